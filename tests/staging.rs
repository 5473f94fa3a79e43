//! Nothing left behind: every command that writes files, failed halfway — bad input, a
//! full disk (a file size limit, `ulimit -f`, with SIGXFSZ ignored so a write fails with
//! EFBIG as on a full disk), SIGINT or SIGTERM — leaves its output directory as it
//! found it, and no `.partial` file anywhere in the test's directories.

// A test crate: its helpers panic on purpose, like the tests that call them; it waits
// for a child process on the wall clock.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{listing, partial_files, run_err, run_ok, s};

/// A lab drive of `seconds`, simulated once per test that needs it.
fn lab(dir: &Path, seconds: &str) -> PathBuf {
    let out = dir.join(format!("sim-{seconds}"));
    run_ok(&[
        "simulate",
        "--scene",
        "lab",
        "--out",
        s(&out),
        "--duration",
        seconds,
    ]);
    out.join("recording.mcap")
}

/// Runs `scantwin ARGS` with a file size limit of `blocks` × 1 KiB (`ulimit -f` in a
/// shell that ignores SIGXFSZ, which the command inherits).
fn with_size_limit(blocks: u64, args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_scantwin"))
        .args(args)
        .output()
        .unwrap()
}

/// Starts `scantwin ARGS`, sends `signal` once `started` holds (or after `max`), and
/// returns its exit status code (128 + the signal when the signal stopped it).
fn interrupted(args: &[&str], signal: &str, started: impl Fn() -> bool) -> Option<i32> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_scantwin"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let begin = Instant::now();
    while !started() && begin.elapsed() < Duration::from_secs(60) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    child.wait().unwrap().code()
}

/// The one-line error of a failed run, and that it failed.
fn assert_failed_in_one_line(out: &Output, needle: &str) {
    assert!(!out.status.success(), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(needle), "`{needle}` missing from: {err}");
}

fn any_partial(dir: &Path) -> bool {
    !partial_files(dir).is_empty()
}

#[test]
fn map_leaves_nothing_on_a_cut_recording_a_full_disk_or_a_signal() {
    let dir = tempfile::tempdir().unwrap();
    let recording = lab(dir.path(), "3");
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("older.ply"), "an older cloud").unwrap();
    let before = listing(&out);

    // A recording cut inside its first chunk: nothing to map.
    let bytes = std::fs::read(&recording).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len().min(6000)]).unwrap();
    for cloud in ["older.ply", "new.ply", "new.las", "new.laz"] {
        run_err(&["map", s(&cut), "--out", s(&out.join(cloud))]);
        assert_eq!(listing(&out), before, "{cloud}");
    }

    // A full disk after 16 KiB of the cloud, for every format, with a report to come.
    for cloud in ["new.ply", "new.las", "new.laz"] {
        let cloud = out.join(cloud);
        let report = out.join("map.json");
        let result = with_size_limit(
            16,
            &[
                "map",
                s(&recording),
                "--out",
                s(&cloud),
                "--report",
                s(&report),
            ],
        );
        assert_failed_in_one_line(&result, "File too large");
        assert_eq!(listing(&out), before, "{}", cloud.display());
    }

    // SIGTERM and SIGINT while the cloud is being written (a longer drive: 300 k points,
    // written in the map's second pass, after the refinement).
    let recording = lab(dir.path(), "60");
    for signal in ["TERM", "INT"] {
        let cloud = out.join("new.ply");
        let staging = out.join("new.ply.partial");
        let code = interrupted(&["map", s(&recording), "--out", s(&cloud)], signal, || {
            staging.exists()
        });
        let number = if signal == "TERM" { 15 } else { 2 };
        assert_eq!(code, Some(128 + number), "SIG{signal}");
        assert_eq!(listing(&out), before, "SIG{signal}");
    }
    assert!(!any_partial(dir.path()));
}

#[test]
fn simulate_leaves_nothing_on_a_full_disk_or_a_signal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    std::fs::create_dir(&out).unwrap();
    let before = listing(&out);
    let result = with_size_limit(
        64,
        &[
            "simulate",
            "--scene",
            "lab",
            "--out",
            s(&out),
            "--duration",
            "5",
        ],
    );
    assert_failed_in_one_line(&result, "File too large");
    assert_eq!(listing(&out), before);

    let staging = out.join("recording.mcap.partial");
    let code = interrupted(
        &["simulate", "--scene", "lab", "--out", s(&out)],
        "TERM",
        || staging.exists(),
    );
    assert_eq!(code, Some(143));
    assert_eq!(listing(&out), before);
}

#[test]
fn calibrate_and_measure_leave_nothing_on_bad_input_or_a_full_disk() {
    let dir = tempfile::tempdir().unwrap();
    let recording = lab(dir.path(), "3");
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let before = listing(&out);
    let cal = out.join("cal.toml");
    let cal_json = out.join("cal.json");

    // Not a recording; a recording cut short.
    let bogus = dir.path().join("bogus.mcap");
    std::fs::write(&bogus, "not a recording").unwrap();
    run_err(&[
        "calibrate",
        s(&bogus),
        "--out",
        s(&cal),
        "--report",
        s(&cal_json),
    ]);
    assert_eq!(listing(&out), before);
    // No room to write the calibration.
    let result = with_size_limit(
        0,
        &[
            "calibrate",
            s(&recording),
            "--out",
            s(&cal),
            "--report",
            s(&cal_json),
        ],
    );
    assert!(!result.status.success());
    assert_eq!(listing(&out), before);

    // measure: no room for the report; a cloud that is not one.
    let cloud = dir.path().join("lab.ply");
    run_ok(&["map", s(&recording), "--out", s(&cloud)]);
    let report = out.join("measure.json");
    let result = with_size_limit(0, &["measure", s(&cloud), "--report", s(&report)]);
    assert!(!result.status.success(), "{result:?}");
    assert_eq!(listing(&out), before);
    run_err(&["measure", s(&bogus), "--report", s(&report)]);
    assert_eq!(listing(&out), before);
    assert!(!any_partial(dir.path()));
}

#[test]
fn sweep_and_demo_leave_nothing_on_a_signal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    std::fs::create_dir(&out).unwrap();
    let before = listing(&out);
    let csv = out.join("sweep.csv");
    // Stopped once its runs' temporary directory exists.
    let watch = out.clone();
    let code = interrupted(
        &[
            "sweep",
            "--scene",
            "lab",
            "--param",
            "slip=0,0.01",
            "--duration",
            "3",
            "--out",
            s(&csv),
        ],
        "TERM",
        move || std::fs::read_dir(&watch).is_ok_and(|mut d| d.next().is_some()),
    );
    assert_eq!(code, Some(143));
    assert_eq!(
        listing(&out),
        before,
        "the sweep's temporary directory is removed"
    );

    // demo: stopped while it simulates; whatever it had finished may stay, nothing
    // half-written does.
    let demo = dir.path().join("demo");
    let staging = demo.join("calibration/recording.mcap.partial");
    let code = interrupted(&["demo", "--out", s(&demo)], "INT", || staging.exists());
    assert_eq!(code, Some(130));
    assert!(!any_partial(dir.path()), "{:?}", partial_files(dir.path()));
}
