//! Other people's files: clouds written by Open3D, plyfile and laspy measure as scantwin's
//! own PLY of the same points; ROS 2 bags written by `rosbags` (MCAP and SQLite) from a
//! simulated drive of a robot described by a URDF map to the simulator's own cloud,
//! score in `sweep --recordings` as the recording does, and calibrate to its angles;
//! and malformed clouds and bags fail in one line, leaving nothing behind.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{json, listing, python, repo_root, run_err, run_ok, s, write_room};
use scantwin_core::cloud_io::{PlyWriter, read_ply};
use scantwin_core::recording::{RecordingReader, RecordingWriter};
use scantwin_core::refine::PlaneFitConfig;
use scantwin_core::sensor::Message;

/// Runs `scripts/interop/<script> ARGS` with the venv's Python; its JSON stdout.
fn run_script(script: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new(python())
        .arg(repo_root().join("scripts/interop").join(script))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{script} failed; run scripts/setup-python.sh:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `measure`'s dimensions of `cloud`: (name, distance m).
fn dimensions(cloud: &Path) -> Vec<(String, f64)> {
    let report = cloud.with_extension("measure.json");
    run_ok(&["measure", s(cloud), "--report", s(&report)]);
    json(&report)["dimensions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            (
                d["name"].as_str().unwrap().to_owned(),
                d["distance_m"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn clouds_from_open3d_plyfile_and_laspy_measure_as_our_own() {
    let dir = tempfile::tempdir().unwrap();
    let ours = dir.path().join("ours.ply");
    write_room(&ours);
    let want = dimensions(&ours);
    assert_eq!(want.len(), 3, "{want:?}");
    let written = run_script("write_clouds.py", &[s(&ours), s(dir.path())]);
    let files: Vec<&str> = written["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(files.len(), 8, "{files:?}");
    for file in files {
        // Lossless copies of the f32 points measure exactly alike. LAS stores them at a
        // 10 µm scale, and Open3D's ASCII PLY prints 6 significant digits (±5 µm for
        // coordinates of 1–10 m): each moves a plane's mean offset by at most 5 µm, a
        // dimension (two offsets) by at most 10 µm.
        let lossy = file.starts_with("laspy") || file == "open3d_ascii.ply";
        let tolerance_m = if lossy { 1e-5 } else { 1e-9 };
        let got = dimensions(&dir.path().join(file));
        assert_eq!(got.len(), want.len(), "{file}: {got:?}");
        for ((name, a), (want_name, b)) in got.iter().zip(&want) {
            assert_eq!(name, want_name, "{file}");
            assert!(
                (a - b).abs() <= tolerance_m,
                "{file} {name}: {a} against {b}"
            );
        }
    }
}

#[test]
fn malformed_clouds_fail_in_one_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let ply = |name: &str, header: &str, data: &[u8]| -> PathBuf {
        let path = dir.path().join(name);
        let mut bytes = format!("ply\n{header}\nend_header\n").into_bytes();
        bytes.extend_from_slice(data);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let full = dir.path().join("full.ply");
    let mut writer = PlyWriter::create(&full).unwrap();
    for i in 0..100 {
        writer.push(i as f32, 1.0, 2.0, 0.0, 0).unwrap();
    }
    writer.finish().unwrap();
    let full_bytes = std::fs::read(&full).unwrap();
    let cut = dir.path().join("cut.ply");
    std::fs::write(&cut, &full_bytes[..full_bytes.len() - 50]).unwrap();
    let pcd = |name: &str, text: &str| -> PathBuf {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let cases: Vec<(PathBuf, &str)> = vec![
        (
            ply(
                "no_z.ply",
                "format ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y",
                b"1 2\n",
            ),
            "element vertex has no property `z`",
        ),
        (
            ply(
                "list_x.ply",
                "format ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\nproperty float z",
                b"1 1 2 3\n",
            ),
            "property `x` of element vertex is a list: a scalar is needed",
        ),
        (
            ply(
                "empty.ply",
                "format binary_big_endian 1.0\nelement vertex 0\nproperty double x\nproperty double y\nproperty double z",
                b"",
            ),
            "no points",
        ),
        (
            ply(
                "faces.ply",
                "format ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices",
                b"3 0 1 2\n",
            ),
            "no `element vertex`",
        ),
        (
            ply(
                "word.ply",
                "format ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z",
                b"1 2 3\n4 five 6\n",
            ),
            "vertex 1: y `five` is not a number",
        ),
        (cut, "truncated: header declares 100 points, data holds 97"),
        (
            pcd(
                "no_z.pcd",
                "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n",
            ),
            "no field `z`",
        ),
        (
            pcd(
                "zip.pcd",
                "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_zipped\n",
            ),
            "DATA `binary_zipped` is not supported",
        ),
        (
            pcd("noise.bin", "\x01\x02 not a cloud"),
            "not a point cloud",
        ),
        (pcd("nothing.ply", ""), "empty file"),
    ];
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let report = out.join("measure.json");
    for (cloud, needle) in &cases {
        let err = run_err(&["measure", s(cloud), "--report", s(&report)]);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(
            err.contains(needle),
            "{}: `{needle}` missing from {err}",
            cloud.display()
        );
        assert!(
            err.contains(cloud.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        assert!(listing(&out).is_empty(), "{}", cloud.display());
    }
}

/// `recording` without its truth (metadata and topics), as a robot would have recorded
/// it: the map frame then starts at the origin, as it does for a bag.
fn without_truth(recording: &Path, out: &Path) {
    let reader = RecordingReader::open(recording).unwrap();
    let robot = reader.robot_description().unwrap();
    let mut writer = RecordingWriter::create(out, &robot, None).unwrap();
    for message in reader {
        let message = message.unwrap();
        if !matches!(message, Message::TruthPose(_) | Message::TruthHits(_)) {
            writer.write(&message).unwrap();
        }
    }
    writer.finish().unwrap();
}

/// The `--laser` argument of write_bag.py: the robot's nominal mount as the
/// `base_link → laser` transform a ROS robot publishes.
fn laser_transform(recording: &Path) -> Vec<String> {
    let robot = RecordingReader::open(recording)
        .unwrap()
        .robot_description()
        .unwrap();
    let t = robot.lidar_mount.base_from_laser_scan();
    let (v, q) = (t.translation.vector, t.rotation);
    [v.x, v.y, v.z, q.i, q.j, q.k, q.w]
        .iter()
        .map(|x| format!("{x:e}"))
        .collect()
}

fn write_bag(recording: &Path, out: &Path, storage: &str, defect: Option<&str>) {
    let laser = laser_transform(recording);
    let mut args = vec![s(recording), s(out), storage, "--laser"];
    args.extend(laser.iter().map(String::as_str));
    if let Some(defect) = defect {
        args.extend(["--defect", defect]);
    }
    run_script("write_bag.py", &args);
}

/// The bag's one storage file.
fn storage_file(bag: &Path, extension: &str) -> PathBuf {
    std::fs::read_dir(bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == extension))
        .unwrap()
}

fn points(cloud: &Path) -> Vec<[f32; 3]> {
    read_ply(cloud)
        .unwrap()
        .points
        .iter()
        .map(|p| p.position_m)
        .collect()
}

#[test]
fn bags_written_by_rosbags_map_to_the_simulators_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let urdf = urdf_robot();
    run_ok(&[
        "simulate",
        "--scene",
        "lab",
        "--robot",
        s(&urdf),
        "--out",
        s(&sim),
        "--duration",
        "8",
    ]);
    let recording = sim.join("recording.mcap");
    let plain = dir.path().join("plain.mcap");
    without_truth(&recording, &plain);
    let reference = dir.path().join("reference.ply");
    run_ok(&["map", s(&plain), "--out", s(&reference)]);
    let want = points(&reference);
    assert!(want.len() > 10_000, "{}", want.len());

    for (storage, extension) in [("mcap", "mcap"), ("sqlite3", "db3")] {
        let bag = dir.path().join(format!("bag-{storage}"));
        write_bag(&recording, &bag, storage, None);
        // The directory, and the storage file alone.
        for input in [bag.clone(), storage_file(&bag, extension)] {
            let cloud = dir.path().join(format!("{storage}.ply"));
            let report = dir.path().join(format!("{storage}.json"));
            run_ok(&[
                "map",
                s(&input),
                "--robot",
                s(&urdf),
                "--out",
                s(&cloud),
                "--report",
                s(&report),
            ]);
            let got = points(&cloud);
            assert_eq!(got.len(), want.len(), "{}", input.display());
            let worst = got
                .iter()
                .zip(&want)
                .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0f32, f32::max))
                .fold(0.0f32, f32::max);
            assert!(worst <= 1e-6, "{}: {worst} m", input.display());
            let bag_report = &json(&report)["bag"];
            assert_eq!(bag_report["lidar_mount_from"], "tf_static");
            assert_eq!(bag_report["skipped"]["/rosout"], 1, "{bag_report}");
            assert_eq!(bag_report["lidar_frame"], "laser");
        }
    }

    // Scored by `sweep --recordings`: the recording with its truth (its map in the
    // scene's frame), the same drive without it and its bag (their maps start at the
    // origin, the room's planes taken to the scene's start pose) measure the same room,
    // to what the map's refinement determines a trajectory to in either frame: its plane
    // fit stops once a round moves no pose more than its tolerance.
    let refined_to_m = PlaneFitConfig::default().tolerance;
    let csv = dir.path().join("recorded.csv");
    let bag = dir.path().join("bag-mcap");
    run_ok(&[
        "sweep",
        "--scene",
        "lab",
        "--recordings",
        s(&recording),
        s(&plain),
        s(&bag),
        "--robot",
        s(&urdf),
        "--jobs",
        "1",
        "--out",
        s(&csv),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "{text}");
    assert_eq!(&header[..3], ["run", "scene", "input"]);
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let value = |row: &[&str], name: &str| -> Option<f64> {
        let cell = row[column(name)];
        (!cell.is_empty()).then(|| cell.parse().unwrap())
    };
    // Only the recording with its truth has a trajectory to score.
    assert!(value(&rows[0], "traj_rms_m").is_some(), "{text}");
    assert!(value(&rows[1], "traj_rms_m").is_none(), "{text}");
    let dimensions: Vec<&str> = header
        .iter()
        .copied()
        .filter(|h| h.starts_with("dim_"))
        .collect();
    let measured: Vec<&str> = dimensions
        .iter()
        .copied()
        .filter(|d| value(&rows[0], d).is_some())
        .collect();
    assert!(!measured.is_empty(), "{text}");
    for d in &measured {
        let want = value(&rows[0], d).unwrap();
        // A few mm: the X4's 1 % range noise averaged over a wall's thousands of points.
        assert!(want.abs() < 0.02, "{d} {want} m: {text}");
        for row in &rows[1..] {
            let got = value(row, d).unwrap_or(f64::NAN);
            assert!(
                (got - want).abs() <= refined_to_m,
                "{d}: {got} against {want}: {text}"
            );
        }
    }
    assert!(common::partial_files(dir.path()).is_empty());
}

#[test]
fn a_bag_of_the_calibration_circle_calibrates_to_the_same_angles() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "calibration",
        "--robot",
        s(&urdf_robot()),
        "--out",
        s(&sim),
        "--mount-error=-0.0058,0.0126,0.0355",
    ]);
    let recording = sim.join("recording.mcap");
    let plain = dir.path().join("plain.mcap");
    without_truth(&recording, &plain);
    let angles = |input: &Path, name: &str| -> [f64; 3] {
        let out = dir.path().join(format!("{name}.toml"));
        let report = dir.path().join(format!("{name}.json"));
        run_ok(&[
            "calibrate",
            s(input),
            "--robot",
            s(&urdf_robot()),
            "--out",
            s(&out),
            "--report",
            s(&report),
        ]);
        let report = json(&report);
        ["alpha_rad", "beta_rad", "gamma_rad"].map(|k| report[k].as_f64().unwrap())
    };
    let want = angles(&plain, "reference");
    for storage in ["sqlite3", "mcap"] {
        let bag = dir.path().join(format!("bag-{storage}"));
        write_bag(&recording, &bag, storage, None);
        let got = angles(&bag, storage);
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() <= 1e-9,
                "{storage}: {got:?} against {want:?}"
            );
        }
    }
}

