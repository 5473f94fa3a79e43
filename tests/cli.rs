//! The command-line contract: subcommands exist, unimplemented ones say so with exit
//! code 2 and write nothing, bad arguments fail with one line (`sweep`'s own are in
//! `tests/sweep.rs`).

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
fn unimplemented_subcommands_exit_2_and_write_nothing() {
    // `live` is the last one (`sweep` is done: tests/sweep.rs).
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("live.ply");
    let args = [
        "live",
        "--lidar",
        "/dev/null",
        "--out",
        cloud.to_str().unwrap(),
    ];
    let out = scantwin().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("not implemented yet"), "{err}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "files written"
    );
}
