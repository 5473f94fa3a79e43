//! Sensor messages: plain timestamped structs in SI units on one clock (`stamp_ns`).
//!
//! sim synthesises them and hw decodes them; the estimator cannot tell which fed it.
//! Ground truth travels separately ([`crate::truth`]) and is never read by estimators.

mod imu_sample;
mod lidar_scan;
mod message;
mod triangulation;
mod wheel_state;

pub use imu_sample::ImuSample;
pub use lidar_scan::LidarScan;
pub use message::{Message, Topic};
pub use triangulation::triangulation_correction_rad;
pub use wheel_state::WheelState;
