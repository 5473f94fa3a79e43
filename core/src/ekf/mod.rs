//! Fusion of wheel odometry and the IMU (paper Eqs. 5–10, with the corrections of `docs/model.md`): an
//! extended Kalman filter, or wheel odometry alone behind the same interface.

mod attitude;
mod config;
mod filter;
mod motion_model;
mod slip;
mod smoother;
mod stats;
mod turns;

pub use attitude::{AttitudeFilter, AttitudeNoise, RESET_AFTER, base_from_imu, base_roll_pitch};
pub use config::{EkfConfig, FusionMode};
pub use filter::{Ekf, EkfState};
pub use motion_model::{
    ControlJacobian, STATE_DIM, StateJacobian, StateMatrix, StateVector, WheelIncrement,
    predict_mean, prediction_jacobians,
};
pub use slip::{SlipConfig, SlipStats};
pub use stats::{EkfStats, SensorCounts};
