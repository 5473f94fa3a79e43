//! ROS 2 bags recorded by other robots: their standard messages into scantwin's.
//!
//! [`BagConverter`] is sans-IO: it is handed each message of a bag (topic, type name,
//! CDR bytes), in the bag's order, and returns scantwin [`Message`]s; the caller reads
//! the bag (MCAP or SQLite) and writes the messages into a recording. What it takes:
//!
//! | bag topic (default) | ROS 2 type | becomes |
//! | --- | --- | --- |
//! | `/scan` | `sensor_msgs/msg/LaserScan` | [`Message::Scan`] (`time_increment` 0 filled, see below) |
//! | `/scan/points` ([`BagTopics::scan_points`], when set) | `sensor_msgs/msg/PointCloud2` with `range`, `angle`, `t` | [`Message::Scan`] of samples at their own angles; `/scan` is then skipped as its summary |
//! | `/imu` | `sensor_msgs/msg/Imu` | [`Message::Imu`], rotated into the base frame by the IMU's `/tf_static` |
//! | `/joint_states` | `sensor_msgs/msg/JointState` | [`Message::Wheels`] (the two wheel joints, by name) |
//! | `/odom` | `nav_msgs/msg/Odometry` | [`Message::Wheels`]: pose increments as wheel angles, twist as wheel rates |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | the lidar's and the IMU's mount ([`StaticTransforms`]) |
//!
//! Every other message is skipped and counted by topic. A LaserScan whose
//! `time_increment` is 0 (many drivers leave it so) gets `scan_time / beams`, or, when
//! `scan_time` is 0 too, `1 / sample_rate_hz` of the robot description; both are
//! counted. Stamps are the messages' header stamps, whatever their epoch (a device's
//! boot is as good as the Unix epoch).

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use thiserror::Error;

use super::cdr::{CdrError, CdrReader};
use super::messages::{decode_joint_state, decode_message, ros_time_to_stamp};
use crate::robot::RobotDescription;
use crate::sensor::{Message, Topic, WheelState};

/// The bag's topic names and the frames and joints scantwin looks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagTopics {
    /// `sensor_msgs/msg/LaserScan`.
    pub scan: String,
    /// `sensor_msgs/msg/PointCloud2` of each scan's samples as measured (fields
    /// `range`, `angle`, `t`, as scantwin records `/scan/points`): when set, the scans
    /// come from it and the LaserScans are skipped as its summary.
    pub scan_points: Option<String>,
    /// `sensor_msgs/msg/Imu` (optional in the bag).
    pub imu: String,
    /// `sensor_msgs/msg/JointState` (this or `odom`).
    pub joint_states: String,
    /// `nav_msgs/msg/Odometry` (this or `joint_states`).
    pub odom: String,
    /// `tf2_msgs/msg/TFMessage` with the static transforms.
    pub tf_static: String,
    /// The robot's base frame in the transforms.
    pub base_frame: String,
    /// The left and right wheel joints' names in the JointState.
    pub wheel_joints: [String; 2],
}

impl Default for BagTopics {
    fn default() -> Self {
        Self {
            scan: "/scan".to_owned(),
            scan_points: None,
            imu: "/imu".to_owned(),
            joint_states: "/joint_states".to_owned(),
            odom: "/odom".to_owned(),
            tf_static: "/tf_static".to_owned(),
            base_frame: "base_link".to_owned(),
            wheel_joints: WheelState::JOINT_NAMES.map(str::to_owned),
        }
    }
}

/// The ROS 2 types scantwin reads, by their `pkg/msg/Type` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum RosType {
    /// `sensor_msgs/msg/LaserScan`.
    LaserScan,
    /// `sensor_msgs/msg/PointCloud2`.
    PointCloud2,
    /// `sensor_msgs/msg/Imu`.
    Imu,
    /// `sensor_msgs/msg/JointState`.
    JointState,
    /// `nav_msgs/msg/Odometry`.
    Odometry,
    /// `tf2_msgs/msg/TFMessage`.
    TfMessage,
}

