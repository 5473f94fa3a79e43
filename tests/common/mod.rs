//! Helpers shared by the end-to-end tests: run the binary, read its JSON reports.

// Helpers panic on purpose, like the tests that call them; not every test uses all.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

/// Runs `scantwin ARGS` expecting failure; returns its stderr.
pub fn run_err(args: &[&str]) -> String {
    let out = scantwin().args(args).output().expect("scantwin runs");
    assert!(!out.status.success(), "scantwin {args:?} should fail");
    String::from_utf8(out.stderr).expect("utf-8 stderr")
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
