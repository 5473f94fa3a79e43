//! Mount calibration on synthetic drives through an analytic box room: exact poses,
//! exact ray casts, optional 1 % range noise. Isolates the calibration from the
//! simulator and the estimator. The poses are exact, so most runs trust them
//! ([`exact_poses`]); the last test corrupts them as an estimator would and checks the
//! trajectory correction.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scantwin_core::calibrate::{
    CalibrationConfig, CalibrationError, CalibrationReport, PosedBeam, calibrate_mount,
};
use scantwin_core::frames::{MountAngles, beam_point_in_lidar};
use scantwin_core::robot::ImuSpec;

const ROOM_MIN: [f64; 3] = [-3.0, -2.5, 0.0];
const ROOM_MAX: [f64; 3] = [4.0, 3.0, 2.6];
const LEVER: [f64; 3] = [0.15, 0.0, 0.30];
const BEAMS_PER_REV: usize = 714;
const SAMPLE_RATE_HZ: f64 = 5000.0;

/// Distance from `origin` (inside the room) along unit `dir` to the room's shell.
fn cast_room(origin: &Point3<f64>, dir: &Vector3<f64>) -> f64 {
    (0..3)
        .filter(|&k| dir[k].abs() > 1e-12)
        .map(|k| {
            let bound = if dir[k] > 0.0 {
                ROOM_MAX[k]
            } else {
                ROOM_MIN[k]
            };
            (bound - origin[k]) / dir[k]
        })
        .fold(f64::INFINITY, f64::min)
}

/// A standard normal draw (Box–Muller), so the test needs no distribution crate.
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    use rand::Rng;
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Beams of a drive with poses from `pose_at(t)`, cast with the true mount and
/// interpreted with the nominal one.
fn drive(
    duration_s: f64,
    pose_at: impl Fn(f64) -> Isometry3<f64>,
    true_mount: MountAngles,
    range_sigma_fraction: f64,
    seed: u64,
) -> Vec<PosedBeam> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rotation = true_mount.rotation();
    let lever = Vector3::from(LEVER);
    let count = (duration_s * SAMPLE_RATE_HZ) as usize;
    (0..count)
        .filter_map(|i| {
            let t = i as f64 / SAMPLE_RATE_HZ;
            let theta = -std::f64::consts::PI
                + (i % BEAMS_PER_REV) as f64 * std::f64::consts::TAU / BEAMS_PER_REV as f64;
            let world_from_base = pose_at(t);
            let origin = world_from_base * Point3::from(lever);
            let dir =
                world_from_base.rotation * (rotation * beam_point_in_lidar(1.0, theta).coords);
            let range = cast_room(&origin, &dir);
            let noisy = range * (1.0 + range_sigma_fraction * gaussian(&mut rng));
            (0.12..=10.0).contains(&noisy).then(|| PosedBeam {
                world_from_base,
                point_in_lidar: beam_point_in_lidar(noisy, theta),
                stamp_ns: (t * 1e9) as i64,
            })
        })
        .collect()
}

/// The paper's circle radius, m.
const PAPER_RADIUS_M: f64 = 0.83;
/// The paper's driving speed, m/s.
const SPEED_M_S: f64 = 0.2;

/// The pose on a counter-clockwise circle of `radius_m` about (0.5, 0.3) at time `t`.
fn circle(radius_m: f64) -> impl Fn(f64) -> Isometry3<f64> {
    move |t| {
        let heading = 0.3 + SPEED_M_S / radius_m * t;
        let center = Vector3::new(0.5, 0.3, 0.0);
        let position = center + radius_m * Vector3::new(heading.sin(), -heading.cos(), 0.0);
        Isometry3::new(position, Vector3::z() * heading)
    }
}

/// One lap of a circle of `radius_m`, s.
fn lap_s(radius_m: f64) -> f64 {
    std::f64::consts::TAU * radius_m / SPEED_M_S
}

fn circle_pose(t: f64) -> Isometry3<f64> {
    circle(PAPER_RADIUS_M)(t)
}

fn circle_duration() -> f64 {
    lap_s(PAPER_RADIUS_M)
}