impl RosType {
    /// The full type name.
    pub fn name(self) -> &'static str {
        match self {
            Self::LaserScan => "sensor_msgs/msg/LaserScan",
            Self::PointCloud2 => "sensor_msgs/msg/PointCloud2",
            Self::Imu => "sensor_msgs/msg/Imu",
            Self::JointState => "sensor_msgs/msg/JointState",
            Self::Odometry => "nav_msgs/msg/Odometry",
            Self::TfMessage => "tf2_msgs/msg/TFMessage",
        }
    }

    /// Whether `name` (`pkg/msg/Type` or `pkg/Type`) is this type.
    pub fn matches(self, name: &str) -> bool {
        let full = self.name();
        name == full || name == full.replace("/msg/", "/")
    }
}

/// An error in a bag's content; the caller adds the file's name.
#[derive(Debug, Error, PartialEq)]
pub enum BagError {
    /// A message does not decode as its type.
    #[error("{topic} message {index} ({type_name}): {source}")]
    Decode {
        /// The topic.
        topic: String,
        /// 0-based index of the message on its topic.
        index: u64,
        /// Its type.
        type_name: String,
        /// What the CDR decoder found.
        source: CdrError,
    },
    /// A message decodes but cannot be used.
    #[error("{topic} message {index}: {reason}")]
    Content {
        /// The topic.
        topic: String,
        /// 0-based index of the message on its topic.
        index: u64,
        /// What is wrong.
        reason: String,
    },
    /// A topic scantwin needs has another type.
    #[error("topic {topic} is `{found}`, not `{expected}`")]
    WrongType {
        /// The topic.
        topic: String,
        /// Its type in the bag.
        found: String,
        /// The type scantwin reads on it.
        expected: &'static str,
    },
    /// No transform chain from the base frame to a sensor's frame.
    #[error("no transform from `{base}` to `{frame}` on {topic} (it holds: {held})")]
    NoTransform {
        /// The transforms' topic.
        topic: String,
        /// The base frame.
        base: String,
        /// The sensor's frame.
        frame: String,
        /// The transforms found, `parent→child`, or `nothing`.
        held: String,
    },
}

/// The static transforms of a bag: `parent → child` poses (`parent_from_child`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StaticTransforms {
    edges: BTreeMap<String, (String, Isometry3<f64>)>,
}

