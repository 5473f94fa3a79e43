//! Encode → decode round trips for every frame type of every codec, under arbitrary
//! read splits and after a garbage prefix (garbage that cannot start a frame: resync
//! is then exact, and the garbage must come out as junk items only).

// Test helpers outside #[test] functions: a panic is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Debug;

use proptest::collection::vec;
use proptest::prelude::*;
use scantwin_hw::stream::{DecodeCounters, FrameDecoder, FrameParser};
use scantwin_hw::{base, hipnuc, x4};

/// Pushes `garbage` then `bytes` cut at `cuts`, draining after every push.
fn decode_split<P: FrameParser>(
    mut decoder: FrameDecoder<P>,
    garbage: &[u8],
    bytes: &[u8],
    cuts: &[usize],
) -> (Vec<P::Frame>, Vec<P::Error>, DecodeCounters, usize) {
    let mut stream = garbage.to_vec();
    stream.extend_from_slice(bytes);
    let mut points: Vec<usize> = cuts.iter().map(|c| c % (stream.len() + 1)).collect();
    points.push(0);
    points.push(stream.len());
    points.sort_unstable();
    let (mut frames, mut errors) = (Vec::new(), Vec::new());
    for w in points.windows(2) {
        decoder.push(&stream[w[0]..w[1]]);
        for item in decoder.by_ref() {
            match item {
                Ok(f) => frames.push(f),
                Err(e) => errors.push(e),
            }
        }
    }
    (frames, errors, decoder.counters(), decoder.pending_len())
}

/// Checks the frames came back (compared by their encodings, so NaN payloads count),
/// the garbage came out as junk, and the counters add up.
fn check<E: Debug>(
    sent: &[Vec<u8>],
    got: &[Vec<u8>],
    errors: &[E],
    is_junk: impl Fn(&E) -> bool,
    counters: DecodeCounters,
    pending: usize,
    garbage_len: usize,
) -> Result<(), TestCaseError> {
    prop_assert_eq!(got, sent);
    prop_assert!(errors.iter().all(is_junk), "errors: {:?}", errors);
    prop_assert_eq!(pending, 0);
    prop_assert_eq!(counters.frames_ok, sent.len() as u64);
    let total: usize = sent.iter().map(Vec::len).sum();
    prop_assert_eq!(counters.frame_bytes, total as u64);
    prop_assert_eq!(counters.bytes_skipped, garbage_len as u64);
    prop_assert_eq!(counters.errors(), 0);
    Ok(())
}

fn cuts() -> impl Strategy<Value = Vec<usize>> {
    vec(any::<usize>(), 0..12)
}

// ---------------------------------------------------------------- X4, host side

fn raw_angle() -> impl Strategy<Value = u16> {
    any::<u16>().prop_map(|a| a | 1)
}

fn scan_packet(layout: x4::SampleLayout) -> impl Strategy<Value = x4::ScanPacket> {
    (
        any::<u8>(),
        raw_angle(),
        raw_angle(),
        vec(
            (any::<u16>(), any::<u8>()).prop_map(|(distance, intensity)| x4::RawSample {
                distance,
                intensity,
            }),
            1..=80,
        ),
    )
        .prop_map(move |(ct, fsa, lsa, samples)| {
            x4::ScanPacket::new(ct, fsa, lsa, layout, samples).unwrap()
        })
}

fn x4_frame(layout: x4::SampleLayout) -> impl Strategy<Value = x4::Frame> {
    prop_oneof![
        4 => scan_packet(layout).prop_map(x4::Frame::Scan),
        1 => (any::<u8>(), any::<u16>(), any::<u8>(), any::<[u8; 16]>()).prop_map(
            |(model, firmware, hardware, serial)| x4::Frame::DeviceInfo(x4::DeviceInfo {
                model,
                firmware,
                hardware,
                serial,
            })
        ),
        1 => (any::<u8>(), any::<u16>()).prop_map(|(s, error_code)| x4::Frame::Health(
            x4::Health {
                status: x4::HealthStatus::from_code(s),
                error_code,
            }
        )),
        1 => (0u32..(1 << 30), 0u8..4).prop_map(|(length, mode)| x4::Frame::ScanStarted(
            x4::ReplyHeader {
                length,
                mode: x4::ReplyMode::from_bits(mode),
                kind: x4::REPLY_SCAN,
            }
        )),
    ]
}

