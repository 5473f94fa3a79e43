//! Writer → reader round trips, truncation, ordering and foreign files.

use std::collections::BTreeMap;
use std::io::Cursor;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::*;
use crate::frames::MountAngles;
use crate::robot::RobotDescription;
use crate::sensor::{ImuSample, LidarScan, Message, Topic, WheelState};
use crate::truth::{BeamHits, SimulationTruth, TruthDimension, TruthPlane, TruthPose};

const MS: i64 = 1_000_000;

fn robot() -> RobotDescription {
    let mut robot = RobotDescription::default();
    robot.drive.wheel_radius_m = 0.034_917_3;
    robot.lidar_mount.lever_arm_m = [0.151, -0.002, 0.298_765_432_1];
    robot.lidar.scan_rate_hz = 7.3;
    robot.imu.gyro_sigma_rps = 1.7e-3;
    robot.encoder.counts_per_rev = 1234;
    robot
}

fn truth() -> SimulationTruth {
    SimulationTruth {
        scene: "lab".into(),
        seed: 0xDEAD_BEEF_1234,
        mount: MountAngles {
            alpha_rad: -0.0058,
            beta_rad: 0.0126,
            gamma_rad: 0.0355,
        },
        slip_fraction: 0.013,
        duration_s: 123.456,
        planes: vec![TruthPlane {
            name: "floor".into(),
            normal: [0.0, 0.1_f64.sin(), 0.1_f64.cos()],
            offset_m: 1.0 / 3.0,
        }],
        dimensions: vec![TruthDimension {
            name: "L1".into(),
            planes: ["wall_x_min".into(), "wall_x_max".into()],
            distance_m: 10.33,
        }],
    }
}

fn scan(stamp_ns: i64, beams: usize) -> LidarScan {
    LidarScan {
        stamp_ns,
        angle_min_rad: -std::f32::consts::PI,
        angle_max_rad: std::f32::consts::PI,
        angle_increment_rad: std::f32::consts::TAU / beams as f32,
        time_increment_s: 2e-4,
        scan_time_s: 1.0 / 7.0,
        range_min_m: 0.12,
        range_max_m: 10.0,
        ranges_m: (0..beams)
            .map(|i| 0.5 + (i % 97) as f32 * 0.093_1)
            .collect(),
        intensities: vec![],
        ..Default::default()
    }
}

fn imu(stamp_ns: i64) -> ImuSample {
    let t = stamp_ns as f64 * 1e-9;
    ImuSample {
        stamp_ns,
        orientation: UnitQuaternion::from_euler_angles(0.001, -0.002, 0.3 * t),
        orientation_covariance: ImuSample::diagonal_covariance([1e-5, 1e-5, 7e-5]),
        angular_velocity_rps: Vector3::new(0.001 * t, -0.002, 0.3),
        angular_velocity_covariance: ImuSample::diagonal_covariance([3e-6; 3]),
        linear_acceleration_mps2: Vector3::new(0.01, -0.02, 9.806_65),
        linear_acceleration_covariance: ImuSample::diagonal_covariance([4e-4; 3]),
    }
}

fn wheels(stamp_ns: i64) -> WheelState {
    let t = stamp_ns as f64 * 1e-9;
    WheelState {
        stamp_ns,
        left_angle_rad: 5.1 * t,
        right_angle_rad: 5.9 * t,
        left_rate_rps: 5.1,
        right_rate_rps: 5.9,
    }
}

/// A simulator's stream over `seconds`: IMU 100 Hz, wheels 50 Hz, truth pose 100 Hz, and a
/// 7 Hz scan (+ hits) written when its revolution ends but stamped at its first beam.
fn sim_stream(seconds: i64, beams: usize) -> Vec<Message> {
    let mut out = Vec::new();
    let scan_period_ns = 1_000_000_000 / 7;
    let mut next_scan_start = 0;
    for tick in 0..seconds * 100 {
        let stamp = tick * 10 * MS;
        out.push(Message::Imu(Box::new(imu(stamp))));
        out.push(Message::TruthPose(TruthPose {
            stamp_ns: stamp,
            world_from_base: Isometry3::new(
                Vector3::new(0.2 * stamp as f64 * 1e-9, 0.0, 0.0),
                Vector3::z() * 0.01,
            ),
        }));
        if tick % 2 == 0 {
            out.push(Message::Wheels(wheels(stamp)));
        }
        if stamp >= next_scan_start + scan_period_ns {
            out.push(Message::Scan(scan(next_scan_start, beams)));
            out.push(Message::TruthHits(BeamHits {
                stamp_ns: next_scan_start,
                hits_m: (0..beams).map(|i| [i as f64, 1.0, 2.0]).collect(),
            }));
            next_scan_start += scan_period_ns;
        }
    }
    out
}

