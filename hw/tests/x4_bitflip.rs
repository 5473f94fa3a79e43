//! The X4 decoder on a long corrupted stream: 60 s of packets (5 kHz samples, 7 Hz
//! revolutions, up to 80 samples a packet) with bits flipped at a rate of 1e-4 by a
//! seeded RNG, read in random chunks.
//!
//! Claims checked:
//! - every packet with no flipped bit is decoded, unchanged;
//! - a packet with flipped bits is accepted only when its flips cancel in the XOR
//!   checksum: an even number of flips at every bit position of the 16-bit words the
//!   checksum covers (the CS word included), none in the header bytes `AA 55`, the LSN
//!   byte or the FSA/LSA check bits, which other checks catch first;
//! - nothing else is accepted (no packet is conjured out of corrupted bytes).

// Test helpers outside #[test] functions: a panic is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_hw::x4::{self, RawSample, SampleLayout, ScanPacket, angle_to_raw};

/// Seeds run (all but seed 2 have at least one cancelling pair).
const SEEDS: std::ops::RangeInclusive<u64> = 1..=8;
const DURATION_S: f64 = 60.0;
const SAMPLE_RATE_HZ: f64 = 5000.0;
const SCAN_RATE_HZ: f64 = 7.0;
const FLIP_RATE: f64 = 1e-4;

struct Sent {
    packet: ScanPacket,
    start: usize,
    end: usize,
}

/// 60 s of X4 packets: per revolution a one-sample ring-start packet at 0°, then
/// packets of 80 samples (the last one shorter).
fn stream(rng: &mut ChaCha8Rng) -> (Vec<u8>, Vec<Sent>) {
    let per_rev = (SAMPLE_RATE_HZ / SCAN_RATE_HZ).round() as usize;
    let step_deg = 360.0 / per_rev as f64;
    let revs = (DURATION_S * SCAN_RATE_HZ) as usize;
    let mut bytes = Vec::new();
    let mut sent = Vec::new();
    let range = |rng: &mut ChaCha8Rng| {
        if rng.random_bool(0.05) {
            RawSample::default()
        } else {
            RawSample::plain_from_mm(rng.random_range(120.0..10_000.0))
        }
    };
    for _ in 0..revs {
        let mut k = 0;
        while k < per_rev {
            let n = if k == 0 { 1 } else { 80.min(per_rev - k) };
            let samples = (0..n).map(|_| range(rng)).collect();
            let fsa = angle_to_raw(k as f64 * step_deg);
            let lsa = angle_to_raw((k + n - 1) as f64 * step_deg);
            let packet =
                ScanPacket::new(u8::from(k == 0), fsa, lsa, SampleLayout::Plain, samples).unwrap();
            let start = bytes.len();
            packet.encode(&mut bytes);
            sent.push(Sent {
                packet,
                start,
                end: bytes.len(),
            });
            k += n;
        }
    }
    (bytes, sent)
}

/// Flips each bit with probability `rate`; returns the flipped bit indices, sorted.
fn flip_bits(bytes: &mut [u8], rate: f64, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let bits = bytes.len() * 8;
    let mut flips = Vec::new();
    // Gaps between flips are geometric: sample them instead of every bit.
    let mut i = 0usize;
    loop {
        let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
        i += (u.ln() / (1.0 - rate).ln()).floor() as usize;
        if i >= bits {
            break;
        }
        bytes[i / 8] ^= 1 << (i % 8);
        flips.push(i);
        i += 1;
    }
    flips
}

/// Whether the flips (bit offsets within one packet) slip past every check: none in
/// `AA 55`, LSN or a check bit, and an even count at each of the 16 word-bit positions.
fn flips_cancel(flips: &[usize]) -> bool {
    let caught = |bit: usize| {
        let byte = bit / 8;
        byte < 2 || byte == 3 || (bit == 4 * 8) || (bit == 6 * 8)
    };
    if flips.is_empty() || flips.iter().any(|&b| caught(b)) {
        return false;
    }
    let mut parity = 0u16;
    for &b in flips {
        // Bit b of the packet is bit (b mod 16) of its little-endian 16-bit word.
        parity ^= 1 << (b % 16);
    }
    parity == 0
}

