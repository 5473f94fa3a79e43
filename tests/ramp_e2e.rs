//! Floors that are not level: `simulate` → `map` over the built-in `ramp` scene against
//! the same drive on a level floor, and the planar fallback and the attitude gate on
//! edited recordings.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{json, run_ok, s};
use nalgebra::{Quaternion, UnitQuaternion};
use scantwin_core::recording::{RecordingReader, RecordingWriter};
use scantwin_core::sensor::Message;

/// The first 62 s of the ramp's loop: up the ramp, over the landing, down the other
/// ramp and into the first corner.
const DURATION_S: &str = "62";

/// The built-in `ramp` scene's text without its ramps and landing: the same room and
/// loop on a level floor.
fn level_twin() -> String {
    let text = include_str!("../scenes/builtin/ramp.toml");
    let mut out = String::new();
    for block in text.split("\n\n") {
        let ramp_or_landing = block.starts_with("[[ramp]]") || block.contains("name = \"landing\"");
        if !ramp_or_landing {
            out.push_str(block);
            out.push_str("\n\n");
        }
    }
    assert!(!out.contains("[[ramp]]") && !out.contains("landing\""));
    out
}

fn simulate_and_map(dir: &std::path::Path, scene: &str) -> serde_json::Value {
    let sim = dir.join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        scene,
        "--out",
        s(&sim),
        "--seed",
        "3",
        "--slip",
        "0.02",
        "--duration",
        DURATION_S,
    ]);
    let report = dir.join("map.json");
    run_ok(&[
        "map",
        s(&sim.join("recording.mcap")),
        "--out",
        s(&dir.join("cloud.ply")),
        "--report",
        s(&report),
    ]);
    json(&report)
}

/// The acceptance of 3D poses, on the climbing part of the loop: the estimated height
/// within 10 mm of the truth at every pose, and the cloud's error against the true hits
/// within 1.2× that of the same drive on a level floor (both default noise, 2 % slip,
/// seed 3).
#[test]
fn the_ramp_maps_as_well_as_a_level_floor_and_the_height_follows_it() {
    let dir = tempfile::tempdir().unwrap();
    let level_scene = dir.path().join("level.toml");
    std::fs::write(&level_scene, level_twin()).unwrap();
    let ramp = simulate_and_map(&dir.path().join("ramp"), "ramp");
    let level = simulate_and_map(&dir.path().join("level"), s(&level_scene));
    let figure = |report: &serde_json::Value, a: &str, b: &str| report[a][b].as_f64().unwrap();
    let (ramp_cloud, level_cloud) = (
        figure(&ramp, "cloud_error", "rms_m"),
        figure(&level, "cloud_error", "rms_m"),
    );
    let max_z = figure(&ramp, "trajectory_error", "max_z_m");
    println!(
        "cloud RMS ramp {ramp_cloud:.4} m, level {level_cloud:.4} m; height error max {max_z:.4} m; trajectory RMS ramp {:.4} m, level {:.4} m",
        figure(&ramp, "trajectory_error", "rms_position_m"),
        figure(&level, "trajectory_error", "rms_position_m"),
    );
    assert!(max_z < 0.010, "height error {max_z} m");
    assert!(
        ramp_cloud <= 1.2 * level_cloud,
        "ramp {ramp_cloud} m vs level {level_cloud} m"
    );
    assert_eq!(ramp["ekf"]["attitude"]["gated"], 0, "{:#}", ramp["ekf"]);
}

/// Rewrites `recording` into `out` with every IMU message passed through `edit`.
fn edited(
    recording: &std::path::Path,
    out: &std::path::Path,
    mut edit: impl FnMut(usize, &mut scantwin_core::sensor::ImuSample),
) {
    let reader = RecordingReader::open(recording).unwrap();
    let robot = reader.robot_description().unwrap();
    let truth = reader.truth();
    let mut writer = RecordingWriter::create(out, &robot, truth.as_ref()).unwrap();
    let mut k = 0;
    for message in reader {
        let mut message = message.unwrap();
        if let Message::Imu(imu) = &mut message {
            edit(k, imu);
            k += 1;
        }
        writer.write(&message).unwrap();
    }
    writer.finish().unwrap();
}

fn map_with_warnings(recording: &std::path::Path) -> (serde_json::Value, String) {
    let report = recording.with_extension("json");
    let out = run_ok(&[
        "map",
        s(recording),
        "--out",
        s(&recording.with_extension("ply")),
        "--report",
        s(&report),
    ]);
    (
        json(&report),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// No finite orientation: planar poses, and the map says so; one reading tilted by
/// 0.2 rad: gated and counted, and the poses keep the true attitude.
#[test]
fn without_orientation_the_poses_are_planar_and_an_attitude_jump_is_counted() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "ramp",
        "--out",
        s(&sim),
        "--duration",
        "14",
    ]);
    let recording = sim.join("recording.mcap");

    let nan = dir.path().join("nan.mcap");
    edited(&recording, &nan, |_, imu| {
        imu.orientation = UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
    });
    let (report, stderr) = map_with_warnings(&nan);
    assert!(stderr.contains("planar poses"), "{stderr}");
    assert!(
        report["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("planar poses"))
    );
    assert_eq!(report["ekf"]["attitude"]["accepted"], 0);

    let jump = dir.path().join("jump.mcap");
    edited(&recording, &jump, |k, imu| {
        if k == 700 {
            imu.orientation *= UnitQuaternion::from_euler_angles(0.0, 0.2, 0.0);
        }
    });
    let (report, stderr) = map_with_warnings(&jump);
    assert_eq!(report["ekf"]["attitude"]["gated"], 1, "{:#}", report["ekf"]);
    assert!(stderr.contains("attitude jumps"), "{stderr}");
    // At 7 s the robot climbs the ramp: the height follows it through the jump.
    let max_z = report["trajectory_error"]["max_z_m"].as_f64().unwrap();
    assert!(max_z < 0.010, "height error {max_z} m");
}
