//! The measurement behind the EKF's state choice: a synthetic closed loop with
//! systematic wheel errors (slip in the turns only, or a common slip everywhere), a
//! noisy IMU yaw and a biased gyro, scored against the exact truth for six estimators. Run with `--nocapture` to see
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

/// What the encoders read per metre of ground, per wheel and where.
#[derive(Debug, Clone, Copy)]
struct WheelErrors {
    /// Left and right scale factors (everywhere).
    left: f64,
    right: f64,
    /// Extra factor on both wheels in the turns only.
    turn_slip: f64,
}

/// Per-wheel scale errors (+1 %, −0.5 %) and 3 % over-read in the turns only.
const TURN_SLIP: WheelErrors = WheelErrors {
    left: 1.01,
    right: 0.995,
    turn_slip: 1.03,
};

/// The same per-wheel errors and a common 5 % over-read everywhere, the simulator's
/// `--slip 0.05`: both wheels, straights and turns alike.
const COMMON_SLIP: WheelErrors = WheelErrors {
    left: 1.01 * 1.05,
    right: 0.995 * 1.05,
    turn_slip: 1.0,
};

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
/// 0.5 rad/s. Wheels at 50 Hz (1600 counts/rev, reading `errors`); IMU at 100 Hz, 3 ms
/// after the wheels (yaw σ 0.5° with an arbitrary zero, gyro σ 0.1°/s with a constant
/// bias).
fn synthetic_drive(
    robot: &RobotDescription,
    seed: u64,
    gyro_bias_deg_s: f64,
    errors: WheelErrors,
) -> Drive {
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
                messages.push(Message::Imu(Box::new(ImuSample {
                    stamp_ns: t_ns,
                    orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
                    orientation_covariance: [0.0; 9],
                    angular_velocity_rps: Vector3::new(0.0, 0.0, rate),
                    angular_velocity_covariance: [0.0; 9],
                    linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
                    linear_acceleration_covariance: [0.0; 9],
                })));
            }
            truth.push(TruthPose {
                stamp_ns: t_ns,
                world_from_base: Isometry3::new(
                    Vector3::new(pose.x_m, pose.y_m, 0.0),
                    Vector3::z() * pose.yaw_rad,
                ),
            });
            pose = integrate_arc(&pose, v, omega, dt_s);
            // What the encoders read.
            let slip = if omega != 0.0 { errors.turn_slip } else { 1.0 };
            left_m += (v - omega * d) * dt_s * errors.left * slip;
            right_m += (v + omega * d) * dt_s * errors.right * slip;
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
fn score(
    robot: &RobotDescription,
    config: EkfConfig,
    gyro_bias_deg_s: f64,
    errors: WheelErrors,
) -> [f64; 3] {
    let seeds = [1_u64, 2, 3];
    let mut out = [0.0; 3];
    for &seed in &seeds {
        let e = run(
            robot,
            config,
            &synthetic_drive(robot, seed, gyro_bias_deg_s, errors),
        );
        out[0] += e.rms_position_m / seeds.len() as f64;
        out[1] += e.rms_yaw_rad.to_degrees() / seeds.len() as f64;
        out[2] += e.final_position_m / seeds.len() as f64;
    }
    out
}

/// Each state beyond the paper's (X, Y, θ) must earn its place: ω (so the gyro can
/// update), the yaw offset o, the gyro bias b, the odometry scale k. Measured here; the
/// table is printed.
#[test]
fn fusion_beats_odometry_and_each_extra_state_is_measured() {
    let robot = RobotDescription::default();
    let base = EkfConfig::from_robot(&robot);
    let no_scale = EkfConfig {
        estimate_odometry_scale: false,
        ..base
    };
    let paper = EkfConfig {
        use_gyro: false,
        estimate_yaw_offset: false,
        estimate_gyro_bias: false,
        ..no_scale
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
        ("+ o, ω, + bias b", no_scale),
        ("+ o, ω, b, + scale k (default)", base),
    ];
    let cases = [
        ("gyro bias 0.5°/s, 3 % slip in the turns", 0.5, TURN_SLIP),
        ("gyro bias 3°/s, 3 % slip in the turns", 3.0, TURN_SLIP),
        ("gyro bias 0.5°/s, 5 % slip everywhere", 0.5, COMMON_SLIP),
        (
            "exact wheels",
            0.5,
            WheelErrors {
                left: 1.0,
                right: 1.0,
                turn_slip: 1.0,
            },
        ),
    ];
    let mut table = Vec::new();
    for (case, bias_deg_s, errors) in cases {
        eprintln!("{case}:");
        for (name, config) in configs {
            let [pos, yaw, drift] = score(&robot, config, bias_deg_s, errors);
            eprintln!(
                "  {name:32} rms position {pos:7.4} m  rms yaw {yaw:6.3}°  final drift {drift:7.4} m"
            );
            table.push((pos, yaw));
        }
    }
    let at = |case: usize, config: usize| table[case * configs.len() + config];
    for bias in 0..2 {
        assert!(at(bias, 1).0 < 0.05 * at(bias, 0).0, "{table:?}");
        assert!(
            at(bias, 2).1 < 0.8 * at(bias, 1).1,
            "offset state: {table:?}"
        );
    }
    assert!(at(0, 3).1 < 0.9 * at(0, 2).1, "gyro: {table:?}");
    assert!(at(1, 4).1 < at(1, 3).1, "bias state: {table:?}");

    // The odometry scale k. A common over-read `e` makes every position read too far
    // from the start by the factor 1 + e; over the 2 m square the RMS distance from the
    // start corner is 2·√(5/6) = 1.83 m, so without k the RMS error is ≈ 0.05 × 1.83 =
    // 0.091 m. With k only the first straight (10 s of 210) goes unseen, its error
    // growing to 5 % of 2 m before the first turn measures k and the cross-covariance
    // takes it back: ≈ 0.1/√3 · √(10/210) = 0.013 m, plus what k's ≈ 1 % posterior σ
    // after one turn leaves.
    let rms_distance_m = 2.0 * (5.0_f64 / 6.0).sqrt();
    let without_k = at(2, 4).0;
    let with_k = at(2, 5).0;
    let first_straight_m = 0.05 * 2.0 / 3.0_f64.sqrt() * (10.0_f64 / 210.0).sqrt();
    assert!(
        without_k > 0.8 * 0.05 * rms_distance_m,
        "the case is not the 5 % scale error it claims: {table:?}"
    );
    assert!(
        with_k < 1.5 * first_straight_m,
        "scale state: {with_k} vs the first straight's {first_straight_m}: {table:?}"
    );
    assert!(with_k < 0.25 * without_k, "scale state: {table:?}");
    // Without wheel errors k costs little (it is one more noisy state).
    assert!(
        at(3, 5).0 < at(3, 4).0 + 0.002,
        "scale state, exact wheels: {table:?}"
    );
    // Its limit, pinned: k assumes the turns and the straights share the scale. Slip in
    // the turns only is learnt as a 3 % over-read and wrongly applied to the straights,
    // which then read ≈ 3 % short: ≈ 0.03 × 1.83 m, ten times the error without k.
    for bias in 0..2 {
        let expected_m = 0.03 * rms_distance_m;
        assert!(
            (at(bias, 5).0 - expected_m).abs() < 0.3 * expected_m,
            "turn-only slip with k: {} vs {expected_m}: {table:?}",
            at(bias, 5).0
        );
    }
}