/// Junk that cannot start an X4 frame.
fn x4_garbage() -> impl Strategy<Value = Vec<u8>> {
    vec(
        any::<u8>().prop_filter("sync", |b| *b != 0xAA && *b != 0xA5),
        0..300,
    )
}

fn x4_round_trip(
    layout: x4::SampleLayout,
    frames: Vec<x4::Frame>,
    garbage: Vec<u8>,
    cuts: Vec<usize>,
) -> Result<(), TestCaseError> {
    let sent: Vec<Vec<u8>> = frames
        .iter()
        .map(|f| {
            let mut v = Vec::new();
            f.encode(&mut v);
            v
        })
        .collect();
    let (got, errors, counters, pending) =
        decode_split(x4::Decoder::new(layout), &garbage, &sent.concat(), &cuts);
    prop_assert_eq!(&got, &frames);
    let got: Vec<Vec<u8>> = got
        .iter()
        .map(|f| {
            let mut v = Vec::new();
            f.encode(&mut v);
            v
        })
        .collect();
    check(
        &sent,
        &got,
        &errors,
        |e| matches!(e, x4::Error::Junk { .. }),
        counters,
        pending,
        garbage.len(),
    )
}

proptest! {
    #[test]
    fn x4_plain_frames_round_trip(
        frames in vec(x4_frame(x4::SampleLayout::Plain), 1..8),
        garbage in x4_garbage(),
        cuts in cuts(),
    ) {
        x4_round_trip(x4::SampleLayout::Plain, frames, garbage, cuts)?;
    }

    #[test]
    fn x4_intensity_frames_round_trip(
        frames in vec(x4_frame(x4::SampleLayout::Intensity8), 1..8),
        garbage in x4_garbage(),
        cuts in cuts(),
    ) {
        x4_round_trip(x4::SampleLayout::Intensity8, frames, garbage, cuts)?;
    }

    #[test]
    fn x4_commands_round_trip(
        codes in vec(any::<u8>().prop_filter("sync", |c| *c != x4::COMMAND_SYNC), 1..20),
        garbage in vec(any::<u8>().prop_filter("sync", |b| *b != x4::COMMAND_SYNC), 0..50),
        cuts in cuts(),
    ) {
        let commands: Vec<x4::Command> = codes.iter().map(|&c| x4::Command::from_code(c)).collect();
        let sent: Vec<Vec<u8>> = commands.iter().map(|c| c.encode().to_vec()).collect();
        let (got, errors, counters, pending) =
            decode_split(x4::CommandDecoder::new(), &garbage, &sent.concat(), &cuts);
        prop_assert_eq!(&got, &commands);
        let got: Vec<Vec<u8>> = got.iter().map(|c| c.encode().to_vec()).collect();
        check(&sent, &got, &errors, |e| matches!(e, x4::Error::Junk { .. }),
            counters, pending, garbage.len())?;
    }
}

// ---------------------------------------------------------------- HiPNUC

fn f32_bits() -> impl Strategy<Value = f32> {
    any::<u32>().prop_map(f32::from_bits)
}

