//! A point cloud written by scantwin-core's PLY writer and read by plyfile (PyPI, pinned in
//! `scripts/interop/requirements.txt`, installed by `scripts/setup-python.sh`): the header
//! it sees is the documented layout and every point comes back exactly.
//!
//! The interpreter is `$SCANTWIN_PYTHON`, else `<repo>/.venv/bin/python`. Without it the
//! test fails (it never passes silently): run `scripts/setup-python.sh`.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use scantwin_core::cloud_io::{PlyWriter, read_ply};
use serde_json::{Value, json};

fn repo_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> PathBuf {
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
fn run_reader(script: &str, file: &Path) -> Value {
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
fn float(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().expect("a float"),
        Value::String(s) if s == "NaN" => f64::NAN,
        Value::String(s) if s == "Infinity" => f64::INFINITY,
        Value::String(s) if s == "-Infinity" => f64::NEG_INFINITY,
        other => panic!("not a float: {other}"),
    }
}

fn same(got: f64, want: f64) -> bool {
    (got.is_nan() && want.is_nan()) || got.to_bits() == want.to_bits()
}

#[test]
fn plyfile_reads_back_the_same_points() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cloud.ply");
    let points: Vec<([f32; 3], f64, u32)> = (0..2000u32)
        .map(|i| {
            let f = i as f32;
            let xyz = match i {
                7 => [f32::NAN, 0.0, 1.0],
                8 => [f32::INFINITY, -0.0, f32::MIN_POSITIVE],
                _ => [f * 0.005 - 3.0, (f * 0.37).sin() * 2.5, 2.35 - f * 1e-4],
            };
            let time_s = 1_700_000_123.456_789 + f64::from(i) * 2e-4;
            (xyz, time_s, i / 720)
        })
        .collect();
    let mut writer = PlyWriter::create(&path).unwrap();
    for &([x, y, z], time, scan) in &points {
        writer.push(x, y, z, time, scan).unwrap();
    }
    assert_eq!(writer.finish().unwrap(), points.len() as u64);
    // Our own reader agrees too.
    assert_eq!(read_ply(&path).unwrap().points.len(), points.len());

    let decoded = run_reader("read_ply.py", &path);
    assert_eq!(decoded["format"], "binary_little_endian");
    assert_eq!(
        decoded["elements"],
        json!([{
            "name": "vertex",
            "count": points.len(),
            "properties": [
                ["x", "float32"], ["y", "float32"], ["z", "float32"],
                ["time", "float64"], ["scan", "uint32"],
            ],
        }])
    );
    let rows = decoded["vertex"].as_array().unwrap();
    assert_eq!(rows.len(), points.len());
    for (i, (row, &(xyz, time_s, scan))) in rows.iter().zip(&points).enumerate() {
        let row = row.as_array().unwrap();
        for axis in 0..3 {
            let got = float(&row[axis]);
            let want = f64::from(xyz[axis]);
            assert!(same(got, want), "point {i} axis {axis}: {got} != {want}");
        }
        assert!(
            same(float(&row[3]), time_s),
            "point {i} time: {} != {time_s}",
            row[3]
        );
        assert_eq!(row[4].as_u64(), Some(u64::from(scan)), "point {i} scan");
    }
}
