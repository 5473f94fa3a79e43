//! A point cloud written by scantwin-core's PLY writer and read by plyfile (PyPI, pinned in
//! `scripts/interop/requirements.txt`, installed by `scripts/setup-python.sh`): the header
//! it sees is the documented layout and every point comes back exactly.
//!
//! The interpreter is `$SCANTWIN_PYTHON`, else `<repo>/.venv/bin/python`. Without it the
//! test fails (it never passes silently): run `scripts/setup-python.sh`.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{float, run_reader};

use scantwin_core::cloud_io::{PlyWriter, read_ply};
use serde_json::json;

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