fn write_all(messages: &[Message], with_truth: bool) -> (RecordingSummary, Vec<u8>) {
    let truth = truth();
    let mut writer = RecordingWriter::new(
        Cursor::new(Vec::new()),
        "<memory>",
        &robot(),
        with_truth.then_some(&truth),
    )
    .unwrap();
    for message in messages {
        writer.write(message).unwrap();
    }
    let (summary, sink) = writer.finish_into_inner().unwrap();
    (summary, sink.into_inner())
}

fn read_all(bytes: &[u8]) -> (RecordingReader<Cursor<&[u8]>>, Vec<Message>) {
    let mut reader = RecordingReader::new(Cursor::new(bytes), "<memory>").unwrap();
    let messages = reader.by_ref().collect::<Result<Vec<_>, _>>().unwrap();
    (reader, messages)
}

/// Stable sort by stamp: the order the reader must produce.
fn in_stamp_order(messages: &[Message]) -> Vec<Message> {
    let mut sorted = messages.to_vec();
    sorted.sort_by_key(Message::stamp_ns);
    sorted
}

#[test]
fn writer_and_reader_can_move_to_another_thread() {
    fn assert_send<T: Send>() {}
    assert_send::<RecordingWriter>();
    assert_send::<RecordingReader>();
}

#[test]
fn every_message_type_and_both_metadata_records_round_trip() {
    let nan_scan = LidarScan {
        ranges_m: vec![
            1.25,
            f32::NAN,
            f32::from_bits(0x7fc0_0001),
            f32::INFINITY,
            0.3,
        ],
        intensities: vec![7.0, 0.0, 1.0, 2.0, 3.0],
        ..scan(1_000 * MS, 5)
    };
    let hits = BeamHits {
        stamp_ns: 1_000 * MS,
        hits_m: vec![[1.0, 2.0, 3.0], [f64::NAN; 3], [4.0, 5.0, 6.0]],
    };
    let messages = vec![
        Message::Imu(Box::new(imu(990 * MS))),
        Message::Wheels(wheels(995 * MS)),
        Message::TruthPose(TruthPose {
            stamp_ns: 999 * MS,
            world_from_base: Isometry3::new(Vector3::new(1.0, 2.0, 0.035), Vector3::z() * -2.9),
        }),
        Message::Scan(nan_scan.clone()),
        Message::TruthHits(hits.clone()),
    ];
    let (summary, bytes) = write_all(&messages, true);
    assert_eq!(summary.total_messages(), 5);
    assert_eq!(summary.count(Topic::Scan), 1);
    assert_eq!(summary.first_stamp_ns, Some(990 * MS));
    assert_eq!(summary.last_stamp_ns, Some(1_000 * MS));

    let (reader, back) = read_all(&bytes);
    assert!(!reader.truncated());
    assert_eq!(reader.robot_description(), Some(robot()));
    assert_eq!(reader.truth(), Some(truth()));
    assert_eq!(reader.stats().total_messages(), 5);
    assert_eq!(reader.stats().message_counts, summary.message_counts);
    assert_eq!(back[..3], messages[..3]);

    let Message::Scan(scan_back) = &back[3] else {
        panic!("expected the scan, got {:?}", back[3])
    };
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&scan_back.ranges_m), bits(&nan_scan.ranges_m));
    assert_eq!(scan_back.intensities, nan_scan.intensities);
    assert_eq!(scan_back.time_increment_s, nan_scan.time_increment_s);
    assert_eq!(scan_back.stamp_ns, nan_scan.stamp_ns);

    let Message::TruthHits(hits_back) = &back[4] else {
        panic!("expected the hits, got {:?}", back[4])
    };
    assert_eq!(hits_back.hits_m.len(), 3);
    assert_eq!(hits_back.hits_m[0], hits.hits_m[0]);
    assert!(hits_back.hits_m[1].iter().all(|v| v.is_nan()));
    assert_eq!(hits_back.hits_m[2], hits.hits_m[2]);
}