fn imusol() -> impl Strategy<Value = hipnuc::Imusol> {
    (
        (any::<u16>(), any::<i8>(), f32_bits(), any::<u32>()),
        (
            [f32_bits(), f32_bits(), f32_bits()],
            [f32_bits(), f32_bits(), f32_bits()],
        ),
        [f32_bits(), f32_bits(), f32_bits()],
        (f32_bits(), f32_bits(), f32_bits()),
        [f32_bits(), f32_bits(), f32_bits(), f32_bits()],
    )
        .prop_map(
            |(
                (status, temperature_c, pressure_pa, system_time_ms),
                (acc_g, gyr_dps),
                mag_ut,
                (roll_deg, pitch_deg, yaw_deg),
                quat_wxyz,
            )| {
                hipnuc::Imusol {
                    status,
                    temperature_c,
                    pressure_pa,
                    system_time_ms,
                    acc_g,
                    gyr_dps,
                    mag_ut,
                    roll_deg,
                    pitch_deg,
                    yaw_deg,
                    quat_wxyz,
                }
            },
        )
}

fn known_item() -> impl Strategy<Value = hipnuc::Item> {
    use hipnuc::Item;
    prop_oneof![
        any::<u8>().prop_map(Item::Id),
        any::<[i16; 3]>().prop_map(Item::AccMg),
        any::<[i16; 3]>().prop_map(Item::GyroDeciDps),
        any::<[i16; 3]>().prop_map(Item::MagDeciUt),
        any::<[i16; 3]>().prop_map(|[p, r, y]| Item::Euler {
            pitch_centideg: p,
            roll_centideg: r,
            yaw_decideg: y
        }),
        [f32_bits(), f32_bits(), f32_bits(), f32_bits()].prop_map(Item::Quat),
        f32_bits().prop_map(Item::PressurePa),
        imusol().prop_map(Item::Imusol),
    ]
}

fn hipnuc_frame() -> impl Strategy<Value = hipnuc::Frame> {
    let unknown = (
        any::<u8>().prop_filter("unknown tag", |t| hipnuc::item_len(*t).is_none()),
        vec(any::<u8>(), 0..20),
    )
        .prop_map(|(tag, rest)| hipnuc::Item::Unknown { tag, rest });
    (vec(known_item(), 0..6), proptest::option::of(unknown)).prop_filter_map(
        "valid frame",
        |(mut items, unknown)| {
            items.extend(unknown);
            hipnuc::Frame::new(items).ok()
        },
    )
}

proptest! {
    #[test]
    fn hipnuc_frames_round_trip(
        frames in vec(hipnuc_frame(), 1..6),
        garbage in vec(any::<u8>().prop_filter("sync", |b| *b != hipnuc::SYNC[0]), 0..300),
        cuts in cuts(),
    ) {
        let sent: Vec<Vec<u8>> = frames.iter().map(hipnuc::Frame::to_bytes).collect();
        let (got, errors, counters, pending) =
            decode_split(hipnuc::Decoder::new(), &garbage, &sent.concat(), &cuts);
        let got: Vec<Vec<u8>> = got.iter().map(hipnuc::Frame::to_bytes).collect();
        check(&sent, &got, &errors, |e| matches!(e, hipnuc::Error::Junk { .. }),
            counters, pending, garbage.len())?;
    }
}

// ---------------------------------------------------------------- base board

fn base_command() -> impl Strategy<Value = base::Command> {
    use base::Command;
    prop_oneof![
        Just(Command::ReadEncoders),
        Just(Command::ResetEncoders),
        Just(Command::GetBaud),
        any::<(i32, i32)>().prop_map(|(left, right)| Command::MotorSpeeds { left, right }),
        any::<(i32, i32)>().prop_map(|(left, right)| Command::RawPwm { left, right }),
        any::<(i32, i32, i32, i32)>().prop_map(|(kp, kd, ki, ko)| Command::UpdatePid {
            kp,
            kd,
            ki,
            ko
        }),
    ]
}

fn base_reply() -> impl Strategy<Value = base::Reply> {
    use base::Reply;
    prop_oneof![
        Just(Reply::Ok),
        Just(Reply::InvalidCommand),
        any::<i64>().prop_map(Reply::Number),
        any::<(i64, i64)>().prop_map(|(left, right)| Reply::Encoders { left, right }),
    ]
}

