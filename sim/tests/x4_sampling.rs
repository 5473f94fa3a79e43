//! The simulated X4 against the real one: a still robot in the lab, its revolutions
//! measured as `scripts/x4-captures.py` measures the three public captures of a real X4
//! (`docs/lidar.md`): samples per revolution (calm capture: median 598) and the share of
//! samples without a return (captures: 11.8–24.3 %).

#![allow(clippy::expect_used)] // A test: a failure to load is a test failure.

mod common;

use scantwin_core::robot::LidarSampling;
use scantwin_core::sensor::{LidarScan, Message};
use scantwin_scenes::{PlanSegment, Scene};
use scantwin_sim::SimConfig;

fn still_lab_scans(seconds: f64, seed: u64) -> Vec<LidarScan> {
    let mut scene = Scene::resolve("lab").expect("the lab loads");
    scene.robot.plan = vec![PlanSegment::Wait {
        duration_s: seconds,
    }];
    let mut config = SimConfig {
        duration_s: Some(seconds),
        seed,
        ..SimConfig::default()
    };
    // The X4 as it samples, its motor at the calm capture's rate (5000 / 598 Hz).
    config.robot.lidar.sampling = LidarSampling::Device;
    config.robot.lidar.scan_rate_hz = 8.36;
    let (messages, _) = common::simulate(&scene, &config);
    messages
        .into_iter()
        .filter_map(|m| match m {
            Message::Scan(s) => Some(s),
            _ => None,
        })
        .collect()
}

#[test]
fn a_still_x4_samples_as_the_calm_capture_and_drops_as_the_captures() {
    let scans = still_lab_scans(6.0, 11);
    assert!(scans.len() >= 45, "{} revolutions", scans.len());
    let mut per_rev: Vec<usize> = scans.iter().map(LidarScan::len).collect();
    per_rev.sort_unstable();
    let median = per_rev[per_rev.len() / 2] as f64;
    let samples: usize = per_rev.iter().sum();
    let zeros: usize = scans
        .iter()
        .map(|s| (0..s.len()).filter(|&i| !s.is_valid(i)).count())
        .sum();
    let zero_share = zeros as f64 / samples as f64;
    println!(
        "{} revolutions: samples per revolution {}..{} (median {median}), {:.1} % zero samples",
        scans.len(),
        per_rev[0],
        per_rev[per_rev.len() - 1],
        100.0 * zero_share
    );
    // The calm capture's median, 598, within 1 %.
    assert!((median / 598.0 - 1.0).abs() <= 0.01, "{median}");
    // Within the three captures' range of zero shares.
    assert!((0.118..=0.243).contains(&zero_share), "{zero_share}");
    // Every sample at its own angle, increasing along the head's turn except where the
    // correction of a nearer range bends it back (at most 10.3°, the correction's span).
    for scan in &scans {
        assert!(scan.has_sample_angles() && scan.is_consistent());
        for i in 1..scan.len() {
            let step = scan.beam_angle_rad(i) - scan.beam_angle_rad(i - 1);
            assert!(step > -0.18 && step < 0.19, "{step}");
            // 200 µs apart: each offset is held in f32, whose step is 7.5 ns at the
            // end of a revolution (0.12 s), and rounded to the ns.
            let dt = scan.beam_stamp_ns(i) - scan.beam_stamp_ns(i - 1);
            assert!((dt - 200_000).abs() <= 9, "{dt}");
        }
    }
}
