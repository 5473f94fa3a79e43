//! `simulate` → `map` end to end against the simulation's ground truth, and `map` on
//! bad input.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{json, run_err, run_ok, s};
use scantwin_core::recording::{RecordingReader, RecordingWriter};
use scantwin_core::sensor::Message;

fn simulate(dir: &std::path::Path, extra: &[&str]) -> std::path::PathBuf {
    let out = dir.join("sim");
    let mut args = vec!["simulate", "--scene", "lab", "--out", s(&out)];
    args.extend_from_slice(extra);
    run_ok(&args);
    out.join("recording.mcap")
}

fn map(recording: &std::path::Path, fusion: &str) -> serde_json::Value {
    let dir = recording.parent().unwrap();
    let cloud = dir.join(format!("{fusion}.ply"));
    let report = dir.join(format!("{fusion}.json"));
    run_ok(&[
        "map",
        s(recording),
        "--fusion",
        fusion,
        "--out",
        s(&cloud),
        "--report",
        s(&report),
    ]);
    json(&report)
}

/// With noise off the sensors are exact but for the encoders' quantisation, so the map
/// is exact but for the estimator: the check holds the odometry scale at 1 (the
/// noise-free robot's, `--fusion ekf-fixed-scale`). With the scale free, each 90° turn
/// leaves it uncertain by ≈ 1.7 % under the filter's noise model, the quantised turn
/// moves it by 0.1–0.3 %, and the straights after it carry 10–30 mm.
#[test]
fn lab_without_noise_maps_within_a_millimetre() {
    let dir = tempfile::tempdir().unwrap();
    let recording = simulate(dir.path(), &["--no-noise"]);
    // The chassis rests 0.46 mrad nose-down: a calibration's resting attitude (here the
    // truth's), without which the height drifts by that much of the 21.9 m.
    let calibration = dir.path().join("cal.toml");
    common::resting_attitude_calibration(&recording, &calibration);
    let cloud = dir.path().join("fixed.ply");
    let report = dir.path().join("fixed.json");
    run_ok(&[
        "map",
        s(&recording),
        "--fusion",
        "ekf-fixed-scale",
        "--calibration",
        s(&calibration),
        "--out",
        s(&cloud),
        "--report",
        s(&report),
    ]);
    let report = json(&report);
    assert_eq!(report["fusion"], "ekf-fixed-scale");
    let rms = report["cloud_error"]["rms_m"].as_f64().unwrap();
    assert!(rms < 1e-3, "cloud error RMS {rms} m: {report:#}");
    assert_eq!(report["cloud_error"]["count"], report["points"]);
}

#[test]
fn ekf_at_least_halves_the_odometry_trajectory_error_with_slip() {
    let dir = tempfile::tempdir().unwrap();
    for seed in ["1", "2", "3"] {
        let seed_dir = dir.path().join(seed);
        let recording = simulate(&seed_dir, &["--seed", seed, "--slip", "0.05"]);
        let ekf = map(&recording, "ekf");
        let odometry = map(&recording, "odometry");
        let ekf_rms = ekf["trajectory_error"]["rms_position_m"].as_f64().unwrap();
        let odometry_rms = odometry["trajectory_error"]["rms_position_m"]
            .as_f64()
            .unwrap();
        println!(
            "seed {seed}: trajectory RMS EKF {ekf_rms:.4} m, odometry {odometry_rms:.4} m; cloud RMS EKF {:.4} m",
            ekf["cloud_error"]["rms_m"].as_f64().unwrap()
        );
        assert!(
            ekf_rms <= 0.5 * odometry_rms,
            "seed {seed}: EKF {ekf_rms} vs odometry {odometry_rms}"
        );
    }
}

#[test]
fn a_file_that_is_not_mcap_is_a_one_line_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bogus = dir.path().join("notes.mcap");
    std::fs::write(&bogus, "this is not a recording\n").unwrap();
    let cloud = dir.path().join("cloud.ply");
    let err = run_err(&["map", s(&bogus), "--out", s(&cloud)]);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("notes.mcap"), "{err}");
    assert!(!cloud.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "stray output files"
    );
}

/// Rewrites `recording` into `out` keeping the messages `keep` accepts.
fn filtered(recording: &std::path::Path, out: &std::path::Path, keep: impl Fn(&Message) -> bool) {
    let reader = RecordingReader::open(recording).unwrap();
    let robot = reader.robot_description().unwrap();
    let truth = reader.truth();
    let mut writer = RecordingWriter::create(out, &robot, truth.as_ref()).unwrap();
    for message in reader {
        let message = message.unwrap();
        if keep(&message) {
            writer.write(&message).unwrap();
        }
    }
    writer.finish().unwrap();
}

#[test]
fn bad_recordings_fail_in_one_line_or_warn_about_what_was_done() {
    let dir = tempfile::tempdir().unwrap();
    let recording = simulate(dir.path(), &["--duration", "8"]);

    // No /scan: nothing to map, and no cloud presented as a result.
    let no_scan = dir.path().join("no_scan.mcap");
    filtered(&recording, &no_scan, |m| !matches!(m, Message::Scan(_)));
    let cloud = dir.path().join("no_scan.ply");
    let err = run_err(&["map", s(&no_scan), "--out", s(&cloud)]);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("/scan"), "{err}");
    assert!(!cloud.exists());

    // No /imu: mapped with odometry only, and said so.
    let no_imu = dir.path().join("no_imu.mcap");
    filtered(&recording, &no_imu, |m| !matches!(m, Message::Imu(_)));
    let report = dir.path().join("no_imu.json");
    let out = run_ok(&[
        "map",
        s(&no_imu),
        "--out",
        s(&dir.path().join("no_imu.ply")),
        "--report",
        s(&report),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("odometry only"), "{stderr}");
    assert!(
        json(&report)["warnings"][0]
            .as_str()
            .unwrap()
            .contains("/imu")
    );

    // A truncated tail: every complete chunk is mapped, with a warning.
    let bytes = std::fs::read(&recording).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10]).unwrap();
    let report = dir.path().join("cut.json");
    let out = run_ok(&[
        "map",
        s(&cut),
        "--out",
        s(&dir.path().join("cut.ply")),
        "--report",
        s(&report),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("footer"));
    let report = json(&report);
    assert_eq!(report["recording_truncated"], true);
    assert!(report["points"].as_u64().unwrap() > 1000);

    // No robot description: one line naming the missing record.
    let no_robot = dir.path().join("no_robot.mcap");
    let renamed: Vec<u8> = {
        let needle = b"scantwin.robot";
        let mut b = bytes.clone();
        let at = b
            .windows(needle.len())
            .position(|w| w == needle)
            .expect("metadata record");
        b[at..at + needle.len()].copy_from_slice(b"scantwin.xxxxx");
        b
    };
    std::fs::write(&no_robot, renamed).unwrap();
    let err = run_err(&[
        "map",
        s(&no_robot),
        "--out",
        s(&dir.path().join("no_robot.ply")),
    ]);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("robot description"), "{err}");
}
