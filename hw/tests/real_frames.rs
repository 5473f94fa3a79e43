//! Real frames with published decoded values: the three HiPNUC example frames
//! (`data/hipnuc_frames.txt`, values in `data/hipnuc_expected.txt`) and two YDLIDAR
//! T-mini Pro scan packets (`data/tmini_pro_packets.txt`).

// Test helpers outside #[test] functions: a panic is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use scantwin_hw::hipnuc::{self, EulerConvention, EulerDeg, EulerSource, ImuConfig, Item};
use scantwin_hw::x4::{self, AngleCorrection, SampleLayout};

fn hex_bytes(s: &str) -> Vec<u8> {
    s.split_ascii_whitespace()
        .map(|h| u8::from_str_radix(h, 16).unwrap())
        .collect()
}

/// The named frames of `hipnuc_frames.txt`.
fn hipnuc_frames() -> Vec<(String, Vec<u8>)> {
    let text = include_str!("data/hipnuc_frames.txt");
    let frames: Vec<_> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let parts: Vec<&str> = l.split('|').collect();
            (parts[0].trim().to_string(), hex_bytes(parts[2]))
        })
        .collect();
    assert_eq!(frames.len(), 3, "the data file must hold three frames");
    frames
}

fn decode_one(bytes: &[u8]) -> hipnuc::Frame {
    let mut d = hipnuc::Decoder::new();
    d.push(bytes);
    let items: Vec<_> = d.by_ref().collect();
    assert_eq!(items.len(), 1, "{items:?}");
    assert_eq!(d.counters().frames_ok, 1);
    assert_eq!(d.counters().bytes_skipped, 0);
    items.into_iter().next().unwrap().unwrap()
}

/// `actual` equals the printed `expected` to within half a unit of its last printed
/// digit (at least `min_decimals` digits are taken as printed).
#[track_caller]
fn close(actual: f64, expected: &str, min_decimals: usize) {
    let decimals = expected
        .split('.')
        .nth(1)
        .map_or(0, str::len)
        .max(min_decimals);
    let tol = 0.5 * 10f64.powi(-(decimals as i32)) + 1e-9;
    let e: f64 = expected.parse().unwrap();
    assert!(
        (actual - e).abs() <= tol,
        "{actual} is not {expected} (±{tol})"
    );
}

#[track_caller]
fn close_all(actual: &[f64], expected: &[&str], min_decimals: usize) {
    assert_eq!(actual.len(), expected.len());
    for (a, e) in actual.iter().zip(expected) {
        close(*a, e, min_decimals);
    }
}

fn crc_field(bytes: &[u8]) -> u16 {
    u16::from_le_bytes([bytes[4], bytes[5]])
}

#[test]
fn hipnuc_legacy_items_decode_to_the_manuals_values() {
    let (name, bytes) = &hipnuc_frames()[0];
    assert_eq!(name, "legacy_items");
    assert_eq!(crc_field(bytes), 0x61FD);
    let frame = decode_one(bytes);
    let tags: Vec<u8> = frame.items().iter().map(Item::tag).collect();
    assert_eq!(tags, [0x90, 0xA0, 0xB0, 0xC0, 0xD0, 0xF0]);
    // The 0xD0 item is pitch, roll, yaw on the wire.
    assert_eq!(
        frame.items()[4],
        Item::Euler {
            pitch_centideg: -3484,
            roll_centideg: 3692,
            yaw_decideg: 443
        }
    );
    let r = frame.reading();
    assert_eq!(r.id, Some(0));
    close_all(&r.acc_g.unwrap(), &["0.597", "0.317", "0.738"], 0);
    close_all(&r.gyr_dps.unwrap(), &["-0.2", "2.3", "6.8"], 0);
    close_all(&r.mag_ut.unwrap(), &["-12.8", "-16.0", "-20.6"], 0);
    let e = r.euler.unwrap();
    close_all(
        &[e.pitch_deg, e.roll_deg, e.yaw_deg],
        &["-34.84", "36.92", "44.3"],
        0,
    );
    assert_eq!(e.source, EulerSource::LegacyItem);
    assert_eq!(r.pressure_pa, Some(0.0));
    assert_eq!(r.quat_wxyz, None);

    // No quaternion: the orientation comes from the Euler angles.
    let s = ImuConfig::default().to_imu_sample(0, &r).unwrap();
    let want = EulerConvention::YawPitchYRollX.rotation(&e);
    assert!(s.orientation.angle_to(&want) < 1e-12);
    assert!((s.linear_acceleration_mps2.x - 0.597 * 9.80665).abs() < 1e-9);
}

#[test]
fn hipnuc_legacy_0x91_decodes_in_the_current_layout() {
    let (name, bytes) = &hipnuc_frames()[1];
    assert_eq!(name, "legacy_0x91");
    assert_eq!(crc_field(bytes), 0x516C);
    let frame = decode_one(bytes);
    let Item::Imusol(s) = &frame.items()[0] else {
        panic!("{frame:?}")
    };
    assert_eq!(frame.items().len(), 1);
    // Older layout: id 0 in the low byte of `status`; the rest of it and the
    // temperature are reserved bytes.
    assert_eq!(s.status & 0xFF, 0);
    let r = frame.reading();
    close_all(&r.acc_g.unwrap(), &["0.224", "0.770", "0.691"], 3);
    close_all(&r.gyr_dps.unwrap(), &["-54.708", "-20.077", "-119.07"], 3);
    close_all(&r.mag_ut.unwrap(), &["19.183", "-26.208", "-34.542"], 3);
    let e = r.euler.unwrap();
    close_all(
        &[e.roll_deg, e.pitch_deg, e.yaw_deg],
        &["48.72", "-21.014", "-45.512"],
        3,
    );
    close_all(
        &r.quat_wxyz.unwrap(),
        &["0.855", "0.31", "-0.31", "-0.277"],
        3,
    );
    assert_eq!(r.system_time_ms, Some(0x0004_BBBD));
}

