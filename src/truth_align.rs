//! Truth for a recording made through the devices: `map REC.mcap --truth-from SIM.mcap`.
//!
//! A recording `record` made from emulated devices has no truth topics, and its stamps
//! are the host's clock, not the simulation's. `emulate --truth-out SIM.mcap` writes the
//! simulation's own recording, truth included. This module pairs the two:
//!
//! - **Scans by content.** A revolution reaches the host through the X4's wire, which
//!   carries each range as a ¼ mm word; the emulator puts the word of every valid beam
//!   and 0 for the others, and the host keeps every sample it receives. So a recorded
//!   scan is a simulated one exactly when the two have the same words, sample for
//!   sample: the lidar data names its revolution, no clock needed.
//!   Range noise makes every simulated scan's words unique; when two are the same (a
//!   still robot without noise), the one nearest the median clock offset of the unique
//!   pairs is taken, and a pair off that offset by more than half a scan period is not
//!   trusted.
//! - **Hits by beam.** The `/truth/hits` of a paired simulated scan are restamped with
//!   the recorded scan's stamp, so each point is scored against the true hit of its own
//!   beam (same revolution, same beam index).
//! - **Poses by the clock offset.** `/truth/pose` is shifted by the median offset of the
//!   paired scans (host stamp − simulation stamp), kept over the recording's span, and
//!   starts with the true pose interpolated at the recording's first stamp, where `map`
//!   anchors the map frame.
//!
//! The result is written as a recording of its own: REC's messages and robot, SIM's
//! truth metadata and the aligned truth topics, which `map` scores as it scores a
//! simulation's recording.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, bail};
use scantwin_core::recording::{RecordingReader, RecordingWriter};
use scantwin_core::sensor::{LidarScan, Message};
use scantwin_core::truth::TruthPose;
use scantwin_hw::x4::RawSample;
use serde::Serialize;

/// How a recording was paired with the simulation behind its devices.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthAlignment {
    /// The simulation's recording.
    pub truth_from: String,
    /// Scans of the simulation.
    pub simulated_scans: u64,
    /// Scans of the recording.
    pub scans: u64,
    /// Of them, paired with a simulated scan (their points are scored).
    pub matched_scans: u64,
    /// Of the paired ones, those whose words more than one simulated scan had.
    pub ambiguous_scans: u64,
    /// Recorded scans whose words matched simulated ones only off the clock offset.
    pub rejected_scans: u64,
    /// Median of (recorded stamp − simulated stamp) over the paired scans, ns.
    pub clock_offset_ns: i64,
    /// Largest |offset − median| over the paired scans: the host's stamping jitter, ns.
    pub clock_offset_spread_ns: i64,
    /// True poses written, over the recording's span.
    pub truth_poses: u64,
}

/// The key of a scan as the X4 carries it: every sample's ¼ mm word, in order (the
/// host keeps every sample of a revolution, so the two scans have the same samples).
fn wire_key(scan: &LidarScan, simulated: bool) -> u64 {
    // FNV-1a, 64 bit: deterministic across runs and platforms.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            hash ^= u64::from(b);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(&(scan.len() as u64).to_le_bytes());
    for (i, &r) in scan.ranges_m.iter().enumerate() {
        // The emulator sends the word of each valid beam, 0 for the rest; the host
        // turns 0 into NaN and any other word back into its range.
        let on_wire = if simulated {
            scan.is_valid(i)
        } else {
            r.is_finite()
        };
        let word = if on_wire {
            RawSample::plain_from_mm(f64::from(r) * 1000.0).distance
        } else {
            0
        };
        eat(&word.to_le_bytes());
    }
    hash
}

/// Recorded scans paired with simulated ones.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Pairing {
    /// `(recorded stamp, simulated stamp)`, in recorded order, ns.
    pairs: Vec<(i64, i64)>,
    /// The median clock offset of the unique pairs, ns.
    offset_ns: i64,
    /// Pairs chosen among several simulated scans with the same key.
    ambiguous: u64,
    /// Recorded scans whose key matched only off the clock offset.
    rejected: u64,
}

