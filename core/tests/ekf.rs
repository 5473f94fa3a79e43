//! The EKF against closed forms, its guards (gating, non-finite values, time order)
//! with their counters, and the measurement behind its state choice.

use nalgebra::{Matrix4, Matrix4x2, RowVector4, UnitQuaternion, Vector3, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_core::ekf::{Ekf, EkfConfig, FusionMode};
use scantwin_core::frames::PlanarPose;
use scantwin_core::odometry::WheelOdometry;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{ImuSample, Message, WheelState};
use scantwin_core::trajectory::StampedPose;

const MS: i64 = 1_000_000;

fn robot() -> RobotDescription {
    RobotDescription::default()
}

fn wheels(stamp_ns: i64, left_rad: f64, right_rad: f64) -> WheelState {
    WheelState {
        stamp_ns,
        left_angle_rad: left_rad,
        right_angle_rad: right_rad,
        left_rate_rps: 0.0,
        right_rate_rps: 0.0,
    }
}

fn imu(stamp_ns: i64, yaw_rad: f64, gyro_z_rps: f64) -> ImuSample {
    ImuSample {
        stamp_ns,
        orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad),
        orientation_covariance: [0.0; 9],
        angular_velocity_rps: Vector3::new(0.0, 0.0, gyro_z_rps),
        angular_velocity_covariance: [0.0; 9],
        linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
        linear_acceleration_covariance: [0.0; 9],
    }
}

fn drain(ekf: &mut Ekf) -> Vec<StampedPose> {
    ekf.poses().collect()
}

/// One wheel step then one yaw reading at the same stamp, by hand: the first reading
/// set the offset o with variance R (the heading was exact), the step gives θ⁻ the
/// variance P⁻ of the encoder figure, and `z = θ + o` updates
/// `θ = θ⁻ + P⁻/(P⁻ + 2R)·(z − θ⁻ − o)`, `P = P⁻ − P⁻²/(P⁻ + 2R)`.
#[test]
fn scalar_yaw_update_equals_the_closed_form() {
    let robot = robot();
    // The closed form of the model without the odometry scale (k held at 1).
    let config = EkfConfig {
        use_gyro: false,
        estimate_odometry_scale: false,
        ..EkfConfig::from_robot(&robot)
    };
    let mut ekf = Ekf::new(&robot, config);
    let r = robot.drive.wheel_radius_m;
    let d = robot.drive.half_track_m;
    ekf.push_wheels(&wheels(0, 0.0, 0.0));
    let psi0 = 1.3; // The IMU's arbitrary zero.
    ekf.push_imu(&imu(0, psi0, 0.0));
    // Turn in place: each wheel rolls 1 cm, Δθ = 0.02/(2d) = 0.1 rad.
    ekf.push_wheels(&wheels(20 * MS, -0.01 / r, 0.01 / r));
    let f = config.distance_sigma_fraction;
    let p_prior = 2.0 * f * f * 0.01 / (4.0 * d * d);
    let state = *ekf.state().unwrap();
    assert!((state.x[2] - 0.1).abs() < 1e-12);
    assert!((state.p[(2, 2)] - p_prior).abs() < 1e-18);
    // The IMU says 0.12 rad since its first reading.
    ekf.push_imu(&imu(20 * MS, psi0 + 0.12, 0.0));
    let rr = config.yaw_sigma_rad.powi(2);
    let s = p_prior + 2.0 * rr;
    let expected = 0.1 + p_prior / s * 0.02;
    let state = *ekf.state().unwrap();
    assert!(
        (state.x[2] - expected).abs() < 1e-12,
        "{} vs {expected}",
        state.x[2]
    );
    assert!((state.p[(2, 2)] - (p_prior - p_prior * p_prior / s)).abs() < 1e-18);
    assert!((state.x[5] - (psi0 + rr / s * 0.02)).abs() < 1e-12);
    assert_eq!(ekf.stats().yaw.accepted, 2);
}

