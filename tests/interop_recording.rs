//! A recording written by scantwin-core and read by the MCAP project's own Python readers
//! (`mcap` + `mcap-ros2-support` from PyPI, pinned in `scripts/interop/requirements.txt`,
//! installed by `scripts/setup-python.sh`): every value they decode must be exactly the
//! value written — a scan's ranges and time increment, an IMU sample's angular velocity,
//! the wheel joints' names and velocities, the truth, and both metadata records.
//!
//! `rosbags`' own CDR deserialiser decodes the `/scan/points` point clouds the same.
//!
//! The interpreter is `$SCANTWIN_PYTHON`, else `<repo>/.venv/bin/python`. Without it the
//! test fails (it never passes silently): run `scripts/setup-python.sh`.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{float, run_reader};

use std::collections::BTreeMap;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use scantwin_core::frames::MountAngles;
use scantwin_core::recording::{RecordingSummary, RecordingWriter};
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{ImuSample, LidarScan, Message, Topic, WheelState};
use scantwin_core::truth::{BeamHits, SimulationTruth, TruthDimension, TruthPlane, TruthPose};
use serde_json::Value;

const MS: i64 = 1_000_000;

fn assert_f32_eq(got: &Value, want: f32, what: &str) {
    let got = float(got);
    if want.is_nan() {
        assert!(got.is_nan(), "{what}: {got} is not NaN");
    } else {
        assert_eq!(got, f64::from(want), "{what}");
    }
}

fn assert_f64_eq(got: &Value, want: f64, what: &str) {
    let got = float(got);
    if want.is_nan() {
        assert!(got.is_nan(), "{what}: {got} is not NaN");
    } else {
        assert_eq!(got.to_bits(), want.to_bits(), "{what}: {got} != {want}");
    }
}

fn assert_f64s_eq(got: &Value, want: &[f64], what: &str) {
    let got = got.as_array().expect("an array");
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_f64_eq(g, *w, &format!("{what}[{i}]"));
    }
}

fn stamp_ns(header_stamp: &Value) -> i64 {
    header_stamp["sec"].as_i64().unwrap() * 1_000_000_000
        + header_stamp["nanosec"].as_i64().unwrap()
}

fn assert_vector_eq(got: &Value, want: &Vector3<f64>, what: &str) {
    for (axis, w) in ["x", "y", "z"].iter().zip(want.iter()) {
        assert_f64_eq(&got[axis], *w, &format!("{what}.{axis}"));
    }
}

fn assert_quaternion_eq(got: &Value, want: &UnitQuaternion<f64>, what: &str) {
    for (axis, w) in ["x", "y", "z", "w"]
        .iter()
        .zip([want.i, want.j, want.k, want.w])
    {
        assert_f64_eq(&got[axis], w, &format!("{what}.{axis}"));
    }
}

fn robot() -> RobotDescription {
    let mut robot = RobotDescription::default();
    robot.drive.wheel_radius_m = 0.034_9;
    robot.lidar_mount.lever_arm_m = [0.15, 0.001, 0.3];
    robot
}

fn truth() -> SimulationTruth {
    SimulationTruth {
        scene: "lab".into(),
        seed: 42,
        mount: MountAngles::from_array([-0.0058, 0.0126, 0.0355]),
        slip_fraction: 0.02,
        duration_s: 1.0,
        planes: vec![TruthPlane {
            name: "floor".into(),
            normal: [0.0, 0.0, 1.0],
            offset_m: 0.0,
        }],
        dimensions: vec![TruthDimension {
            name: "L1".into(),
            planes: ["wall_x_min".into(), "wall_x_max".into()],
            distance_m: 10.33,
        }],
    }
}

