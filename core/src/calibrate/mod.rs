//! Mount calibration from a circle drive (paper §4, Eqs. 15–17), automatic and with its
//! uncertainty.
//!
//! On a circle every surface is seen twice, once by each half of the vertical scan (the
//! beams pointing into the circle and those pointing out). A wrong mount makes the two
//! reconstructions disagree; the mount angles that make them agree are the estimate.
//! Correspondences are found automatically (nearest neighbour, point-to-plane), the
//! angles are fitted with Levenberg–Marquardt under a robust loss, re-associated in an
//! outer loop, and the fit reports σ of each angle and whether the drive determines it.

mod correspond;
mod error;
mod posed_beam;
mod problem;
mod report;
mod residual;
mod solve;

pub use error::CalibrationError;
pub use posed_beam::{PosedBeam, View};
pub use report::{CalibrationReport, IterationRecord, Observability};
pub use residual::{PointPair, PointToPlane};
pub use solve::{CalibrationConfig, CostKind, calibrate_mount};