const PAPER: MountAngles = MountAngles {
    alpha_rad: -0.0058,
    beta_rad: 0.0126,
    gamma_rad: 0.0355,
};

/// Two more mount errors within ±3° of the nominal mount, of mixed signs.
const OTHER_SETS: [MountAngles; 2] = [
    MountAngles {
        alpha_rad: 0.04,
        beta_rad: -0.03,
        gamma_rad: -0.05,
    },
    MountAngles {
        alpha_rad: -0.05,
        beta_rad: 0.045,
        gamma_rad: 0.02,
    },
];

/// Every run's error must be within this many reported σ. Over 27 draws (9 runs × 3
/// angles) a 3σ bound would fail by chance in 7 % of seedings even with an exact σ;
/// 3.5σ fails in 1.3 %. (Observed while developing: the largest was 3.1σ, γ of the wide
/// circle, seed 123.)
const K_SIGMA: f64 = 3.5;

fn all_sets() -> [MountAngles; 3] {
    [PAPER, OTHER_SETS[0], OTHER_SETS[1]]
}

/// Each angle's error within 3 of the report's σ.
fn assert_within_three_sigma(errors: [f64; 3], report: &CalibrationReport) {
    for k in 0..3 {
        assert!(
            errors[k].abs() < 3.0 * report.sigma_rad[k],
            "angle {k}: error {} vs σ {}",
            errors[k],
            report.sigma_rad[k]
        );
    }
}

fn errors(report: &CalibrationReport, truth: MountAngles) -> [f64; 3] {
    let (e, t) = (report.angles().to_array(), truth.to_array());
    [e[0] - t[0], e[1] - t[1], e[2] - t[2]]
}

/// The calibration for exactly posed beams: no trajectory correction (it would only
/// spend information on a trajectory that is already right).
fn exact_poses() -> CalibrationConfig {
    CalibrationConfig {
        trajectory_knot_s: None,
        ..Default::default()
    }
}

/// Calibrates from zero angles, printing the run (a row of the table of runs; the time
/// per circle is measured by `cargo bench -p scantwin-core --bench calibrate`).
fn run(beams: &[PosedBeam], truth: MountAngles, label: &str) -> (CalibrationReport, [f64; 3]) {
    let report = match calibrate_mount(beams, LEVER, &exact_poses()) {
        Ok(report) => report,
        Err(err) => panic!("{label}: {err}"),
    };
    let e = errors(&report, truth);
    let mrad = |v: [f64; 3]| v.map(|x| format!("{:+.3}", x * 1e3)).join(" ");
    eprintln!(
        "{label}: injected [{}] estimated [{}] σ [{}] error [{}] mrad; {} beams, {} iterations",
        mrad(truth.to_array()),
        mrad(report.angles().to_array()),
        mrad(report.sigma_rad),
        mrad(e),
        beams.len(),
        report.iterations,
    );
    (report, e)
}

#[test]
fn noise_free_circle_recovers_each_angle_set_within_0_05_mrad() {
    for (k, truth) in all_sets().into_iter().enumerate() {
        let beams = drive(circle_duration(), circle_pose, truth, 0.0, 1);
        let (report, e) = run(&beams, truth, &format!("noise-free set {k}"));
        assert!(
            e.iter().all(|e| e.abs() < 0.05e-3),
            "set {k}: errors {e:?}, report {report:#?}"
        );
        assert!(report.converged, "set {k}");
        assert!(report.rmse_after_m < report.rmse_before_m, "set {k}");
        // The history is the paper's Fig. 8: it starts at the initial angles, has one
        // record per outer iteration, and its cost falls.
        assert_eq!(report.history.len(), report.iterations + 1);
        assert_eq!(report.history[0].angles_rad, [0.0; 3]);
        let (first, last) = (&report.history[0], &report.history[report.iterations]);
        assert!(
            last.cost < 1e-3 * first.cost,
            "{} vs {}",
            last.cost,
            first.cost
        );
    }
}