/// Turning in place makes the heading sub-problem (θ, ω, b, o) exactly linear:
/// `θ' = θ + Δθ`, `ω' = Δθ/Δt`, `b' = b`, `o' = o`, yaw `z = θ + o`, gyro `z = ω + b`. A plain linear
/// Kalman filter written here from those equations, on the same schedule (IMU samples
/// between wheel readings split the increments), must give the EKF's numbers.
#[test]
fn with_linear_models_it_equals_the_closed_form_kalman_filter() {
    let robot = robot();
    // The gates are the filter's one non-linear element: open them. The odometry scale
    // makes the turn bilinear (θ' = θ + k·Δθ): hold it at 1 (tested on its own below).
    let config = EkfConfig {
        yaw_gate_chi2: f64::INFINITY,
        gyro_gate_chi2: f64::INFINITY,
        estimate_odometry_scale: false,
        ..EkfConfig::from_robot(&robot)
    };
    let mut ekf = Ekf::new(&robot, config);
    let (r, d) = (robot.drive.wheel_radius_m, robot.drive.half_track_m);
    let f2 = config.distance_sigma_fraction.powi(2);
    let q_bias = config.gyro_bias_walk_rps_per_sqrt_s.powi(2);
    let (r_yaw, r_gyro) = (config.yaw_sigma_rad.powi(2), config.gyro_sigma_rps.powi(2));

    // Reference: x = (θ, ω, b, o). At t = 0 the heading is exact and the first yaw
    // reading ψ₀ gives o = ψ₀ with variance R.
    let psi0 = -0.4;
    let mut x = Vector4::new(0.0, 0.0, 0.0, psi0);
    let mut p = Matrix4::from_diagonal(&Vector4::new(
        0.0,
        1.0,
        config.gyro_bias_sigma_rps.powi(2),
        r_yaw,
    ));
    let update =
        |x: &mut Vector4<f64>, p: &mut Matrix4<f64>, h: RowVector4<f64>, z: f64, rv: f64| {
            let s = (h * *p * h.transpose())[(0, 0)] + rv;
            let k = *p * h.transpose() / s;
            *x += k * (z - (h * *x)[(0, 0)]);
            *p = (Matrix4::identity() - k * h) * *p;
        };
    let predict = |x: &mut Vector4<f64>, p: &mut Matrix4<f64>, dl: f64, dr: f64, dt: f64| {
        let dtheta = (dr - dl) / (2.0 * d);
        let fm = Matrix4::from_diagonal(&Vector4::new(1.0, 0.0, 1.0, 1.0));
        let g = Matrix4x2::new(-1.0, 1.0, -1.0 / dt, 1.0 / dt, 0.0, 0.0, 0.0, 0.0) / (2.0 * d);
        let su = nalgebra::Matrix2::new(f2 * dl.abs(), 0.0, 0.0, f2 * dr.abs());
        let mut q = g * su * g.transpose();
        q[(2, 2)] += q_bias * dt;
        *x = Vector4::new(x[0] + dtheta, dtheta / dt, x[2], x[3]);
        *p = fm * *p * fm.transpose() + q;
    };

    ekf.push_wheels(&wheels(0, 0.0, 0.0));
    ekf.push_imu(&imu(0, psi0, 0.011));
    // The gyro at t = 0 updates.
    update(
        &mut x,
        &mut p,
        RowVector4::new(0.0, 1.0, 1.0, 0.0),
        0.011,
        r_gyro,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut left, mut right) = (0.0, 0.0);
    let mut t_prev = 0;
    for k in 1..=60 {
        let t = k * 20 * MS;
        // Turn in place at a varying rate: Δl = −Δr.
        let roll = 0.004 * (1.0 + 0.5 * (k as f64 * 0.3).sin());
        // IMU 7 ms after the previous wheel reading, then the wheel reading.
        let t_imu = t_prev + 7 * MS;
        let rate = roll / d / 0.02;
        let z_yaw = x[0] + rate * 0.007 + 0.01 * (rng.random::<f64>() - 0.5);
        let z_gyro = rate + 0.02 * (rng.random::<f64>() - 0.5);
        ekf.push_imu(&imu(t_imu, psi0 + z_yaw, z_gyro));
        left -= roll / r;
        right += roll / r;
        ekf.push_wheels(&wheels(t, left, right));

        let dt = 0.02;
        let (dl, dr) = (r * (-roll / r), r * (roll / r));
        let c = 7.0 / 20.0;
        predict(&mut x, &mut p, dl * c, dr * c, dt * c);
        update(
            &mut x,
            &mut p,
            RowVector4::new(1.0, 0.0, 0.0, 1.0),
            psi0 + z_yaw,
            r_yaw,
        );
        update(
            &mut x,
            &mut p,
            RowVector4::new(0.0, 1.0, 1.0, 0.0),
            z_gyro,
            r_gyro,
        );
        predict(
            &mut x,
            &mut p,
            dl * (1.0 - c),
            dr * (1.0 - c),
            dt * (1.0 - c),
        );
        t_prev = t;

        let state = ekf.state().unwrap();
        let heading = [2, 3, 4, 5];
        for (i, &si) in heading.iter().enumerate() {
            let tol = 1e-9 * x[i].abs().max(1.0);
            assert!(
                (state.x[si] - x[i]).abs() < tol,
                "step {k} x[{i}] {} {}",
                state.x[si],
                x[i]
            );
            for (j, &sj) in heading.iter().enumerate() {
                let tol = 1e-9 * p[(i, j)].abs().max(1e-12);
                assert!(
                    (state.p[(si, sj)] - p[(i, j)]).abs() < tol,
                    "step {k} P[{i},{j}]"
                );
            }
        }
        // Turning in place: the position neither moves nor correlates with the heading.
        assert_eq!((state.x[0], state.x[1]), (0.0, 0.0));
        assert!(state.p[(0, 2)].abs() < 1e-15 && state.p[(1, 2)].abs() < 1e-15);
    }
    let stats = ekf.stats();
    assert_eq!((stats.yaw.accepted, stats.gyro.accepted), (61, 61));
    assert_eq!(stats.yaw.gated + stats.gyro.gated, 0);
}

