//! What a calibration reports: the estimate, its uncertainty, the iterations, the fit.

use serde::{Deserialize, Serialize};

use super::{CostKind, PosedBeam};
use crate::frames::MountAngles;
use crate::planar_constraint::{DriftProblem, TrajectoryBasis};

/// One outer iteration (association + LM solve): the paper's Fig. 8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Outer iteration, from 0 (the starting angles).
    pub iteration: usize,
    /// The angles at the start of this iteration, rad.
    pub angles_rad: [f64; 3],
    /// Mean weighted squared residual `Σ wᵢ rᵢ² / m` of this association at these
    /// angles: m² with Huber weights; for the planar cost the weights also hold the noise
    /// model's `1/(ρ̂ᵢ cos)²`, so it is dimensionless: about the relative range variance
    /// at the optimum.
    pub cost: f64,
    /// RMS of the residuals of this association at these angles, m.
    pub rmse_m: f64,
    /// Robust scale of the residuals (1.4826 · MAD), m.
    pub robust_sigma_m: f64,
    /// Correspondences in this association.
    pub correspondences: usize,
    /// Distance gate of the association, m (planar cost: the relative range gate times
    /// the median noise scale of the assigned beams).
    pub max_distance_m: f64,
    /// Planes in the model (planar cost; 0 for the others).
    pub planes: usize,
}

/// How well the drive determines each angle, from the normal matrix `JᵀWJ`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observability {
    /// Eigenvalues of the normal matrix, ascending.
    pub eigenvalues: [f64; 3],
    /// Their eigenvectors (columns as rows here), in the same order.
    pub eigenvectors: [[f64; 3]; 3],
    /// Largest over smallest eigenvalue.
    pub condition_number: f64,
}

/// The result of a calibration (`CAL.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    /// Estimated yaw α, rad.
    pub alpha_rad: f64,
    /// Estimated pitch β, rad.
    pub beta_rad: f64,
    /// Estimated roll γ, rad.
    pub gamma_rad: f64,
    /// σ of (α, β, γ): the larger of the formal and the jackknife estimate, rad.
    pub sigma_rad: [f64; 3],
    /// σ from the covariance of the fit, `s² (JᵀWJ)⁻¹`, rad.
    pub formal_sigma_rad: [f64; 3],
    /// σ from a delete-one-block jackknife over time (catches correlated errors such
    /// as trajectory drift that the formal σ ignores), rad.
    pub jackknife_sigma_rad: [f64; 3],
    /// Outer iterations run.
    pub iterations: usize,
    /// Every outer iteration, the starting point first.
    pub history: Vec<IterationRecord>,
    /// RMS distance between the two views at the starting angles, m.
    pub rmse_before_m: f64,
    /// RMS distance between the two views at the estimate, m.
    pub rmse_after_m: f64,
    /// Whether the angles stopped changing and the last solve converged.
    pub converged: bool,
    /// Correspondences in the final association.
    pub correspondences: usize,
    /// The cost minimised.
    pub cost: CostKind,
    /// The normal matrix's verdict.
    pub observability: Observability,
    /// The trajectory correction solved with the angles (planar cost), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<HeadingScaleCorrection>,
}

/// The low-order correction of the estimated trajectory solved with the mount: a
/// heading correction piecewise linear in time and a distance scale (see `calibrate`
/// docs). Not the refinement's [`crate::refine::AnchorCorrection`], which carries poses
/// by the corrected submap anchors around them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingScaleCorrection {
    /// Time between the heading knots, s.
    pub knot_spacing_s: f64,
    /// Distance scale correction at each knot: corrected distances are `(1 + s)` times
    /// the estimate's.
    pub scale: Vec<f64>,
    /// Heading correction at each knot, rad (0 at the first: the gauge).
    pub heading_rad: Vec<f64>,
    /// The constant heading rate solved with it (the gyro bias left in a gyro-integrated
    /// heading), rad/s; `None` when the heading walk had no rate.
    #[serde(default)]
    pub heading_rate_rad_per_s: Option<f64>,
}

impl HeadingScaleCorrection {
    /// `beams` under the correction: the poses the angles were solved with. `beams` are
    /// those calibrated, in the same order; `None` if they do not span the correction's
    /// knots.
    pub fn apply(&self, beams: &[PosedBeam]) -> Option<Vec<PosedBeam>> {
        let mut basis = TrajectoryBasis::new(beams, self.knot_spacing_s)?;
        if self.heading_rate_rad_per_s.is_some() {
            basis = basis.with_heading_rate();
        }
        let q =
            basis.parameters_from(&self.scale, &self.heading_rad, self.heading_rate_rad_per_s)?;
        Some(DriftProblem::corrected(&basis, beams, &q))
    }
}

impl CalibrationReport {
    /// The report of a fit: σ the larger of the formal and the jackknife σ of each
    /// angle (`[formal, jackknife]`), the RMSE before and after from the first and the
    /// last iteration.
    pub(crate) fn assemble(
        angles: MountAngles,
        [formal_sigma_rad, jackknife_sigma_rad]: [[f64; 3]; 2],
        iterations: usize,
        correspondences: usize,
        history: Vec<IterationRecord>,
        converged: bool,
        cost: CostKind,
        observability: Observability,
        trajectory: Option<HeadingScaleCorrection>,
    ) -> Self {
        Self {
            alpha_rad: angles.alpha_rad,
            beta_rad: angles.beta_rad,
            gamma_rad: angles.gamma_rad,
            sigma_rad: std::array::from_fn(|k| formal_sigma_rad[k].max(jackknife_sigma_rad[k])),
            formal_sigma_rad,
            jackknife_sigma_rad,
            iterations,
            correspondences,
            rmse_before_m: history.first().map_or(f64::NAN, |r| r.rmse_m),
            rmse_after_m: history.last().map_or(f64::NAN, |r| r.rmse_m),
            history,
            converged,
            cost,
            observability,
            trajectory,
        }
    }

    /// The estimated angles.
    pub fn angles(&self) -> MountAngles {
        MountAngles {
            alpha_rad: self.alpha_rad,
            beta_rad: self.beta_rad,
            gamma_rad: self.gamma_rad,
        }
    }
}
