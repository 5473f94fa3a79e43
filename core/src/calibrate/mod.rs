//! Mount calibration from a circle drive (paper §4, Eqs. 15–17), automatic and with its
//! uncertainty.
//!
//! On a circle every surface is seen twice, once by each half of the vertical scan (the
//! beams pointing into the circle and those pointing out). A wrong mount makes the two
//! reconstructions disagree; the mount angles that make them agree are the estimate.
//! The cost ([`CostKind::Planes`], the planar constraints of So et al. 2013) segments both
//! views together into large planes by RANSAC, assigns each beam to the plane its ray
//! hits, and solves the angles and the planes jointly by Levenberg–Marquardt under a
//! robust loss (the toolkit of [`crate::lsq`], the planes eliminated as landmark blocks),
//! re-segmenting in an outer loop with a shrinking gate; each residual then carries one
//! beam's range noise, zero-mean. Every fit reports σ of each angle and whether the
//! drive determines it.
//!
//! The estimated trajectory is not exact: its heading drifts by mrad and its distances
//! carry the odometry's scale error, which on a circle bias the angles by as much as the
//! mount error itself. So the planar cost, once converged on the trajectory as given,
//! solves a low-order correction of the trajectory with the angles (`drift`: heading and
//! distance scale piecewise linear in time, the path dead-reckoned along the heading, as
//! a differential-drive base moves); its σ then include what the trajectory's freedom
//! costs. `CalibrationConfig::trajectory_knot_s = None` trusts the trajectory as given.
//!
//! The trajectory to start from is best not the filter's: [`gyro_odometry`] dead-reckons
//! the drive from the gyro's heading and the wheels' distance, whose errors over a minute
//! are a heading ramp, the gyro's noise walk and a nearly constant scale — what the
//! correction models, under the priors of [`CalibrationConfig::for_gyro_odometry`].
//!
//! How well yaw is determined depends on the circle: a yaw moves the points of a wall
//! by an amount that grows with how far the lidar travels along it between the two
//! views. With the X4's 1 % range noise the paper's r = 0.83 m circle leaves σ(α) ≈
//! 0.7 mrad even with the true trajectory, a r = 1.8 m circle in the same room
//! ≈ 0.25 mrad (the `calibration-wide` scene).

mod config;
mod error;
mod gyro_odometry;
mod joint;
pub mod odometry;
mod planar;
mod posed_beam;
mod report;
pub(crate) mod segment;
mod solve;
mod uncertainty;

pub use crate::planar_constraint::{LocalPlane, PointOnPlane};
pub use config::{CalibrationConfig, CostKind};
pub use error::CalibrationError;
pub use gyro_odometry::{GyroOdometryInfo, GyroRate, gyro_odometry};
pub use posed_beam::{PosedBeam, View};
pub use report::{CalibrationReport, HeadingScaleCorrection, IterationRecord, Observability};
pub use solve::calibrate_mount;
