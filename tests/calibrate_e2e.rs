//! `simulate` → `calibrate` end to end on the `calibration-wide` scene (one circle of
//! r = 1.8 m) and the paper's `calibration` (r = 0.83 m), scored against the recording's
//! truth: the injected mount relative to the floor-levelled base (the chassis rests
//! pitched by ≈ 0.46 mrad on its wheels, which a calibration from planar poses sees as
//! lidar pitch).

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{json, run_ok, s, scantwin};

/// The paper's calibrated angles (α, β, γ), rad, injected as the true mount error.
const PAPER: &str = "-0.0058,0.0126,0.0355";

/// Simulates `scene`'s circle and calibrates it; returns CAL.json.
fn calibrate(
    dir: &std::path::Path,
    scene: &str,
    seed: &str,
    mount: &str,
    extra: &[&str],
) -> serde_json::Value {
    let sim = dir.join(format!("sim-{scene}-{seed}"));
    let mount_arg = format!("--mount-error={mount}");
    let mut args = vec![
        "simulate",
        "--scene",
        scene,
        "--out",
        s(&sim),
        "--seed",
        seed,
        &mount_arg,
    ];
    args.extend_from_slice(extra);
    run_ok(&args);
    let report = sim.join("cal.json");
    run_ok(&[
        "calibrate",
        s(&sim.join("recording.mcap")),
        "--out",
        s(&sim.join("cal.toml")),
        "--report",
        s(&report),
    ]);
    json(&report)
}

fn array(value: &serde_json::Value) -> [f64; 3] {
    std::array::from_fn(|k| value[k].as_f64().unwrap())
}

/// One row of the table of runs, on stderr.
fn print_row(label: &str, report: &serde_json::Value) {
    let mrad = |v: [f64; 3]| v.map(|x| format!("{:+.3}", x * 1e3)).join(" ");
    let truth = &report["truth"];
    eprintln!(
        "{label}: true [{}] estimated [{}] σ [{}] error [{}] mrad",
        mrad(array(&truth["expected_rad"])),
        mrad([
            report["alpha_rad"].as_f64().unwrap(),
            report["beta_rad"].as_f64().unwrap(),
            report["gamma_rad"].as_f64().unwrap()
        ]),
        mrad(array(&report["sigma_rad"])),
        mrad(array(&truth["error_rad"])),
    );
}

/// The runs, with the default noise and 5 % slip: the paper's angles on three
/// seeds and two more angle sets within ±3°.
const RUNS: [(&str, &str); 5] = [
    ("1", PAPER),
    ("2", PAPER),
    ("3", PAPER),
    ("4", "0.04,-0.03,-0.05"),
    ("5", "-0.05,0.045,0.02"),
];

/// Every angle's true error within 3 reported σ (the σ carries the trajectory
/// correction's share), and within `bound_rad` when there is one.
fn check_runs(scene: &str, runs: &[(&str, &str)], bound_rad: Option<f64>) {
    let dir = tempfile::tempdir().unwrap();
    for &(seed, mount) in runs {
        let report = calibrate(dir.path(), scene, seed, mount, &["--slip", "0.05"]);
        print_row(&format!("{scene} seed {seed} mount {mount}"), &report);
        assert_eq!(report["converged"], true, "{report:#}");
        let sigmas = array(&report["truth"]["error_sigmas"]);
        let errors = array(&report["truth"]["error_rad"]);
        for k in 0..3 {
            assert!(
                sigmas[k].abs() <= 3.0,
                "{scene} seed {seed} angle {k}: {:+.2} σ\n{report:#}",
                sigmas[k]
            );
            if let Some(bound) = bound_rad {
                assert!(
                    errors[k].abs() < bound,
                    "{scene} seed {seed} angle {k}: {:+.3} mrad\n{report:#}",
                    errors[k] * 1e3
                );
            }
        }
    }
}

/// The wide circle: each angle within the 0.5 mrad, and within 3 σ.
#[test]
fn wide_circles_calibrate_within_half_a_mrad() {
    check_runs("calibration-wide", &RUNS, Some(0.5e-3));
}

/// The paper's circle: within 3 σ. Its yaw is not asserted to 0.5 mrad: on this small
/// circle the lidar's range noise alone leaves σ(α) ≈ 0.7 mrad, even posed with the true
/// trajectory.
#[test]
fn paper_circles_calibrate_within_three_reported_sigma() {
    check_runs("calibration", &RUNS[..3], None);
}

/// Noise off, each angle within 0.05 mrad of the truth.
#[test]
fn noise_free_circle_recovers_each_angle_within_0_05_mrad() {
    let dir = tempfile::tempdir().unwrap();
    let report = calibrate(dir.path(), "calibration", "1", PAPER, &["--no-noise"]);
    print_row("noise off", &report);
    for (k, e) in array(&report["truth"]["error_rad"]).iter().enumerate() {
        assert!(e.abs() < 0.05e-3, "angle {k}: {e:+.2e} rad\n{report:#}");
    }
    // Before / after: the ceiling fitted from the circle's cloud is tilted by the
    // mount's pitch and roll (|(β, γ)| ≈ 38 mrad) with the nominal mount, and level
    // within the calibration's error after.
    let ceiling = |mount: &str| {
        report["surfaces"][mount]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["name"] == "ceiling")
            .unwrap_or_else(|| panic!("no ceiling with the {mount} mount: {report:#}"))
            ["normal_deviation_rad"]
            .as_f64()
            .unwrap()
    };
    let (before, after) = (ceiling("nominal"), ceiling("calibrated"));
    assert!(before > 0.03 && after < 0.1e-3, "{before} → {after}");
}

/// A straight drive sees every surface from one side only: refused, naming an angle,
/// with nothing written.
#[test]
fn straight_recording_is_refused_as_unobservable() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("straight");
    run_ok(&[
        "simulate",
        "--scene",
        "corridor",
        "--out",
        s(&sim),
        "--duration",
        "12",
    ]);
    let out_path = sim.join("cal.toml");
    let out = scantwin()
        .args([
            "calibrate",
            s(&sim.join("recording.mcap")),
            "--out",
            s(&out_path),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("does not determine")
            && ["alpha", "beta", "gamma"]
                .iter()
                .all(|name| stderr.contains(name)),
        "{stderr}"
    );
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(!out_path.exists());
}