#[test]
fn only_cancelling_flips_slip_through_the_checksum() {
    let mut slipped = 0;
    for seed in SEEDS {
        slipped += run(seed);
    }
    // The figures the test stands on: the weakness shows up, and only where predicted.
    assert!(slipped >= 1, "no seed has a cancelling pair");
}

/// One corrupted stream; returns how many corrupted packets were accepted.
fn run(seed: u64) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (clean, sent) = stream(&mut rng);
    let mut bytes = clean.clone();
    let flips = flip_bits(&mut bytes, FLIP_RATE, &mut rng);

    // Flips per packet (as bit offsets within the packet).
    let mut per_packet: Vec<Vec<usize>> = vec![Vec::new(); sent.len()];
    let mut p = 0;
    for &f in &flips {
        while sent[p].end * 8 <= f {
            p += 1;
        }
        per_packet[p].push(f - sent[p].start * 8);
    }
    let corrupted = per_packet.iter().filter(|f| !f.is_empty()).count();
    let predicted: Vec<usize> = (0..sent.len())
        .filter(|&i| flips_cancel(&per_packet[i]))
        .collect();

    // Decode in random chunks, noting where each accepted packet ends.
    let mut d = x4::Decoder::new(SampleLayout::Plain);
    let mut accepted = Vec::new();
    let mut pushed = 0;
    while pushed < bytes.len() {
        let n = rng.random_range(1..=4096).min(bytes.len() - pushed);
        d.push(&bytes[pushed..pushed + n]);
        pushed += n;
        while let Some(item) = d.next() {
            if let Ok(x4::Frame::Scan(packet)) = item {
                accepted.push((pushed - d.pending_len(), packet));
            }
        }
    }

    let by_end: std::collections::HashMap<usize, usize> =
        sent.iter().enumerate().map(|(i, s)| (s.end, i)).collect();
    let mut accepted_corrupted = Vec::new();
    let mut seen = vec![false; sent.len()];
    for (end, packet) in &accepted {
        let Some(&i) = by_end.get(end) else {
            panic!("a packet ending at byte {end} was conjured out of corrupted bytes");
        };
        seen[i] = true;
        let on_wire = &bytes[sent[i].start..sent[i].end];
        assert_eq!(packet.to_bytes(), on_wire, "packet {i} decoded wrongly");
        if per_packet[i].is_empty() {
            assert_eq!(packet, &sent[i].packet);
        } else {
            accepted_corrupted.push(i);
        }
    }
    let intact_missed: Vec<usize> = (0..sent.len())
        .filter(|&i| per_packet[i].is_empty() && !seen[i])
        .collect();

    let c = d.counters();
    eprintln!(
        "seed {seed}: {} packets, {} bytes, {} bits flipped; {} packets corrupted; \
         {} accepted ({} intact, {} corrupted: {:?}); predicted cancelling: {:?}",
        sent.len(),
        bytes.len(),
        flips.len(),
        corrupted,
        accepted.len(),
        accepted.len() - accepted_corrupted.len(),
        accepted_corrupted.len(),
        accepted_corrupted
            .iter()
            .map(|&i| (i, &per_packet[i]))
            .collect::<Vec<_>>(),
        predicted,
    );
    eprintln!("{c:?}");

    assert!(
        intact_missed.is_empty(),
        "intact packets missed: {intact_missed:?}"
    );
    assert_eq!(accepted_corrupted, predicted);
    assert_eq!(accepted.len(), sent.len() - corrupted + predicted.len());
    assert!(flips.len() > 400, "{}", flips.len());
    // Every refused packet whose `AA 55` survived is an error item of its own.
    let header_hit = per_packet
        .iter()
        .filter(|f| f.iter().any(|&b| b < 16))
        .count();
    let refused_with_header = corrupted - predicted.len() - header_hit;
    assert!(c.errors() >= refused_with_header as u64, "{c:?}");
    assert_eq!(
        c.frame_bytes + c.bytes_skipped + d.pending_len() as u64,
        bytes.len() as u64
    );
    predicted.len()
}
