//! The `ros2msg` schema texts of the recording's channels.
//!
//! Each text is the message's own definition followed by the definitions of every type
//! it uses, each after a line of 80 `=` and a `MSG: pkg/Type` line, the concatenated form
//! rosbag2 writes and Foxglove, `mcap-ros2-support` and rerun parse. Field names and
//! types are those of the ROS 2 (Humble and later) definitions; comments are left out.

use crate::sensor::Topic;

/// The message encoding of every channel (MCAP registry: `cdr`).
pub const MESSAGE_ENCODING: &str = "cdr";

/// The schema encoding of every schema (MCAP registry: `ros2msg`).
pub const SCHEMA_ENCODING: &str = "ros2msg";

/// The MCAP profile of a recording (MCAP registry: `ros2`).
pub const PROFILE: &str = "ros2";

macro_rules! separator {
    () => {
        "================================================================================\n"
    };
}

macro_rules! time_def {
    () => {
        concat!(
            separator!(),
            "MSG: builtin_interfaces/Time\n",
            "int32 sec\n",
            "uint32 nanosec\n",
        )
    };
}

macro_rules! header_def {
    () => {
        concat!(
            separator!(),
            "MSG: std_msgs/Header\n",
            "builtin_interfaces/Time stamp\n",
            "string frame_id\n",
        )
    };
}

macro_rules! quaternion_def {
    () => {
        concat!(
            separator!(),
            "MSG: geometry_msgs/Quaternion\n",
            "float64 x 0\n",
            "float64 y 0\n",
            "float64 z 0\n",
            "float64 w 1\n",
        )
    };
}

/// `sensor_msgs/msg/LaserScan`.
pub const LASER_SCAN: &str = concat!(
    "std_msgs/Header header\n",
    "float32 angle_min\n",
    "float32 angle_max\n",
    "float32 angle_increment\n",
    "float32 time_increment\n",
    "float32 scan_time\n",
    "float32 range_min\n",
    "float32 range_max\n",
    "float32[] ranges\n",
    "float32[] intensities\n",
    header_def!(),
    time_def!(),
);

/// `sensor_msgs/msg/PointCloud2`.
pub const POINT_CLOUD2: &str = concat!(
    "std_msgs/Header header\n",
    "uint32 height\n",
    "uint32 width\n",
    "sensor_msgs/PointField[] fields\n",
    "bool is_bigendian\n",
    "uint32 point_step\n",
    "uint32 row_step\n",
    "uint8[] data\n",
    "bool is_dense\n",
    header_def!(),
    time_def!(),
    separator!(),
    "MSG: sensor_msgs/PointField\n",
    "uint8 INT8 = 1\n",
    "uint8 UINT8 = 2\n",
    "uint8 INT16 = 3\n",
    "uint8 UINT16 = 4\n",
    "uint8 INT32 = 5\n",
    "uint8 UINT32 = 6\n",
    "uint8 FLOAT32 = 7\n",
    "uint8 FLOAT64 = 8\n",
    "string name\n",
    "uint32 offset\n",
    "uint8 datatype\n",
    "uint32 count\n",
);

/// `sensor_msgs/msg/Imu`.
pub const IMU: &str = concat!(
    "std_msgs/Header header\n",
    "geometry_msgs/Quaternion orientation\n",
    "float64[9] orientation_covariance\n",
    "geometry_msgs/Vector3 angular_velocity\n",
    "float64[9] angular_velocity_covariance\n",
    "geometry_msgs/Vector3 linear_acceleration\n",
    "float64[9] linear_acceleration_covariance\n",
    header_def!(),
    time_def!(),
    quaternion_def!(),
    separator!(),
    "MSG: geometry_msgs/Vector3\n",
    "float64 x\n",
    "float64 y\n",
    "float64 z\n",
);

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: &str = concat!(
    "std_msgs/Header header\n",
    "string[] name\n",
    "float64[] position\n",
    "float64[] velocity\n",
    "float64[] effort\n",
    header_def!(),
    time_def!(),
);

/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: &str = concat!(
    "std_msgs/Header header\n",
    "geometry_msgs/Pose pose\n",
    header_def!(),
    time_def!(),
    separator!(),
    "MSG: geometry_msgs/Pose\n",
    "geometry_msgs/Point position\n",
    "geometry_msgs/Quaternion orientation\n",
    separator!(),
    "MSG: geometry_msgs/Point\n",
    "float64 x\n",
    "float64 y\n",
    "float64 z\n",
    quaternion_def!(),
);

/// `scantwin_msgs/msg/BeamHits`: the true hit of each beam of the `/scan` message with
/// the same stamp (see [`crate::truth::BeamHits`]).
pub const BEAM_HITS: &str = concat!(
    "builtin_interfaces/Time stamp\n",
    "float64[] x_m\n",
    "float64[] y_m\n",
    "float64[] z_m\n",
    time_def!(),
);

/// The schema text of a topic's message type ([`Topic::schema_name`]).
pub fn schema_text(topic: Topic) -> &'static str {
    match topic {
        Topic::Scan => LASER_SCAN,
        Topic::ScanPoints => POINT_CLOUD2,
        Topic::Imu => IMU,
        Topic::JointStates => JOINT_STATE,
        Topic::TruthPose => POSE_STAMPED,
        Topic::TruthHits => BEAM_HITS,
    }
}

/// The `frame_id` written in a topic's `std_msgs/Header` (`None`: the type has no header).
pub fn frame_id(topic: Topic) -> Option<&'static str> {
    match topic {
        Topic::Scan | Topic::ScanPoints => Some("laser"),
        Topic::Imu => Some("imu_link"),
        Topic::JointStates => Some("base_link"),
        // The pose of base_link expressed in the world frame.
        Topic::TruthPose => Some("map"),
        Topic::TruthHits => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_dependency_is_defined_once_after_a_separator() {
        for topic in Topic::ALL {
            let text = schema_text(topic);
            let sections: Vec<&str> = text.split(separator!()).collect();
            let defined: Vec<&str> = sections[1..]
                .iter()
                .map(|s| s.lines().next().unwrap().strip_prefix("MSG: ").unwrap())
                .collect();
            let mut unique = defined.clone();
            unique.sort_unstable();
            unique.dedup();
            assert_eq!(unique.len(), defined.len(), "{topic:?}");
            // Every non-primitive field type is defined.
            for section in &sections {
                for line in section.lines().filter(|l| !l.starts_with("MSG: ")) {
                    let ty = line.split_whitespace().next().unwrap();
                    let ty = ty.split('[').next().unwrap();
                    if ty.contains('/') {
                        assert!(defined.contains(&ty), "{topic:?}: {ty} undefined");
                    }
                }
            }
        }
    }
}
