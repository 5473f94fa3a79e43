//! One message of a recording, sensor or truth, tagged by its topic.

use crate::sensor::{ImuSample, LidarScan, WheelState};
use crate::truth::{BeamHits, TruthPose};

/// The topics of a recording (`docs/formats.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `/scan`, `sensor_msgs/msg/LaserScan`.
    Scan,
    /// `/scan/points`, `sensor_msgs/msg/PointCloud2`: a scan of samples at their own
    /// angles and times, kept as measured (its `/scan` is the grid summary for viewers).
    ScanPoints,
    /// `/imu`, `sensor_msgs/msg/Imu`.
    Imu,
    /// `/joint_states`, `sensor_msgs/msg/JointState`.
    JointStates,
    /// `/truth/pose`, `geometry_msgs/msg/PoseStamped` (simulations only).
    TruthPose,
    /// `/truth/hits`, `scantwin_msgs/msg/BeamHits` (simulations only).
    TruthHits,
}

impl Topic {
    /// Every topic, in a fixed order.
    pub const ALL: [Topic; 6] = [
        Topic::Scan,
        Topic::ScanPoints,
        Topic::Imu,
        Topic::JointStates,
        Topic::TruthPose,
        Topic::TruthHits,
    ];

    /// The topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Scan => "/scan",
            Topic::ScanPoints => "/scan/points",
            Topic::Imu => "/imu",
            Topic::JointStates => "/joint_states",
            Topic::TruthPose => "/truth/pose",
            Topic::TruthHits => "/truth/hits",
        }
    }

    /// The ROS 2 message type.
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Scan => "sensor_msgs/msg/LaserScan",
            Topic::ScanPoints => "sensor_msgs/msg/PointCloud2",
            Topic::Imu => "sensor_msgs/msg/Imu",
            Topic::JointStates => "sensor_msgs/msg/JointState",
            Topic::TruthPose => "geometry_msgs/msg/PoseStamped",
            Topic::TruthHits => "scantwin_msgs/msg/BeamHits",
        }
    }

    /// The topic with this name.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// One message of a recording.
///
/// The IMU sample is boxed: with its three covariances it is ~300 bytes, four times the
/// other variants, and messages move by value through the recording reader's and the
/// collator's reorder heaps, so an unboxed sample made every message that large and
/// every move of one a copy of it (one allocation per sample costs less).
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// A lidar revolution.
    Scan(LidarScan),
    /// An IMU sample.
    Imu(Box<ImuSample>),
    /// A wheel-encoder reading.
    Wheels(WheelState),
    /// The true pose of the base (simulations only).
    TruthPose(TruthPose),
    /// The true hit point of each beam of one scan (simulations only).
    TruthHits(BeamHits),
}

impl Message {
    /// The message's time stamp, ns.
    pub fn stamp_ns(&self) -> i64 {
        match self {
            Message::Scan(m) => m.stamp_ns,
            Message::Imu(m) => m.stamp_ns,
            Message::Wheels(m) => m.stamp_ns,
            Message::TruthPose(m) => m.stamp_ns,
            Message::TruthHits(m) => m.stamp_ns,
        }
    }

    /// The topic the message travels on (a scan of samples at their own angles also
    /// travels on [`Topic::ScanPoints`]).
    pub fn topic(&self) -> Topic {
        match self {
            Message::Scan(_) => Topic::Scan,
            Message::Imu(_) => Topic::Imu,
            Message::Wheels(_) => Topic::JointStates,
            Message::TruthPose(_) => Topic::TruthPose,
            Message::TruthHits(_) => Topic::TruthHits,
        }
    }
}
