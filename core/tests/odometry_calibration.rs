//! The odometry calibration (Censi et al. 2013) against tuples simulated from a robot
//! whose wheels and axle are off their nominal values: exact tuples give the parameters
//! to 1e-9; noisy ones give every parameter within 3 reported σ, the σ near the
//! Cramér–Rao bound of the tuples' noise model, and an estimator whose spread over
//! noise draws is near that bound; degenerate drives are refused naming what they
//! leave free.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry2, Matrix6, Vector2, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_core::calibrate::odometry::{
    Degeneracy, OdometryConfig, OdometryError, OdometryParameters, OdometryTuple, Parameter,
    calibrate_odometry,
};
use scantwin_core::frames::PlanarPose;
use scantwin_core::odometry::integrate_arc;
use scantwin_core::robot::RobotDescription;

/// The robot: the nominal drive of the reference robot with r_L −1.5 %, r_R +0.8 %,
/// b +2 %; the sensor 0.15 m ahead of the axle (the lidar's lever arm), 1 cm to the
/// left, turned by 0.02 rad.
fn truth() -> OdometryParameters {
    let nominal = RobotDescription::default();
    let r = nominal.drive.wheel_radius_m;
    let b = 2.0 * nominal.drive.half_track_m;
    OdometryParameters {
        wheel_radius_left_m: r * (1.0 - 0.015),
        wheel_radius_right_m: r * (1.0 + 0.008),
        wheel_separation_m: b * 1.02,
        sensor_x_m: nominal.lidar_mount.lever_arm_m[0],
        sensor_y_m: 0.01,
        sensor_theta_rad: 0.02,
    }
}

/// The sensor's motion over an interval, by the odometry module's exact arc and
/// nalgebra's rigid motions (independent of the calibration's own model).
fn sensor_motion(
    p: &OdometryParameters,
    interval_s: f64,
    left_rps: f64,
    right_rps: f64,
) -> [f64; 3] {
    let v = 0.5 * (p.wheel_radius_left_m * left_rps + p.wheel_radius_right_m * right_rps);
    let omega = (p.wheel_radius_right_m * right_rps - p.wheel_radius_left_m * left_rps)
        / p.wheel_separation_m;
    let end = integrate_arc(&PlanarPose::default(), v, omega, interval_s);
    // Unwrapped: the base turns by ω T, whatever wrap_angle made of the heading.
    let o = Isometry2::new(Vector2::new(end.x_m, end.y_m), omega * interval_s);
    let sensor = Isometry2::new(Vector2::new(p.sensor_x_m, p.sensor_y_m), p.sensor_theta_rad);
    let s = sensor.inverse() * o * sensor;
    [s.translation.x, s.translation.y, s.rotation.angle()]
}

/// A drive of `n` intervals of 0.5–1.2 s with speeds up to 0.25 m/s and turn rates up
/// to 1.2 rad/s drawn independently: every curvature from straights to turns in place.
/// Returns the intervals and the wheels' rates as the true robot turns them.
fn varied_drive(rng: &mut ChaCha8Rng, n: usize) -> Vec<(f64, f64, f64)> {
    let p = truth();
    (0..n)
        .map(|_| {
            let interval = rng.random_range(0.5..1.2);
            let v = rng.random_range(-0.25..0.25);
            let omega = rng.random_range(-1.2..1.2);
            let half = 0.5 * omega * p.wheel_separation_m;
            (
                interval,
                (v - half) / p.wheel_radius_left_m,
                (v + half) / p.wheel_radius_right_m,
            )
        })
        .collect()
}

/// The noise model of the simulated tuples: the sensor's motion carries independent
/// Gaussian errors of these σ (x m, y m, θ rad); the wheels are exact.
const NOISE: [f64; 3] = [0.002, 0.002, 0.002];

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u: f64 = 1.0 - rng.random::<f64>();
    let w: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * w).cos()
}

