//! The simulator's sensors map the scene exactly when their noise is off: core's EKF
//! and Mapper (as `scantwin map` runs them) on a noise-free `lab` drive reproduce the
//! true trajectory and the true hits to a fraction of a millimetre. What is left is the
//! physics' own residue (rolling-radius creep ≲ 10⁻⁴, f32 poses) and the encoders'
//! quantisation (0.14 mm per count).

#![allow(clippy::expect_used)] // A missing scene or report is a test failure.

mod common;

use scantwin_core::assemble::{MapReport, Mapper, MapperConfig};
use scantwin_core::frames::PlanarPose;
use scantwin_core::truth::resting_attitude;
use scantwin_scenes::Scene;
use scantwin_sim::SimConfig;

/// Simulates `duration_s` of `scene` with noise off and maps it with the EKF, the
/// estimator starting at the first true pose (as `scantwin map` does with truth).
fn map_noiseless(scene: &str, duration_s: f64) -> MapReport {
    let scene = Scene::resolve(scene).expect("built-in scene");
    let config = SimConfig {
        duration_s: Some(duration_s),
        ..SimConfig::default()
    }
    .without_noise();
    let (messages, _) = common::simulate(&scene, &config);
    let truth = common::truth_poses(&messages);
    let first = truth[0].world_from_base;
    let mut mapper_config = MapperConfig::from_robot(&config.robot);
    mapper_config.ekf.start_pose = PlanarPose::new(
        first.translation.x,
        first.translation.y,
        first.rotation.euler_angles().2,
    );
    // The odometry scale state (core 7d6ba15) is left out: it is unobservable on the
    // lab's first straight and wanders by ≈ 1.5·10⁻³ there (6 mm after 4 m), which would
    // score core's estimator, not the simulator's sensors.
    mapper_config.ekf.estimate_odometry_scale = false;
    // The chassis' resting roll and pitch (0.46 mrad nose-down), as `calibrate` measures
    // it with the IMU: the height is integrated along the attitude less it (without,
    // 1.8 mm of height over the 3.6 m).
    let (roll, pitch) = resting_attitude(&truth[..]).expect("true poses");
    mapper_config.ekf.resting_roll_pitch_rad = [roll, pitch];
    let mut mapper = Mapper::new(&config.robot, mapper_config);
    let mut points = 0_usize;
    for message in messages {
        mapper.push(message, &mut |_| points += 1);
    }
    let report = mapper.finish(&mut |_| points += 1);
    assert!(points > 10_000, "only {points} points");
    report
}

#[test]
fn noiseless_lab_maps_within_half_a_millimetre_of_the_truth() {
    // 20 s: the start and 3.6 m of the first 7.7 m leg at 0.2 m/s.
    let report = map_noiseless("lab", 20.0);
    let trajectory = report.trajectory_error.expect("trajectory scored");
    let cloud = report.cloud_error.expect("cloud scored");
    eprintln!("{trajectory:?}\n{cloud:?}");
    assert!(
        trajectory.rms_position_m < 0.0005,
        "trajectory RMS {} m (final {} m)",
        trajectory.rms_position_m,
        trajectory.final_position_m
    );
    assert!(trajectory.final_position_m < 0.001, "{trajectory:?}");
    assert!(trajectory.max_z_m < 0.0005, "{trajectory:?}");
    assert!(cloud.rms_m < 0.001, "cloud RMS {} m", cloud.rms_m);
}