/// Pairs recorded scans (stamp, key) with simulated ones; `None` when no key matches a
/// single simulated scan.
fn pair_scans(
    recorded: &[(i64, u64)],
    simulated: &[(i64, u64)],
    half_period_ns: i64,
) -> Option<Pairing> {
    let mut by_key: HashMap<u64, Vec<i64>> = HashMap::new();
    for &(stamp_ns, key) in simulated {
        by_key.entry(key).or_default().push(stamp_ns);
    }
    let mut unique: Vec<i64> = recorded
        .iter()
        .filter_map(|(stamp_ns, key)| match by_key.get(key).map(Vec::as_slice) {
            Some([sim_ns]) => Some(stamp_ns - sim_ns),
            _ => None,
        })
        .collect();
    if unique.is_empty() {
        return None;
    }
    unique.sort_unstable();
    let offset_ns = unique[unique.len() / 2];
    let (mut pairs, mut ambiguous, mut rejected) = (Vec::new(), 0, 0);
    for (stamp_ns, key) in recorded {
        let Some(candidates) = by_key.get(key) else {
            continue;
        };
        let best = candidates
            .iter()
            .copied()
            .min_by_key(|sim_ns| (stamp_ns - sim_ns - offset_ns).abs());
        match best {
            Some(sim_ns) if (stamp_ns - sim_ns - offset_ns).abs() <= half_period_ns => {
                ambiguous += u64::from(candidates.len() > 1);
                pairs.push((*stamp_ns, sim_ns));
            }
            _ => rejected += 1,
        }
    }
    Some(Pairing {
        pairs,
        offset_ns,
        ambiguous,
        rejected,
    })
}

