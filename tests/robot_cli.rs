//! Robot descriptions on the command line: `robot show` of a URDF and of the TOML it
//! prints agree value for value; `--robot` reaches the recording; a bad description is
//! one line, exit code 2, nothing written.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

use common::{repo_root, run_ok, s, scantwin};
use scantwin_core::recording::RecordingReader;

fn fixture(name: &str) -> PathBuf {
    repo_root().join("tests/fixtures/robots").join(name)
}

fn show_json(path: &Path) -> serde_json::Value {
    let out = run_ok(&["robot", "show", s(path), "--json"]);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn robot_show_of_the_urdf_and_of_the_toml_it_prints_agree_value_for_value() {
    let urdf = fixture("turtlebot3-like.urdf");
    let printed = run_ok(&["robot", "show", s(&urdf)]).stdout;
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("printed.toml");
    std::fs::write(&toml, &printed).unwrap();
    let (a, b) = (show_json(&urdf), show_json(&toml));
    let sections = a.as_object().unwrap();
    assert_eq!(sections.len(), 6, "{a}");
    let mut compared = 0;
    for (section, keys) in sections {
        let Some(keys) = keys.as_object() else {
            assert_eq!(&b[section], keys);
            continue;
        };
        assert_eq!(
            keys.len(),
            b[section].as_object().unwrap().len(),
            "{section}"
        );
        for (key, entry) in keys {
            assert_eq!(entry["value"], b[section][key]["value"], "{section}.{key}");
            assert_eq!(entry["unit"], b[section][key]["unit"], "{section}.{key}");
            compared += 1;
        }
    }
    assert!(compared >= 30, "{compared} keys");
    // The URDF's values, with their sources.
    let radius = &a["drive"]["wheel_radius_m"];
    assert!((radius["value"].as_f64().unwrap() - 0.033).abs() < 1e-12);
    assert!(
        radius["source"]
            .as_str()
            .unwrap()
            .contains("wheel_left_link")
    );
    let separation = a["drive"]["wheel_separation_m"]["value"].as_f64().unwrap();
    assert!((separation - 0.160).abs() < 1e-12);
    let mass = &a["chassis"]["mass_kg"];
    assert_eq!(mass["value"], 1.0);
    assert!(
        mass["source"]
            .as_str()
            .unwrap()
            .contains("turtlebot3-like.toml line")
    );
    assert_eq!(a["lidar"]["scan_rate_hz"]["source"], "default");
    assert!(
        b["drive"]["wheel_radius_m"]["source"]
            .as_str()
            .unwrap()
            .contains("printed.toml line")
    );
}

#[test]
fn simulate_with_a_robot_records_its_nominal_description() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let robot = fixture("large-base.toml");
    run_ok(&[
        "simulate",
        "--scene",
        "example",
        "--duration",
        "1",
        "--robot",
        s(&robot),
        "--out",
        s(&out),
    ]);
    let reader = RecordingReader::open(out.join("recording.mcap")).unwrap();
    let recorded = reader.robot_description().unwrap();
    assert_eq!(recorded.drive.wheel_radius_m, 0.10);
    assert_eq!(recorded.drive.half_track_m, 0.25);
    assert_eq!(recorded.lidar_mount.lever_arm_m, [0.3, 0.0, 1.2]);
}

/// Runs `scantwin ARGS`, expecting exit code 2 and a one-line error containing every
/// part; returns the line.
fn bad_input(args: &[&str], parts: &[&str]) -> String {
    let out = scantwin().args(args).output().unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for part in parts {
        assert!(err.contains(part), "`{part}` not in: {err}");
    }
    err
}