/// Encoders over-reading by 5 %: a 2 m straight (read as 2.1 m), then a 90° turn in
/// place that the wheels read as 94.5°. Before the turn nothing sees the scale; the
/// turn measures k against the IMU, and the cross-covariance P_{X,k} built up along
/// the straight moves X back to the true 2 m.
#[test]
fn a_turn_measures_the_odometry_scale_and_corrects_the_straight_before_it() {
    let robot = robot();
    let mut ekf = Ekf::new(&robot, EkfConfig::from_robot(&robot));
    let (r, d) = (robot.drive.wheel_radius_m, robot.drive.half_track_m);
    let over = 1.05;
    let (mut t, mut left, mut right, mut yaw) = (0, 0.0, 0.0, 0.0);
    let psi0 = 0.7;
    let mut step = |ekf: &mut Ekf, dl: f64, dr: f64| {
        // True wheel distances dl, dr over 20 ms; the IMU (noise-free) 10 ms later.
        left += over * dl / r;
        right += over * dr / r;
        t += 20 * MS;
        ekf.push_wheels(&wheels(t, left, right));
        let rate = (dr - dl) / (2.0 * d) / 0.02;
        yaw += (dr - dl) / (2.0 * d);
        ekf.push_imu(&imu(t + 10 * MS, psi0 + yaw + rate * 0.01, rate));
    };
    ekf.push_wheels(&wheels(0, 0.0, 0.0));
    ekf.push_imu(&imu(10 * MS, psi0, 0.0));
    // Rest 1 s, then 2 m at 0.2 m/s.
    for _ in 0..50 {
        step(&mut ekf, 0.0, 0.0);
    }
    for _ in 0..500 {
        step(&mut ekf, 0.004, 0.004);
    }
    let before = *ekf.state().unwrap();
    assert!((before.x[0] - 2.1).abs() < 1e-3, "{}", before.x[0]);
    assert!(
        (before.x[6] - 1.0).abs() < 1e-9,
        "the scale is unobservable so far"
    );
    // 90° in place at 0.5 rad/s, then rest 1 s.
    let roll = 0.5 * d * 0.02;
    let turn_steps = (std::f64::consts::FRAC_PI_2 / 0.5 / 0.02).round() as usize;
    for _ in 0..turn_steps {
        step(&mut ekf, -roll, roll);
    }
    for _ in 0..50 {
        step(&mut ekf, 0.0, 0.0);
    }
    let after = *ekf.state().unwrap();
    let k = after.x[6];
    // One turn is not exact: the filter's random wheel noise (1 %/√m, each wheel
    // rolling 0.165 m) alone explains σ ≈ 0.01·√(2·0.165)/(2d) = 0.029 rad of the
    // turn's 1.65 rad, i.e. 1.7 % of k, against the 5 % prior: the posterior σ_k is
    // ≈ 1.6 % and (σ_post/σ_prior)² ≈ 10 % of the error remains. Ask for ≥ 5×.
    let true_k = 1.0 / over;
    let sigma_k = after.p[(6, 6)].sqrt();
    assert!((k - true_k).abs() < 0.2 * (1.0 - true_k), "k {k}");
    assert!(sigma_k < 0.02 && sigma_k > 0.01, "σ_k {sigma_k}");
    // The 10 cm read too much on the straight is taken back, as far as k is known.
    assert!((after.x[0] - 2.0).abs() < 0.02, "X {}", after.x[0]);
    assert!(after.x[1].abs() < 0.01, "Y {}", after.x[1]);
    assert!((after.x[2] - std::f64::consts::FRAC_PI_2).abs() < 0.01);
}

