//! `scantwin measure` end to end: a room cloud written with core's PlyWriter is measured
//! against its truth (the paper's Table 3 on stdout, MEASURE.json with the keys of docs/formats.md),
//! and bad input fails with one line naming the file and writes nothing.

// The generators and assertion helpers outside the #[test] functions unwrap too: a
// failure there is the test's failure.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;
use std::process::Output;

use common::{ROOM_M, scantwin, write_room};
use scantwin_core::cloud_io::PlyWriter;
use serde_json::{Value, json};

fn truth_json() -> Value {
    let [lx, ly, lz] = ROOM_M;
    json!({
        "scene": "synthetic",
        "seed": 0,
        "mount": { "alpha_rad": 0.0, "beta_rad": 0.0, "gamma_rad": 0.0 },
        "slip_fraction": 0.0,
        "duration_s": 0.0,
        "planes": [
            { "name": "floor", "normal": [0.0, 0.0, 1.0], "offset_m": 0.0 },
            { "name": "ceiling", "normal": [0.0, 0.0, -1.0], "offset_m": -lz },
            { "name": "wall_x_min", "normal": [1.0, 0.0, 0.0], "offset_m": 0.0 },
            { "name": "wall_x_max", "normal": [-1.0, 0.0, 0.0], "offset_m": -lx },
            { "name": "wall_y_min", "normal": [0.0, 1.0, 0.0], "offset_m": 0.0 },
            { "name": "wall_y_max", "normal": [0.0, -1.0, 0.0], "offset_m": -ly },
        ],
        "dimensions": [
            { "name": "L1", "planes": ["wall_x_min", "wall_x_max"], "distance_m": lx },
            { "name": "L2", "planes": ["wall_y_min", "wall_y_max"], "distance_m": ly },
            { "name": "L3", "planes": ["floor", "ceiling"], "distance_m": lz },
        ],
    })
}

struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Self {
        let fixture = Self {
            dir: tempfile::tempdir().unwrap(),
        };
        write_room(&fixture.path("room.ply"));
        fixture.write_truth(&truth_json());
        fixture
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn write_truth(&self, truth: &Value) {
        std::fs::write(self.path("truth.json"), truth.to_string()).unwrap();
    }

    fn measure(&self, cloud: &str, truth: bool) -> Output {
        let mut command = scantwin();
        command.arg("measure").arg(self.path(cloud));
        if truth {
            command.arg("--truth").arg(self.path("truth.json"));
        }
        command.arg("--report").arg(self.path("MEASURE.json"));
        command.output().unwrap()
    }

    fn report(&self) -> Value {
        serde_json::from_str(&std::fs::read_to_string(self.path("MEASURE.json")).unwrap()).unwrap()
    }

    fn assert_nothing_written(&self) {
        assert!(
            !self.path("MEASURE.json").exists(),
            "report written on error"
        );
        assert!(
            !self.path("MEASURE.json.partial").exists(),
            "partial report left"
        );
    }
}

/// Asserts a failed run with exit code 1 and one line on stderr containing `needles`.
fn assert_one_line_error(out: &Output, needles: &[&str]) {
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for needle in needles {
        assert!(err.contains(needle), "`{needle}` missing from: {err}");
    }
}

#[test]
fn measure_with_truth_prints_table_3_and_writes_the_report() {
    let fixture = Fixture::new();
    let out = fixture.measure("room.ply", true);
    assert!(out.status.success(), "{out:?}");
    let stdout = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "dimension",
        "experiment",
        "actual",
        "error",
        "L1",
        "L2",
        "L3",
        "mm",
    ] {
        assert!(
            stdout.contains(needle),
            "`{needle}` missing from:\n{stdout}"
        );
    }
    assert!(!fixture.path("MEASURE.json.partial").exists());

    let report = fixture.report();
    for key in [
        "cloud",
        "truth",
        "settings",
        "points",
        "planes",
        "dimensions",
    ] {
        assert!(report.get(key).is_some(), "no `{key}` in {report:#}");
    }
    let planes = report["planes"].as_array().unwrap();
    assert_eq!(planes.len(), 6, "{report:#}");
    for plane in planes {
        let normal: Vec<f64> = plane["normal"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_f64().unwrap())
            .collect();
        let norm = normal.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-9, "{plane}");
        assert!(plane["offset_m"].is_f64(), "{plane}");
        assert!(plane["inliers"].as_u64().unwrap() > 1000, "{plane}");
        assert!(["horizontal", "vertical"].contains(&plane["class"].as_str().unwrap()));
        assert!(plane["truth_name"].is_string(), "{plane}");
    }
    let dimensions = report["dimensions"].as_array().unwrap();
    let names: Vec<&str> = dimensions
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["L1", "L2", "L3"]);
    for (dimension, truth_m) in dimensions.iter().zip(ROOM_M) {
        assert_eq!(dimension["planes"].as_array().unwrap().len(), 2);
        let spread = &dimension["spread"];
        for key in [
            "min",
            "q1",
            "median",
            "q3",
            "max",
            "whisker_low",
            "whisker_high",
        ] {
            assert!(spread[key].is_f64(), "no spread.{key} in {dimension}");
        }
        assert_eq!(dimension["truth_m"].as_f64(), Some(truth_m));
        // ±3 mm uniform noise on 2 cm voxels: the median distance is within a mm.
        let error_m = dimension["error_m"].as_f64().unwrap();
        assert!(error_m.abs() < 1e-3, "{dimension}");
        let distance_m = dimension["distance_m"].as_f64().unwrap();
        assert!((distance_m - truth_m - error_m).abs() < 1e-12);
    }
    assert_eq!(dimensions[0]["planes"], json!(["wall_x_min", "wall_x_max"]));
    assert_eq!(
        report["settings"]["extraction"]["ransac"]["threshold_m"].as_f64(),
        Some(0.05)
    );
}

