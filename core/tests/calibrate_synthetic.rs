//! Mount calibration on synthetic drives through an analytic box room: exact poses,
//! exact ray casts, optional 1 % range noise. Isolates the calibration from the
//! simulator and the estimator.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scantwin_core::calibrate::{CalibrationConfig, CalibrationError, PosedBeam, calibrate_mount};
use scantwin_core::frames::{MountAngles, beam_point_in_lidar};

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

fn circle_pose(t: f64) -> Isometry3<f64> {
    let (radius, speed) = (0.83, 0.2);
    let heading = 0.3 + speed / radius * t;
    let center = Vector3::new(0.5, 0.3, 0.0);
    let position = center + radius * Vector3::new(heading.sin(), -heading.cos(), 0.0);
    Isometry3::new(position, Vector3::z() * heading)
}

fn circle_duration() -> f64 {
    std::f64::consts::TAU * 0.83 / 0.2
}

const PAPER: MountAngles = MountAngles {
    alpha_rad: -0.0058,
    beta_rad: 0.0126,
    gamma_rad: 0.0355,
};

#[test]
fn noise_free_circle_recovers_the_paper_angles_within_0_05_mrad() {
    let beams = drive(circle_duration(), circle_pose, PAPER, 0.0, 1);
    let report = calibrate_mount(&beams, LEVER, &CalibrationConfig::default()).unwrap();
    let errors = [
        report.alpha_rad - PAPER.alpha_rad,
        report.beta_rad - PAPER.beta_rad,
        report.gamma_rad - PAPER.gamma_rad,
    ];
    assert!(
        errors.iter().all(|e| e.abs() < 0.05e-3),
        "errors {errors:?}, report {report:#?}"
    );
    assert!(report.converged);
    assert!(report.rmse_after_m < report.rmse_before_m);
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

#[test]
#[ignore = "exploration"]
fn explore() {
    let sets = [
        PAPER,
        MountAngles {
            alpha_rad: 0.04,
            beta_rad: -0.03,
            gamma_rad: -0.05,
        },
    ];
    let variants: Vec<(&str, f64, CalibrationConfig)> = vec![
        ("default", 0.01, CalibrationConfig::default()),
        (
            "nonoise-gate4",
            0.0,
            CalibrationConfig {
                min_gate: 0.04,
                ..Default::default()
            },
        ),
        (
            "lowcos",
            0.01,
            CalibrationConfig {
                min_incidence_cos: 0.1,
                ..Default::default()
            },
        ),
    ];
    for (name, noise, config) in &variants {
        for truth in sets {
            let mut errs = vec![];
            for seed in 1..=8 {
                if *noise == 0.0 && seed > 1 {
                    break;
                }
                let beams = drive(circle_duration(), circle_pose, truth, *noise, seed);
                let t = std::time::Instant::now();
                let r = calibrate_mount(&beams, LEVER, config).unwrap();
                let e = [
                    r.alpha_rad - truth.alpha_rad,
                    r.beta_rad - truth.beta_rad,
                    r.gamma_rad - truth.gamma_rad,
                ];
                println!(
                    "{name} seed {seed}: err mrad {:.3} {:.3} {:.3} sigma {:.3} {:.3} {:.3} formal {:.3} {:.3} {:.3} it {} n {} {:?}",
                    e[0] * 1e3,
                    e[1] * 1e3,
                    e[2] * 1e3,
                    r.sigma_rad[0] * 1e3,
                    r.sigma_rad[1] * 1e3,
                    r.sigma_rad[2] * 1e3,
                    r.formal_sigma_rad[0] * 1e3,
                    r.formal_sigma_rad[1] * 1e3,
                    r.formal_sigma_rad[2] * 1e3,
                    r.iterations,
                    r.correspondences,
                    t.elapsed()
                );
                errs.push(e);
            }
            let n = errs.len() as f64;
            let mean: Vec<f64> = (0..3)
                .map(|k| errs.iter().map(|e| e[k]).sum::<f64>() / n)
                .collect();
            let sd: Vec<f64> = (0..3)
                .map(|k| {
                    (errs.iter().map(|e| (e[k] - mean[k]).powi(2)).sum::<f64>()
                        / (n - 1.0).max(1.0))
                    .sqrt()
                })
                .collect();
            println!(
                "{name} truth {:?}: mean {:.3} {:.3} {:.3} sd {:.3} {:.3} {:.3}",
                truth.alpha_rad,
                mean[0] * 1e3,
                mean[1] * 1e3,
                mean[2] * 1e3,
                sd[0] * 1e3,
                sd[1] * 1e3,
                sd[2] * 1e3
            );
        }
    }
}