fn tuples(drive: &[(f64, f64, f64)], noise: Option<&mut ChaCha8Rng>) -> Vec<OdometryTuple> {
    let p = truth();
    let mut noise = noise;
    drive
        .iter()
        .map(|&(interval_s, left, right)| {
            let mut sm = sensor_motion(&p, interval_s, left, right);
            if let Some(rng) = noise.as_deref_mut() {
                for (value, sigma) in sm.iter_mut().zip(NOISE) {
                    *value += sigma * gaussian(rng);
                }
            }
            OdometryTuple {
                interval_s,
                left_rate_rps: left,
                right_rate_rps: right,
                sensor_motion: sm,
            }
        })
        .collect()
}

/// The Cramér–Rao bound of the noise model on `drive`: the inverse of the Fisher
/// information `Σ Jᵢᵀ diag(σ⁻²) Jᵢ`, `Jᵢ` the sensor motion's Jacobian in the six
/// parameters at the truth, by central differences of [`sensor_motion`].
fn cramer_rao(drive: &[(f64, f64, f64)]) -> Matrix6<f64> {
    let x = truth().to_vector();
    let weights = Vector3::from(NOISE.map(|s| 1.0 / (s * s)));
    let mut information = Matrix6::zeros();
    for &(interval, left, right) in drive {
        let mut jacobian = nalgebra::Matrix3x6::zeros();
        for k in 0..6 {
            let h = 1e-6 * x[k].abs().max(1e-2);
            let shifted = |delta: f64| {
                let mut y = x;
                y[k] += delta;
                Vector3::from(sensor_motion(
                    &OdometryParameters::from_vector(&y),
                    interval,
                    left,
                    right,
                ))
            };
            jacobian.set_column(k, &((shifted(h) - shifted(-h)) / (2.0 * h)));
        }
        information += jacobian.transpose() * Matrix3::from_diagonal(&weights) * jacobian;
    }
    information
        .try_inverse()
        .expect("the varied drive determines every parameter")
}

use nalgebra::Matrix3;

const NAMES: [&str; 6] = ["r_L m", "r_R m", "b m", "l_x m", "l_y m", "l_theta rad"];

#[test]
fn exact_tuples_give_the_parameters_to_1e9() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // Straights, turns in place and arcs of either sense, exact.
    let mut drive = varied_drive(&mut rng, 40);
    let p = truth();
    for k in 0..10 {
        let (v, omega) = if k % 2 == 0 { (0.2, 0.0) } else { (0.0, 0.9) };
        let half = 0.5 * omega * p.wheel_separation_m;
        drive.push((
            0.8,
            (v - half) / p.wheel_radius_left_m,
            (v + half) / p.wheel_radius_right_m,
        ));
    }
    let result = calibrate_odometry(&tuples(&drive, None), &OdometryConfig::default()).unwrap();
    let (estimate, truth) = (result.parameters.to_vector(), truth().to_vector());
    for k in 0..6 {
        assert!(
            (estimate[k] - truth[k]).abs() < 1e-9,
            "{}: {} vs {}",
            NAMES[k],
            estimate[k],
            truth[k]
        );
    }
    assert!(result.rejected.is_empty(), "{:?}", result.rejected);
    assert_eq!(result.used.len(), drive.len());
}

#[test]
fn noisy_tuples_within_three_sigma_and_sigma_near_the_cramer_rao_bound() {
    let config = OdometryConfig::default();
    let truth_vector = truth().to_vector();
    println!("seed  parameter    injected        estimated       σ            σ/CRB");
    for seed in 0..5 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let drive = varied_drive(&mut rng, 400);
        let bound = cramer_rao(&drive);
        let result = calibrate_odometry(&tuples(&drive, Some(&mut rng)), &config).unwrap();
        let estimate = result.parameters.to_vector();
        let sigma = result.sigma();
        for k in 0..6 {
            let crb = bound[(k, k)].sqrt();
            let error = estimate[k] - truth_vector[k];
            println!(
                "{seed:>4}  {:<11} {:>+.9} {:>+.9} {:.3e}   {:.3}",
                NAMES[k],
                truth_vector[k],
                estimate[k],
                sigma[k],
                sigma[k] / crb
            );
            assert!(
                error.abs() < 3.0 * sigma[k],
                "seed {seed} {}: error {error:e}, σ {:e}",
                NAMES[k],
                sigma[k]
            );
            assert!(
                sigma[k] <= 1.5 * crb && sigma[k] >= crb / 1.5,
                "seed {seed} {}: σ {:e}, Cramér–Rao bound {crb:e}",
                NAMES[k],
                sigma[k]
            );
        }
    }
}

