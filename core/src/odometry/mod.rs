//! Differential-drive wheel odometry with the corrected kinematics of `docs/model.md`.

mod diff_drive;

pub use diff_drive::{DiffDrive, WheelOdometry, integrate_arc};
