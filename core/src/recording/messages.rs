//! [`Message`] ⇄ CDR bytes of its ROS 2 type.
//!
//! | message | ROS 2 type | mapping |
//! | --- | --- | --- |
//! | [`LidarScan`] | `sensor_msgs/msg/LaserScan` | field for field (both `f32`); a scan of samples at their own angles goes on a grid of 0.5° ([`LidarScan::to_grid`]) |
//! | [`LidarScan`] of samples at their own angles | `sensor_msgs/msg/PointCloud2` (`/scan/points`) | one point per sample (`points.rs`) |
//! | [`ImuSample`] | `sensor_msgs/msg/Imu` | quaternion (x, y, z, w) taken as stored, not renormalised |
//! | [`WheelState`] | `sensor_msgs/msg/JointState` | joints [`WheelState::JOINT_NAMES`]: position = angle, velocity = rate; `effort` empty |
//! | [`TruthPose`] | `geometry_msgs/msg/PoseStamped` | `world_from_base` |
//! | [`BeamHits`] | `scantwin_msgs/msg/BeamHits` | three `float64[]` of one length |
//!
//! Stamps go into `builtin_interfaces/Time` (`int32 sec`, `uint32 nanosec`); encoding
//! rejects a stamp outside 0 ≤ sec ≤ 2³¹ − 1. Decoding finds the wheel joints by name,
//! so a JointState from another driver with more joints, or another order, still reads.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::cdr::{CdrError, CdrReader, CdrWriter};
use super::points::{read_scan_points, write_scan_points};
use super::schemas::frame_id;
use crate::sensor::{ImuSample, LidarScan, Message, Topic, WheelState};
use crate::truth::{BeamHits, TruthPose};

const NS_PER_S: i64 = 1_000_000_000;

/// Bins a turn of the `/scan` summary of a scan of samples at their own angles: 0.5°,
/// the YDLidar ROS driver's grid for the X4.
pub const SUMMARY_BINS_PER_TURN: usize = 720;

/// `builtin_interfaces/Time` of a stamp, or `None` outside 0 ≤ sec ≤ 2³¹ − 1.
pub fn stamp_to_ros_time(stamp_ns: i64) -> Option<(i32, u32)> {
    if stamp_ns < 0 {
        return None;
    }
    let sec = i32::try_from(stamp_ns / NS_PER_S).ok()?;
    Some((sec, (stamp_ns % NS_PER_S) as u32))
}

/// The stamp of a `builtin_interfaces/Time`, ns (negative seconds allowed on read).
pub fn ros_time_to_stamp(sec: i32, nanosec: u32) -> i64 {
    i64::from(sec) * NS_PER_S + i64::from(nanosec)
}

