//! The command-line contract: subcommands exist, bad arguments fail with one line and
//! write nothing (`sweep`'s own are in `tests/sweep.rs`, `record`'s in
//! `tests/hw_pty.rs`).

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

fn scantwin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scantwin"))
}

#[test]
fn every_subcommand_of_the_contract_has_help() {
    for sub in [
        "demo",
        "simulate",
        "calibrate",
        "map",
        "measure",
        "record",
        "emulate",
        "live",
        "sweep",
        "robot",
        "scenes",
        "bench",
    ] {
        let out = scantwin().args([sub, "--help"]).output().unwrap();
        assert!(out.status.success(), "{sub} --help failed: {out:?}");
    }
}

#[test]
fn scenes_lists_the_builtins() {
    let out = scantwin().arg("scenes").output().unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    for name in scantwin_scenes::builtin_names() {
        assert!(
            text.lines().any(|l| l.starts_with(name)),
            "{name} missing from:\n{text}"
        );
    }
}

#[test]
fn unknown_scene_is_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = scantwin()
        .args(["simulate", "--scene", "no_such_scene", "--out"])
        .arg(dir.path().join("sim"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("no_such_scene"), "{err}");
    assert!(!dir.path().join("sim").exists(), "output written on error");
}

#[test]
fn live_refuses_bad_ports_in_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("live.ply");
    let rec = dir.path().join("live.mcap");
    let rrd = dir.path().join("live.rrd");
    let (cloud, rec, rrd) = (
        cloud.to_str().unwrap(),
        rec.to_str().unwrap(),
        rrd.to_str().unwrap(),
    );
    // (arguments, exit code, what the line names)
    let cases: [(&[&str], i32, &str); 4] = [
        (&["--recording", rec, "--out", cloud], 2, "--lidar"),
        (
            &[
                "--lidar",
                "/dev/no_such_lidar",
                "--recording",
                rec,
                "--out",
                cloud,
                "--rrd",
                rrd,
            ],
            1,
            "--lidar /dev/no_such_lidar",
        ),
        (
            &[
                "--lidar",
                "/dev/null",
                "--imu",
                "/dev/no_such_imu",
                "--recording",
                rec,
                "--out",
                cloud,
            ],
            1,
            "--imu /dev/no_such_imu",
        ),
        (
            &[
                "--lidar",
                "/dev/null",
                "--recording",
                rec,
                "--out",
                "live.xyz",
            ],
            2,
            "--out",
        ),
    ];
    for (args, code, names) in cases {
        let out = scantwin().arg("live").args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(code), "{args:?}: {out:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(names), "{args:?}: {err}");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{args:?}: files written"
        );
    }
}
