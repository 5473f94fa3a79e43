//! What the filter did with each sensor's readings.

use serde::Serialize;

use super::SlipStats;

/// Counts for one sensor (or one component of a sensor's message).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct SensorCounts {
    /// Readings used.
    pub accepted: u64,
    /// Rejected by the Mahalanobis gate.
    pub gated: u64,
    /// Dropped for a NaN or infinite component.
    pub non_finite: u64,
    /// Rejected: not newer than the sensor's previous reading.
    pub backwards: u64,
    /// Dropped: older than the filter's time, or waited too long for the wheels, or
    /// still waiting when the stream ended.
    pub stale: u64,
    /// Ignored by the mode (odometry-only ignores the IMU) or disabled by the config.
    pub ignored: u64,
}

/// Per-sensor counts of [`super::Ekf`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EkfStats {
    /// Wheel readings (the prediction).
    pub wheels: SensorCounts,
    /// IMU messages as a whole (time order, waiting for the wheels).
    pub imu: SensorCounts,
    /// The yaw component of IMU messages.
    pub yaw: SensorCounts,
    /// The gyro z-rate component of IMU messages.
    pub gyro: SensorCounts,
    /// The roll and pitch of IMU messages' orientation (`gated`: attitude jumps).
    pub attitude: SensorCounts,
    /// Restarts of the attitude after a lasting jump ([`super::RESET_AFTER`]
    /// rejections in a row).
    pub attitude_resets: u64,
    /// Whole turns that observed the odometry scale (`gated`: rejected by
    /// [`super::EkfConfig::turn_gate_chi2`]).
    pub turns: SensorCounts,
    /// Slip bursts taken off the wheels ([`super::EkfConfig::slip_correction`]).
    pub slip: SlipStats,
    /// Poses emitted.
    pub poses: u64,
}