/// A garbage line: printable junk that is not a valid line, then the terminator
/// (a line protocol resyncs at line ends, so garbage must end in one).
fn garbage_line(end: &'static [u8], valid: fn(&[u8]) -> bool) -> impl Strategy<Value = Vec<u8>> {
    proptest::option::of("[ -~]{1,40}".prop_filter("invalid", move |s| {
        !s.trim().is_empty() && !valid(s.trim().as_bytes())
    }))
    .prop_map(move |line| {
        line.map_or_else(Vec::new, |l| {
            let mut v = l.into_bytes();
            v.extend_from_slice(end);
            v
        })
    })
}

proptest! {
    #[test]
    fn base_replies_round_trip(
        replies in vec(base_reply(), 1..10),
        garbage in garbage_line(b"\r\n", |l| base::Reply::parse_line(l).is_ok()),
        cuts in cuts(),
    ) {
        let sent: Vec<Vec<u8>> = replies.iter().map(|r| { let mut v = Vec::new(); r.encode(&mut v); v }).collect();
        let (got, errors, counters, pending) =
            decode_split(base::ReplyDecoder::new(), &garbage, &sent.concat(), &cuts);
        prop_assert_eq!(&got, &replies);
        // A garbage line is one bad-line item (not junk): the line parsed and failed.
        prop_assert_eq!(errors.len(), usize::from(!garbage.is_empty()));
        prop_assert_eq!(counters.frames_ok, replies.len() as u64);
        prop_assert_eq!(counters.bytes_skipped, garbage.len() as u64);
        prop_assert_eq!(pending, 0);
    }

    #[test]
    fn base_commands_round_trip(
        commands in vec(base_command(), 1..10),
        garbage in garbage_line(b"\r", |l| base::Command::parse_line(l).is_ok()),
        cuts in cuts(),
    ) {
        let sent: Vec<Vec<u8>> = commands.iter().map(|c| { let mut v = Vec::new(); c.encode(&mut v); v }).collect();
        let (got, errors, counters, pending) =
            decode_split(base::CommandDecoder::new(), &garbage, &sent.concat(), &cuts);
        prop_assert_eq!(&got, &commands);
        prop_assert_eq!(errors.len(), usize::from(!garbage.is_empty()));
        prop_assert_eq!(counters.frames_ok, commands.len() as u64);
        prop_assert_eq!(pending, 0);
    }
}

// ---------------------------------------------------------------- any bytes at all

/// Every byte pushed is accounted for, whatever the bytes.
fn accounts_for_every_byte<P: FrameParser>(
    decoder: FrameDecoder<P>,
    bytes: &[u8],
    cuts: &[usize],
) -> Result<(), TestCaseError> {
    let (_, _, c, pending) = decode_split(decoder, &[], bytes, cuts);
    prop_assert_eq!(
        c.frame_bytes + c.bytes_skipped + c.bytes_dropped + pending as u64,
        bytes.len() as u64
    );
    Ok(())
}

proptest! {
    #[test]
    fn decoders_account_for_arbitrary_bytes(
        bytes in vec(any::<u8>(), 0..2000),
        cuts in cuts(),
    ) {
        accounts_for_every_byte(x4::Decoder::new(x4::SampleLayout::Plain), &bytes, &cuts)?;
        accounts_for_every_byte(x4::Decoder::new(x4::SampleLayout::Intensity8), &bytes, &cuts)?;
        accounts_for_every_byte(x4::CommandDecoder::new(), &bytes, &cuts)?;
        accounts_for_every_byte(hipnuc::Decoder::new(), &bytes, &cuts)?;
        accounts_for_every_byte(base::ReplyDecoder::new(), &bytes, &cuts)?;
        accounts_for_every_byte(base::CommandDecoder::new(), &bytes, &cuts)?;
    }
}
