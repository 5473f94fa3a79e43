//! The measurement behind the EKF's state choice: a synthetic closed loop with
//! systematic wheel errors, slip in the turns, a noisy IMU yaw and a biased gyro,
//! scored against the exact truth for five estimators. Run with `--nocapture` to see
//! the table.

// Helpers of a test binary: a missing overlap is a test failure.
#![allow(clippy::expect_used)]

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_core::ekf::{Ekf, EkfConfig, FusionMode};
use scantwin_core::frames::PlanarPose;
use scantwin_core::odometry::integrate_arc;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{ImuSample, Message, WheelState};
use scantwin_core::trajectory::{StampedPose, TrajectoryError, trajectory_error};
use scantwin_core::truth::TruthPose;

const MS: i64 = 1_000_000;

struct Drive {
    messages: Vec<Message>,
    truth: Vec<TruthPose>,
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A 2 × 2 m square driven four times round: 0.2 m/s straights, 90° turns in place at
/// 0.5 rad/s. Wheels at 50 Hz (1600 counts/rev, left +1 %, right −0.5 % scale, 3 %
/// over-read in the turns); IMU at 100 Hz, 3 ms after the wheels (yaw σ 0.5° with an
/// arbitrary zero, gyro σ 0.1°/s with a constant bias).
fn synthetic_drive(robot: &RobotDescription, seed: u64, gyro_bias_deg_s: f64) -> Drive {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (r, d) = (robot.drive.wheel_radius_m, robot.drive.half_track_m);
    let count = std::f64::consts::TAU / f64::from(robot.encoder.counts_per_rev);
    let mut segments = Vec::new();
    for _ in 0..16 {
        segments.push((0.2, 0.0, 10.0));
        segments.push((0.0, 0.5, std::f64::consts::FRAC_PI_2 / 0.5));
    }
    let dt_s = 1e-3;
    let mut pose = PlanarPose::default();
    let (mut left_m, mut right_m) = (0.0, 0.0);
    let mut messages = Vec::new();
    let mut truth = Vec::new();
    let mut t_ns: i64 = 0;
    let bias = gyro_bias_deg_s.to_radians();
    let yaw_zero = 2.0;
    for (v, omega, duration_s) in segments {
        let steps = (duration_s / dt_s).round() as i64;
        for _ in 0..steps {
            if t_ns % (20 * MS) == 0 {
                let quantise = |a: f64| (a / count).round() * count;
                messages.push(Message::Wheels(WheelState {
                    stamp_ns: t_ns,
                    left_angle_rad: quantise(left_m / r),
                    right_angle_rad: quantise(right_m / r),
                    left_rate_rps: 0.0,
                    right_rate_rps: 0.0,
                }));
            }
            if t_ns % (10 * MS) == 3 * MS {
                let yaw = pose.yaw_rad + yaw_zero + robot.imu.yaw_sigma_rad * gaussian(&mut rng);
                let rate = omega + bias + robot.imu.gyro_sigma_rps * gaussian(&mut rng);
                messages.push(Message::Imu(ImuSample {
                    stamp_ns: t_ns,
                    orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
                    orientation_covariance: [0.0; 9],
                    angular_velocity_rps: Vector3::new(0.0, 0.0, rate),
                    angular_velocity_covariance: [0.0; 9],
                    linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
                    linear_acceleration_covariance: [0.0; 9],
                }));
            }
            truth.push(TruthPose {
                stamp_ns: t_ns,
                world_from_base: Isometry3::new(
                    Vector3::new(pose.x_m, pose.y_m, 0.0),
                    Vector3::z() * pose.yaw_rad,
                ),
            });
            pose = integrate_arc(&pose, v, omega, dt_s);
            // What the encoders read: scale errors, and 3 % over-read in the turns.
            let slip = if omega != 0.0 { 1.03 } else { 1.0 };
            left_m += (v - omega * d) * dt_s * 1.01 * slip;
            right_m += (v + omega * d) * dt_s * 0.995 * slip;
            t_ns += MS;
        }
    }
    Drive { messages, truth }
}

fn run(robot: &RobotDescription, config: EkfConfig, drive: &Drive) -> TrajectoryError {
    let mut ekf = Ekf::new(robot, config);
    let mut poses: Vec<StampedPose> = Vec::new();
    for m in &drive.messages {
        ekf.push(m);
        poses.extend(ekf.poses());
    }
    trajectory_error(&poses, &drive.truth).expect("overlap")
}

/// Mean RMS position, RMS yaw and final drift over three seeds.
fn score(robot: &RobotDescription, config: EkfConfig, gyro_bias_deg_s: f64) -> [f64; 3] {
    let seeds = [1_u64, 2, 3];
    let mut out = [0.0; 3];
    for &seed in &seeds {
        let e = run(
            robot,
            config,
            &synthetic_drive(robot, seed, gyro_bias_deg_s),
        );
        out[0] += e.rms_position_m / seeds.len() as f64;
        out[1] += e.rms_yaw_rad.to_degrees() / seeds.len() as f64;
        out[2] += e.final_position_m / seeds.len() as f64;
    }
    out
}

/// Each state beyond the paper's (X, Y, θ) must earn its place: ω (so the gyro can
/// update), the yaw offset o, the gyro bias b. Measured here; the table is printed.
#[test]
fn fusion_beats_odometry_and_each_extra_state_is_measured() {
    let robot = RobotDescription::default();
    let base = EkfConfig::from_robot(&robot);
    let paper = EkfConfig {
        use_gyro: false,
        estimate_yaw_offset: false,
        estimate_gyro_bias: false,
        ..base
    };
    let configs = [
        ("odometry only", base.with_mode(FusionMode::Odometry)),
        ("EKF (X,Y,θ): yaw, fixed offset", paper),
        (
            "+ offset state o",
            EkfConfig {
                estimate_yaw_offset: true,
                ..paper
            },
        ),
        (
            "+ o, + ω: gyro updates",
            EkfConfig {
                estimate_yaw_offset: true,
                use_gyro: true,
                ..paper
            },
        ),
        ("+ o, ω, + bias b (default)", base),
    ];
    let mut table = Vec::new();
    for bias_deg_s in [0.5, 3.0] {
        eprintln!("gyro bias {bias_deg_s}°/s:");
        for (name, config) in configs {
            let [pos, yaw, drift] = score(&robot, config, bias_deg_s);
            eprintln!(
                "  {name:32} rms position {pos:7.4} m  rms yaw {yaw:6.3}°  final drift {drift:7.4} m"
            );
            table.push((pos, yaw));
        }
    }
    let at = |bias: usize, config: usize| table[bias * configs.len() + config];
    for bias in 0..2 {
        assert!(at(bias, 1).0 < 0.05 * at(bias, 0).0, "{table:?}");
        assert!(
            at(bias, 2).1 < 0.8 * at(bias, 1).1,
            "offset state: {table:?}"
        );
    }
    assert!(at(0, 3).1 < 0.9 * at(0, 2).1, "gyro: {table:?}");
    assert!(at(1, 4).1 < at(1, 3).1, "bias state: {table:?}");
}