#[test]
fn hipnuc_hi91_decodes_to_the_driver_tests_values() {
    let (name, bytes) = &hipnuc_frames()[2];
    assert_eq!(name, "hi91");
    assert_eq!(crc_field(bytes), 0xBB14);
    let frame = decode_one(bytes);
    let r = frame.reading();
    assert_eq!(r.status, Some(0x1508));
    assert_eq!(r.temperature_c, Some(35));
    close(r.pressure_pa.unwrap(), "100676.1", 0);
    assert_eq!(r.system_time_ms, Some(1_840_392));
    close_all(&r.acc_g.unwrap(), &["-0.220615", "0.209189", "0.948889"], 0);
    close_all(&r.gyr_dps.unwrap(), &["-0.0617", "-0.0060", "-0.0101"], 0);
    close_all(&r.mag_ut.unwrap(), &["7.892", "14.625", "-60.042"], 0);
    let e = r.euler.unwrap();
    close_all(
        &[e.roll_deg, e.pitch_deg, e.yaw_deg],
        &["13.052", "12.188", "-122.477"],
        0,
    );
    close_all(
        &r.quat_wxyz.unwrap(),
        &["-0.485922", "-0.14982", "0.038087", "0.860223"],
        0,
    );

    let s = ImuConfig::default().to_imu_sample(42, &r).unwrap();
    assert_eq!(s.stamp_ns, 42);
    assert!((s.linear_acceleration_mps2.z - 0.948889 * 9.80665).abs() < 1e-5);
    assert!((s.angular_velocity_rps.x - (-0.0617f64).to_radians()).abs() < 1e-6);
}

/// The Euler conventions documented in `hipnuc::ImuConfig`: each example frame's
/// angles, composed in its convention, give back its own quaternion.
#[test]
fn hipnuc_euler_conventions_match_the_example_frames() {
    let frames = hipnuc_frames();
    let error_deg = |bytes: &[u8], convention: EulerConvention| {
        let r = decode_one(bytes).reading();
        let e = r.euler.unwrap();
        let [w, x, y, z] = r.quat_wxyz.unwrap();
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let from_euler = convention.rotation(&EulerDeg {
            source: EulerSource::LegacyItem,
            ..e
        });
        q.angle_to(&from_euler).to_degrees()
    };
    // The older frame prints its quaternion to 3 decimals: ≈0.06° of slack.
    let older = error_deg(&frames[1].1, EulerConvention::YawPitchYRollX);
    assert!(older < 0.1, "{older}°");
    let current = error_deg(&frames[2].1, EulerConvention::YawPitchXRollY);
    assert!(current < 0.001, "{current}°");
    // And not the other way round.
    assert!(error_deg(&frames[1].1, EulerConvention::YawPitchXRollY) > 5.0);
    assert!(error_deg(&frames[2].1, EulerConvention::YawPitchYRollX) > 1.0);
}

fn tmini_packets() -> Vec<Vec<u8>> {
    let packets: Vec<_> = include_str!("data/tmini_pro_packets.txt")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(hex_bytes)
        .collect();
    assert_eq!(packets.len(), 2);
    packets
}

#[test]
fn tmini_pro_packets_pass_the_intensity_layout_checksum() {
    for bytes in tmini_packets() {
        let mut d = x4::Decoder::new(SampleLayout::Intensity8);
        d.push(&bytes);
        let Some(Ok(x4::Frame::Scan(p))) = d.next() else {
            panic!("packet not decoded: {:?}", d.counters())
        };
        assert_eq!(d.next(), None);
        assert_eq!(p.wire_len(), bytes.len());
        assert_eq!(p.to_bytes(), bytes, "re-encoding gives the same bytes");
        assert_eq!(p.checksum(), u16::from_le_bytes([bytes[8], bytes[9]]));
        // Plausible content: ranges within the T-mini Pro's 0.02–12 m.
        for i in 0..p.len() {
            let r = p.range_mm(i);
            assert!(r == 0.0 || (20.0..12_000.0).contains(&r), "{r}");
            let a = p.sample_angle_deg(i, AngleCorrection::None);
            assert!((0.0..360.0).contains(&a));
        }

        // The plain (X4) layout reads the same bytes as a different packet, which
        // fails its checksum.
        let mut plain = x4::Decoder::new(SampleLayout::Plain);
        plain.push(&bytes);
        let items: Vec<_> = plain.by_ref().collect();
        assert!(items.iter().all(|i| i.is_err()), "{items:?}");
        assert!(plain.counters().bad_checksum >= 1);
    }
}

#[test]
fn tmini_pro_packet_fields() {
    let bytes = &tmini_packets()[0];
    let mut d = x4::Decoder::new(SampleLayout::Intensity8);
    d.push(bytes);
    let Some(Ok(x4::Frame::Scan(p))) = d.next() else {
        panic!()
    };
    assert_eq!(p.ct(), 0xB0);
    assert!(!p.is_ring_start());
    assert_eq!(p.len(), 0x27);
    assert_eq!((p.fsa(), p.lsa()), (0x28E3, 0x39F3));
    // First sample: intensity 0x79, distance word 0x05B6: 365 mm, flags 2.
    assert_eq!(p.samples()[0].intensity, 0x79);
    assert_eq!(p.range_mm(0), f64::from(0x05B6u16 >> 2));
    assert_eq!(p.flags(0), 2);
}
