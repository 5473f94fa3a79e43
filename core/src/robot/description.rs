//! What the estimator may know about the robot: nominal geometry and noise figures.

use serde::{Deserialize, Serialize};

use crate::frames::{LidarMount, MountAngles};
use crate::odometry::DiffDrive;

/// The 2D lidar (defaults: YDLIDAR X4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LidarSpec {
    /// Beams per second.
    pub sample_rate_hz: f64,
    /// Revolutions per second.
    pub scan_rate_hz: f64,
    /// Shortest valid range, m.
    pub range_min_m: f64,
    /// Longest valid range, m.
    pub range_max_m: f64,
    /// Range noise σ as a fraction of range.
    pub range_sigma_fraction: f64,
    /// Range quantisation step, m.
    pub range_step_m: f64,
}

impl Default for LidarSpec {
    fn default() -> Self {
        Self {
            sample_rate_hz: 5000.0,
            scan_rate_hz: 7.0,
            range_min_m: 0.12,
            range_max_m: 10.0,
            range_sigma_fraction: 0.01,
            range_step_m: 0.00025,
        }
    }
}

/// The IMU (defaults: HiPNUC HI219).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImuSpec {
    /// Samples per second.
    pub rate_hz: f64,
    /// Roll and pitch noise σ, rad.
    pub roll_pitch_sigma_rad: f64,
    /// Yaw noise σ, rad.
    pub yaw_sigma_rad: f64,
    /// Gyro noise σ, rad/s.
    pub gyro_sigma_rps: f64,
    /// Accelerometer noise σ, m/s².
    pub accel_sigma_mps2: f64,
}

impl Default for ImuSpec {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            roll_pitch_sigma_rad: 0.3_f64.to_radians(),
            yaw_sigma_rad: 0.5_f64.to_radians(),
            gyro_sigma_rps: 0.1_f64.to_radians(),
            accel_sigma_mps2: 0.02,
        }
    }
}

/// The wheel encoders.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EncoderSpec {
    /// Readings per second.
    pub rate_hz: f64,
    /// Encoder counts per wheel revolution.
    pub counts_per_rev: u32,
    /// Distance error σ as a fraction of distance travelled (≈ 1 % per metre).
    pub distance_sigma_fraction: f64,
}

impl Default for EncoderSpec {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            counts_per_rev: 1600,
            distance_sigma_fraction: 0.01,
        }
    }
}

/// The robot as the estimator knows it: nominal geometry and sensor figures. Stored in
/// the `scantwin.robot` metadata record of every recording.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotDescription {
    /// The drive geometry.
    pub drive: DiffDrive,
    /// The nominal lidar mount (zero angles unless calibrated).
    pub lidar_mount: LidarMount,
    /// The lidar.
    pub lidar: LidarSpec,
    /// The IMU.
    pub imu: ImuSpec,
    /// The wheel encoders.
    pub encoder: EncoderSpec,
    /// Where the IMU sits on the base (at the base origin with the base's axes unless a
    /// description says otherwise; then written, else left out, so recordings of the
    /// reference robot read and write as before).
    #[serde(default, skip_serializing_if = "ImuMount::is_default")]
    pub imu_mount: ImuMount,
}

/// The IMU's pose on the base: its origin in the base frame and its axes as roll,
/// pitch, yaw (`R = Rz(yaw) · Ry(pitch) · Rx(roll)`, URDF's convention).
///
/// Carried in the description for tools that read the recording; the estimator and
/// the simulator take the IMU's axes as the base's (a HI219 is mounted so, its x
/// forward and z up), and the position does not enter the yaw and gyro they use.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImuMount {
    /// The IMU origin in the base frame, m.
    pub xyz_m: [f64; 3],
    /// Roll, pitch, yaw of the IMU's axes in the base frame, rad.
    pub rpy_rad: [f64; 3],
}

impl ImuMount {
    /// Whether this is the default mount (origin, base axes).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

impl Default for RobotDescription {
    /// The reference robot: 35 mm wheels 0.1 m from the centre, the X4
    /// 0.15 m ahead of the axle and 0.30 m up.
    fn default() -> Self {
        Self {
            drive: DiffDrive::new(0.035, 0.1),
            lidar_mount: LidarMount::new(MountAngles::default(), [0.15, 0.0, 0.30]),
            lidar: LidarSpec::default(),
            imu: ImuSpec::default(),
            encoder: EncoderSpec::default(),
            imu_mount: ImuMount::default(),
        }
    }
}
