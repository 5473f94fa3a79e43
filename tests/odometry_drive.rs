//! `simulate` → `calibrate` on the `calibration-wide` drive with a robot whose wheels
//! differ from its drawing (tests/fixtures/robots/miscalibrated-wheels.toml: r_L −1.5 %,
//! r_R +0.8 %, b +2 %): the odometry intrinsics in CAL.json against the wheels' true
//! advance per encoder radian (the `[truth]` radius times the run's encoder scale error,
//! which `simulate` prints), and CAL.toml's `[odometry]` carried into `map`.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{json, repo_root, run_ok, s};

/// The fixture's `[truth]`: r_L, r_R, b, m.
const TRUE_DRIVE: [f64; 3] = [0.034475, 0.03528, 0.204];
/// The bounds on the relative error of r_L, r_R and b.
const BOUNDS: [f64; 3] = [1e-3, 1e-3, 2e-3];

#[test]
fn calibration_drive_recovers_the_true_wheels() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let robot = repo_root().join("tests/fixtures/robots/miscalibrated-wheels.toml");
    let out = run_ok(&[
        "simulate",
        "--scene",
        "calibration-wide",
        "--robot",
        s(&robot),
        "--seed",
        "1",
        "--mount-error=-0.0058,0.0126,0.0355",
        "--out",
        s(&sim),
    ]);
    let stdout = String::from_utf8(out.stdout).unwrap();
    let line = stdout
        .lines()
        .find(|l| l.starts_with("encoders:"))
        .expect("simulate prints the encoder scale errors");
    let percent = |after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap() + after.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    let e = [percent("left ") / 100.0, percent("right ") / 100.0];
    let truth = [
        TRUE_DRIVE[0] * (1.0 + e[0]),
        TRUE_DRIVE[1] * (1.0 + e[1]),
        TRUE_DRIVE[2],
    ];
    let cal = sim.join("cal.toml");
    let report = sim.join("cal.json");
    run_ok(&[
        "calibrate",
        s(&sim.join("recording.mcap")),
        "--out",
        s(&cal),
        "--report",
        s(&report),
    ]);
    let odometry = &json(&report)["odometry"];
    let value = |key: &str| odometry[key].as_f64().unwrap_or_else(|| panic!("{key}"));
    let estimate = [
        value("wheel_radius_left_m"),
        value("wheel_radius_right_m"),
        value("wheel_separation_m"),
    ];
    let sigma = [
        value("wheel_radius_left_sigma_m"),
        value("wheel_radius_right_sigma_m"),
        value("wheel_separation_sigma_m"),
    ];
    for k in 0..3 {
        let error = estimate[k] / truth[k] - 1.0;
        assert!(
            error.abs() < BOUNDS[k],
            "parameter {k}: {:.6} m against {:.6} m ({error:+.2e})\n{odometry:#}",
            estimate[k],
            truth[k]
        );
    }
    // The radii's reported σ claims their bound (three of it fit inside). b's σ varies
    // with how the turns in place scatter, and its bound is the larger.
    for k in 0..2 {
        assert!(
            3.0 * sigma[k] / truth[k] < BOUNDS[k],
            "parameter {k}: σ {:.2e} m too wide for the bound {:.1e}\n{odometry:#}",
            sigma[k],
            BOUNDS[k]
        );
    }
    assert!(sigma[2] > 0.0 && sigma[2].is_finite());
    // The tuples are the base's own motion: the sensor sits at the base's origin.
    let pose = &odometry["sensor_pose"];
    let pose_sigma = &odometry["sensor_pose_sigma"];
    for k in 0..2 {
        let (p, sp) = (pose[k].as_f64().unwrap(), pose_sigma[k].as_f64().unwrap());
        assert!(p.abs() < 5.0 * sp + 2e-3, "sensor pose {k}: {p} (σ {sp})");
    }

    // CAL.toml carries them; map applies them and defaults to the fixed-scale EKF.
    let text = std::fs::read_to_string(&cal).unwrap();
    assert!(text.contains("[odometry]"), "{text}");
    let map = dir.path().join("map.json");
    run_ok(&[
        "map",
        s(&sim.join("recording.mcap")),
        "--calibration",
        s(&cal),
        "--out",
        s(&dir.path().join("cloud.ply")),
        "--report",
        s(&map),
    ]);
    let summary = json(&map);
    let cloud = dir.path().join("cloud.ply");
    let recording = sim.join("recording.mcap");
    assert_eq!(summary["fusion"], "ekf-fixed-scale", "{summary:#}");
    assert_eq!(
        summary["odometry"]["wheel_radius_left_m"].as_f64(),
        Some(estimate[0])
    );
    // An explicit --fusion wins; a CAL.toml without `[odometry]` maps as before.
    let mount_only = dir.path().join("mount-only.toml");
    std::fs::write(&mount_only, text.split("[odometry]").next().unwrap()).unwrap();
    for (calibration, extra, fusion) in [(&cal, Some("ekf"), "ekf"), (&mount_only, None, "ekf")] {
        let mut args = vec![
            "map",
            s(&recording),
            "--calibration",
            s(calibration),
            "--out",
            s(&cloud),
            "--report",
            s(&map),
        ];
        if let Some(f) = extra {
            args.extend(["--fusion", f]);
        }
        run_ok(&args);
        let summary = json(&map);
        assert_eq!(summary["fusion"], fusion, "{summary:#}");
        assert_eq!(summary["odometry"].is_null(), calibration == &mount_only);
    }
}