#[test]
fn a_robot_recording_has_no_truth() {
    let (_, bytes) = write_all(&[Message::Wheels(wheels(0))], false);
    let (reader, back) = read_all(&bytes);
    assert_eq!(reader.robot_description(), Some(robot()));
    assert_eq!(reader.truth(), None);
    assert_eq!(back, vec![Message::Wheels(wheels(0))]);
    // Only the topics seen are counted.
    assert_eq!(
        reader.stats().message_counts,
        BTreeMap::from([(Topic::JointStates, 1)])
    );
}

#[test]
fn the_same_messages_give_byte_identical_files() {
    let messages = sim_stream(3, 300);
    assert_eq!(write_all(&messages, true).1, write_all(&messages, true).1);
}

#[test]
fn out_of_order_writes_come_out_in_stamp_order() {
    let messages = sim_stream(10, 50);
    // The stream is out of order: each scan comes after IMU samples later than its stamp.
    assert!(
        messages
            .windows(2)
            .any(|w| w[1].stamp_ns() < w[0].stamp_ns())
    );
    let (_, bytes) = write_all(&messages, true);
    let (reader, back) = read_all(&bytes);
    assert_eq!(back, in_stamp_order(&messages));
    assert_eq!(reader.stats().late, 0);
}

#[test]
fn equal_stamps_keep_file_order() {
    let messages = vec![
        Message::Wheels(wheels(5 * MS)),
        Message::Imu(Box::new(imu(5 * MS))),
        Message::Scan(scan(5 * MS, 3)),
        Message::Imu(Box::new(imu(4 * MS))),
    ];
    let (_, bytes) = write_all(&messages, false);
    let (_, back) = read_all(&bytes);
    assert_eq!(
        back.iter().map(Message::topic).collect::<Vec<_>>(),
        [Topic::Imu, Topic::JointStates, Topic::Imu, Topic::Scan]
    );
}

#[test]
fn a_message_later_than_the_window_is_yielded_and_counted() {
    let late = Message::Imu(Box::new(imu(1_000 * MS)));
    let messages = vec![
        Message::Imu(Box::new(imu(500 * MS))),
        Message::Imu(Box::new(imu(4_000 * MS))),
        Message::Imu(Box::new(imu(5_000 * MS))),
        late.clone(),
        Message::Imu(Box::new(imu(6_000 * MS))),
    ];
    let (_, bytes) = write_all(&messages, false);
    let (reader, back) = read_all(&bytes);
    let stamps: Vec<i64> = back.iter().map(|m| m.stamp_ns() / MS).collect();
    // 500 and 4000 left the window when 5000 (then 6000) was read; 1000 came too late.
    assert_eq!(stamps, [500, 1_000, 4_000, 5_000, 6_000]);
    assert_eq!(
        reader.stats().late,
        0,
        "1000 arrived before 4000 was released"
    );
    // The window is applied after each chunk: a message is late when a chunk read before
    // its own has moved the window past it.
    let mut writer =
        RecordingWriter::new(Cursor::new(Vec::new()), "<memory>", &robot(), None).unwrap();
    for ms in [500, 4_000, 7_000] {
        writer.write(&Message::Imu(Box::new(imu(ms * MS)))).unwrap();
    }
    writer.flush().unwrap();
    writer.write(&late).unwrap();
    writer
        .write(&Message::Imu(Box::new(imu(8_000 * MS))))
        .unwrap();
    let bytes = writer.finish_into_inner().unwrap().1.into_inner();
    let (reader, back) = read_all(&bytes);
    let stamps: Vec<i64> = back.iter().map(|m| m.stamp_ns() / MS).collect();
    assert_eq!(stamps, [500, 4_000, 1_000, 7_000, 8_000]);
    assert_eq!(reader.stats().late, 1);
}

#[test]
fn negative_stamps_are_rejected_and_the_file_stays_usable() {
    let mut writer =
        RecordingWriter::new(Cursor::new(Vec::new()), "neg.mcap", &robot(), None).unwrap();
    let err = writer.write(&Message::Imu(Box::new(imu(-1)))).unwrap_err();
    assert!(matches!(
        err,
        RecordingError::NegativeStamp {
            stamp_ns: -1,
            topic: Topic::Imu,
            ..
        }
    ));
    assert_eq!(
        err.to_string(),
        "neg.mcap: /imu message stamped -1 ns: stamps must be >= 0"
    );
    writer.write(&Message::Imu(Box::new(imu(0)))).unwrap();
    let (summary, sink) = writer.finish_into_inner().unwrap();
    assert_eq!(summary.total_messages(), 1);
    assert_eq!(read_all(sink.get_ref()).1.len(), 1);
}