/// On the paper's circle (r = 0.83 m) with σ = 1 % of range, the estimate must be
/// unbiased and its σ honest. Roll γ is well determined (σ ≈ 0.02 mrad); yaw α and
/// pitch β only through the small differential shift between the two views of each
/// wall (≈ diameter × angle: 1 mm per 0.6 mrad), and with 3–5 cm range noise the
/// information of one 26 s lap bounds them at σ ≈ 0.7 and 0.5 mrad (the formal σ,
/// which matched the spread of 16 seeds while developing this).
#[test]
fn noisy_paper_circle_is_unbiased_with_errors_within_3_5_reported_sigma() {
    let mut z_sum = [0.0; 3];
    let mut z_sq = [0.0; 3];
    let mut runs = 0.0;
    for (k, truth) in all_sets().into_iter().enumerate() {
        // Distinct seeds for every run, so that the 9 errors are independent.
        for seed in (1..=3).map(|s| 10 * k as u64 + s) {
            let beams = drive(circle_duration(), circle_pose, truth, 0.01, seed);
            let (report, e) = run(&beams, truth, &format!("paper circle set {k} seed {seed}"));
            for i in 0..3 {
                let z = e[i] / report.sigma_rad[i];
                assert!(
                    z.abs() < K_SIGMA,
                    "set {k} seed {seed} angle {i}: {e:?} vs σ {:?}",
                    report.sigma_rad
                );
                z_sum[i] += z;
                z_sq[i] += z * z;
            }
            assert!(e[2].abs() < 0.1e-3, "γ: {e:?}");
            assert!(report.sigma_rad[2] < 0.1e-3, "{:?}", report.sigma_rad);
            assert!(report.sigma_rad[0] < 1.5e-3 && report.sigma_rad[1] < 1.5e-3);
            runs += 1.0;
        }
    }
    for i in 0..3 {
        // Unbiased: the mean standardised error of 9 runs has σ 1/3.
        let mean = z_sum[i] / runs;
        assert!(mean.abs() < 1.0, "angle {i}: mean z {mean}");
        // Honest σ: the standardised errors' RMS is near 1, not ≪ (σ inflated
        // without need) — the < 3 bound above guards the other side.
        let rms = (z_sq[i] / runs).sqrt();
        assert!(rms > 0.25, "angle {i}: rms z {rms}");
    }
}

/// The information on α and β grows with the circle's diameter squared and with the
/// beams: three laps of a 1.8 m circle in the same room bring their σ to ≈ 0.13 mrad, so
/// that 0.5 mrad is ≈ 4σ and "every angle of 9 runs within 0.5 mrad" is a sound test
/// (with two laps, σ ≈ 0.156 mrad, 0.5 mrad is 3.2σ: 27 draws would exceed it by chance
/// in ~4 % of seedings).
#[test]
fn noisy_wide_circle_recovers_each_angle_within_0_5_mrad() {
    let radius = 1.8;
    for (k, truth) in all_sets().into_iter().enumerate() {
        for seed in (1..=3).map(|s| 100 + 10 * k as u64 + s) {
            let beams = drive(3.0 * lap_s(radius), circle(radius), truth, 0.01, seed);
            let (report, e) = run(&beams, truth, &format!("wide circle set {k} seed {seed}"));
            for i in 0..3 {
                assert!(
                    e[i].abs() < 0.5e-3,
                    "set {k} seed {seed}: {e:?}, σ {:?}",
                    report.sigma_rad
                );
                assert!(
                    e[i].abs() < K_SIGMA * report.sigma_rad[i],
                    "set {k} seed {seed}: {e:?}, σ {:?}",
                    report.sigma_rad
                );
            }
        }
    }
}

/// Started at the truth, the noisy estimate goes where it goes from zero: the minimum
/// does not depend on the start (the old patch selection moved it).
#[test]
fn noisy_estimate_does_not_depend_on_the_start() {
    let beams = drive(circle_duration(), circle_pose, PAPER, 0.01, 2);
    let from_zero = calibrate_mount(&beams, LEVER, &exact_poses()).unwrap();
    let at_truth = CalibrationConfig {
        initial: PAPER,
        ..exact_poses()
    };
    let from_truth = calibrate_mount(&beams, LEVER, &at_truth).unwrap();
    let (a, b) = (
        from_zero.angles().to_array(),
        from_truth.angles().to_array(),
    );
    for i in 0..3 {
        assert!(
            (a[i] - b[i]).abs() < 0.05 * from_zero.sigma_rad[i],
            "{a:?} vs {b:?}, σ {:?}",
            from_zero.sigma_rad
        );
    }
}

