//! Helpers shared by the end-to-end tests: run the binary, read its JSON reports.

// Helpers panic on purpose, like the tests that call them; not every test uses all.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use scantwin_core::cloud_io::PlyWriter;
use serde_json::Value;

/// The built `scantwin` binary.
pub fn scantwin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scantwin"))
}

/// Runs `scantwin ARGS`, panicking with its stderr if it fails.
pub fn run_ok(args: &[&str]) -> Output {
    let out = scantwin().args(args).output().expect("scantwin runs");
    assert!(
        out.status.success(),
        "scantwin {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs `scantwin ARGS` expecting failure; returns its stderr. Every temporary directory
/// an argument names (the path's own, or its parent's) is walked after the failure: no
/// `.partial` file may be left in it.
pub fn run_err(args: &[&str]) -> String {
    let out = scantwin().args(args).output().expect("scantwin runs");
    assert!(!out.status.success(), "scantwin {args:?} should fail");
    for arg in args {
        assert_no_partial_files_near(Path::new(arg));
    }
    String::from_utf8(out.stderr).expect("utf-8 stderr")
}

/// Panics naming any `*.partial` file under `path` (a directory) or beside it (a file),
/// when that directory lies in the system's temporary directory (the tests' own).
pub fn assert_no_partial_files_near(path: &Path) {
    let dir = if path.is_dir() {
        path
    } else {
        match path.parent() {
            Some(parent) if parent.is_dir() => parent,
            _ => return,
        }
    };
    let temp = std::env::temp_dir();
    let Ok(dir) = dir.canonicalize() else { return };
    let temp = temp.canonicalize().unwrap_or(temp);
    if dir == temp || !dir.starts_with(&temp) {
        return;
    }
    let left = partial_files(&dir);
    assert!(left.is_empty(), "staging files left behind: {left:?}");
}

/// Every `*.partial` file under `dir`, recursively.
pub fn partial_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut pending = vec![dir.to_owned()];
    while let Some(dir) = pending.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                pending.push(path);
            } else if path.to_string_lossy().ends_with(".partial") {
                found.push(path);
            }
        }
    }
    found
}

/// The names and sizes of every file under `dir` (recursively, sorted): what a failed
/// command must leave as it found it.
pub fn listing(dir: &Path) -> Vec<(PathBuf, u64)> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_owned()];
    while let Some(at) = pending.pop() {
        for entry in std::fs::read_dir(&at)
            .expect("readable directory")
            .flatten()
        {
            let path = entry.path();
            let meta = entry.metadata().expect("metadata");
            if meta.is_dir() {
                pending.push(path.clone());
            }
            let relative = path.strip_prefix(dir).expect("under dir").to_owned();
            files.push((relative, if meta.is_dir() { 0 } else { meta.len() }));
        }
    }
    files.sort();
    files
}

/// Reads a JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("report exists"))
        .expect("valid JSON")
}

/// `path` as a `&str`.
pub fn s(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

// The Python interop readers (`scripts/interop/`, installed by `scripts/setup-python.sh`).
// The interpreter is `$SCANTWIN_PYTHON`, else `<repo>/.venv/bin/python`; without it
// an interop test fails, never passes silently.

pub fn repo_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

pub fn python() -> PathBuf {
    let python = std::env::var_os("SCANTWIN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"));
    assert!(
        python.exists(),
        "no Python interpreter at {}: run scripts/setup-python.sh (or set SCANTWIN_PYTHON) \
         to install the pinned interop readers",
        python.display()
    );
    python
}

/// Runs `scripts/interop/<script> <file>` and parses the JSON it prints.
pub fn run_reader(script: &str, file: &Path) -> Value {
    let python = python();
    let out = Command::new(&python)
        .arg(repo_root().join("scripts/interop").join(script))
        .arg(file)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    assert!(
        out.status.success(),
        "{script} failed ({}); if a module is missing, run scripts/setup-python.sh:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the reader prints one JSON object")
}

/// A float printed by the reader ("NaN", "Infinity", "-Infinity" for non-finite ones).
pub fn float(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().expect("a float"),
        Value::String(s) if s == "NaN" => f64::NAN,
        Value::String(s) if s == "Infinity" => f64::INFINITY,
        Value::String(s) if s == "-Infinity" => f64::NEG_INFINITY,
        other => panic!("not a float: {other}"),
    }
}

/// The synthetic room of the measure tests: 4 × 3 × 2.5 m, x from 0, y from 0, z from 0.
pub const ROOM_M: [f64; 3] = [4.0, 3.0, 2.5];

/// A tiny deterministic generator for the noise (the root package has no rand).
pub struct XorShift(u64);

impl XorShift {
    /// Uniform in [−1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The six faces of the room on a 4 cm grid (2 cm in from every edge), ±3 mm uniform
/// noise along each face's normal.
pub fn write_room(path: &Path) {
    let mut writer = PlyWriter::create(path).unwrap();
    let mut rng = XorShift(0x5EED);
    let step = 0.04;
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0.0, ROOM_M[axis]] {
            let (nu, nv) = ((ROOM_M[u] / step) as usize, (ROOM_M[v] / step) as usize);
            for i in 0..nu {
                for j in 0..nv {
                    let mut p = [0.0; 3];
                    p[axis] = side + 0.003 * rng.next();
                    p[u] = (i as f64 + 0.5) * step;
                    p[v] = (j as f64 + 0.5) * step;
                    writer
                        .push(p[0] as f32, p[1] as f32, p[2] as f32, 0.0, 0)
                        .unwrap();
                }
            }
        }
    }
    writer.finish().unwrap();
}

/// Writes at `path` a calibration with the nominal mount and the resting roll and pitch
/// of the chassis in `recording`'s truth: what `calibrate` measures, for maps that
/// should not drift in height by that small angle times the distance driven.
pub fn resting_attitude_calibration(recording: &Path, path: &Path) {
    use scantwin_core::recording::RecordingReader;
    use scantwin_core::sensor::Message;
    let truth: Vec<_> = RecordingReader::open(recording)
        .unwrap()
        .filter_map(|m| match m.unwrap() {
            Message::TruthPose(pose) => Some(pose),
            _ => None,
        })
        .collect();
    let (roll, pitch) = scantwin_core::truth::resting_attitude(&truth).unwrap();
    std::fs::write(
        path,
        format!(
            "alpha_rad = 0.0\nbeta_rad = 0.0\ngamma_rad = 0.0\nresting_roll_pitch_rad = [{roll:e}, {pitch:e}]\n"
        ),
    )
    .unwrap();
}

/// The largest difference, degrees, between a recorded scan's sample angles and the
/// angles `simulated`'s samples decode to from the emulator's packets (compared modulo
/// a turn), over the samples with a return: how far the host moved any sample off the
/// angle the wire gives it.
pub fn worst_wire_angle_error_deg(
    simulated: &scantwin_core::sensor::LidarScan,
    recorded: &scantwin_core::sensor::LidarScan,
    encode: &scantwin_hw::x4::EncodeConfig,
) -> f64 {
    use std::f64::consts::{PI, TAU};
    let packets = scantwin_hw::x4::encode_scan(simulated, encode).unwrap();
    scantwin_hw::x4::wire_scan_angles_rad(&packets, encode)
        .iter()
        .enumerate()
        .filter(|&(i, _)| simulated.is_valid(i))
        .map(|(i, want)| {
            ((recorded.beam_angle_rad(i) - want + PI).rem_euclid(TAU) - PI)
                .abs()
                .to_degrees()
        })
        .fold(0.0, f64::max)
}
