//! The planar constraint (a beam lies on a plane of the scene) and the trajectory's
//! correction solved with it: shared by the mount calibration ([`crate::calibrate`],
//! angles, correction and planes) and the refinement's plane fit
//! ([`crate::refine::fit_to_planes`], the mount held).
//!
//! - `residual`: [`PointOnPlane`] in distance and in range form with analytic Jacobians,
//!   the plane's local parametrisation [`LocalPlane`];
//! - `drift`: the correction's basis (a heading and a distance scale piecewise linear in
//!   time, the path re-integrated along the heading);
//! - `drift_solve`: the joint problem of the mount angles, the correction and the planes,
//!   solved with the planes eliminated as landmarks ([`crate::lsq`]).

mod drift;
mod drift_solve;
mod residual;

pub(crate) use drift::TrajectoryBasis;
pub(crate) use drift_solve::{DriftPrior, DriftProblem};
pub(crate) use residual::MountFrame;
pub use residual::{LocalPlane, PointOnPlane};