/// One second of a simulator's output, scans written after the IMU samples of their
/// revolution (out of stamp order, as sim writes them).
fn messages() -> Vec<Message> {
    let beams = 720;
    let mut out = Vec::new();
    for tick in 0..100i64 {
        let stamp = 1_700_000_000_000 * MS + tick * 10 * MS;
        let t = tick as f64 * 0.01;
        out.push(Message::Imu(Box::new(ImuSample {
            stamp_ns: stamp,
            orientation: UnitQuaternion::from_euler_angles(0.002, -0.001, 0.3 * t),
            orientation_covariance: ImuSample::diagonal_covariance([2.7e-5, 2.7e-5, 7.6e-5]),
            angular_velocity_rps: Vector3::new(0.001 * t, -0.0007, 0.3 + t / 7.0),
            angular_velocity_covariance: ImuSample::diagonal_covariance([3e-6; 3]),
            linear_acceleration_mps2: Vector3::new(0.012, -0.02, 9.806_65),
            linear_acceleration_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        })));
        if tick % 2 == 0 {
            out.push(Message::Wheels(WheelState {
                stamp_ns: stamp,
                left_angle_rad: 5.1 * t,
                right_angle_rad: 5.9 * t + 1e-9,
                left_rate_rps: 5.1 + t / 3.0,
                right_rate_rps: -5.9 - t,
            }));
            out.push(Message::TruthPose(TruthPose {
                stamp_ns: stamp,
                world_from_base: Isometry3::new(
                    Vector3::new(0.2 * t, 0.01 * t * t, 0.035),
                    Vector3::z() * (0.3 * t),
                ),
            }));
        }
        if tick % 28 == 27 {
            // A revolution as the X4 measures it: samples at their own angles and times.
            let scan_stamp = stamp - 130 * MS;
            let samples = (0..600).map(|i| {
                let range = match i % 40 {
                    0 => f32::NAN,
                    1 => 0.05,
                    _ => 0.2 + (i * 37 % 1000) as f32 * 0.007_3,
                };
                let angle = -3.1 + i as f32 * 0.010_47 + 0.004 * (i as f32 * 0.1).sin();
                (angle, range, i as f32 * 2.000_3e-4)
            });
            out.push(Message::Scan(LidarScan::from_samples(
                scan_stamp,
                samples,
                2e-4,
                0.12,
                (0.12, 10.0),
            )));
        } else if tick % 14 == 13 {
            let scan_stamp = stamp - 130 * MS;
            out.push(Message::Scan(LidarScan {
                stamp_ns: scan_stamp,
                angle_min_rad: -std::f32::consts::PI,
                angle_max_rad: std::f32::consts::PI - 0.5f32.to_radians(),
                angle_increment_rad: 0.5f32.to_radians(),
                time_increment_s: 1.0 / 5000.0,
                scan_time_s: 1.0 / 7.0,
                range_min_m: 0.12,
                range_max_m: 10.0,
                ranges_m: (0..beams)
                    .map(|i| match i % 50 {
                        0 => f32::NAN,
                        1 => f32::INFINITY,
                        _ => 0.12 + (i * 37 % 1000) as f32 * 0.009_876_5,
                    })
                    .collect(),
                intensities: vec![],
                ..Default::default()
            }));
            out.push(Message::TruthHits(BeamHits {
                stamp_ns: scan_stamp,
                hits_m: (0..beams)
                    .map(|i| {
                        if i % 50 == 0 {
                            [f64::NAN; 3]
                        } else {
                            [i as f64 * 0.01, -1.0 / (i as f64 + 1.0), 2.35]
                        }
                    })
                    .collect(),
            }));
        }
    }
    out
}

/// Writes [`messages`] with the robot and truth to `path`.
fn write_recording(path: &std::path::Path) -> (Vec<Message>, RecordingSummary) {
    let messages = messages();
    let mut writer = RecordingWriter::create(path, &robot(), Some(&truth())).unwrap();
    for message in &messages {
        writer.write(message).unwrap();
    }
    (messages, writer.finish().unwrap())
}

/// A `/scan/points` message: every sample's six float32 fields as written.
fn assert_points(got: &Value, scan: &LidarScan, what: &str) {
    let msg = &got["msg"];
    assert_eq!(got["schema"], "sensor_msgs/msg/PointCloud2", "{what}");
    assert_eq!(stamp_ns(&msg["header"]["stamp"]), scan.stamp_ns, "{what}");
    assert_eq!(msg["header"]["frame_id"], "laser", "{what}");
    assert_eq!(msg["height"], 1, "{what}");
    assert_eq!(msg["width"].as_u64(), Some(scan.len() as u64), "{what}");
    assert_eq!(msg["is_bigendian"], false, "{what}");
    let fields: Vec<(String, usize)> = msg["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            assert_eq!(f["datatype"], 7, "{what}: FLOAT32");
            assert_eq!(f["count"], 1, "{what}");
            (
                f["name"].as_str().unwrap().to_owned(),
                f["offset"].as_u64().unwrap() as usize,
            )
        })
        .collect();
    let names: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["x", "y", "z", "range", "angle", "t"], "{what}");
    let step = msg["point_step"].as_u64().unwrap() as usize;
    let data: Vec<u8> = msg["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_u64().unwrap() as u8)
        .collect();
    assert_eq!(data.len(), step * scan.len(), "{what}: data");
    for (i, point) in data.chunks_exact(step).enumerate() {
        let field = |k: usize| {
            let at = fields[k].1;
            f32::from_le_bytes(point[at..at + 4].try_into().unwrap())
        };
        let range = if scan.is_valid(i) {
            scan.ranges_m[i]
        } else {
            f32::NAN
        };
        let angle = scan.angles_rad[i];
        let (sin, cos) = f64::from(angle).sin_cos();
        let want = [
            (f64::from(range) * cos) as f32,
            (f64::from(range) * sin) as f32,
            if range.is_nan() { f32::NAN } else { 0.0 },
            range,
            angle,
            scan.time_offsets_s[i],
        ];
        for (k, w) in want.into_iter().enumerate() {
            let g = field(k);
            assert!(
                g.to_bits() == w.to_bits() || g.is_nan() && w.is_nan(),
                "{what}[{i}].{}: {g} != {w}",
                fields[k].0
            );
        }
    }
}

