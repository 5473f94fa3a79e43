//! `scantwin simulate` end to end: the files it writes, its argument handling, and a
//! simulated recording read by the Python interop reader (mcap + mcap-ros2-support).

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{float, json, run_err, run_ok, run_reader, s};
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::{Message, Topic};

#[test]
fn a_simulated_recording_reads_the_same_in_python() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "example",
        "--out",
        s(&out),
        "--duration",
        "2",
        "--seed",
        "7",
        "--mount-error=-0.0058,0.0126,0.0355",
        "--slip",
        "0.05",
    ]);
    let truth = json(&out.join("truth.json"));
    assert_eq!(truth["seed"], 7);
    assert_eq!(truth["scene"], "example");
    assert_eq!(truth["mount"]["alpha_rad"].as_f64(), Some(-0.0058));
    assert_eq!(truth["slip_fraction"].as_f64(), Some(0.05));
    assert!(
        truth["dimensions"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d["name"] == "L1")
    );

    let recording = out.join("recording.mcap");
    let ours: Vec<Message> = RecordingReader::open(&recording)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let python = run_reader("read_mcap.py", &recording);
    let theirs = python["messages"].as_array().unwrap();
    assert_eq!(theirs.len(), ours.len());
    // A lidar on a grid writes no `/scan/points` (its `/scan` holds every beam).
    for topic in Topic::ALL.into_iter().filter(|&t| t != Topic::ScanPoints) {
        let count = |name: &str| theirs.iter().filter(|m| m["topic"] == name).count();
        let ours_count = ours.iter().filter(|m| m.topic() == topic).count();
        assert_eq!(count(topic.name()), ours_count, "{}", topic.name());
        assert!(ours_count > 0, "no {} messages", topic.name());
    }
    let scan = ours
        .iter()
        .find_map(|m| {
            if let Message::Scan(scan) = m {
                Some(scan)
            } else {
                None
            }
        })
        .unwrap();
    let their_scan = theirs.iter().find(|m| m["topic"] == "/scan").unwrap();
    let ranges = their_scan["msg"]["ranges"].as_array().unwrap();
    assert_eq!(ranges.len(), scan.ranges_m.len());
    for (got, want) in ranges.iter().zip(&scan.ranges_m) {
        let got = float(got) as f32;
        assert!(
            got == *want || (got.is_nan() && want.is_nan()),
            "{got} vs {want}"
        );
    }
    assert_eq!(
        float(&their_scan["msg"]["time_increment"]) as f32,
        scan.time_increment_s
    );
    let robot = &python["metadata"]["scantwin.robot"]["json"];
    assert_eq!(
        robot["lidar_mount"]["angles"]["alpha_rad"].as_f64(),
        Some(0.0),
        "nominal mount"
    );
    let their_truth = &python["metadata"]["scantwin.truth"]["json"];
    assert_eq!(their_truth["mount"]["gamma_rad"].as_f64(), Some(0.0355));
}

#[test]
fn bad_simulate_arguments_fail_in_one_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    for args in [
        vec![
            "simulate",
            "--scene",
            "example",
            "--out",
            s(&out),
            "--slip",
            "1.5",
        ],
        vec![
            "simulate",
            "--scene",
            "example",
            "--out",
            s(&out),
            "--duration=-3",
        ],
        vec![
            "simulate",
            "--scene",
            "example",
            "--out",
            s(&out),
            "--mount-error=0.1,0.2",
        ],
    ] {
        let err = run_err(&args);
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(!out.join("recording.mcap").exists(), "{args:?}");
    }
    let bad_scene = dir.path().join("bad.toml");
    std::fs::write(&bad_scene, "name = \"bad\"\n[room]\nmin_m = [0, 0, 0]\n").unwrap();
    let err = run_err(&["simulate", "--scene", s(&bad_scene), "--out", s(&out)]);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("bad.toml"), "{err}");
    assert!(!out.join("recording.mcap").exists());
}

#[test]
fn the_same_seed_gives_a_byte_identical_recording() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let out = dir.path().join(name);
        run_ok(&[
            "simulate",
            "--scene",
            "example",
            "--out",
            s(&out),
            "--duration",
            "3",
            "--seed",
            "11",
        ]);
        std::fs::read(out.join("recording.mcap")).unwrap()
    };
    assert!(run("a") == run("b"), "recordings differ");
}