#[test]
fn chunks_close_every_second_of_stamps() {
    let messages = sim_stream(10, 20);
    let (_, bytes) = write_all(&messages, true);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunks = &summary.chunk_indexes;
    assert!((10..=12).contains(&chunks.len()), "{} chunks", chunks.len());
    for chunk in chunks {
        let span = chunk.message_end_time - chunk.message_start_time;
        assert!(span < 1_200_000_000, "chunk spans {span} ns");
    }
}

/// Offsets of the chunks' ends, and the messages (in file order) each complete prefix of
/// chunks holds.
fn chunk_ends(bytes: &[u8]) -> Vec<(u64, usize)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut total = 0;
    summary
        .chunk_indexes
        .iter()
        .map(|chunk| {
            let indexes = summary.read_message_indexes(bytes, chunk).unwrap();
            total += indexes.values().map(Vec::len).sum::<usize>();
            (chunk.chunk_start_offset + chunk.chunk_length, total)
        })
        .collect()
}

#[test]
fn a_cut_file_yields_every_complete_chunk_then_says_truncated() {
    let messages = sim_stream(12, 200);
    let (_, bytes) = write_all(&messages, true);
    let ends = chunk_ends(&bytes);
    assert!(ends.len() >= 10);
    let data_end = ends.last().unwrap().0 as usize;
    let first_chunk_start =
        mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes[0].chunk_start_offset as usize;

    let mut cuts = vec![
        first_chunk_start,      // metadata only
        first_chunk_start + 10, // inside the first chunk's header
        ends[0].0 as usize,     // exactly after a chunk
        ends[3].0 as usize + 1, // one byte into the next
        data_end - 1,           // inside the last chunk
        data_end + 5,           // inside the data-end record
        bytes.len() - 3,        // inside the end magic
    ];
    cuts.extend((1..10).map(|i| first_chunk_start + (data_end - first_chunk_start) * i / 10));
    for cut in cuts {
        let complete = ends
            .iter()
            .take_while(|(end, _)| *end as usize <= cut)
            .last()
            .map_or(0, |&(_, n)| n);
        let (reader, back) = read_all(&bytes[..cut]);
        assert!(reader.truncated(), "cut at {cut}");
        assert_eq!(reader.robot_description(), Some(robot()), "cut at {cut}");
        assert_eq!(reader.truth(), Some(truth()), "cut at {cut}");
        assert_eq!(back.len(), complete, "cut at {cut}");
        assert_eq!(back, in_stamp_order(&messages[..complete]), "cut at {cut}");
    }
    // Cut before the first record: not an MCAP file at all.
    for cut in [0, 5, 8] {
        let err = RecordingReader::new(Cursor::new(&bytes[..cut]), "cut.mcap").unwrap_err();
        assert!(
            matches!(err, RecordingError::NotMcap { .. }),
            "cut at {cut}: {err}"
        );
    }
}

#[test]
fn a_killed_writer_leaves_a_readable_truncated_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let messages = sim_stream(5, 200);
    let mut writer = RecordingWriter::create(&path, &robot(), Some(&truth())).unwrap();
    // Flushed explicitly after 3.5 s; the rest (< 1 s) stays in the open chunk.
    let flushed = messages
        .iter()
        .take_while(|m| m.stamp_ns() < 3_500 * MS)
        .count();
    for message in &messages[..flushed] {
        writer.write(message).unwrap();
    }
    writer.flush().unwrap();
    for message in messages[flushed..]
        .iter()
        .filter(|m| m.stamp_ns() < 4_300 * MS)
    {
        writer.write(message).unwrap();
    }
    // A kill: no drop, no flush of the buffered writer, no chunk close.
    std::mem::forget(writer);

    let mut reader = RecordingReader::open(&path).unwrap();
    assert_eq!(reader.robot_description(), Some(robot()));
    let back = reader.by_ref().collect::<Result<Vec<_>, _>>().unwrap();
    assert!(reader.truncated());
    assert_eq!(back, in_stamp_order(&messages[..flushed]));
}