#[test]
fn measure_without_truth_names_the_dimensions_by_axis() {
    let fixture = Fixture::new();
    let out = fixture.measure("room.ply", false);
    assert!(out.status.success(), "{out:?}");
    let report = fixture.report();
    assert!(report["truth"].is_null());
    let dimensions = report["dimensions"].as_array().unwrap();
    let names: Vec<&str> = dimensions
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["L1", "L2", "L3"],
        "the long side first, the vertical pair last"
    );
    for (dimension, truth_m) in dimensions.iter().zip(ROOM_M) {
        assert!((dimension["distance_m"].as_f64().unwrap() - truth_m).abs() < 1e-3);
        assert!(dimension.get("truth_m").is_none() && dimension.get("error_m").is_none());
    }
    for plane in report["planes"].as_array().unwrap() {
        assert!(plane["truth_name"].is_null());
        assert!(plane["name"].as_str().unwrap().starts_with("plane_"));
    }
}

#[test]
fn a_missing_cloud_is_a_one_line_error_naming_the_file() {
    let fixture = Fixture::new();
    let out = fixture.measure("no_such.ply", true);
    assert_one_line_error(&out, &["no_such.ply"]);
    fixture.assert_nothing_written();
}

#[test]
fn a_file_that_is_not_ply_is_a_one_line_error_naming_the_file() {
    let fixture = Fixture::new();
    std::fs::write(fixture.path("garbage.ply"), b"hello\nworld\n").unwrap();
    let out = fixture.measure("garbage.ply", false);
    assert_one_line_error(&out, &["garbage.ply", "not a point cloud"]);
    fixture.assert_nothing_written();
}

#[test]
fn a_cloud_with_nan_or_no_points_is_a_one_line_error_naming_the_file() {
    let fixture = Fixture::new();
    let mut writer = PlyWriter::create(fixture.path("nan.ply")).unwrap();
    for i in 0..10 {
        let z = if i == 4 { f32::NAN } else { 0.0 };
        writer.push(i as f32, 0.0, z, 0.0, 0).unwrap();
    }
    writer.finish().unwrap();
    let out = fixture.measure("nan.ply", false);
    assert_one_line_error(&out, &["nan.ply", "non-finite", "point 4"]);
    fixture.assert_nothing_written();

    PlyWriter::create(fixture.path("empty.ply"))
        .unwrap()
        .finish()
        .unwrap();
    let out = fixture.measure("empty.ply", false);
    assert_one_line_error(&out, &["empty.ply", "no points"]);
    fixture.assert_nothing_written();
}

#[test]
fn a_cloud_without_enough_points_is_a_one_line_error() {
    let fixture = Fixture::new();
    let mut writer = PlyWriter::create(fixture.path("few.ply")).unwrap();
    for i in 0..50 {
        writer
            .push(i as f32 * 0.1, (i % 7) as f32, 0.0, 0.0, 0)
            .unwrap();
    }
    writer.finish().unwrap();
    let out = fixture.measure("few.ply", false);
    assert_one_line_error(&out, &["few.ply", "too few points"]);
    fixture.assert_nothing_written();
}

#[test]
fn a_bad_truth_file_names_the_file_and_the_key() {
    let fixture = Fixture::new();
    let mut truth = truth_json();
    truth["planes"][1]["normal"] = json!("up");
    fixture.write_truth(&truth);
    let out = fixture.measure("room.ply", true);
    assert_one_line_error(&out, &["truth.json", "planes[1].normal", "invalid type"]);
    fixture.assert_nothing_written();

    let mut truth = truth_json();
    truth.as_object_mut().unwrap().remove("dimensions");
    fixture.write_truth(&truth);
    let out = fixture.measure("room.ply", true);
    assert_one_line_error(&out, &["truth.json", "`dimensions`", "missing"]);

    let mut truth = truth_json();
    truth["dimensions"][2]["planes"][1] = json!("roof");
    fixture.write_truth(&truth);
    let out = fixture.measure("room.ply", true);
    assert_one_line_error(&out, &["truth.json", "dimensions[2].planes", "roof"]);

    std::fs::write(fixture.path("truth.json"), "{ not json").unwrap();
    let out = fixture.measure("room.ply", true);
    assert_one_line_error(&out, &["truth.json", "not valid JSON"]);

    std::fs::remove_file(fixture.path("truth.json")).unwrap();
    let out = fixture.measure("room.ply", true);
    assert_one_line_error(&out, &["truth.json", "cannot read"]);
    fixture.assert_nothing_written();
}

#[test]
fn a_report_in_a_missing_directory_fails_before_the_work() {
    let fixture = Fixture::new();
    let out = scantwin()
        .arg("measure")
        .arg(fixture.path("room.ply"))
        .arg("--report")
        .arg(fixture.path("no_dir/MEASURE.json"))
        .output()
        .unwrap();
    assert_one_line_error(&out, &["no_dir", "does not exist"]);
}
