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

/// A unit cube's OBJ: corners (0,0,0)–(1,1,1), twelve triangles.
const CUBE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";

fn write_rays(path: &std::path::Path, rays: &[[f32; 6]]) {
    let bytes: Vec<u8> = rays
        .iter()
        .flat_map(|r| r.iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn bench_rays_casts_the_given_rays_and_refuses_bad_files_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("cube.obj");
    std::fs::write(&mesh, CUBE_OBJ).unwrap();
    // From 2 m in front of the cube: towards it (hits), away from it and past it (miss),
    // and from inside it (hits a face).
    let rays = dir.path().join("rays.bin");
    write_rays(
        &rays,
        &[
            [-2.0, 0.5, 0.5, 1.0, 0.0, 0.0],
            [-2.0, 0.5, 0.5, -1.0, 0.0, 0.0],
            [-2.0, 0.5, 0.5, 0.0, 0.0, 1.0],
            [0.5, 0.5, 0.5, 0.0, 1.0, 0.0],
        ],
    );
    let bench = |extra: &[&std::ffi::OsStr]| {
        scantwin()
            .args(["bench", "rays", "--mesh"])
            .arg(&mesh)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = bench(&["--rays".as_ref(), rays.as_os_str()]);
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("12 triangles; 4 rays"), "{text}");
    assert!(text.contains("hit fraction 0.5000"), "{text}");
    assert!(text.contains(" M rays/s"), "{text}");

    // The simulator's fans, written for another caster: six float32 a ray.
    let fans = dir.path().join("fans.bin");
    let out = bench(&[
        "--fan".as_ref(),
        "--count".as_ref(),
        "1428".as_ref(),
        "--write-rays".as_ref(),
        fans.as_os_str(),
    ]);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(std::fs::metadata(&fans).unwrap().len(), 1428 * 24);

    let short = dir.path().join("short.bin");
    std::fs::write(&short, [0u8; 30]).unwrap();
    let long = dir.path().join("long.bin");
    write_rays(&long, &[[0.0, 0.0, 0.0, 2.0, 0.0, 0.0]]);
    let nan = dir.path().join("nan.bin");
    write_rays(&nan, &[[f32::NAN, 0.0, 0.0, 1.0, 0.0, 0.0]]);
    let before: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    for (file, says) in [
        (&short, "not a whole number of rays"),
        (&long, "ray 0: the direction's length is 2"),
        (&nan, "ray 0: a value is not finite"),
    ] {
        let out = bench(&["--rays".as_ref(), file.as_os_str()]);
        assert_eq!(out.status.code(), Some(2), "{out:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(says), "{err}");
    }
    let out = scantwin()
        .args(["bench", "rays", "--mesh"])
        .arg(dir.path().join("missing.stl"))
        .arg("--fan")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        before.len(),
        "files written"
    );
}