impl StaticTransforms {
    /// Adds the transforms of one `tf2_msgs/msg/TFMessage` (a later one of the same
    /// child replaces an earlier one).
    pub fn add(&mut self, cdr: &[u8]) -> Result<(), CdrError> {
        let mut r = CdrReader::new(cdr)?;
        let count = r.read_len(8)?;
        for _ in 0..count {
            let _sec = r.read_i32()?;
            let _nanosec = r.read_u32()?;
            let parent = r.read_string()?.trim_start_matches('/').to_owned();
            let child = r.read_string()?.trim_start_matches('/').to_owned();
            let [x, y, z] = r.read_f64_array::<3>()?;
            let [qx, qy, qz, qw] = r.read_f64_array::<4>()?;
            let values = [x, y, z, qx, qy, qz, qw];
            let norm = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
            if !values.iter().all(|v| v.is_finite()) || (norm - 1.0).abs() > 1e-3 {
                return Err(CdrError::Content {
                    reason: format!(
                        "transform {parent}→{child}: not a finite translation and unit quaternion ({values:?})"
                    ),
                });
            }
            let rotation = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz));
            self.edges.insert(
                child,
                (
                    parent,
                    Isometry3::from_parts(Translation3::new(x, y, z), rotation),
                ),
            );
        }
        Ok(())
    }

    /// `base_from_frame`, composed along the chain of parents; `None` without one.
    pub fn lookup(&self, base: &str, frame: &str) -> Option<Isometry3<f64>> {
        let (base, frame) = (base.trim_start_matches('/'), frame.trim_start_matches('/'));
        let mut pose = Isometry3::identity();
        let mut at = frame;
        for _ in 0..=self.edges.len() {
            if at == base {
                return Some(pose);
            }
            let (parent, parent_from_at) = self.edges.get(at)?;
            pose = parent_from_at * pose;
            at = parent;
        }
        None
    }

    /// The transforms held, `parent→child`, for error messages.
    pub fn describe(&self) -> String {
        if self.edges.is_empty() {
            return "nothing".to_owned();
        }
        self.edges
            .iter()
            .map(|(child, (parent, _))| format!("{parent}→{child}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// What a conversion saw.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BagCounts {
    /// Messages converted per scantwin topic.
    pub converted: BTreeMap<Topic, u64>,
    /// Messages skipped, per bag topic (types and topics scantwin does not use).
    pub skipped: BTreeMap<String, u64>,
    /// LaserScans with `time_increment` 0 timed from `scan_time / beams`.
    pub scans_timed_from_scan_time: u64,
    /// LaserScans with `time_increment` and `scan_time` 0 timed from the robot
    /// description's sample rate.
    pub scans_timed_from_sample_rate: u64,
}

/// Converts a bag's messages (see the module's docs).
#[derive(Debug, Clone)]
pub struct BagConverter {
    topics: BagTopics,
    robot: RobotDescription,
    /// `base_from_imu`'s rotation, when the IMU is not aligned with the base.
    imu_rotation: Option<UnitQuaternion<f64>>,
    /// Per bag topic: messages seen.
    seen: BTreeMap<String, u64>,
    /// The last odometry pose (x, y, yaw) and the accumulated wheel angles.
    odometry: Option<([f64; 3], [f64; 2])>,
    counts: BagCounts,
}

impl BagConverter {
    /// A converter for `topics` on `robot` (its drive geometry turns odometry into wheel
    /// angles, its lidar's sample rate times scans without a time increment);
    /// `base_from_imu` rotates the IMU's readings into the base frame.
    pub fn new(
        topics: BagTopics,
        robot: RobotDescription,
        base_from_imu: Option<UnitQuaternion<f64>>,
    ) -> Self {
        let imu_rotation = base_from_imu.filter(|q| q.angle() > 1e-12);
        Self {
            topics,
            robot,
            imu_rotation,
            seen: BTreeMap::new(),
            odometry: None,
            counts: BagCounts::default(),
        }
    }

    /// What was converted and skipped so far.
    pub fn counts(&self) -> &BagCounts {
        &self.counts
    }

    /// Converts one message of topic `topic` and type `type_name`; `Ok(None)` for a
    /// message skipped (and counted).
    pub fn push(
        &mut self,
        topic: &str,
        type_name: &str,
        cdr: &[u8],
    ) -> Result<Option<Message>, BagError> {
        let index = {
            let seen = self.seen.entry(topic.to_owned()).or_insert(0);
            *seen += 1;
            *seen - 1
        };
        let points = self.topics.scan_points.as_deref();
        let want = if Some(topic) == points {
            Some(RosType::PointCloud2)
        } else if topic == self.topics.scan && points.is_some() {
            None
        } else if topic == self.topics.scan {
            Some(RosType::LaserScan)
        } else if topic == self.topics.imu {
            Some(RosType::Imu)
        } else if topic == self.topics.joint_states {
            Some(RosType::JointState)
        } else if topic == self.topics.odom {
            Some(RosType::Odometry)
        } else {
            None
        };
        let Some(want) = want else {
            *self.counts.skipped.entry(topic.to_owned()).or_insert(0) += 1;
            return Ok(None);
        };
        if !want.matches(type_name) {
            return Err(BagError::WrongType {
                topic: topic.to_owned(),
                found: type_name.to_owned(),
                expected: want.name(),
            });
        }
        let decode = |source| BagError::Decode {
            topic: topic.to_owned(),
            index,
            type_name: type_name.to_owned(),
            source,
        };
        let content = |reason: String| BagError::Content {
            topic: topic.to_owned(),
            index,
            reason,
        };
        check_stamp(cdr).map_err(decode)?;
        let message = match want {
            RosType::LaserScan => {
                let Message::Scan(mut scan) = decode_message(Topic::Scan, cdr).map_err(decode)?
                else {
                    return Err(content("not a scan".to_owned()));
                };
                if scan.ranges_m.is_empty() {
                    return Err(content("a LaserScan with no ranges".to_owned()));
                }
                for (name, value) in [
                    ("angle_min", scan.angle_min_rad),
                    ("angle_increment", scan.angle_increment_rad),
                    ("time_increment", scan.time_increment_s),
                    ("scan_time", scan.scan_time_s),
                ] {
                    if !value.is_finite() {
                        return Err(content(format!("{name} is {value}: not a number")));
                    }
                }
                if scan.angle_increment_rad == 0.0 {
                    return Err(content("angle_increment is 0".to_owned()));
                }
                if scan.time_increment_s < 0.0 {
                    // Some drivers scan clockwise with a negative increment: the beams
                    // are then timed from the last to the first; scantwin reads the time
                    // of beam 0 + i·increment, which is what the sign says.
                } else if scan.time_increment_s == 0.0 {
                    if scan.scan_time_s > 0.0 {
                        scan.time_increment_s = scan.scan_time_s / scan.ranges_m.len() as f32;
                        self.counts.scans_timed_from_scan_time += 1;
                    } else {
                        scan.time_increment_s = (1.0 / self.robot.lidar.sample_rate_hz) as f32;
                        self.counts.scans_timed_from_sample_rate += 1;
                    }
                }
                Message::Scan(scan)
            }
            RosType::PointCloud2 => {
                let message = decode_message(Topic::ScanPoints, cdr).map_err(decode)?;
                if let Message::Scan(scan) = &message
                    && scan.is_empty()
                {
                    return Err(content("a PointCloud2 with no points".to_owned()));
                }
                message
            }
            RosType::Imu => {
                let mut message = decode_message(Topic::Imu, cdr).map_err(decode)?;
                if let (Some(base_from_imu), Message::Imu(imu)) = (self.imu_rotation, &mut message)
                {
                    // world_from_base = world_from_imu · imu_from_base; vectors into base.
                    imu.orientation *= base_from_imu.inverse();
                    imu.angular_velocity_rps = base_from_imu * imu.angular_velocity_rps;
                    imu.linear_acceleration_mps2 = base_from_imu * imu.linear_acceleration_mps2;
                }
                message
            }
            RosType::JointState => {
                let [left, right] = &self.topics.wheel_joints;
                let wheels = decode_joint_state(cdr, [left, right]).map_err(decode)?;
                Message::Wheels(wheels)
            }
            RosType::Odometry => Message::Wheels(self.odometry_wheels(cdr).map_err(decode)?),
            RosType::TfMessage => return Ok(None),
        };
        *self.counts.converted.entry(message.topic()).or_insert(0) += 1;
        Ok(Some(message))
    }

    /// An Odometry message as the wheel state that drives its pose increment: the
    /// distance along the mean heading and the heading change, through the drive's
    /// wheel radius and half track; the rates from the twist.
    fn odometry_wheels(&mut self, cdr: &[u8]) -> Result<WheelState, CdrError> {
        let mut r = CdrReader::new(cdr)?;
        let stamp_ns = ros_time_to_stamp(r.read_i32()?, r.read_u32()?);
        let _frame = r.read_string()?;
        let _child = r.read_string()?;
        let [x, y, _z] = r.read_f64_array::<3>()?;
        let [qx, qy, qz, qw] = r.read_f64_array::<4>()?;
        let _pose_covariance = r.read_f64_array::<36>()?;
        let [vx, _vy, _vz] = r.read_f64_array::<3>()?;
        let [_wx, _wy, wz] = r.read_f64_array::<3>()?;
        if ![x, y, qx, qy, qz, qw, vx, wz].iter().all(|v| v.is_finite()) {
            return Err(CdrError::Content {
                reason: "pose or twist is not finite".to_owned(),
            });
        }
        let yaw = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz))
            .euler_angles()
            .2;
        let drive = self.robot.drive;
        let (r_m, d_m) = (drive.wheel_radius_m, drive.half_track_m);
        let angles = match self.odometry {
            None => [0.0, 0.0],
            Some(([x0, y0, yaw0], [left, right])) => {
                let turn = crate::frames::wrap_angle(yaw - yaw0);
                let heading = yaw0 + turn / 2.0;
                let distance = (x - x0) * heading.cos() + (y - y0) * heading.sin();
                [
                    left + (distance - d_m * turn) / r_m,
                    right + (distance + d_m * turn) / r_m,
                ]
            }
        };
        self.odometry = Some(([x, y, yaw], angles));
        Ok(WheelState {
            stamp_ns,
            left_angle_rad: angles[0],
            right_angle_rad: angles[1],
            left_rate_rps: (vx - wz * d_m) / r_m,
            right_rate_rps: (vx + wz * d_m) / r_m,
        })
    }
}

