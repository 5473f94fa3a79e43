//! The filter's settings, by default taken from the robot description.

use serde::{Deserialize, Serialize};

use super::SlipConfig;
use crate::frames::PlanarPose;
use crate::robot::RobotDescription;

/// Which estimator runs behind [`super::Ekf`]'s interface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FusionMode {
    /// Wheel odometry predicts, IMU yaw and gyro rate update.
    #[default]
    Ekf,
    /// Wheel odometry alone (dead reckoning, with its growing covariance); IMU samples
    /// are counted and ignored.
    Odometry,
}

/// Settings of [`super::Ekf`].
///
/// Noise model: each wheel's rolled distance `Δ` has variance
/// `(distance_sigma_fraction)² · |Δ| · 1 m` ("σ ≈ 1 % per metre": errors accrue as a
/// random walk in distance), the two wheels independent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EkfConfig {
    /// Estimator.
    pub mode: FusionMode,
    /// The pose at the first wheel reading: the world frame's placement. Default
    /// identity (the world frame is the start pose).
    pub start_pose: PlanarPose,
    /// Wheel distance σ as a fraction of distance, per √metre (see above).
    pub distance_sigma_fraction: f64,
    /// σ of one IMU yaw reading, rad.
    pub yaw_sigma_rad: f64,
    /// σ of one gyro z-rate reading, rad/s.
    pub gyro_sigma_rps: f64,
    /// Prior σ of the gyro's z bias, rad/s.
    pub gyro_bias_sigma_rps: f64,
    /// Random walk of the gyro bias, rad/s per √s.
    pub gyro_bias_walk_rps_per_sqrt_s: f64,
    /// Estimate the offset of the IMU's yaw zero (otherwise it stays at its first
    /// reading's value, and that reading's noise becomes a constant heading bias).
    pub estimate_yaw_offset: bool,
    /// Random walk of the IMU's yaw offset (yaw drift), rad per √s.
    pub yaw_offset_walk_rad_per_sqrt_s: f64,
    /// Estimate the odometry scale k (ground distance = k × encoder distance, both
    /// wheels; otherwise k is held at exactly 1). [`FusionMode::Odometry`] always holds
    /// it at 1.
    pub estimate_odometry_scale: bool,
    /// Prior σ of k about 1: what slip and the tyres' rolling radius may do to the
    /// encoders' distance (a few per cent on a hard floor).
    pub odometry_scale_sigma: f64,
    /// Random walk of k per √metre of wheel travel (the floor and the load change).
    pub odometry_scale_walk_per_sqrt_m: f64,
    /// Observe k from whole turns (`turns.rs`) instead of from every yaw and gyro
    /// reading (whose Jacobian, at the encoders' quantised rotation, draws k down along
    /// straights). Off by default: with only the turns observing it, k is known to
    /// ≈ 1.7 % a turn under the wheels' 1 %/√m noise, and the reference robot's lab
    /// maps worse (`docs/model.md`); on a base whose quantisation dominates (0.10 m
    /// wheels) it maps ten times better.
    pub odometry_scale_from_turns: bool,
    /// With [`Self::odometry_scale_from_turns`]: a turn is under way while the
    /// gyro's heading rate, less its bias, exceeds this, rad/s. 1°/s is ten σ of the
    /// HI219's gyro noise: a straight does not start one.
    pub turn_rate_rps: f64,
    /// The smallest turn that observes k, rad: over 0.5 rad the encoders' quantisation
    /// (one count of either wheel at each end, ≈ 1 mrad) is 2·10⁻³ of the turn, so its
    /// errors-in-variables bias on k, `(σ/A)²`, is under 10⁻⁵.
    pub turn_min_rad: f64,
    /// χ² gate of a turn's observation of k (one degree of freedom).
    pub turn_gate_chi2: f64,
    /// Take slip bursts off the wheel that over-read, told by the gyro (`slip.rs`);
    /// `None`: the wheels as measured. Needs the gyro ([`Self::use_gyro`]).
    pub slip_correction: Option<SlipConfig>,
    /// Use IMU yaw updates.
    pub use_yaw: bool,
    /// Use gyro rate updates.
    pub use_gyro: bool,
    /// Estimate the gyro bias (otherwise it is held at exactly zero).
    pub estimate_gyro_bias: bool,
    /// Mahalanobis gate of the yaw update: innovations with `ν²/S` above it are
    /// rejected (χ² with one degree of freedom; 10.83 is p = 0.001).
    pub yaw_gate_chi2: f64,
    /// Mahalanobis gate of the gyro update (χ², one degree of freedom).
    pub gyro_gate_chi2: f64,
    /// 3D poses from the IMU's attitude ([`super::AttitudeFilter`]): the base's roll
    /// and pitch from the IMU's orientation, the wheels' distance integrated along
    /// them (height, and the horizontal part of the distance and of the turn), every
    /// pose with its Z, roll and pitch. Off, or while no finite orientation has come:
    /// planar poses (Z, roll and pitch stay at the start pose's).
    pub imu_attitude: bool,
    /// The chassis' roll and pitch at rest on a level floor, rad (on its wheels and
    /// caster it does not sit exactly level; `calibrate` measures it with the IMU over
    /// the circle drive, `CAL.toml`'s `resting_roll_pitch_rad`). The wheels roll along
    /// the floor, so the height and the tilt of travel come from the attitude less
    /// this; the poses keep the chassis' whole attitude.
    pub resting_roll_pitch_rad: [f64; 2],
    /// Random walk of roll and pitch beyond the gyro's noise, rad/√s (what the gyro's
    /// samples miss of a jolt): with the HI219's figures the filtered attitude's σ is
    /// then ≈ 0.7 mrad, its time constant ≈ 0.5 s.
    pub attitude_walk_rad_per_sqrt_s: f64,
    /// σ of one roll or pitch reading of the IMU's orientation, rad.
    pub roll_pitch_sigma_rad: f64,
    /// χ² gate of a roll/pitch reading against the gyro-carried attitude (two degrees
    /// of freedom): a reading beyond it is an attitude jump, rejected and counted.
    /// 27.63 is p = 10⁻⁶: a sound reading is rejected by chance once in 10⁶ samples
    /// (2.8 h at 100 Hz), a jump of 5 σ in either angle always.
    pub attitude_gate_chi2: f64,
    /// Longest an IMU sample waits for the wheel reading that brackets it, ns; older
    /// waiting samples are dropped (and counted) so memory stays bounded when the
    /// wheels fall silent.
    pub max_imu_wait_ns: i64,
}

