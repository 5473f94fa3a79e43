//! The example scene simulates end to end: the robot drives and every topic flows.

mod common;

use scantwin_core::sensor::{Message, Topic};
use scantwin_sim::SimConfig;

#[test]
fn example_scene_produces_every_topic_in_order() {
    let scene = common::example();
    let config = SimConfig {
        duration_s: Some(3.0),
        ..SimConfig::default()
    };
    let (messages, summary) = common::simulate(&scene, &config);
    assert!(!messages.is_empty());
    // `/scan/points` is a recording's second form of a scan, not a message's topic.
    for topic in Topic::ALL.into_iter().filter(|&t| t != Topic::ScanPoints) {
        let stamps: Vec<i64> = common::of_topic(&messages, topic)
            .iter()
            .map(|m| m.stamp_ns())
            .collect();
        assert!(!stamps.is_empty(), "no {topic:?}");
        assert!(
            stamps.windows(2).all(|w| w[0] <= w[1]),
            "{topic:?} out of order"
        );
    }
    let count = |topic| common::of_topic(&messages, topic).len();
    // 3 s: 300 IMU samples, 150 encoder readings, 720 physics steps (+ t = 0),
    // 21 whole revolutions of 714 beams at 5 kHz.
    assert_eq!(count(Topic::Imu), 300);
    assert_eq!(count(Topic::JointStates), 150);
    assert_eq!(count(Topic::TruthPose), 721);
    assert_eq!(count(Topic::Scan), 21);
    assert_eq!(count(Topic::TruthHits), 21);
    for m in &messages {
        if let Message::Scan(scan) = m {
            assert_eq!(scan.len(), 714);
            let valid = scan.valid_beams().count();
            assert!(valid > 600, "only {valid} valid beams");
        }
    }
    // The robot drove forward (the plan starts with 5 m straight at 0.2 m/s).
    assert!(summary.true_end.x_m > 0.3, "{:?}", summary.true_end);
    assert!(summary.true_end.y_m.abs() < 0.02, "{:?}", summary.true_end);
}