/// Serialises a message as the CDR bytes of its ROS 2 type (encapsulation header
/// included).
pub fn encode_message(message: &Message) -> Result<Vec<u8>, CdrError> {
    let stamp_ns = message.stamp_ns();
    let (sec, nanosec) =
        stamp_to_ros_time(stamp_ns).ok_or(CdrError::StampOutOfRange { stamp_ns })?;
    let topic = message.topic();
    let mut w = CdrWriter::with_capacity(estimated_size(message));
    w.write_i32(sec);
    w.write_u32(nanosec);
    if let Some(frame) = frame_id(topic) {
        w.write_string(frame);
    }
    match message {
        Message::Scan(scan) => {
            // A scan of samples at their own angles goes to `/scan` on the grid viewers
            // expect (its samples as measured go to `/scan/points`).
            let grid;
            let scan = if scan.has_sample_angles() {
                grid = scan.to_grid(SUMMARY_BINS_PER_TURN);
                &grid
            } else {
                scan
            };
            for value in [
                scan.angle_min_rad,
                scan.angle_max_rad,
                scan.angle_increment_rad,
                scan.time_increment_s,
                scan.scan_time_s,
                scan.range_min_m,
                scan.range_max_m,
            ] {
                w.write_f32(value);
            }
            w.write_f32_seq(&scan.ranges_m);
            w.write_f32_seq(&scan.intensities);
        }
        Message::Imu(imu) => {
            write_quaternion(&mut w, &imu.orientation);
            w.write_f64_array(&imu.orientation_covariance);
            write_vector(&mut w, &imu.angular_velocity_rps);
            w.write_f64_array(&imu.angular_velocity_covariance);
            write_vector(&mut w, &imu.linear_acceleration_mps2);
            w.write_f64_array(&imu.linear_acceleration_covariance);
        }
        Message::Wheels(wheels) => {
            w.write_string_seq(&WheelState::JOINT_NAMES);
            w.write_f64_seq([wheels.left_angle_rad, wheels.right_angle_rad].into_iter());
            w.write_f64_seq([wheels.left_rate_rps, wheels.right_rate_rps].into_iter());
            w.write_f64_seq(std::iter::empty::<f64>());
        }
        Message::TruthPose(pose) => {
            let t = &pose.world_from_base.translation.vector;
            write_vector(&mut w, t);
            write_quaternion(&mut w, &pose.world_from_base.rotation);
        }
        Message::TruthHits(hits) => {
            for axis in 0..3 {
                w.write_f64_seq(hits.hits_m.iter().map(|h| h[axis]));
            }
        }
    }
    Ok(w.into_bytes())
}

/// Serialises a scan as the CDR bytes of the `sensor_msgs/msg/PointCloud2` of
/// [`Topic::ScanPoints`] (encapsulation header included).
pub fn encode_scan_points(scan: &LidarScan) -> Result<Vec<u8>, CdrError> {
    let (sec, nanosec) = stamp_to_ros_time(scan.stamp_ns).ok_or(CdrError::StampOutOfRange {
        stamp_ns: scan.stamp_ns,
    })?;
    let mut w = CdrWriter::with_capacity(128 + 24 * scan.len());
    w.write_i32(sec);
    w.write_u32(nanosec);
    if let Some(frame) = frame_id(Topic::ScanPoints) {
        w.write_string(frame);
    }
    write_scan_points(&mut w, scan);
    Ok(w.into_bytes())
}

/// Deserialises the CDR bytes of a topic's ROS 2 type.
pub fn decode_message(topic: Topic, cdr: &[u8]) -> Result<Message, CdrError> {
    let mut r = CdrReader::new(cdr)?;
    let sec = r.read_i32()?;
    let nanosec = r.read_u32()?;
    let stamp_ns = ros_time_to_stamp(sec, nanosec);
    if frame_id(topic).is_some() {
        r.read_string()?;
    }
    Ok(match topic {
        Topic::Scan => {
            let mut f = [0.0f32; 7];
            for value in &mut f {
                *value = r.read_f32()?;
            }
            Message::Scan(LidarScan {
                stamp_ns,
                angle_min_rad: f[0],
                angle_max_rad: f[1],
                angle_increment_rad: f[2],
                time_increment_s: f[3],
                scan_time_s: f[4],
                range_min_m: f[5],
                range_max_m: f[6],
                ranges_m: r.read_f32_seq()?,
                intensities: r.read_f32_seq()?,
                angles_rad: Vec::new(),
                time_offsets_s: Vec::new(),
            })
        }
        Topic::ScanPoints => Message::Scan(read_scan_points(&mut r, stamp_ns)?),
        Topic::Imu => Message::Imu(Box::new(ImuSample {
            stamp_ns,
            orientation: read_quaternion(&mut r)?,
            orientation_covariance: r.read_f64_array()?,
            angular_velocity_rps: read_vector(&mut r)?,
            angular_velocity_covariance: r.read_f64_array()?,
            linear_acceleration_mps2: read_vector(&mut r)?,
            linear_acceleration_covariance: r.read_f64_array()?,
        })),
        Topic::JointStates => {
            Message::Wheels(read_wheels(&mut r, stamp_ns, WheelState::JOINT_NAMES)?)
        }
        Topic::TruthPose => {
            let translation = read_vector(&mut r)?;
            let rotation = read_quaternion(&mut r)?;
            Message::TruthPose(TruthPose {
                stamp_ns,
                world_from_base: Isometry3::from_parts(Translation3::from(translation), rotation),
            })
        }
        Topic::TruthHits => {
            let x = r.read_f64_seq()?;
            let y = r.read_f64_seq()?;
            let z = r.read_f64_seq()?;
            if x.len() != y.len() || x.len() != z.len() {
                return Err(CdrError::Content {
                    reason: format!(
                        "x_m, y_m, z_m have {}, {}, {} elements; they must be equal",
                        x.len(),
                        y.len(),
                        z.len()
                    ),
                });
            }
            let hits_m = x
                .into_iter()
                .zip(y)
                .zip(z)
                .map(|((x, y), z)| [x, y, z])
                .collect();
            Message::TruthHits(BeamHits { stamp_ns, hits_m })
        }
    })
}