fn assert_same(got: &Value, want: &Message, what: &str) {
    let msg = &got["msg"];
    let stamp = want.stamp_ns();
    assert_eq!(got["topic"], want.topic().name(), "{what}");
    assert_eq!(got["schema"], want.topic().schema_name(), "{what}");
    assert_eq!(
        got["log_time_ns"].as_i64(),
        Some(stamp),
        "{what}: log time = stamp"
    );
    assert_eq!(
        got["publish_time_ns"].as_i64(),
        Some(stamp),
        "{what}: publish time = stamp"
    );
    match want {
        Message::Scan(scan) => {
            // A scan of samples at their own angles is on `/scan` as its grid.
            let scan = &scan.to_grid(scantwin_core::recording::SUMMARY_BINS_PER_TURN);
            assert_eq!(stamp_ns(&msg["header"]["stamp"]), stamp, "{what}");
            assert_eq!(msg["header"]["frame_id"], "laser", "{what}");
            for (field, value) in [
                ("angle_min", scan.angle_min_rad),
                ("angle_max", scan.angle_max_rad),
                ("angle_increment", scan.angle_increment_rad),
                ("time_increment", scan.time_increment_s),
                ("scan_time", scan.scan_time_s),
                ("range_min", scan.range_min_m),
                ("range_max", scan.range_max_m),
            ] {
                assert_f32_eq(&msg[field], value, &format!("{what}.{field}"));
            }
            let ranges = msg["ranges"].as_array().unwrap();
            assert_eq!(ranges.len(), scan.ranges_m.len(), "{what}: beams");
            for (i, (got, want)) in ranges.iter().zip(&scan.ranges_m).enumerate() {
                assert_f32_eq(got, *want, &format!("{what}.ranges[{i}]"));
            }
            assert_eq!(msg["intensities"], Value::Array(vec![]), "{what}");
        }
        Message::Imu(imu) => {
            assert_eq!(stamp_ns(&msg["header"]["stamp"]), stamp, "{what}");
            assert_eq!(msg["header"]["frame_id"], "imu_link", "{what}");
            assert_quaternion_eq(&msg["orientation"], &imu.orientation, what);
            assert_vector_eq(&msg["angular_velocity"], &imu.angular_velocity_rps, what);
            assert_vector_eq(
                &msg["linear_acceleration"],
                &imu.linear_acceleration_mps2,
                what,
            );
            for (field, value) in [
                ("orientation_covariance", &imu.orientation_covariance),
                (
                    "angular_velocity_covariance",
                    &imu.angular_velocity_covariance,
                ),
                (
                    "linear_acceleration_covariance",
                    &imu.linear_acceleration_covariance,
                ),
            ] {
                assert_f64s_eq(&msg[field], value, &format!("{what}.{field}"));
            }
        }
        Message::Wheels(wheels) => {
            assert_eq!(stamp_ns(&msg["header"]["stamp"]), stamp, "{what}");
            assert_eq!(msg["header"]["frame_id"], "base_link", "{what}");
            assert_eq!(
                msg["name"],
                serde_json::json!(WheelState::JOINT_NAMES),
                "{what}"
            );
            assert_f64s_eq(
                &msg["position"],
                &[wheels.left_angle_rad, wheels.right_angle_rad],
                &format!("{what}.position"),
            );
            assert_f64s_eq(
                &msg["velocity"],
                &[wheels.left_rate_rps, wheels.right_rate_rps],
                &format!("{what}.velocity"),
            );
            assert_eq!(msg["effort"], Value::Array(vec![]), "{what}");
        }
        Message::TruthPose(pose) => {
            assert_eq!(stamp_ns(&msg["header"]["stamp"]), stamp, "{what}");
            assert_eq!(msg["header"]["frame_id"], "map", "{what}");
            let position = &msg["pose"]["position"];
            assert_vector_eq(position, &pose.world_from_base.translation.vector, what);
            let orientation = &msg["pose"]["orientation"];
            assert_quaternion_eq(orientation, &pose.world_from_base.rotation, what);
        }
        Message::TruthHits(hits) => {
            assert_eq!(stamp_ns(&msg["stamp"]), stamp, "{what}");
            for (axis, field) in ["x_m", "y_m", "z_m"].iter().enumerate() {
                let want: Vec<f64> = hits.hits_m.iter().map(|h| h[axis]).collect();
                assert_f64s_eq(&msg[field], &want, &format!("{what}.{field}"));
            }
        }
    }
}

