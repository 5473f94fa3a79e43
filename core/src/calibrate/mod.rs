//! Mount calibration from a circle drive (paper §4, Eqs. 15–17), automatic and with its
//! uncertainty.
//!
//! On a circle every surface is seen twice, once by each half of the vertical scan (the
//! beams pointing into the circle and those pointing out). A wrong mount makes the two
//! reconstructions disagree; the mount angles that make them agree are the estimate.
//! The default cost ([`CostKind::Planes`], the planar constraints of So et al. 2013) segments
//! both views together into large planes by RANSAC, assigns each beam to the plane its
//! ray hits, and solves the angles and the planes jointly by Levenberg–Marquardt under a
//! robust loss, re-segmenting in an outer loop with a shrinking gate; each residual then
//! carries one beam's range noise, zero-mean. The costs between the two views
//! (patch-to-plane, and the paper's point pairs) remain for comparison. Every fit
//! reports σ of each angle and whether the drive determines it.
//!
//! The estimated trajectory is not exact: its heading drifts by mrad and its distances
//! carry the odometry's scale error, which on a circle bias the angles by as much as the
//! mount error itself. So the planar cost, once converged on the trajectory as given,
//! solves a low-order correction of the trajectory with the angles (`drift`: heading and
//! distance scale piecewise linear in time, the path dead-reckoned along the heading, as
//! a differential-drive base moves); its σ then include what the trajectory's freedom
//! costs. `CalibrationConfig::trajectory_knot_s = None` trusts the trajectory as given.

mod correspond;
pub(crate) mod drift;
pub(crate) mod drift_solve;
mod error;
mod joint;
mod planar;
mod posed_beam;
mod problem;
mod report;
mod residual;
pub(crate) mod rng;
pub(crate) mod segment;
mod solve;

pub use error::CalibrationError;
pub use posed_beam::{PosedBeam, View};
pub use report::{CalibrationReport, IterationRecord, Observability, TrajectoryCorrection};
pub use residual::{LocalPlane, PointOnPlane, PointPair, PointToPlane};
pub use solve::{CalibrationConfig, CostKind, calibrate_mount};