#[test]
fn a_bad_description_is_one_line_exit_two_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let out = dir.path().join("sim");
    let cases = [
        (
            write(
                "nan.toml",
                "format = 1\n[drive]\nwheel_radius_m = nan\nwheel_separation_m = 0.2\n[lidar]\nxyz_m = [0.1, 0.0, 0.3]\n",
            ),
            vec!["nan.toml: line 3: drive.wheel_radius_m", "got nan"],
        ),
        (
            write(
                "typo.toml",
                "format = 1\n[drive]\nwheel_radius_m = 0.03\nwheel_seperation_m = 0.2\n",
            ),
            vec!["typo.toml: line 4: drive.wheel_seperation_m", "unknown key"],
        ),
        (
            write("robot.urdf", "format = 1\n"),
            vec!["robot.urdf: line 1", "not XML"],
        ),
        (
            write(
                "one-wheel.urdf",
                "<robot name=\"r\">\n<link name=\"base_link\"/>\n</robot>\n",
            ),
            vec![
                "one-wheel.urdf: line 1",
                "two continuous wheel joints",
                "found 0",
            ],
        ),
        (
            write("missing.toml", "format = 1\n"),
            vec!["missing.toml", "drive.wheel_radius_m", "missing key"],
        ),
    ];
    for (path, parts) in &cases {
        bad_input(
            &[
                "simulate",
                "--scene",
                "example",
                "--robot",
                s(path),
                "--out",
                s(&out),
            ],
            parts,
        );
        assert!(!out.exists(), "output written for {}", path.display());
        bad_input(&["robot", "show", s(path)], parts);
    }
    bad_input(
        &[
            "robot",
            "show",
            s(&fixture("turtlebot3-like.urdf")),
            "--lidar-link",
            "mast_link",
        ],
        &["link \"mast_link\"", "not a vertical push-broom mount"],
    );
}

/// Simulates `seconds` of the lab without noise with `robot` and maps it with the odometry
/// scale held (exact sensors): the cloud's RMS against the true hits, m.
fn noiseless_lab_cloud_rms(dir: &Path, robot: &Path, seconds: &str) -> f64 {
    let out = dir.join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "lab",
        "--duration",
        seconds,
        "--no-noise",
        "--robot",
        s(robot),
        "--out",
        s(&out),
    ]);
    let recording = out.join("recording.mcap");
    // Each chassis rests at its own small pitch on its wheels and caster: a
    // calibration's resting attitude (here the truth's), without which the height
    // drifts by that angle times the distance driven, for any robot.
    let calibration = dir.join("cal.toml");
    common::resting_attitude_calibration(&recording, &calibration);
    let (cloud, report) = (dir.join("cloud.ply"), dir.join("map.json"));
    // The estimator's trajectory as it is: what the description alone decides (the
    // refinement's plane fit adds its own millimetre on a noise-free drive).
    run_ok(&[
        "map",
        s(&recording),
        "--no-refine",
        "--fusion",
        "ekf-fixed-scale",
        "--calibration",
        s(&calibration),
        "--out",
        s(&cloud),
        "--report",
        s(&report),
    ]);
    common::json(&report)["cloud_error"]["rms_m"]
        .as_f64()
        .unwrap()
}

/// The URDF route end to end: the TurtleBot3-like robot simulated without noise on the
/// lab's first straight and corner maps as the reference robot does, within the
/// acceptance's 1.5× the reference's error or 2 mm, whichever is larger (measured:
/// 1.16 mm against 0.69 mm, each with its chassis' resting attitude). A wrong lever arm, radius or separation anywhere between
/// the URDF and the map would put the walls centimetres off.
#[test]
fn the_turtlebot_urdf_simulates_and_maps_as_the_reference_robot_without_noise() {
    let dir = tempfile::tempdir().unwrap();
    let (tb3, reference) = (dir.path().join("tb3"), dir.path().join("reference"));
    let urdf = fixture("turtlebot3-like.urdf");
    let rms = noiseless_lab_cloud_rms(&tb3, &urdf, "45");
    let described = RecordingReader::open(tb3.join("sim/recording.mcap"))
        .unwrap()
        .robot_description()
        .unwrap();
    assert!((described.drive.wheel_radius_m - 0.033).abs() < 1e-12);
    let reference_rms = noiseless_lab_cloud_rms(&reference, &fixture("reference.toml"), "45");
    println!(
        "lab 45 s without noise: cloud RMS {rms:.5} m (turtlebot3-like) vs {reference_rms:.5} m (reference)"
    );
    assert!(
        rms <= (1.5 * reference_rms).max(0.002),
        "cloud error RMS {rms} m vs the reference's {reference_rms} m"
    );
}
