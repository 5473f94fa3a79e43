//! What the estimator may know about the robot: nominal geometry and noise figures.

use serde::{Deserialize, Serialize};

use crate::frames::{LidarMount, MountAngles};
use crate::odometry::DiffDrive;

/// How the lidar samples a revolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LidarSampling {
    /// As the X4 measures: samples at the sample rate at the head's angle of the moment
    /// (the head turning at a rate that drifts and jitters about `scan_rate_hz`), each
    /// sample's angle bent by the triangulation correction of its range, zero samples and
    /// edges as the device gives them; a revolution ends at the ring start.
    Device,
    /// A fixed grid: `round(sample_rate / scan_rate)` beams a revolution at uniform
    /// corrected angles, exactly `1 / scan_rate` apart.
    #[default]
    Grid,
}

impl LidarSampling {
    /// The name in a robot description (`"device"`, `"grid"`).
    pub fn name(self) -> &'static str {
        match self {
            LidarSampling::Device => "device",
            LidarSampling::Grid => "grid",
        }
    }

    /// The sampling of this name.
    pub fn from_name(name: &str) -> Option<Self> {
        [LidarSampling::Device, LidarSampling::Grid]
            .into_iter()
            .find(|s| s.name() == name)
    }
}

/// The 2D lidar (defaults: YDLIDAR X4 at its datasheet's 7 Hz; the device sampling's
/// figures fitted to three real captures, `docs/lidar.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LidarSpec {
    /// How a revolution is sampled.
    pub sampling: LidarSampling,
    /// Beams per second.
    pub sample_rate_hz: f64,
    /// Revolutions per second (with device sampling: the motor's set point).
    pub scan_rate_hz: f64,
    /// Device sampling: σ of the head's rate from one revolution to the next, as a
    /// fraction of the set point.
    pub rate_jitter_fraction: f64,
    /// Device sampling: σ of the head rate's slow drift (a random walk pulled back to the
    /// set point over 10 s), as a fraction of the set point.
    pub rate_drift_fraction: f64,
    /// Device sampling: probability that a revolution's ring start is missed, so the
    /// revolution runs on into the next turn.
    pub missed_ring_start_fraction: f64,
    /// Device sampling: fraction of samples without a return besides those the surfaces
    /// give (too near, too far, dark, grazing), in runs.
    pub zero_fraction: f64,
    /// Device sampling: mean length of those runs of zero samples.
    pub zero_run_length: f64,
    /// Device sampling: a sample whose true range differs from the previous sample's by
    /// more than this fraction straddles a depth edge: it has no return, or with
    /// `mixed_pixel_fraction` a mixed range between the two surfaces.
    pub edge_jump_fraction: f64,
    /// Device sampling: of the samples straddling an edge, the fraction returned as a
    /// mixed pixel rather than as no return.
    pub mixed_pixel_fraction: f64,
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
            sampling: LidarSampling::Grid,
            sample_rate_hz: 5000.0,
            scan_rate_hz: 7.0,
            rate_jitter_fraction: 0.0013,
            rate_drift_fraction: 0.002,
            missed_ring_start_fraction: 0.0,
            zero_fraction: 0.11,
            zero_run_length: 2.2,
            edge_jump_fraction: 0.07,
            mixed_pixel_fraction: 0.0,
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
