//! The EKF's odometry scale k on simulated drives of the `lab` with the noise off: the
//! encoders are exact but for their quantisation (and the simulator's rolling-radius
//! residue, ≲ 5·10⁻⁵ on straights), so k must stay at 1 along the first straight, where
//! nothing observes it, and the first whole turn must find it within the σ it claims.
//! With k observed per reading instead (the default), the updates' Jacobian at the
//! encoders' quantised rotation draws it down along the straight.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use scantwin_core::ekf::{Ekf, EkfConfig, EkfStats};
use scantwin_core::frames::wrap_angle;
use scantwin_core::sensor::Message;
use scantwin_scenes::Scene;
use scantwin_scenes::robot::RobotSpec;
use scantwin_sim::{SimConfig, Simulation};

/// The large base of the test fixtures: 0.10 m wheels 0.50 m apart (0.39 mm a count).
const LARGE_BASE: &str = "tests/fixtures/robots/large-base.toml";

/// The filter's k and its σ at one instant, with the true heading change since the
/// start.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t_s: f64,
    k: f64,
    sigma_k: f64,
    true_turn_rad: f64,
}

/// `duration_s` of the lab with the noise off, `robot` (a fixture) or the reference
/// robot, through the EKF with k observed from whole turns.
fn run(robot: Option<&str>, duration_s: f64) -> (Vec<Sample>, EkfStats) {
    let scene = Scene::resolve("lab").unwrap();
    let mut config = SimConfig {
        duration_s: Some(duration_s),
        ..SimConfig::default()
    };
    if let Some(file) = robot {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let spec =
            RobotSpec::from_toml_str(&std::fs::read_to_string(&path).unwrap(), file).unwrap();
        config.robot = spec.description();
        config.body = Some(spec.body());
    }
    let config = config.without_noise();
    let mut sim = Simulation::new(&scene, &config).unwrap();
    let mut messages = Vec::new();
    while sim.step(&mut messages).unwrap() {}
    messages.sort_by_key(Message::stamp_ns);
    let ekf_config = EkfConfig {
        odometry_scale_from_turns: true,
        ..EkfConfig::from_robot(&config.robot)
    };
    let mut ekf = Ekf::new(&config.robot, ekf_config);
    let (mut start_yaw, mut true_turn_rad) = (None, 0.0);
    let mut samples = Vec::new();
    for message in &messages {
        if let Message::TruthPose(pose) = message {
            let yaw = pose.world_from_base.rotation.euler_angles().2;
            true_turn_rad = wrap_angle(yaw - *start_yaw.get_or_insert(yaw));
        }
        ekf.push(message);
        if let Some(state) = ekf.state() {
            samples.push(Sample {
                t_s: state.stamp_ns as f64 * 1e-9,
                k: state.x[6],
                sigma_k: state.p[(6, 6)].sqrt(),
                true_turn_rad,
            });
        }
    }
    (samples, *ekf.stats())
}

/// The samples of the first straight: until the robot has turned by 10 mrad.
fn straight(samples: &[Sample]) -> &[Sample] {
    let end = samples
        .iter()
        .position(|s| s.true_turn_rad.abs() > 0.01)
        .unwrap_or(samples.len());
    &samples[..end]
}

fn worst_scale_error(samples: &[Sample]) -> f64 {
    samples
        .iter()
        .map(|s| (s.k - 1.0).abs())
        .fold(0.0, f64::max)
}

/// The reference robot along the lab's 38 s first straight (7.7 m at 0.2 m/s).
#[test]
fn with_the_noise_off_the_scale_holds_along_the_labs_straight() {
    let (samples, _) = run(None, 40.0);
    let straight = straight(&samples);
    let length_s = straight.last().unwrap().t_s - straight[0].t_s;
    let worst = worst_scale_error(straight);
    println!("straight {length_s:.1} s, worst |k − 1| {worst:.2e}");
    assert!(length_s > 38.0, "the straight lasted {length_s} s");
    assert!(worst <= 1e-4, "k off 1 by {worst:e} along the straight");
}

/// The large base (a count is 0.39 mm of wheel, 0.8 mrad of heading): k holds along
/// the straight, and the first 90° turn observes it once, within 3 σ of what the filter
/// claims and well inside its 5 % prior.
#[test]
fn a_large_wheeled_base_keeps_its_scale_and_a_turn_finds_it() {
    let (samples, stats) = run(Some(LARGE_BASE), 47.0);
    let straight = straight(&samples);
    let worst = worst_scale_error(straight);
    let last = samples.last().unwrap();
    println!(
        "straight worst |k − 1| {worst:.2e}; after the turn k {:.6} ± {:.6}; turns {:?}",
        last.k, last.sigma_k, stats.turns
    );
    assert!(worst <= 1e-4, "k off 1 by {worst:e} along the straight");
    assert!(
        (last.true_turn_rad - std::f64::consts::FRAC_PI_2).abs() < 0.05,
        "the drive did not end past its first turn: {last:?}"
    );
    assert_eq!(stats.turns.accepted, 1, "{:?}", stats.turns);
    assert!(last.sigma_k < 0.5 * 0.05, "σ_k {}", last.sigma_k);
    assert!(
        (last.k - 1.0).abs() <= 3.0 * last.sigma_k,
        "k {} ± {}",
        last.k,
        last.sigma_k
    );
}