/// The header stamp's nanoseconds must be below 1e9.
fn check_stamp(cdr: &[u8]) -> Result<(), CdrError> {
    let mut r = CdrReader::new(cdr)?;
    let _sec = r.read_i32()?;
    let nanosec = r.read_u32()?;
    if nanosec >= 1_000_000_000 {
        return Err(CdrError::Content {
            reason: format!("header stamp nanosec {nanosec} is not below 1e9"),
        });
    }
    Ok(())
}

/// The `frame_id` of a message's `std_msgs/Header`.
pub fn header_frame(cdr: &[u8]) -> Result<String, CdrError> {
    let mut r = CdrReader::new(cdr)?;
    let _sec = r.read_i32()?;
    let _nanosec = r.read_u32()?;
    Ok(r.read_string()?.trim_start_matches('/').to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::cdr::CdrWriter;
    use crate::recording::encode_message;
    use crate::sensor::LidarScan;
    use nalgebra::Vector3;

    fn scan_bytes(time_increment_s: f32, scan_time_s: f32, ranges: usize) -> Vec<u8> {
        encode_message(&Message::Scan(LidarScan {
            stamp_ns: 5_000_000_000,
            angle_min_rad: -1.0,
            angle_max_rad: 1.0,
            angle_increment_rad: 0.01,
            time_increment_s,
            scan_time_s,
            range_min_m: 0.1,
            range_max_m: 10.0,
            ranges_m: vec![1.0; ranges],
            intensities: vec![],
            ..Default::default()
        }))
        .unwrap()
    }

    #[test]
    fn scans_without_a_time_increment_are_timed_and_counted() {
        let mut converter =
            BagConverter::new(BagTopics::default(), RobotDescription::default(), None);
        let type_name = "sensor_msgs/msg/LaserScan";
        let Some(Message::Scan(scan)) = converter
            .push("/scan", type_name, &scan_bytes(0.0, 0.1, 500))
            .unwrap()
        else {
            panic!("a scan")
        };
        assert_eq!(scan.time_increment_s, 0.1 / 500.0);
        let Some(Message::Scan(scan)) = converter
            .push("/scan", type_name, &scan_bytes(0.0, 0.0, 500))
            .unwrap()
        else {
            panic!("a scan")
        };
        assert_eq!(scan.time_increment_s, (1.0 / 5000.0) as f32);
        assert_eq!(converter.counts().scans_timed_from_scan_time, 1);
        assert_eq!(converter.counts().scans_timed_from_sample_rate, 1);
        let err = converter
            .push("/scan", type_name, &scan_bytes(0.0, 0.1, 0))
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "/scan message 2: a LaserScan with no ranges"
        );
        let err = converter
            .push("/scan", type_name, &scan_bytes(f32::NAN, 0.1, 3))
            .unwrap_err();
        assert!(err.to_string().contains("time_increment is NaN"), "{err}");
        let err = converter
            .push("/scan", "std_msgs/msg/String", &scan_bytes(0.0, 0.1, 3))
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "topic /scan is `std_msgs/msg/String`, not `sensor_msgs/msg/LaserScan`"
        );
        assert_eq!(
            converter
                .push("/camera", "sensor_msgs/msg/Image", b"")
                .unwrap(),
            None
        );
        assert_eq!(converter.counts().skipped.get("/camera"), Some(&1));
    }

    fn odometry_bytes(stamp_s: i32, x: f64, y: f64, yaw: f64, v: f64, w: f64) -> Vec<u8> {
        let mut c = CdrWriter::new();
        c.write_i32(stamp_s);
        c.write_u32(0);
        c.write_string("odom");
        c.write_string("base_link");
        c.write_f64_array(&[x, y, 0.0]);
        c.write_f64_array(&[0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()]);
        c.write_f64_array(&[0.0; 36]);
        c.write_f64_array(&[v, 0.0, 0.0]);
        c.write_f64_array(&[0.0, 0.0, w]);
        c.write_f64_array(&[0.0; 36]);
        c.into_bytes()
    }

    #[test]
    fn odometry_becomes_the_wheel_angles_of_its_increments() {
        let robot = RobotDescription::default();
        let mut converter = BagConverter::new(BagTopics::default(), robot, None);
        let t = "nav_msgs/msg/Odometry";
        converter
            .push("/odom", t, &odometry_bytes(1, 0.0, 0.0, 0.0, 0.2, 0.0))
            .unwrap();
        // 0.5 m straight ahead, then a quarter turn on the spot.
        let Some(Message::Wheels(a)) = converter
            .push("/odom", t, &odometry_bytes(2, 0.5, 0.0, 0.0, 0.2, 0.0))
            .unwrap()
        else {
            panic!()
        };
        let r = robot.drive.wheel_radius_m;
        assert!(
            (a.left_angle_rad - 0.5 / r).abs() < 1e-12
                && (a.right_angle_rad - 0.5 / r).abs() < 1e-12
        );
        assert!((a.left_rate_rps - 0.2 / r).abs() < 1e-12);
        let turn = std::f64::consts::FRAC_PI_2;
        let Some(Message::Wheels(b)) = converter
            .push("/odom", t, &odometry_bytes(3, 0.5, 0.0, turn, 0.0, 1.0))
            .unwrap()
        else {
            panic!()
        };
        let arc = robot.drive.half_track_m * turn / r;
        assert!((b.right_angle_rad - a.right_angle_rad - arc).abs() < 1e-12);
        assert!((b.left_angle_rad - a.left_angle_rad + arc).abs() < 1e-12);
    }

    #[test]
    fn transforms_compose_along_the_chain_and_name_what_they_hold() {
        let mut c = CdrWriter::new();
        c.write_len(2);
        for (parent, child, x) in [("base_link", "mast", 0.1), ("/mast", "laser", 0.05)] {
            c.write_i32(0);
            c.write_u32(0);
            c.write_string(parent);
            c.write_string(child);
            c.write_f64_array(&[x, 0.0, 0.2]);
            c.write_f64_array(&[0.0, 0.0, 0.0, 1.0]);
        }
        let mut tf = StaticTransforms::default();
        tf.add(&c.into_bytes()).unwrap();
        let t = tf.lookup("base_link", "laser").unwrap().translation.vector;
        assert!((t - Vector3::new(0.15, 0.0, 0.4)).norm() < 1e-12);
        assert!(tf.lookup("base_link", "imu_link").is_none());
        assert_eq!(tf.describe(), "mast→laser, base_link→mast");
        assert!(StaticTransforms::default().add(&[0, 1, 0, 0, 9]).is_err());
    }
}