fn estimated_size(message: &Message) -> usize {
    match message {
        Message::Scan(scan) => 64 + 4 * (scan.ranges_m.len() + scan.intensities.len()),
        Message::Imu(_) => 340,
        Message::Wheels(_) => 128,
        Message::TruthPose(_) => 80,
        Message::TruthHits(hits) => 32 + 24 * hits.hits_m.len(),
    }
}

fn write_vector(w: &mut CdrWriter, v: &Vector3<f64>) {
    w.write_f64_array(v.as_slice());
}

fn read_vector(r: &mut CdrReader<'_>) -> Result<Vector3<f64>, CdrError> {
    Ok(Vector3::from(r.read_f64_array::<3>()?))
}

/// `geometry_msgs/Quaternion` is (x, y, z, w).
fn write_quaternion(w: &mut CdrWriter, q: &UnitQuaternion<f64>) {
    w.write_f64_array(&[q.i, q.j, q.k, q.w]);
}

/// Taken as stored (no renormalisation), so a round trip is bit-exact. ROS allows an
/// all-zero orientation with covariance[0] = −1 for "no orientation": it passes through.
fn read_quaternion(r: &mut CdrReader<'_>) -> Result<UnitQuaternion<f64>, CdrError> {
    let [x, y, z, w] = r.read_f64_array::<4>()?;
    Ok(UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z)))
}

/// A `sensor_msgs/msg/JointState` as the wheels' state, the wheel joints found by their
/// `[left, right]` names (another robot's, e.g. `wheel_left_joint`).
pub(crate) fn decode_joint_state(cdr: &[u8], names: [&str; 2]) -> Result<WheelState, CdrError> {
    let mut r = CdrReader::new(cdr)?;
    let stamp_ns = ros_time_to_stamp(r.read_i32()?, r.read_u32()?);
    r.read_string()?;
    read_wheels(&mut r, stamp_ns, names)
}

