//! `simulate` → `map` (the refinement, its default) end to end against the simulation's
//! ground truth.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{json, run_ok, s};

fn simulate(dir: &std::path::Path, extra: &[&str]) -> std::path::PathBuf {
    let out = dir.join("sim");
    let mut args = vec!["simulate", "--scene", "lab", "--out", s(&out)];
    args.extend_from_slice(extra);
    run_ok(&args);
    out.join("recording.mcap")
}

fn map_refined(recording: &std::path::Path) -> serde_json::Value {
    let dir = recording.parent().unwrap();
    let cloud = dir.join("refined.ply");
    let report = dir.join("refined.json");
    run_ok(&[
        "map",
        s(recording),
        "--out",
        s(&cloud),
        "--report",
        s(&report),
    ]);
    assert!(cloud.exists());
    json(&report)
}

fn rms(report: &serde_json::Value, key: &str) -> f64 {
    report["refine"][key]["rms_position_m"].as_f64().unwrap()
}

/// The first 25 s of the lab: one straight, nothing seen twice. It still maps, says so,
/// and does not make the trajectory worse.
#[test]
fn a_drive_without_revisit_maps_and_says_no_loop_was_closed() {
    let dir = tempfile::tempdir().unwrap();
    let recording = simulate(
        dir.path(),
        &["--seed", "1", "--slip", "0.05", "--duration", "25"],
    );
    let report = map_refined(&recording);
    let refine = &report["refine"];
    assert_eq!(refine["loops_closed"], 0, "{refine:#}");
    assert!(
        refine["loop_note"]
            .as_str()
            .unwrap()
            .contains("no loop was closed"),
        "{refine:#}"
    );
    let (before, after) = (
        rms(&report, "trajectory_error_before"),
        rms(&report, "trajectory_error_after"),
    );
    assert!(after <= before + 0.005, "before {before}, after {after}");
    assert_eq!(report["cloud_error"]["count"], report["points"]);
}

/// The lab's closed loop with 5 % slip: the refined trajectory is at least 3× better
/// than the EKF's, loops are closed, the plane fit ran on the room's walls, floor and
/// ceiling, and the cloud is within 1.2× the lidar's own noise.
#[test]
fn the_lab_loop_refined_is_three_times_better_than_the_ekf() {
    let dir = tempfile::tempdir().unwrap();
    let recording = simulate(dir.path(), &["--seed", "1", "--slip", "0.05"]);
    let report = map_refined(&recording);
    let refine = &report["refine"];
    let (before, after) = (
        rms(&report, "trajectory_error_before"),
        rms(&report, "trajectory_error_after"),
    );
    println!(
        "trajectory RMS EKF {before:.4} m, smoothed {:.4} m, refined {after:.4} m; cloud RMS {:.4} -> {:.4} m (noise floor {:.4} m)",
        rms(&report, "trajectory_error_smoothed"),
        refine["cloud_error_before"]["rms_m"].as_f64().unwrap(),
        refine["cloud_error_after"]["rms_m"].as_f64().unwrap(),
        refine["cloud_error_true_trajectory"]["rms_m"]
            .as_f64()
            .unwrap(),
    );
    assert!(after * 3.0 <= before, "before {before}, after {after}");
    assert!(refine["loops_closed"].as_u64().unwrap() > 0, "{refine:#}");
    let cloud_after = refine["cloud_error_after"]["rms_m"].as_f64().unwrap();
    assert!(cloud_after < refine["cloud_error_before"]["rms_m"].as_f64().unwrap());
    // The bound: the refined cloud within 1.2× the lidar's own noise (the
    // same beams placed with the true trajectory).
    let floor = refine["cloud_error_true_trajectory"]["rms_m"]
        .as_f64()
        .unwrap();
    assert!(
        cloud_after <= 1.2 * floor,
        "cloud RMS {cloud_after} against the noise floor {floor}"
    );
    assert_eq!(
        refine["plane_fit"]["fitted"]["planes"]
            .as_u64()
            .map(|n| n >= 6),
        Some(true),
        "{:#}",
        refine["plane_fit"]
    );
}