#[test]
fn straight_drive_is_refused_as_unobservable() {
    let straight =
        |t: f64| Isometry3::new(Vector3::new(-2.0 + 0.2 * t, 0.2, 0.0), Vector3::zeros());
    let beams = drive(25.0, straight, PAPER, 0.01, 4);
    let err = calibrate_mount(&beams, LEVER, &CalibrationConfig::default()).unwrap_err();
    match err {
        // Straight, each surface is seen from one side of the scan plane only. Yaw and
        // pitch then move points within the walls, floor and ceiling (all parallel to
        // the drive), and a roll turns the whole cross-section rigidly about the drive
        // axis, which the planes' own parameters absorb: none of the three is
        // determined, and the refusal must say so before any solve.
        CalibrationError::Unobservable {
            angle, condition, ..
        } => {
            assert!(
                ["alpha", "beta", "gamma"]
                    .iter()
                    .any(|name| angle.starts_with(name)),
                "{angle}"
            );
            assert!(
                condition > CalibrationConfig::default().max_condition,
                "{condition}"
            );
        }
        other => panic!("expected Unobservable, got {other}"),
    }
}

/// The estimated trajectory of `truth`'s circle as a filter would give it: the heading
/// off by `h(t)` (a few mrad, rising over the first seconds as a gyro bias is learnt,
/// then wandering) and the distances 2 % long at first, settling to 0.5 %; the positions
/// dead-reckoned along that heading, as a differential-drive base moves.
fn drifting(
    truth: impl Fn(f64) -> Isometry3<f64>,
    duration_s: f64,
) -> impl Fn(f64) -> Isometry3<f64> {
    dead_reckoned(
        truth,
        duration_s,
        |t| 6e-3 * (1.0 - (-t / 2.0).exp()) + 2e-3 * (t / 7.0).sin(),
        |t| 0.005 + 0.015 * (-t / 5.0).exp(),
    )
}

/// `truth`'s drive dead-reckoned with the heading off by `heading_error(t)` and the
/// distances `1 + scale_error(t)` times the true ones.
fn dead_reckoned(
    truth: impl Fn(f64) -> Isometry3<f64>,
    duration_s: f64,
    heading_error: impl Fn(f64) -> f64,
    scale_error: impl Fn(f64) -> f64,
) -> impl Fn(f64) -> Isometry3<f64> {
    let dt = 1e-3;
    let steps = (duration_s / dt).ceil() as usize + 2;
    let mut table = Vec::with_capacity(steps);
    let mut p = truth(0.0).translation.vector;
    for k in 0..steps {
        let t = k as f64 * dt;
        let pose = truth(t);
        let yaw = pose.rotation.euler_angles().2 + heading_error(t);
        table.push(Isometry3::new(p, Vector3::z() * yaw));
        let step = truth(t + dt).translation.vector - pose.translation.vector;
        let mid = truth(t + dt / 2.0).rotation.euler_angles().2 + heading_error(t + dt / 2.0);
        let along = Vector3::new(mid.cos(), mid.sin(), 0.0);
        p += (1.0 + scale_error(t)) * step.norm() * along;
    }
    move |t: f64| {
        let k = ((t / dt) as usize).min(table.len() - 2);
        let f = t / dt - k as f64;
        table[k].lerp_slerp(&table[k + 1], f)
    }
}

/// Beams cast from the true circle, posed by the drifting estimate.
fn drifting_drive(seed: u64) -> Vec<PosedBeam> {
    let duration = circle_duration();
    repose(
        drive(duration, circle_pose, PAPER, 0.01, seed),
        drifting(circle_pose, duration),
    )
}