#[test]
fn a_killed_writers_open_chunk_placeholder_reads_as_truncated() {
    // mcap writes a chunk's opcode and a placeholder length u64::MAX when it opens the
    // chunk and patches them when it closes it: a kill in between leaves the placeholder.
    let messages = sim_stream(4, 50);
    let (_, bytes) = write_all(&messages, true);
    let ends = chunk_ends(&bytes);
    let (end, complete) = ends[1];
    let mut cut = bytes[..end as usize].to_vec();
    cut.push(mcap::records::op::CHUNK);
    cut.extend_from_slice(&u64::MAX.to_le_bytes());
    cut.extend_from_slice(&[0; 40]);
    let (reader, back) = read_all(&cut);
    assert!(reader.truncated());
    assert_eq!(back, in_stamp_order(&messages[..complete]));
}

#[test]
fn a_dropped_writer_keeps_its_messages_but_no_footer() {
    let messages = sim_stream(2, 30);
    let mut sink = Vec::new();
    {
        let mut writer =
            RecordingWriter::new(Cursor::new(&mut sink), "<memory>", &robot(), None).unwrap();
        for message in &messages {
            writer.write(message).unwrap();
        }
    }
    let (reader, back) = read_all(&sink);
    assert!(
        reader.truncated(),
        "an unfinished file must not read as complete"
    );
    assert_eq!(back, in_stamp_order(&messages));
}

#[test]
fn a_file_that_is_not_mcap_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.mcap");
    std::fs::write(&path, "ply\nformat ascii 1.0\nthis is not a recording\n").unwrap();
    let err = RecordingReader::open(&path).unwrap_err();
    assert!(matches!(err, RecordingError::NotMcap { .. }));
    let text = err.to_string();
    assert_eq!(
        text,
        format!("{}: not an MCAP file (bad magic)", path.display())
    );
    assert!(!text.contains('\n'));

    let missing = dir.path().join("missing.mcap");
    let err = RecordingReader::open(&missing).unwrap_err();
    assert!(
        err.to_string()
            .starts_with(&format!("{}: cannot open", missing.display()))
    );
}

/// A foreign file, written with the raw MCAP writer: an unknown topic, `/scan` of another
/// type, and an `/imu` channel with one good and one broken message.
#[test]
fn unknown_topics_are_skipped_and_counted_and_bad_channels_reported() {
    let mut bytes = Cursor::new(Vec::new());
    {
        let mut writer = mcap::Writer::new(&mut bytes).unwrap();
        let none = BTreeMap::new();
        let camera_schema = writer
            .add_schema("sensor_msgs/msg/Image", "ros2msg", b"uint32 height")
            .unwrap();
        let camera = writer
            .add_channel(camera_schema, "/camera", "cdr", &none)
            .unwrap();
        let string_schema = writer
            .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
            .unwrap();
        let bad_scan = writer
            .add_channel(string_schema, "/scan", "cdr", &none)
            .unwrap();
        let imu_schema = writer
            .add_schema("sensor_msgs/msg/Imu", "ros2msg", schemas::IMU.as_bytes())
            .unwrap();
        let imu_channel = writer
            .add_channel(imu_schema, "/imu", "cdr", &none)
            .unwrap();
        let header = |channel_id, t: u64| mcap::records::MessageHeader {
            channel_id,
            sequence: 0,
            log_time: t,
            publish_time: t,
        };
        for i in 0..3 {
            writer
                .write_to_known_channel(&header(camera, i), &[0, 1, 0, 0])
                .unwrap();
        }
        writer
            .write_to_known_channel(&header(bad_scan, 5), &[0, 1, 0, 0])
            .unwrap();
        let imu_bytes = encode_message(&Message::Imu(Box::new(imu(7)))).unwrap();
        writer
            .write_to_known_channel(&header(imu_channel, 7), &imu_bytes)
            .unwrap();
        writer
            .write_to_known_channel(&header(imu_channel, 8), &[0, 1, 0, 0, 9])
            .unwrap();
        writer.finish().unwrap();
    }
    let bytes = bytes.into_inner();
    let mut reader = RecordingReader::new(Cursor::new(&bytes[..]), "foreign.mcap").unwrap();
    assert_eq!(reader.robot_description(), None);
    let items: Vec<_> = reader.by_ref().collect();
    assert!(!reader.truncated());
    let errors: Vec<String> = items
        .iter()
        .filter_map(|i| i.as_ref().err().map(ToString::to_string))
        .collect();
    let messages: Vec<&Message> = items.iter().filter_map(|i| i.as_ref().ok()).collect();
    assert_eq!(messages, vec![&Message::Imu(Box::new(imu(7)))]);
    assert_eq!(errors.len(), 2, "{errors:#?}");
    assert!(
        errors[0].contains("channel /scan has schema `std_msgs/msg/String`"),
        "{}",
        errors[0]
    );
    assert!(
        errors[1].starts_with("foreign.mcap: /imu message at log time 8 ns does not decode"),
        "{}",
        errors[1]
    );
    assert_eq!(reader.stats().skipped.get("/camera"), Some(&3));
    assert_eq!(reader.stats().skipped.get("/scan"), Some(&1));
    assert_eq!(reader.stats().total_skipped(), 4);
}

