//! What a refinement did.

use serde::Serialize;

use super::{EdgeKind, IcpFailure, Pose2, SolverReport};

/// The verdict on one registration candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Trusted in every direction.
    Accepted,
    /// Trusted in the directions the geometry constrains only (a corridor-like match).
    AcceptedPartial,
    /// ICP's own checks failed.
    Rejected(IcpFailure),
    /// The match disagrees with the estimator's relative pose beyond its uncertainty.
    InconsistentWithOdometry,
    /// Accepted first, then left out as an outlier of the optimised graph.
    OutlierInGraph,
}

impl Verdict {
    /// Whether the constraint went into the final graph.
    pub fn is_accepted(&self) -> bool {
        matches!(self, Self::Accepted | Self::AcceptedPartial)
    }
}

/// One registration candidate and what became of it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConstraintRecord {
    /// Target submap.
    pub from: usize,
    /// Source submap.
    pub to: usize,
    /// Sequential (close in time) or loop.
    pub kind: EdgeKind,
    /// Fraction of the smaller submap's coarse voxels the other shares.
    pub overlap: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// Inlier correspondences.
    pub inliers: usize,
    /// Inliers over source points.
    pub inlier_fraction: f64,
    /// RMS of the point-to-plane residuals, m.
    pub rms_m: f64,
    /// Eigenvalues of the per-point Hessian (θ scaled by 1 m), ascending.
    pub constraint: [f64; 3],
    /// ICP's relative pose against the estimator's: `z_est⁻¹ ∘ z_icp`.
    pub change: Pose2,
    /// Squared Mahalanobis norm of `change` under the estimator's relative covariance.
    pub odometry_chi2: f64,
}

/// Counts of rejections by reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Rejections {
    /// Too few inliers.
    pub too_few_inliers: usize,
    /// Too little overlap after alignment.
    pub low_overlap: usize,
    /// Residuals too large.
    pub high_rms: usize,
    /// No constrained direction.
    pub degenerate: usize,
    /// Disagrees with the estimator.
    pub inconsistent_with_odometry: usize,
    /// Outlier of the optimised graph.
    pub outlier_in_graph: usize,
}

/// What [`super::refine_trajectory`] did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RefineReport {
    /// Submaps cut.
    pub submaps: usize,
    /// Odometry edges between consecutive anchors.
    pub odometry_edges: usize,
    /// Registration candidates tried.
    pub candidates: usize,
    /// Registrations accepted in every direction.
    pub accepted: usize,
    /// Registrations accepted in their constrained directions only (degenerate).
    pub accepted_partial: usize,
    /// Registrations rejected.
    pub rejected: usize,
    /// Rejections by reason.
    pub rejected_by: Rejections,
    /// Accepted registrations between submaps far apart in time.
    pub loops_closed: usize,
    /// A sentence on the loops.
    pub loop_note: String,
    /// The pose-graph solve.
    pub solver: SolverReport,
    /// RMS of the anchors' position corrections, m.
    pub correction_rms_m: f64,
    /// Largest anchor position correction, m.
    pub correction_max_m: f64,
    /// Largest anchor heading correction, rad.
    pub correction_max_yaw_rad: f64,
    /// Every candidate.
    pub constraints: Vec<ConstraintRecord>,
}