#[test]
fn malformed_bags_fail_in_one_line_and_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "lab",
        "--out",
        s(&sim),
        "--duration",
        "2",
    ]);
    let recording = sim.join("recording.mcap");
    let bags = dir.path().join("bags");
    std::fs::create_dir(&bags).unwrap();
    let mut cases: Vec<(PathBuf, &str)> = Vec::new();
    for (defect, needle) in [
        ("no-scan", "no sensor_msgs/msg/LaserScan messages on /scan"),
        (
            "scan-wrong-type",
            "topic /scan is `std_msgs/msg/String`, not `sensor_msgs/msg/LaserScan`",
        ),
        ("no-wheels", "no wheel motion"),
        ("empty-scan", "/scan message 4: a LaserScan with no ranges"),
        ("nan-time", "/scan message 4: time_increment is NaN"),
        ("bad-stamp", "nanosec 1500000000 is not below 1e9"),
        (
            "tf-garbage",
            "/tf_static message 0 (tf2_msgs/msg/TFMessage)",
        ),
        ("tf-wrong-type", "topic /tf_static is `std_msgs/msg/String`"),
        (
            "tf-no-laser",
            "no transform from `base_link` to `laser` on /tf_static (it holds: base_link→imu_link)",
        ),
        ("tf-nan", "not a finite translation and unit quaternion"),
        (
            "imu-wrong-type",
            "topic /imu is `sensor_msgs/msg/Temperature`",
        ),
        ("joints-renamed", "joint `left_wheel_joint` missing"),
    ] {
        let storage = if cases.len().is_multiple_of(2) {
            "sqlite3"
        } else {
            "mcap"
        };
        let bag = bags.join(defect);
        write_bag(&recording, &bag, storage, Some(defect));
        cases.push((bag, needle));
    }
    // Files cut short, empty and of the wrong kind.
    let good = bags.join("good");
    write_bag(&recording, &good, "sqlite3", None);
    let db3 = std::fs::read(storage_file(&good, "db3")).unwrap();
    let cut_db3 = bags.join("cut.db3");
    std::fs::write(&cut_db3, &db3[..db3.len() / 2]).unwrap();
    cases.push((cut_db3, "cannot read as a rosbag2 SQLite file"));
    let header_only = bags.join("header.db3");
    std::fs::write(&header_only, &db3[..100]).unwrap();
    cases.push((header_only, "cannot read as a rosbag2 SQLite file"));
    let good_mcap = bags.join("good-mcap");
    write_bag(&recording, &good_mcap, "mcap", None);
    let mcap = std::fs::read(storage_file(&good_mcap, "mcap")).unwrap();
    let cut_mcap = bags.join("cut.mcap");
    std::fs::write(&cut_mcap, &mcap[..mcap.len() * 2 / 3]).unwrap();
    cases.push((cut_mcap, "cannot read as MCAP"));
    let empty_dir = bags.join("empty");
    std::fs::create_dir(&empty_dir).unwrap();
    std::fs::write(
        empty_dir.join("metadata.yaml"),
        "rosbag2_bagfile_information: {}\n",
    )
    .unwrap();
    cases.push((empty_dir, "a directory without a .mcap or .db3 file"));

    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("older.ply"), "an older cloud").unwrap();
    let before = listing(&out);
    assert!(cases.len() >= 16);
    for (bag, needle) in &cases {
        for command in ["map", "calibrate"] {
            let target = if command == "map" {
                out.join("cloud.ply")
            } else {
                out.join("cal.toml")
            };
            let err = run_err(&[
                command,
                s(bag),
                "--robot",
                s(&reference_robot()),
                "--out",
                s(&target),
                "--report",
                s(&out.join("r.json")),
            ]);
            assert_eq!(err.trim_end().lines().count(), 1, "{err}");
            assert!(
                err.contains(needle),
                "{command} {}: `{needle}` missing from {err}",
                bag.display()
            );
            assert_eq!(listing(&out), before, "{command} {}", bag.display());
        }
    }
}

