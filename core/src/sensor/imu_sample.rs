//! One IMU sample, as ROS `sensor_msgs/Imu`.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// One IMU sample in the IMU's body frame (taken parallel to the base frame).
///
/// Covariances are row-major 3×3 about x, y, z; ROS's convention holds: a first
/// element of −1 means "not provided".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    /// Time of the sample, ns.
    pub stamp_ns: i64,
    /// Orientation, world from IMU.
    pub orientation: UnitQuaternion<f64>,
    /// Covariance of the orientation (roll, pitch, yaw), rad².
    pub orientation_covariance: [f64; 9],
    /// Angular velocity, rad/s.
    pub angular_velocity_rps: Vector3<f64>,
    /// Covariance of the angular velocity, (rad/s)².
    pub angular_velocity_covariance: [f64; 9],
    /// Linear acceleration including gravity reaction (+9.81 on z at rest), m/s².
    pub linear_acceleration_mps2: Vector3<f64>,
    /// Covariance of the linear acceleration, (m/s²)².
    pub linear_acceleration_covariance: [f64; 9],
}

impl ImuSample {
    /// Roll, pitch and yaw of the orientation (Rz(yaw)·Ry(pitch)·Rx(roll)), rad.
    pub fn roll_pitch_yaw_rad(&self) -> (f64, f64, f64) {
        self.orientation.euler_angles()
    }

    /// A diagonal covariance with the given variances.
    pub fn diagonal_covariance(variances: [f64; 3]) -> [f64; 9] {
        [
            variances[0],
            0.0,
            0.0,
            0.0,
            variances[1],
            0.0,
            0.0,
            0.0,
            variances[2],
        ]
    }
}