#[test]
fn the_mcap_projects_python_reader_decodes_exactly_what_scantwin_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("recording.mcap");
    let (messages, summary) = write_recording(&path);

    let decoded = run_reader("read_mcap.py", &path);

    assert_eq!(decoded["profile"], "ros2");
    let channels = decoded["channels"].as_array().unwrap();
    assert_eq!(channels.len(), Topic::ALL.len());
    for channel in channels {
        let topic = Topic::from_name(channel["topic"].as_str().unwrap()).unwrap();
        assert_eq!(channel["schema"], topic.schema_name());
        assert_eq!(channel["message_encoding"], "cdr");
        assert_eq!(channel["schema_encoding"], "ros2msg");
    }

    let counts: BTreeMap<String, u64> =
        serde_json::from_value(decoded["statistics"]["channel_message_counts"].clone()).unwrap();
    let expected: BTreeMap<String, u64> = summary
        .message_counts
        .iter()
        .map(|(t, n)| (t.name().to_owned(), *n))
        .collect();
    assert_eq!(counts, expected);
    assert_eq!(
        decoded["statistics"]["message_count"].as_u64(),
        Some(summary.total_messages())
    );

    let metadata = &decoded["metadata"];
    let robot_back: RobotDescription =
        serde_json::from_value(metadata["scantwin.robot"]["json"].clone()).unwrap();
    assert_eq!(robot_back, robot());
    let truth_back: SimulationTruth =
        serde_json::from_value(metadata["scantwin.truth"]["json"].clone()).unwrap();
    assert_eq!(truth_back, truth());

    // Match each decoded message with the one written as (topic, index on the topic).
    // A scan of samples at their own angles is also on `/scan/points`.
    let mut by_topic: BTreeMap<&str, Vec<&Message>> = BTreeMap::new();
    for message in &messages {
        if let Message::Scan(scan) = message
            && scan.has_sample_angles()
        {
            by_topic
                .entry(Topic::ScanPoints.name())
                .or_default()
                .push(message);
        }
        by_topic
            .entry(message.topic().name())
            .or_default()
            .push(message);
    }
    let points = by_topic[Topic::ScanPoints.name()].len();
    assert!(points >= 3);
    let decoded_messages = decoded["messages"].as_array().unwrap();
    assert_eq!(decoded_messages.len(), messages.len() + points);
    for got in decoded_messages {
        let topic = got["topic"].as_str().unwrap();
        let sequence = got["sequence"].as_u64().unwrap() as usize;
        let want = by_topic[topic][sequence];
        let what = format!("{topic} #{sequence}");
        match want {
            Message::Scan(scan) if topic == Topic::ScanPoints.name() => {
                assert_points(got, scan, &what);
            }
            _ => assert_same(got, want, &what),
        }
    }
}

#[test]
fn rosbags_decodes_the_scan_points_exactly_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("recording.mcap");
    let (messages, _) = write_recording(&path);
    let sample_scans: Vec<&LidarScan> = messages
        .iter()
        .filter_map(|m| match m {
            Message::Scan(scan) if scan.has_sample_angles() => Some(scan),
            _ => None,
        })
        .collect();
    let decoded = run_reader("read_points_rosbags.py", &path);
    let decoded = decoded["messages"].as_array().unwrap();
    assert_eq!(decoded.len(), sample_scans.len());
    assert!(decoded.len() >= 3);
    for got in decoded {
        let sequence = got["sequence"].as_u64().unwrap() as usize;
        assert_points(
            got,
            sample_scans[sequence],
            &format!("rosbags /scan/points #{sequence}"),
        );
    }
}