/// The reported σ is a bound the estimator could miss; its actual spread over noise
/// draws on one drive must be near the bound too.
#[test]
fn spread_over_noise_draws_is_near_the_cramer_rao_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let drive = varied_drive(&mut rng, 200);
    let bound = cramer_rao(&drive);
    let truth_vector = truth().to_vector();
    let draws = 200;
    let mut square = Vector6::zeros();
    for _ in 0..draws {
        let result =
            calibrate_odometry(&tuples(&drive, Some(&mut rng)), &OdometryConfig::default())
                .unwrap();
        let error = result.parameters.to_vector() - truth_vector;
        square += error.component_mul(&error);
    }
    for k in 0..6 {
        let spread = (square[k] / draws as f64).sqrt();
        let crb = bound[(k, k)].sqrt();
        println!(
            "{:<11} RMS error {spread:.3e}  Cramér–Rao {crb:.3e}  ratio {:.3}",
            NAMES[k],
            spread / crb
        );
        // 200 draws estimate an RMS to ±5 % (1σ); no estimator beats the bound.
        assert!(
            spread <= 1.5 * crb && spread >= 0.8 * crb,
            "{}: RMS {spread:e}, bound {crb:e}",
            NAMES[k]
        );
    }
}

fn refusal(tuples: &[OdometryTuple]) -> (Degeneracy, Vec<Parameter>, String) {
    match calibrate_odometry(tuples, &OdometryConfig::default()) {
        Err(e @ OdometryError::Unobservable(_)) => {
            let message = e.to_string();
            let OdometryError::Unobservable(verdict) = e else {
                unreachable!()
            };
            (verdict.degeneracy, verdict.unobservable, message)
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

/// Tuples of one motion (v, ω) with noise on the sensor's motion.
fn one_motion(v: f64, omega: f64, n: usize, seed: u64) -> Vec<OdometryTuple> {
    let p = truth();
    let half = 0.5 * omega * p.wheel_separation_m;
    let drive: Vec<(f64, f64, f64)> = (0..n)
        .map(|k| {
            let scale = 0.6 + 0.4 * (k % 5) as f64 / 4.0;
            (
                0.8,
                scale * (v - half) / p.wheel_radius_left_m,
                scale * (v + half) / p.wheel_radius_right_m,
            )
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    tuples(&drive, Some(&mut rng))
}

#[test]
fn degenerate_drives_are_refused_naming_what_they_leave_free() {
    use Parameter::*;
    let (kind, names, message) = refusal(&one_motion(0.2, 0.0, 100, 1));
    assert_eq!(kind, Degeneracy::StraightLinesOnly, "{message}");
    assert_eq!(names, [WheelSeparation, SensorX, SensorY], "{message}");
    assert!(
        message.contains("axle") && message.contains("l_x") && message.contains("l_y"),
        "{message}"
    );

    // Turns in place both ways.
    let mut turns = one_motion(0.0, 0.9, 50, 2);
    turns.extend(one_motion(0.0, -0.9, 50, 3));
    let (kind, names, message) = refusal(&turns);
    assert_eq!(kind, Degeneracy::TurnsInPlaceOnly, "{message}");
    assert_eq!(
        names,
        [LeftWheelRadius, RightWheelRadius, WheelSeparation],
        "{message}"
    );

    // A circle of r = 0.5 m, 2.45 wheel separations; in the wheels' rotations, as the
    // verdict measures it (the radii taken equal), (a_R + a_L) / (2 (a_R − a_L)).
    let circle = one_motion(0.15, 0.3, 100, 4);
    let (kind, names, message) = refusal(&circle);
    let Degeneracy::OneCurvature {
        radius_over_separation,
    } = kind
    else {
        panic!("{message}")
    };
    let (a_l, a_r) = circle[0].wheel_angles_rad();
    let expected = (a_r + a_l) / (2.0 * (a_r - a_l));
    assert!(
        (radius_over_separation - expected).abs() < 1e-9,
        "{message}"
    );
    assert!((expected - 0.5 / 0.204).abs() < 0.2, "{expected}");
    assert_eq!(
        names,
        [LeftWheelRadius, RightWheelRadius, WheelSeparation],
        "{message}"
    );

    // Fewer tuples than parameters, though varied.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let drive = varied_drive(&mut rng, 5);
    let (kind, names, message) = refusal(&tuples(&drive, None));
    assert_eq!(
        kind,
        Degeneracy::TooFewTuples {
            found: 5,
            needed: 6
        },
        "{message}"
    );
    assert_eq!(names, Parameter::ALL, "{message}");

    // Straights and turns in place together determine everything.
    let mut both = one_motion(0.2, 0.0, 50, 6);
    both.extend(one_motion(0.0, 0.9, 50, 7));
    calibrate_odometry(&both, &OdometryConfig::default()).unwrap();
}

/// The reference implementation's published tuples and results (its
/// `reference-output/` directory, which carries no licence and so is not part of this
/// repository): every parameter within the 6 significant digits it prints. Run with
/// `SCANTWIN_CENSI_REFERENCE=DIR cargo nextest run -p scantwin-core --run-ignored only
/// -E 'test(reference_implementation)'`.
#[test]
#[ignore = "needs the reference implementation's reference-output directory"]
fn matches_the_reference_implementation_on_its_published_tuples() {
    use scantwin_core::calibrate::odometry::read_tuples;
    let dir = std::path::PathBuf::from(
        std::env::var("SCANTWIN_CENSI_REFERENCE").expect("SCANTWIN_CENSI_REFERENCE=DIR"),
    );
    for set in ["l90", "lmov", "lstraight"] {
        for part in ["", "_0", "_1", "_2"] {
            let name = format!("{set}{part}");
            let text = std::fs::read_to_string(dir.join(format!("{name}.tuple"))).unwrap();
            let tuples: Vec<OdometryTuple> = read_tuples(&text)
                .unwrap()
                .iter()
                .map(|t| t.tuple)
                .collect();
            let result = calibrate_odometry(&tuples, &OdometryConfig::default()).unwrap();
            let reference: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join(format!("{name}_results.json"))).unwrap(),
            )
            .unwrap();
            let p = result.parameters;
            let ours = [
                ("axle", p.wheel_separation_m),
                ("l_diam", 2.0 * p.wheel_radius_left_m),
                ("r_diam", 2.0 * p.wheel_radius_right_m),
                ("l_x", p.sensor_x_m),
                ("l_y", p.sensor_y_m),
                ("l_theta", p.sensor_theta_rad),
            ];
            for (key, value) in ours {
                let printed = reference[key].as_f64().unwrap();
                // "%g": 6 significant digits, so within half a unit of the 6th.
                let half_unit = 0.5 * 10_f64.powf(printed.abs().log10().floor() - 5.0);
                println!("{name:<12} {key:<8} ours {value:+.9e}  reference {printed:+.5e}");
                assert!(
                    (value - printed).abs() <= half_unit * (1.0 + 1e-9),
                    "{name} {key}: {value} vs {printed}"
                );
            }
            // The covariance, printed to 6 digits too: within 1e-5 σᵢσⱼ.
            let covariance = reference["covariance"].as_array().unwrap();
            let printed = |i: usize, j: usize| covariance[i][j].as_f64().unwrap();
            for i in 0..6 {
                for j in 0..6 {
                    let scale = (printed(i, i) * printed(j, j)).sqrt();
                    assert!(
                        (result.covariance[i][j] - printed(i, j)).abs() <= 1e-5 * scale,
                        "{name} covariance[{i}][{j}]: {} vs {}",
                        result.covariance[i][j],
                        printed(i, j)
                    );
                }
            }
        }
    }
}