/// The reference robot's description, which the simulated drives of these bags used.
fn reference_robot() -> std::path::PathBuf {
    repo_root().join("tests/fixtures/robots/reference.toml")
}

/// A robot described by a URDF (with the robot.toml of the same name beside it for
/// what a URDF cannot say), as a ROS robot's bag comes with.
/// A bag of a recording whose scans are samples at their own angles (the simulated X4
/// as it samples) keeps `/scan/points`; `map` reads the scans from it, not from the
/// `/scan` grid beside it, and makes the recording's own cloud.
#[test]
fn a_bag_with_scan_points_maps_its_samples_as_measured() {
    let dir = tempfile::tempdir().unwrap();
    let robot = dir.path().join("x4.toml");
    let reference =
        std::fs::read_to_string(repo_root().join("tests/fixtures/robots/reference.toml")).unwrap();
    std::fs::write(
        &robot,
        format!("{reference}sampling = \"device\"\nscan_rate_hz = 8.36\n"),
    )
    .unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "lab",
        "--robot",
        s(&robot),
        "--out",
        s(&sim),
        "--duration",
        "6",
    ]);
    let recording = sim.join("recording.mcap");
    let plain = dir.path().join("plain.mcap");
    without_truth(&recording, &plain);
    let own = dir.path().join("own.ply");
    run_ok(&["map", s(&plain), "--no-refine", "--out", s(&own)]);
    let want = points(&own);
    assert!(want.len() > 10_000, "{}", want.len());
    let bag = dir.path().join("bag-mcap");
    write_bag(&recording, &bag, "mcap", None);
    let cloud = dir.path().join("bag.ply");
    let report = dir.path().join("bag.json");
    run_ok(&[
        "map",
        s(&bag),
        "--robot",
        s(&robot),
        "--no-refine",
        "--out",
        s(&cloud),
        "--report",
        s(&report),
    ]);
    let got = points(&cloud);
    assert_eq!(got.len(), want.len());
    let worst = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0f32, f32::max))
        .fold(0.0f32, f32::max);
    assert!(worst <= 1e-6, "{worst} m");
    let bag_report = &json(&report)["bag"];
    assert!(
        bag_report["skipped"]["/scan"].as_u64().unwrap() > 0,
        "{bag_report}"
    );
}

fn urdf_robot() -> std::path::PathBuf {
    repo_root().join("tests/fixtures/robots/turtlebot3-like.urdf")
}

#[test]
fn a_bag_without_a_robot_description_is_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    run_ok(&[
        "simulate",
        "--scene",
        "lab",
        "--out",
        s(&sim),
        "--duration",
        "2",
    ]);
    let bag = dir.path().join("bag");
    write_bag(&sim.join("recording.mcap"), &bag, "sqlite3", None);
    let before = listing(dir.path());
    for command in ["map", "calibrate"] {
        let target = dir.path().join(if command == "map" {
            "cloud.ply"
        } else {
            "cal.toml"
        });
        let err = run_err(&[command, s(&bag), "--out", s(&target)]);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("needs --robot"), "{err}");
        assert_eq!(listing(dir.path()), before, "{command}");
    }
}