/// A straight drive where one IMU yaw reading jumps by 90°.
#[test]
fn a_90_degree_imu_yaw_glitch_is_gated_out() {
    let robot = robot();
    let mut ekf = Ekf::new(&robot, EkfConfig::from_robot(&robot));
    let r = robot.drive.wheel_radius_m;
    let mut poses = Vec::new();
    for k in 0..100 {
        let t = k * 20 * MS;
        let angle = k as f64 * 0.004 / r;
        ekf.push_wheels(&wheels(t, angle, angle));
        let yaw = if k == 50 {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        ekf.push_imu(&imu(t + 10 * MS, 2.0 + yaw, 0.0));
        poses.extend(drain(&mut ekf));
    }
    let stats = ekf.stats();
    assert_eq!(stats.yaw.gated, 1);
    assert_eq!(stats.yaw.accepted, 98);
    assert_eq!(stats.gyro.gated, 0);
    assert!(poses.iter().all(|p| p.pose.yaw_rad.abs() < 1e-9));
    let last = poses.last().unwrap().pose;
    assert!((last.x_m - 99.0 * 0.004).abs() < 1e-9);
}

#[test]
fn nan_components_are_dropped_and_counted() {
    let robot = robot();
    let mut ekf = Ekf::new(&robot, EkfConfig::from_robot(&robot));
    ekf.push_wheels(&wheels(0, 0.0, 0.0));
    ekf.push_imu(&imu(5 * MS, 0.0, 0.0));
    // NaN orientation: the yaw is dropped, the finite gyro is used.
    let mut bad_orientation = imu(10 * MS, 0.0, 0.01);
    bad_orientation.orientation =
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
    ekf.push_imu(&bad_orientation);
    // Infinite gyro: the gyro is dropped, the yaw is used.
    ekf.push_imu(&imu(15 * MS, 0.0, f64::INFINITY));
    ekf.push_wheels(&wheels(20 * MS, 0.1, 0.1));
    // A NaN wheel angle: the whole reading is dropped, the next one is used.
    ekf.push_wheels(&wheels(40 * MS, f64::NAN, 0.2));
    ekf.push_wheels(&wheels(60 * MS, 0.3, 0.3));
    let stats = ekf.stats();
    assert_eq!(stats.yaw.non_finite, 1);
    assert_eq!(stats.gyro.non_finite, 1);
    assert_eq!(stats.wheels.non_finite, 1);
    assert_eq!((stats.yaw.accepted, stats.gyro.accepted), (2, 2));
    assert_eq!(stats.wheels.accepted, 3);
    let state = ekf.state().unwrap();
    assert!(state.x.iter().all(|v| v.is_finite()));
    assert!(state.p.iter().all(|v| v.is_finite()));
    assert!(
        (state.x[0] - 0.3 * robot.drive.wheel_radius_m).abs() < 1e-6,
        "{}",
        state.x[0]
    );
}

#[test]
fn time_going_backwards_is_rejected() {
    let robot = robot();
    let mut ekf = Ekf::new(&robot, EkfConfig::from_robot(&robot));
    ekf.push_imu(&imu(0, 0.0, 0.0)); // before the trajectory starts
    ekf.push_wheels(&wheels(10 * MS, 0.0, 0.0));
    ekf.push_wheels(&wheels(30 * MS, 0.1, 0.1));
    ekf.push_wheels(&wheels(20 * MS, 0.2, 0.2)); // older than the last wheel reading
    ekf.push_wheels(&wheels(30 * MS, 0.2, 0.2)); // same stamp again
    ekf.push_imu(&imu(25 * MS, 0.0, 0.0)); // older than the filter's time
    ekf.push_imu(&imu(35 * MS, 0.0, 0.0));
    ekf.push_imu(&imu(33 * MS, 0.0, 0.0)); // older than the last IMU sample
    ekf.push_wheels(&wheels(50 * MS, 0.2, 0.2));
    let stats = ekf.stats();
    assert_eq!(stats.wheels.backwards, 2);
    assert_eq!(stats.wheels.accepted, 3);
    assert_eq!(stats.imu.backwards, 1);
    assert_eq!(stats.imu.stale, 2);
    assert_eq!(stats.imu.accepted, 1);
    let stamps: Vec<i64> = drain(&mut ekf).iter().map(|p| p.stamp_ns).collect();
    assert_eq!(stamps, vec![10 * MS, 30 * MS, 35 * MS, 50 * MS]);
    let x = ekf.state().unwrap().x[0];
    assert!((x - 0.2 * robot.drive.wheel_radius_m).abs() < 1e-12);
}

#[test]
fn odometry_mode_equals_wheel_odometry_bit_for_bit() {
    let robot = robot();
    let config = EkfConfig {
        start_pose: PlanarPose::new(1.0, -2.0, 0.7),
        ..EkfConfig::from_robot(&robot)
    }
    .with_mode(FusionMode::Odometry);
    let mut ekf = Ekf::new(&robot, config);
    let mut odometry = WheelOdometry::new(robot.drive, config.start_pose);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut left, mut right) = (0.0, 0.0);
    for k in 0..500 {
        let w = wheels(k * 20 * MS, left, right);
        ekf.push(&Message::Wheels(w));
        ekf.push(&Message::Imu(Box::new(imu(k * 20 * MS + 5 * MS, 1.0, 0.2))));
        let expected = odometry.update(&w);
        let got: Vec<StampedPose> = drain(&mut ekf);
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].pose, expected, "step {k}");
        left += rng.random::<f64>() * 0.2;
        right += rng.random::<f64>() * 0.2;
    }
    let stats = ekf.stats();
    assert_eq!(stats.imu.ignored, 500);
    assert_eq!(stats.yaw.accepted + stats.gyro.accepted, 0);
    // The covariance grows with distance.
    let p = ekf.state().unwrap().p;
    assert!(p[(0, 0)] + p[(1, 1)] > 0.0 && p[(2, 2)] > 0.0);
}

