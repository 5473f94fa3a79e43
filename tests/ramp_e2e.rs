//! Floors that are not level: `simulate` → `map` over the built-in `ramp` scene, and
//! the planar fallback and the attitude gate on edited recordings.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{json, run_ok, s};
use nalgebra::{Quaternion, UnitQuaternion};
use scantwin_core::recording::{RecordingReader, RecordingWriter};
use scantwin_core::sensor::Message;

/// The first 62 s of the ramp's loop: up the ramp, over the landing, down the other
/// side and into the first corner.
const DURATION_S: &str = "62";

/// The climbing part of the loop, default noise, 2 % slip, seed 3: the estimated
/// height within 10 mm of the truth at every pose (the acceptance bound; the IMU's
/// pitch noise integrates to ≈ 1 mm over the 10 m) and the heading within the IMU's
/// own yaw σ (0.5°) RMS: before the ramp's slope became one solid with fixed internal
/// edges, a wheel crossing the slope's diagonal kicked the chassis by 0.27 rad.
#[test]
fn over_the_ramp_the_height_follows_it_and_the_heading_holds() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "ramp",
        "--out",
        s(&sim),
        "--seed",
        "3",
        "--slip",
        "0.02",
        "--duration",
        DURATION_S,
    ]);
    let report = dir.path().join("map.json");
    run_ok(&[
        "map",
        s(&sim.join("recording.mcap")),
        "--out",
        s(&dir.path().join("cloud.ply")),
        "--report",
        s(&report),
    ]);
    let report = json(&report);
    let error = &report["trajectory_error"];
    let (max_z, rms_yaw) = (
        error["max_z_m"].as_f64().unwrap(),
        error["rms_yaw_rad"].as_f64().unwrap(),
    );
    println!(
        "height error max {max_z:.4} m, heading RMS {:.3}°",
        rms_yaw.to_degrees()
    );
    assert!(max_z < 0.010, "height error {max_z} m: {error:#}");
    assert!(
        rms_yaw < 0.5_f64.to_radians(),
        "heading RMS {rms_yaw} rad: {error:#}"
    );
    assert!(report["ekf"]["attitude"]["accepted"].as_u64().unwrap() > 5000);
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

/// The ramp's whole loop and the same loop on a level floor (the scene without its
/// ramp), default noise, 2 % slip, seed 3, both mapped with the calibration of the
/// `calibration` drive in the same conditions (the mount and the wheels, hence the
/// fixed-scale EKF): the ramp's cloud error against the true hits within 1.2× the
/// level loop's, and its height within 10 mm of the truth at every pose.
#[test]
fn the_calibrated_ramp_maps_as_well_as_the_level_loop() {
    let dir = tempfile::tempdir().unwrap();
    let common = ["--seed", "3", "--slip", "0.02"];
    let simulate = |scene: &str, out: &std::path::Path| {
        let mut args = vec!["simulate", "--scene", scene, "--out", s(out)];
        args.extend(common);
        run_ok(&args);
        out.join("recording.mcap")
    };
    let circle = simulate("calibration", &dir.path().join("circle"));
    let cal = dir.path().join("cal.toml");
    run_ok(&["calibrate", s(&circle), "--out", s(&cal)]);

    let ramp_text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/builtin/ramp.toml"),
    )
    .unwrap();
    let (before, rest) = ramp_text.split_once("[[ramp]]").unwrap();
    let after = &rest[rest.find("\n[robot]").unwrap()..];
    let level = dir.path().join("ramp-level.toml");
    std::fs::write(
        &level,
        format!("{before}{after}").replacen("name = \"ramp\"", "name = \"ramp-level\"", 1),
    )
    .unwrap();

    let mapped = |scene: &str, name: &str| {
        let recording = simulate(scene, &dir.path().join(name));
        let report = dir.path().join(format!("{name}.json"));
        run_ok(&[
            "map",
            s(&recording),
            "--calibration",
            s(&cal),
            "--out",
            s(&dir.path().join(format!("{name}.ply"))),
            "--report",
            s(&report),
        ]);
        json(&report)
    };
    let ramp = mapped("ramp", "ramp");
    let flat = mapped(s(&level), "level");
    assert_eq!(
        ramp["fusion"], "ekf-fixed-scale",
        "{:#}",
        ramp["fusion_choice"]
    );
    let rms = |r: &serde_json::Value| r["cloud_error"]["rms_m"].as_f64().unwrap();
    let max_z = ramp["trajectory_error"]["max_z_m"].as_f64().unwrap();
    println!(
        "cloud RMS ramp {:.4} m, level {:.4} m: ratio {:.2}; ramp height error max {max_z:.4} m",
        rms(&ramp),
        rms(&flat),
        rms(&ramp) / rms(&flat)
    );
    assert!(
        rms(&ramp) <= 1.2 * rms(&flat),
        "{} vs {}",
        rms(&ramp),
        rms(&flat)
    );
    assert!(max_z < 0.010, "height error {max_z} m");
}