/// `beams` posed by `estimate` instead.
fn repose(beams: Vec<PosedBeam>, estimate: impl Fn(f64) -> Isometry3<f64>) -> Vec<PosedBeam> {
    beams
        .into_iter()
        .map(|b| PosedBeam {
            world_from_base: estimate(b.stamp_ns as f64 * 1e-9),
            ..b
        })
        .collect()
}

/// A heading a few mrad off and distances a few per cent long bias the fixed-trajectory
/// estimate far outside its σ; solved with the trajectory correction, every angle is
/// back within 3 reported σ (and the correction found is the one injected).
#[test]
fn trajectory_correction_removes_the_bias_of_a_drifting_estimate() {
    let beams = drifting_drive(7);
    let fixed = calibrate_mount(&beams, LEVER, &exact_poses()).unwrap();
    let corrected = calibrate_mount(&beams, LEVER, &CalibrationConfig::default()).unwrap();
    let (ef, ec) = (errors(&fixed, PAPER), errors(&corrected, PAPER));
    let mrad = |v: [f64; 3]| v.map(|x| format!("{:+.3}", x * 1e3)).join(" ");
    eprintln!(
        "drifting estimate: fixed error [{}] σ [{}]; corrected error [{}] σ [{}] mrad",
        mrad(ef),
        mrad(fixed.sigma_rad),
        mrad(ec),
        mrad(corrected.sigma_rad)
    );
    assert!(
        (0..3).any(|k| ef[k].abs() > 5.0 * fixed.sigma_rad[k]),
        "the drift should bias the fixed-trajectory estimate: {ef:?} σ {:?}",
        fixed.sigma_rad
    );
    assert_within_three_sigma(ec, &corrected);
    let correction = corrected.trajectory.expect("the correction is reported");
    // The heading correction undoes the injected error (up to the constant gauge, which
    // the first knot pins): after the first seconds it is about −6 mrad ± the wander.
    let late: Vec<f64> = correction.heading_rad[2..].to_vec();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    assert!(
        (-9e-3..-3e-3).contains(&mean),
        "{:?}",
        correction.heading_rad
    );
}

/// A gyro-integrated heading off by the bias its constant missed, a ramp of 0.5 mrad/s
/// (15 mrad at the end), and wheel distances 5 % long (the slip): with the gyro
/// odometry's priors every angle is within 3 reported σ, and the heading correction
/// undoes the ramp to within what it trades with the yaw (the constant part of a heading
/// error and a mount yaw differ only through the path it bends).
#[test]
fn a_gyro_heading_ramp_and_a_slip_are_solved_with_the_mount() {
    let (rate, slip) = (5e-4, 0.05);
    let duration = circle_duration();
    let beams = repose(
        drive(duration, circle_pose, PAPER, 0.01, 11),
        dead_reckoned(circle_pose, duration, |t| rate * t, |_| slip),
    );
    let config = CalibrationConfig::for_gyro_odometry(&ImuSpec::default());
    let report = calibrate_mount(&beams, LEVER, &config).unwrap();
    let e = errors(&report, PAPER);
    eprintln!(
        "gyro ramp: error [{}] σ [{}] mrad",
        e.map(|x| format!("{:+.3}", x * 1e3)).join(" "),
        report
            .sigma_rad
            .map(|x| format!("{:.3}", x * 1e3))
            .join(" ")
    );
    assert_within_three_sigma(e, &report);
    let correction = report.trajectory.expect("the correction is reported");
    let solved_rate = correction.heading_rate_rad_per_s.expect("a rate is solved");
    let last = correction.heading_rad.len() - 1;
    let t_last = last as f64 * correction.knot_spacing_s;
    let left = correction.heading_rad[last] + rate * t_last.min(duration);
    assert!(
        left.abs() < 3.0 * report.sigma_rad[0],
        "heading left at {t_last} s: {left} rad (rate {solved_rate} rad/s)"
    );
    // The scale undoes the slip: distances 1/(1 + slip) of the estimate's.
    for s in &correction.scale {
        assert!(
            (s - (1.0 / (1.0 + slip) - 1.0)).abs() < 0.01,
            "{:?}",
            correction.scale
        );
    }
}
