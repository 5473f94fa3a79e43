//! The simulator builds the described robot: a `[truth]` wheel radius off the nominal
//! reaches the encoders as the odometry error it causes, and other bodies drive their
//! plan.
//!
//! Tolerances, from the model (`slip.rs`): with noise off the encoders read
//! `r_nominal / r_true` × the ground advance; the physics wheel rolls within 0.3 % of
//! the measured rolling radius (the slip tests' residual), far below the 1 % tested.

mod common;

use scantwin_core::odometry::DiffDrive;
use scantwin_scenes::PlanSegment;
use scantwin_scenes::robot::{Chassis, TrueRobot};
use scantwin_sim::{SimConfig, SimSummary};

/// Physics residual of the rolling radius, relative.
const PHYSICS_TOLERANCE: f64 = 0.003;

fn straight_drive(config: &SimConfig) -> SimSummary {
    let scene = common::example_with_plan(vec![PlanSegment::Straight {
        distance_m: 2.0,
        speed_mps: 0.2,
    }]);
    common::simulate(&scene, config).1
}

fn with_true_radii(factor: [f64; 2]) -> SimConfig {
    let config = SimConfig::default().without_noise();
    let nominal = TrueRobot::nominal(&config.robot);
    SimConfig {
        body: Some(TrueRobot {
            wheel_radius_m: [
                nominal.wheel_radius_m[0] * factor[0],
                nominal.wheel_radius_m[1] * factor[1],
            ],
            ..nominal
        }),
        ..config
    }
}

#[test]
fn true_radii_one_percent_off_show_in_the_encoder_to_ground_ratio() {
    for factor in [1.01, 0.99] {
        let summary = straight_drive(&with_true_radii([factor, factor]));
        let [left, right] = summary.encoder_distance_m;
        let ratio = (left + right) / 2.0 / summary.true_path_length_m;
        let expected = 1.0 / factor;
        assert!(
            (ratio - expected).abs() < PHYSICS_TOLERANCE * expected,
            "true radius ×{factor}: encoder/ground = {ratio}, expected {expected}"
        );
    }
}

#[test]
fn a_large_base_drives_its_plan_and_its_encoders_read_the_ground() {
    let robot_drive = DiffDrive::new(0.10, 0.25);
    let mut config = SimConfig::default().without_noise();
    config.robot.drive = robot_drive;
    config.robot.lidar_mount.lever_arm_m = [0.3, 0.0, 1.2];
    config.body = Some(TrueRobot {
        chassis: Chassis {
            size_m: [0.60, 0.40, 0.15],
            center_m: [-0.10, 0.0, 0.05],
            mass_kg: 20.0,
            wheel_mass_kg: 0.8,
            caster_xy_m: [-0.35, 0.0],
            caster_radius_m: 0.04,
        },
        ..TrueRobot::nominal(&config.robot)
    });
    let summary = straight_drive(&config);
    assert!(summary.plan_completed);
    let [left, right] = summary.encoder_distance_m;
    let ratio = (left + right) / 2.0 / summary.true_path_length_m;
    assert!(
        (ratio - 1.0).abs() < PHYSICS_TOLERANCE,
        "encoder/ground = {ratio}"
    );
    assert!((summary.true_end.x_m - summary.planned_end.x_m).abs() < 0.01);
}