#[test]
fn imu_samples_wait_for_the_wheels_and_are_bounded() {
    let robot = robot();
    let mut ekf = Ekf::new(&robot, EkfConfig::from_robot(&robot));
    ekf.push_wheels(&wheels(0, 0.0, 0.0));
    for k in 1..=100 {
        ekf.push_imu(&imu(k * 10 * MS, 0.0, 0.0));
    }
    // The wheels fell silent: only the last 200 ms of samples are kept.
    assert_eq!(ekf.waiting_imu(), 21);
    assert_eq!(ekf.stats().imu.stale, 79);
    ekf.finish();
    assert_eq!(ekf.waiting_imu(), 0);
    assert_eq!(ekf.stats().imu.stale, 100);
}

#[test]
fn roll_and_pitch_come_from_the_imu_unless_planar() {
    let robot = robot();
    for flag in [false, true] {
        let config = EkfConfig {
            imu_attitude: flag,
            ..EkfConfig::from_robot(&robot)
        };
        let mut ekf = Ekf::new(&robot, config);
        ekf.push_wheels(&wheels(0, 0.0, 0.0));
        let mut tilted = imu(10 * MS, 0.3, 0.0);
        tilted.orientation = UnitQuaternion::from_euler_angles(0.02, -0.03, 0.3);
        ekf.push_imu(&tilted);
        ekf.push_wheels(&wheels(20 * MS, 0.1, 0.1));
        let last = drain(&mut ekf).last().unwrap().pose;
        if flag {
            assert!((last.roll_rad - 0.02).abs() < 1e-12 && (last.pitch_rad + 0.03).abs() < 1e-12);
        } else {
            assert_eq!((last.roll_rad, last.pitch_rad), (0.0, 0.0));
        }
    }
}

