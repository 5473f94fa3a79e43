//! The two wheels' angles and rates, as ROS `sensor_msgs/JointState`.

use serde::{Deserialize, Serialize};

/// The wheel encoders at one instant. Angles accumulate (they do not wrap); positive
/// rotation drives the robot forward.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelState {
    /// Time of the reading, ns.
    pub stamp_ns: i64,
    /// Left wheel angle, rad.
    pub left_angle_rad: f64,
    /// Right wheel angle, rad.
    pub right_angle_rad: f64,
    /// Left wheel rate, rad/s.
    pub left_rate_rps: f64,
    /// Right wheel rate, rad/s.
    pub right_rate_rps: f64,
}

impl WheelState {
    /// The joint names in the recording (`/joint_states`), left first.
    pub const JOINT_NAMES: [&'static str; 2] = ["left_wheel_joint", "right_wheel_joint"];
}
