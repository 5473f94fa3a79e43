//! Drift correction: the estimator's trajectory cut into rigid submaps, registered to
//! each other where their clouds overlap (planar point-to-plane ICP with checks), a
//! pose graph over the submap anchors, and the correction of every pose; then the
//! corrected trajectory fitted to the room's large planes ([`fit_to_planes`]).
//!
//! ```text
//!  poses + points ─► build_submaps ─► overlap candidates ─► register_planar (ICP)
//!                                                              │ checks: inliers, RMS,
//!                                                              │ degeneracy, χ² vs EKF
//!  AnchorCorrection ◄── PoseGraph::optimize ◄── odometry + registration edges
//!          │
//!          ▼
//!  fit_to_planes: RANSAC planes ─► assign beams ─► planes + heading correction (LM)
//! ```

mod correction;
mod icp;
mod plane_cloud;
mod plane_fit;
mod pose2;
mod pose_graph;
mod refiner;
mod report;
mod submap;

#[cfg(test)]
pub(crate) mod tests;

pub use correction::{AnchorCorrection, CorrectedAnchor};
pub use icp::{IcpConfig, IcpFailure, Registration, register_planar};
pub use plane_cloud::PlaneCloud;
pub use plane_fit::{
    PlaneFitConfig, PlaneFitReport, PlaneFitSkipped, ScaleCrossCheck, ScaleEstimate, fit_to_planes,
    plane_consistency,
};
pub use pose_graph::{Edge, EdgeKind, PoseGraph, SolverConfig, SolverReport, StopReason};
pub use pose2::Pose2;
pub use refiner::{
    RefineConfig, RefineOutcome, evaluate_candidate, refine_trajectory, relative_covariance,
};
pub use report::{ConstraintRecord, RefineReport, Rejections, Verdict};
pub use submap::{Submap, SubmapConfig, build_submaps, cut_stretches, move_points};