/// A straight at 0.2 m/s for 4 s, wheels at 50 Hz and the IMU at 100 Hz (gyro and yaw
/// exact: no turn), the right encoder over-reading by 30 % for 0.3 s from t = 1 s (a
/// slip burst: 18 mm of excess on one wheel). Returns the final X, m, the filter's
/// slip counters and the σ of its gyro bias estimate when the burst starts, rad/s.
#[allow(clippy::unwrap_used)] // a test helper: a filter without a state is a failure
fn straight_with_a_burst(config: EkfConfig) -> (f64, scantwin_core::ekf::SlipStats, f64) {
    let robot = robot();
    let r = robot.drive.wheel_radius_m;
    let mut ekf = Ekf::new(&robot, config);
    let (speed, burst) = (0.2, 0.3);
    let (mut left, mut right) = (0.0, 0.0);
    let mut bias_sigma_at_burst = f64::NAN;
    ekf.push_wheels(&wheels(0, 0.0, 0.0));
    ekf.push_imu(&imu(0, 0.0, 0.0));
    for step in 1..=200 {
        let t_s = step as f64 * 0.02;
        // The IMU sample half-way through the interval and at its end.
        ekf.push_imu(&imu(step * 20 * MS - 10 * MS, 0.0, 0.0));
        ekf.push_imu(&imu(step * 20 * MS, 0.0, 0.0));
        let ground = speed * 0.02;
        left += ground / r;
        let extra = if (1.0..1.3).contains(&(t_s - 1e-9)) {
            burst
        } else {
            0.0
        };
        right += ground * (1.0 + extra) / r;
        if step == 50 {
            bias_sigma_at_burst = ekf.state().unwrap().p[(4, 4)].sqrt();
        }
        ekf.push_wheels(&wheels(step * 20 * MS, left, right));
    }
    drain(&mut ekf);
    (
        ekf.state().unwrap().x[0],
        ekf.stats().slip,
        bias_sigma_at_burst,
    )
}

#[test]
fn a_slip_burst_on_one_wheel_is_taken_off_by_the_gyro() {
    let config = EkfConfig {
        estimate_odometry_scale: false,
        ..EkfConfig::from_robot(&robot())
    };
    let truth = 0.8;
    let excess = 0.2 * 0.3 * 0.3;
    let (corrected, stats, bias_sigma) = straight_with_a_burst(config);
    let (as_measured, off, _) = straight_with_a_burst(EkfConfig {
        slip_correction: None,
        ..config
    });
    assert_eq!(off, Default::default());
    // Without the correction the distance keeps about half the burst's excess (the
    // gyro pulls the heading back, not the distance).
    assert!(
        (as_measured - truth - excess / 2.0).abs() < 0.2 * excess,
        "as measured {as_measured}"
    );
    // With it, what is left is at most half the band: four counts of 0.14 mm, widened
    // by what three σ of the bias estimate and the radius mismatch allowed for at
    // 0.2 m/s accumulate over the leak's time.
    let slip = config.slip_correction.unwrap();
    let band = slip.deadband_m
        + (3.0 * bias_sigma * 2.0 * robot().drive.half_track_m + slip.radius_mismatch * 0.2)
            * slip.leak_s;
    println!("left {} m, band {band} m, {stats:?}", corrected - truth);
    assert!(band < 0.2 * excess, "band {band}");
    assert!(
        (corrected - truth).abs() <= 0.5 * band + 1e-6,
        "corrected {corrected}, {stats:?}"
    );
}
