//! `scantwin map --out CLOUD.las|.laz` read by laspy (PyPI, with its lazrs LAZ backend,
//! pinned in `scripts/interop/requirements.txt`, installed by `scripts/setup-python.sh`):
//! from one short simulated recording, the LAS and the LAZ hold the same points as the
//! PLY `map` writes (same count and order, coordinates within 0.1 mm, times within 1 µs),
//! the header's count and bounds are right; and an unknown extension is a usage error
//! that writes nothing.
//!
//! The interpreter is `$SCANTWIN_PYTHON`, else `<repo>/.venv/bin/python`. Without it the
//! test fails (it never passes silently): run `scripts/setup-python.sh`.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{float, run_ok, run_reader, s, scantwin};

use scantwin_core::cloud_io::read_ply;

#[test]
fn laspy_reads_the_same_points_as_the_ply_from_one_recording() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "example",
        "--duration",
        "3",
        "--out",
        s(&sim),
    ]);
    let recording = sim.join("recording.mcap");
    let ply = dir.path().join("cloud.ply");
    run_ok(&["map", s(&recording), "--out", s(&ply)]);
    let reference = read_ply(&ply).unwrap().points;
    assert!(reference.len() > 1000, "{} points", reference.len());

    for name in ["cloud.las", "cloud.LAZ"] {
        let path = dir.path().join(name);
        run_ok(&["map", s(&recording), "--out", s(&path)]);
        let decoded = run_reader("read_las.py", &path);
        assert_eq!(decoded["version"], "1.2", "{name}");
        assert_eq!(decoded["point_format"], 1, "{name}");
        assert_eq!(decoded["compressed"], name.ends_with(".LAZ"), "{name}");
        assert_eq!(decoded["point_count"], reference.len(), "{name}");
        for axis in 0..3 {
            assert_eq!(float(&decoded["scales"][axis]), 1e-4, "{name} scale {axis}");
        }
        let rows = decoded["points"].as_array().unwrap();
        assert_eq!(rows.len(), reference.len(), "{name}");
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for (i, (row, want)) in rows.iter().zip(&reference).enumerate() {
            for axis in 0..3 {
                let got = float(&row[axis]);
                let want = f64::from(want.position_m[axis]);
                assert!(
                    (got - want).abs() <= 1e-4,
                    "{name} point {i} axis {axis}: {got} vs the PLY's {want}"
                );
                min[axis] = min[axis].min(got);
                max[axis] = max[axis].max(got);
            }
            let time_s = float(&row[3]);
            assert!(
                (time_s - want.time_s).abs() <= 1e-6,
                "{name} point {i}: GPS time {time_s} vs the PLY's {}",
                want.time_s
            );
            assert_eq!(
                row[4].as_u64(),
                Some(u64::from(want.scan % 65_536)),
                "{name} point {i}: point source id = scan"
            );
        }
        for axis in 0..3 {
            // Bounds hold every point, rounded outwards to the 0.1 mm scale at most.
            let (lo, hi) = (float(&decoded["mins"][axis]), float(&decoded["maxs"][axis]));
            let step = 1e-4 + 1e-9;
            assert!(
                lo <= min[axis] + 1e-9 && min[axis] - lo <= step,
                "{name} min {axis}: {lo} vs {}",
                min[axis]
            );
            assert!(
                hi >= max[axis] - 1e-9 && hi - max[axis] <= step,
                "{name} max {axis}: {hi} vs {}",
                max[axis]
            );
        }
    }
}

#[test]
fn voxel_output_goes_through_the_same_writer() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "example",
        "--duration",
        "2",
        "--out",
        s(&sim),
    ]);
    let recording = sim.join("recording.mcap");
    let ply = dir.path().join("voxel.ply");
    let las = dir.path().join("voxel.las");
    for out in [&ply, &las] {
        run_ok(&["map", s(&recording), "--voxel", "0.05", "--out", s(out)]);
    }
    let reference = read_ply(&ply).unwrap().points;
    let decoded = run_reader("read_las.py", &las);
    assert_eq!(decoded["point_count"], reference.len());
    let rows = decoded["points"].as_array().unwrap();
    assert_eq!(rows.len(), reference.len());
    for (i, (row, want)) in rows.iter().zip(&reference).enumerate() {
        for axis in 0..3 {
            let (got, want) = (float(&row[axis]), f64::from(want.position_m[axis]));
            assert!(
                (got - want).abs() <= 1e-4,
                "voxel point {i} axis {axis}: {got} vs {want}"
            );
        }
        assert!(
            (float(&row[3]) - want.time_s).abs() <= 1e-6,
            "voxel point {i} time"
        );
    }
}

#[test]
fn an_unknown_cloud_extension_is_a_usage_error_that_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["cloud.xyz", "cloud"] {
        let out = dir.path().join(name);
        let report = dir.path().join("map.json");
        // The recording need not exist: the extension is checked first.
        let result = scantwin()
            .args([
                "map",
                s(&dir.path().join("missing.mcap")),
                "--out",
                s(&out),
                "--report",
                s(&report),
            ])
            .output()
            .unwrap();
        assert_eq!(result.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8(result.stderr).unwrap();
        assert_eq!(stderr.lines().count(), 1, "{name}: one line: {stderr}");
        assert!(stderr.contains(".ply, .las or .laz"), "{name}: {stderr}");
        assert!(stderr.contains(name), "{name}: names the file: {stderr}");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "{name}: wrote {left:?}");
    }
}

/// `measure` reads the LAS `map` wrote: the same room dimensions as from the PLY of the
/// same recording. Not bit for bit: the 0.1 mm quantisation moves points across the
/// measurement's voxel and RANSAC boundaries, which moves a plane by a fraction of a
/// millimetre (measured: 0.28 mm on L1), against a spread of the distances of ≈ 20 mm
/// IQR; 1 mm tells a cloud read right from one read wrong (a swapped axis or a lost
/// offset moves a dimension by metres).
#[test]
fn measure_reads_the_las_map_wrote_like_its_ply() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&["simulate", "--scene", "calibration", "--out", s(&sim)]);
    let recording = sim.join("recording.mcap");
    let truth = sim.join("truth.json");
    let mut distances = Vec::new();
    for ext in ["ply", "las"] {
        let cloud = dir.path().join(format!("cloud.{ext}"));
        run_ok(&["map", s(&recording), "--out", s(&cloud)]);
        let report = dir.path().join(format!("measure-{ext}.json"));
        run_ok(&[
            "measure",
            s(&cloud),
            "--truth",
            s(&truth),
            "--report",
            s(&report),
        ]);
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let dims: Vec<(String, f64)> = json["dimensions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| {
                (
                    d["name"].as_str().unwrap().to_owned(),
                    d["distance_m"].as_f64().unwrap(),
                )
            })
            .collect();
        assert!(!dims.is_empty(), "{json:#}");
        distances.push(dims);
    }
    assert_eq!(distances[0].len(), distances[1].len());
    for ((name_ply, ply), (name_las, las)) in distances[0].iter().zip(&distances[1]) {
        assert_eq!(name_ply, name_las);
        assert!((ply - las).abs() < 1e-3, "{name_ply}: {ply} vs {las}");
    }
}