impl EkfConfig {
    /// The EKF with the figures of `robot` and the defaults above.
    pub fn from_robot(robot: &RobotDescription) -> Self {
        Self {
            mode: FusionMode::Ekf,
            start_pose: PlanarPose::default(),
            distance_sigma_fraction: robot.encoder.distance_sigma_fraction,
            yaw_sigma_rad: robot.imu.yaw_sigma_rad,
            gyro_sigma_rps: robot.imu.gyro_sigma_rps,
            gyro_bias_sigma_rps: 1.0_f64.to_radians(),
            gyro_bias_walk_rps_per_sqrt_s: 0.01_f64.to_radians(),
            estimate_yaw_offset: true,
            yaw_offset_walk_rad_per_sqrt_s: 0.0,
            estimate_odometry_scale: true,
            odometry_scale_sigma: 0.05,
            odometry_scale_walk_per_sqrt_m: 0.001,
            odometry_scale_from_turns: false,
            turn_rate_rps: 1.0_f64.to_radians(),
            turn_min_rad: 0.5,
            turn_gate_chi2: 10.83,
            slip_correction: Some(SlipConfig::for_encoders(
                robot.drive.wheel_radius_m,
                robot.encoder.counts_per_rev,
            )),
            use_yaw: true,
            use_gyro: true,
            estimate_gyro_bias: true,
            yaw_gate_chi2: 10.83,
            gyro_gate_chi2: 10.83,
            imu_attitude: true,
            resting_roll_pitch_rad: [0.0; 2],
            attitude_walk_rad_per_sqrt_s: 1e-3,
            roll_pitch_sigma_rad: robot.imu.roll_pitch_sigma_rad,
            attitude_gate_chi2: 27.63,
            max_imu_wait_ns: 200_000_000,
        }
    }

    /// The same settings with another mode.
    pub fn with_mode(self, mode: FusionMode) -> Self {
        Self { mode, ..self }
    }
}

impl Default for EkfConfig {
    fn default() -> Self {
        Self::from_robot(&RobotDescription::default())
    }
}
