//! The same scene, seed and options give bit-identical messages; another seed does not.

mod common;

use scantwin_sim::SimConfig;

#[test]
fn two_runs_are_bit_identical() {
    let scene = common::example();
    let config = SimConfig {
        seed: 42,
        duration_s: Some(4.0),
        slip_fraction: 0.05,
        ..SimConfig::default()
    };
    let (first, _) = common::simulate(&scene, &config);
    let (second, _) = common::simulate(&scene, &config);
    assert!(first.len() > 1000);
    assert_eq!(common::fingerprint(&first), common::fingerprint(&second));
    let other = SimConfig { seed: 43, ..config };
    let (third, _) = common::simulate(&scene, &other);
    assert_ne!(common::fingerprint(&first), common::fingerprint(&third));
}