/// A revolution as a device measures it: uneven angles, a no-return sample, a range
/// outside the limits, times off the grid.
fn sample_scan(stamp_ns: i64) -> LidarScan {
    let samples = (0..600).map(|i| {
        let angle = -3.1 + i as f32 * 0.010_4 + 1e-4 * (i as f32 * 0.37).sin();
        let range = match i % 7 {
            0 => f32::NAN,
            1 => 0.05,
            _ => 0.3 + (i % 53) as f32 * 0.071_3,
        };
        (angle, range, i as f32 * 2.003e-4)
    });
    LidarScan::from_samples(stamp_ns, samples, 2e-4, 0.12, (0.12, 10.0))
}

#[test]
fn a_scan_of_samples_reads_back_from_its_points_with_every_sample_as_written() {
    let written: Vec<Message> = (0..5)
        .flat_map(|k| {
            let stamp = k * 120 * MS;
            [
                Message::Scan(sample_scan(stamp)),
                Message::Wheels(wheels(stamp + MS)),
            ]
        })
        .collect();
    let (summary, bytes) = write_all(&written, false);
    assert_eq!(summary.count(Topic::ScanPoints), 5);
    assert_eq!(summary.count(Topic::Scan), 5);
    let (reader, read) = read_all(&bytes);
    let scans: Vec<&LidarScan> = read
        .iter()
        .filter_map(|m| match m {
            Message::Scan(s) => Some(s),
            _ => None,
        })
        .collect();
    // One scan per revolution (the `/scan` summaries are not read twice).
    assert_eq!(scans.len(), 5);
    assert!(reader.stats().skipped.is_empty());
    for (scan, original) in scans.iter().zip(written.iter().step_by(2)) {
        let Message::Scan(original) = original else {
            unreachable!()
        };
        assert_eq!(scan.stamp_ns, original.stamp_ns);
        assert_eq!(scan.angles_rad, original.angles_rad);
        assert_eq!(scan.time_offsets_s, original.time_offsets_s);
        for i in 0..original.len() {
            assert_eq!(scan.is_valid(i), original.is_valid(i), "sample {i}");
            if original.is_valid(i) {
                assert_eq!(scan.ranges_m[i], original.ranges_m[i]);
            }
            assert_eq!(scan.beam_stamp_ns(i), original.beam_stamp_ns(i));
        }
        assert!((scan.time_increment_s - 2.003e-4).abs() < 1e-9);
    }
}

#[test]
fn a_point_cloud_without_a_field_or_with_a_mistyped_one_is_an_error_naming_it() {
    let scan = sample_scan(0);
    let good = encode_scan_points(&scan).unwrap();
    assert!(matches!(
        decode_message(Topic::ScanPoints, &good),
        Ok(Message::Scan(s)) if s.len() == scan.len()
    ));
    // The field names are written in order after the header; rename `t` and retype
    // `angle` in place.
    let find =
        |bytes: &[u8], name: &[u8]| bytes.windows(name.len()).position(|w| w == name).unwrap();
    let mut renamed = good.clone();
    let at = find(&renamed, b"t\0");
    renamed[at] = b'q';
    let err = decode_message(Topic::ScanPoints, &renamed).unwrap_err();
    assert_eq!(err.to_string(), "PointCloud2 field `t` missing");
    let mut retyped = good.clone();
    // name "angle\0" (6 bytes, from a 4-aligned start) → 2 bytes of padding, offset, datatype.
    let at = find(&retyped, b"angle\0") + 6 + 2 + 4;
    assert_eq!(retyped[at], 7);
    retyped[at] = 8;
    let err = decode_message(Topic::ScanPoints, &retyped).unwrap_err();
    assert!(
        err.to_string().contains("field `angle` is datatype 8"),
        "{err}"
    );
    // A cut message is an error too, never a panic.
    for cut in [10, good.len() / 2, good.len() - 1] {
        assert!(decode_message(Topic::ScanPoints, &good[..cut]).is_err());
    }
}