/// Writes `out`: `recording`'s messages with the truth of `simulation` aligned to them
/// (see the module docs), and returns how they were paired.
pub fn write_aligned(
    recording: &Path,
    simulation: &Path,
    out: &Path,
) -> anyhow::Result<TruthAlignment> {
    let rec_reader = RecordingReader::open(recording)?;
    let robot = rec_reader.robot_description().with_context(|| {
        format!(
            "{}: no robot description (metadata record `scantwin.robot`)",
            recording.display()
        )
    })?;
    if rec_reader.truth().is_some() {
        bail!(
            "{}: already has the truth of a simulation: --truth-from is for recordings made through the devices",
            recording.display()
        );
    }
    let sim_reader = RecordingReader::open(simulation)?;
    let Some(truth) = sim_reader.truth() else {
        bail!(
            "--truth-from {}: no simulation truth (metadata record `scantwin.truth`): write it with `emulate --truth-out`",
            simulation.display()
        );
    };
    let robot_rate_hz = robot.lidar.scan_rate_hz;

    let mut simulated = Vec::new();
    for message in sim_reader {
        if let Message::Scan(scan) = message? {
            simulated.push((scan.stamp_ns, wire_key(&scan, true)));
        }
    }
    let mut recorded = Vec::new();
    let mut span: Option<(i64, i64)> = None;
    for message in rec_reader {
        let message = message?;
        let stamp_ns = message.stamp_ns();
        span = Some(span.map_or((stamp_ns, stamp_ns), |(a, b)| {
            (a.min(stamp_ns), b.max(stamp_ns))
        }));
        if let Message::Scan(scan) = &message {
            recorded.push((scan.stamp_ns, wire_key(scan, false)));
        }
    }
    let Some((first_ns, last_ns)) = span else {
        bail!("{}: no messages", recording.display());
    };
    let half_period_ns = (0.5e9 / robot_rate_hz).round() as i64;
    let Some(Pairing {
        pairs,
        offset_ns,
        ambiguous,
        rejected,
    }) = pair_scans(&recorded, &simulated, half_period_ns)
    else {
        bail!(
            "--truth-from {}: none of the {} scans of {} is one of its {} scans: was the recording made from this emulation?",
            simulation.display(),
            recorded.len(),
            recording.display(),
            simulated.len()
        );
    };
    let spread_ns = pairs
        .iter()
        .map(|(rec_ns, sim_ns)| (rec_ns - sim_ns - offset_ns).abs())
        .max()
        .unwrap_or(0);
    let restamp: HashMap<i64, i64> = pairs
        .iter()
        .map(|&(rec_ns, sim_ns)| (sim_ns, rec_ns))
        .collect();

    // The aligned truth, streamed from the simulation's recording.
    let mut truth_messages = {
        let mut reader = RecordingReader::open(simulation)?;
        let mut previous: Option<TruthPose> = None;
        let mut started = false;
        let mut pending: Option<Message> = None;
        std::iter::from_fn(move || {
            if let Some(m) = pending.take() {
                return Some(Ok(m));
            }
            loop {
                let message = match reader.next()? {
                    Ok(m) => m,
                    Err(e) => return Some(Err(anyhow::Error::from(e))),
                };
                match message {
                    Message::TruthHits(mut hits) => {
                        if let Some(&rec_ns) = restamp.get(&hits.stamp_ns) {
                            hits.stamp_ns = rec_ns;
                            return Some(Ok(Message::TruthHits(hits)));
                        }
                    }
                    Message::TruthPose(mut pose) => {
                        pose.stamp_ns += offset_ns;
                        let last = previous.replace(pose);
                        if pose.stamp_ns < first_ns || pose.stamp_ns > last_ns + 1_000_000_000 {
                            continue;
                        }
                        if !started {
                            started = true;
                            if let Some(before) = last.filter(|b| b.stamp_ns < first_ns) {
                                let t = (first_ns - before.stamp_ns) as f64
                                    / (pose.stamp_ns - before.stamp_ns) as f64;
                                let first = TruthPose {
                                    stamp_ns: first_ns,
                                    world_from_base: before.interpolate(&pose, t),
                                };
                                pending = Some(Message::TruthPose(pose));
                                return Some(Ok(Message::TruthPose(first)));
                            }
                        }
                        return Some(Ok(Message::TruthPose(pose)));
                    }
                    _ => {}
                }
            }
        })
        .peekable()
    };

    let mut writer = RecordingWriter::create(out, &robot, Some(&truth))?;
    let mut truth_poses = 0;
    let mut messages = RecordingReader::open(recording)?.peekable();
    loop {
        let take_truth = match (messages.peek(), truth_messages.peek()) {
            (None, None) => break,
            (Some(_), None) => false,
            (None, Some(_)) => true,
            (Some(Ok(m)), Some(Ok(t))) => t.stamp_ns() < m.stamp_ns(),
            (Some(Err(_)), _) => false,
            (_, Some(Err(_))) => true,
        };
        let message = if take_truth {
            truth_messages.next().context("truth stream")??
        } else {
            messages.next().context("recording stream")??
        };
        truth_poses += u64::from(matches!(message, Message::TruthPose(_)));
        writer.write(&message)?;
    }
    writer.finish()?;
    Ok(TruthAlignment {
        truth_from: simulation.display().to_string(),
        simulated_scans: simulated.len() as u64,
        scans: recorded.len() as u64,
        matched_scans: pairs.len() as u64,
        ambiguous_scans: ambiguous,
        rejected_scans: rejected,
        clock_offset_ns: offset_ns,
        clock_offset_spread_ns: spread_ns,
        truth_poses,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scans_pair_by_content_and_ties_by_the_clock_offset() {
        // Simulated keys 1..=5 at 0, 100, …; key 9 twice (a still robot, no noise).
        let simulated = [(0, 1), (100, 2), (200, 9), (300, 9), (400, 3), (500, 4)];
        // Recorded ~1000 later, with jitter; key 9 once; key 4 far off the offset; key 7
        // was never simulated.
        let recorded = [(1102, 2), (1299, 9), (1401, 3), (1700, 4), (1800, 7)];
        let pairing = pair_scans(&recorded, &simulated, 50).unwrap();
        assert_eq!(
            pairing,
            Pairing {
                pairs: vec![(1102, 100), (1299, 300), (1401, 400)],
                offset_ns: 1002,
                ambiguous: 1,
                rejected: 1,
            }
        );
        assert!(pair_scans(&[(0, 42)], &simulated, 50).is_none());
    }

    #[test]
    fn a_scan_through_the_wire_has_its_simulated_key() {
        let simulated = LidarScan {
            angle_min_rad: -std::f32::consts::PI,
            angle_increment_rad: 0.0088,
            range_min_m: 0.12,
            range_max_m: 10.0,
            ranges_m: vec![1.234_567, f32::NAN, 0.05, 9.876_543, 20.0],
            ..Default::default()
        };
        // What the host decodes: each valid range rounded to ¼ mm, the rest NaN.
        let decoded = LidarScan {
            ranges_m: vec![
                (4938.0_f64 / 4000.0) as f32,
                f32::NAN,
                f32::NAN,
                (39506.0_f64 / 4000.0) as f32,
                f32::NAN,
            ],
            ..simulated.clone()
        };
        assert_eq!(wire_key(&simulated, true), wire_key(&decoded, false));
        let off_by_a_word = LidarScan {
            ranges_m: vec![
                (4939.0_f64 / 4000.0) as f32,
                f32::NAN,
                f32::NAN,
                (39506.0_f64 / 4000.0) as f32,
                f32::NAN,
            ],
            ..simulated.clone()
        };
        assert_ne!(wire_key(&simulated, true), wire_key(&off_by_a_word, false));
    }
}