fn read_wheels(
    r: &mut CdrReader<'_>,
    stamp_ns: i64,
    [left, right]: [&str; 2],
) -> Result<WheelState, CdrError> {
    // Per message, without allocating: the wheels' indices among the names, and the two
    // sequences left in place.
    let names_at = r.clone();
    let (mut left_index, mut right_index) = (None, None);
    for i in 0..r.read_len(5)? {
        let name = r.read_string()?;
        if name == left {
            left_index = left_index.or(Some(i));
        } else if name == right {
            right_index = right_index.or(Some(i));
        }
    }
    let position = r.read_f64_seq_in_place()?;
    let velocity = r.read_f64_seq_in_place()?;
    let find = |joint: &str, index: Option<usize>| -> Result<(f64, f64), CdrError> {
        let content = |reason: String| CdrError::Content { reason };
        let i = index.ok_or_else(|| {
            let names = names_at.clone().read_string_seq().unwrap_or_default();
            content(format!("joint `{joint}` missing (names: {names:?})"))
        })?;
        let angle = position
            .get(i)
            .ok_or_else(|| content(format!("joint `{joint}` has no position")))?;
        let rate = velocity
            .get(i)
            .ok_or_else(|| content(format!("joint `{joint}` has no velocity")))?;
        Ok((angle, rate))
    };
    let (left_angle_rad, left_rate_rps) = find(left, left_index)?;
    let (right_angle_rad, right_rate_rps) = find(right, right_index)?;
    Ok(WheelState {
        stamp_ns,
        left_angle_rad,
        right_angle_rad,
        left_rate_rps,
        right_rate_rps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn round_trip(message: &Message) -> Message {
        let bytes = encode_message(message).unwrap();
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        decode_message(message.topic(), &bytes).unwrap()
    }

    #[test]
    fn stamps_split_into_sec_and_nanosec() {
        assert_eq!(stamp_to_ros_time(1_500_000_001), Some((1, 500_000_001)));
        assert_eq!(stamp_to_ros_time(0), Some((0, 0)));
        assert_eq!(stamp_to_ros_time(-1), None);
        assert_eq!(stamp_to_ros_time(i64::MAX), None);
        assert_eq!(ros_time_to_stamp(1, 500_000_001), 1_500_000_001);
        assert_eq!(ros_time_to_stamp(-1, 0), -1_000_000_000);
    }

    #[test]
    fn laser_scan_layout_matches_ros() {
        let scan = LidarScan {
            stamp_ns: 2_000_000_003,
            angle_min_rad: -1.0,
            ranges_m: vec![1.5, f32::NAN],
            ..Default::default()
        };
        let bytes = encode_message(&Message::Scan(scan)).unwrap();
        // header, sec 2, nanosec 3, "laser\0" (len 6), 2 pad, 7 floats, count 2, 2 floats,
        // count 0.
        assert_eq!(&bytes[4..8], &2i32.to_le_bytes());
        assert_eq!(&bytes[8..12], &3u32.to_le_bytes());
        assert_eq!(&bytes[12..16], &6u32.to_le_bytes());
        assert_eq!(&bytes[16..22], b"laser\0");
        assert_eq!(&bytes[24..28], &(-1.0f32).to_le_bytes());
        assert_eq!(&bytes[52..56], &2u32.to_le_bytes());
        assert_eq!(&bytes[56..60], &1.5f32.to_le_bytes());
        assert_eq!(&bytes[64..68], &0u32.to_le_bytes());
        assert_eq!(bytes.len(), 68);
    }

    #[test]
    fn every_message_type_round_trips_exactly() {
        let scan = LidarScan {
            stamp_ns: 1_234_567_891,
            angle_min_rad: -std::f32::consts::PI,
            angle_max_rad: std::f32::consts::PI,
            angle_increment_rad: 0.5f32.to_radians(),
            time_increment_s: 2e-4,
            scan_time_s: 1.0 / 7.0,
            range_min_m: 0.12,
            range_max_m: 10.0,
            ranges_m: vec![1.0, f32::NAN, f32::INFINITY, 0.123_456_78, 9.999],
            intensities: vec![],
            ..Default::default()
        };
        let Message::Scan(back) = round_trip(&Message::Scan(scan.clone())) else {
            panic!("not a scan")
        };
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.ranges_m), bits(&scan.ranges_m));
        let nan_free = |s: &LidarScan| LidarScan {
            ranges_m: vec![],
            ..s.clone()
        };
        assert_eq!(nan_free(&back), nan_free(&scan));

        let imu = ImuSample {
            stamp_ns: 5,
            orientation: UnitQuaternion::from_euler_angles(0.01, -0.02, 1.3),
            orientation_covariance: ImuSample::diagonal_covariance([1e-4, 2e-4, 3e-4]),
            angular_velocity_rps: Vector3::new(0.1, -0.2, 0.3),
            angular_velocity_covariance: [0.5; 9],
            linear_acceleration_mps2: Vector3::new(0.01, 0.02, 9.81),
            linear_acceleration_covariance: [-1.0; 9],
        };
        assert_eq!(
            round_trip(&Message::Imu(Box::new(imu.clone()))),
            Message::Imu(Box::new(imu))
        );

        let wheels = WheelState {
            stamp_ns: 7_000_000_000,
            left_angle_rad: -12.5,
            right_angle_rad: 13.25,
            left_rate_rps: 5.7,
            right_rate_rps: -0.001,
        };
        assert_eq!(
            round_trip(&Message::Wheels(wheels)),
            Message::Wheels(wheels)
        );

        let pose = TruthPose {
            stamp_ns: 42,
            world_from_base: Isometry3::new(Vector3::new(1.0, -2.0, 0.035), Vector3::z() * 0.7),
        };
        assert_eq!(
            round_trip(&Message::TruthPose(pose)),
            Message::TruthPose(pose)
        );

        let hits = BeamHits {
            stamp_ns: 1_234_567_891,
            hits_m: vec![[1.0, 2.0, 3.0], [f64::NAN; 3], [-0.5, 0.25, 2.35]],
        };
        let Message::TruthHits(back) = round_trip(&Message::TruthHits(hits.clone())) else {
            panic!("not hits")
        };
        assert_eq!(back.stamp_ns, hits.stamp_ns);
        assert_eq!(back.hits_m[0], hits.hits_m[0]);
        assert!(back.hits_m[1].iter().all(|v| v.is_nan()));
        assert_eq!(back.hits_m[2], hits.hits_m[2]);
    }

    #[test]
    fn joint_states_are_found_by_name() {
        let mut w = CdrWriter::new();
        w.write_i32(1);
        w.write_u32(0);
        w.write_string("base_link");
        w.write_string_seq(&["caster", "right_wheel_joint", "left_wheel_joint"]);
        w.write_f64_seq([0.0, 2.0, 1.0].into_iter());
        w.write_f64_seq([0.0, 20.0, 10.0].into_iter());
        w.write_f64_seq(std::iter::empty());
        let Message::Wheels(wheels) = decode_message(Topic::JointStates, &w.into_bytes()).unwrap()
        else {
            panic!("not wheels")
        };
        assert_eq!(wheels.left_angle_rad, 1.0);
        assert_eq!(wheels.right_rate_rps, 20.0);

        let mut w = CdrWriter::new();
        w.write_i32(1);
        w.write_u32(0);
        w.write_string("base_link");
        w.write_string_seq(&["left_wheel_joint"]);
        w.write_f64_seq([1.0].into_iter());
        w.write_f64_seq([1.0].into_iter());
        w.write_f64_seq(std::iter::empty());
        let err = decode_message(Topic::JointStates, &w.into_bytes()).unwrap_err();
        assert!(err.to_string().contains("right_wheel_joint"), "{err}");
    }

    #[test]
    fn negative_stamps_do_not_encode() {
        let wheels = WheelState {
            stamp_ns: -1,
            ..Default::default()
        };
        assert_eq!(
            encode_message(&Message::Wheels(wheels)),
            Err(CdrError::StampOutOfRange { stamp_ns: -1 })
        );
    }

    #[test]
    fn truncated_messages_are_errors_not_panics() {
        let scan = LidarScan {
            ranges_m: vec![1.0; 10],
            ..Default::default()
        };
        let bytes = encode_message(&Message::Scan(scan)).unwrap();
        for cut in 0..bytes.len() {
            assert!(
                decode_message(Topic::Scan, &bytes[..cut]).is_err(),
                "cut {cut}"
            );
        }
    }
}
