//! Planar point-to-plane ICP between two submaps, with the checks that decide whether
//! its answer can be trusted.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::Serialize;

use super::{PlaneCloud, Pose2};
use crate::lsq::truncated_step;

/// Settings of [`register_planar`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpConfig {
    /// Largest number of Gauss–Newton iterations.
    pub max_iterations: usize,
    /// Correspondence distance gate of the first iteration, m.
    pub initial_max_distance_m: f64,
    /// Correspondence distance gate the gate shrinks to, m.
    pub final_max_distance_m: f64,
    /// Huber threshold on the point-to-plane residual, m.
    pub huber_m: f64,
    /// Stop when a step moves less than this (translation m, rotation rad × 1 m).
    pub convergence_m: f64,
    /// Length that turns a rotation into a displacement for conditioning, m.
    pub lever_m: f64,
    /// A direction is degenerate when the smallest eigenvalue of the per-point
    /// Hessian (in m², rotations scaled by `lever_m`) is below this.
    pub min_constraint: f64,
    /// Fewest inlier correspondences for a trusted match.
    pub min_inliers: usize,
    /// Smallest fraction of the source points with an inlier correspondence.
    pub min_inlier_fraction: f64,
    /// Largest RMS of the inlier residuals, m.
    pub max_rms_m: f64,
    /// Most source points registered (all by default): a larger submap is registered
    /// by an even subsample (its points are in time order, so every part of it is
    /// kept).
    pub max_source_points: usize,
}

impl Default for IcpConfig {
    fn default() -> Self {
        Self {
            max_iterations: 40,
            initial_max_distance_m: 0.5,
            final_max_distance_m: 0.15,
            huber_m: 0.03,
            convergence_m: 1e-5,
            lever_m: 1.0,
            min_constraint: 0.01,
            min_inliers: 100,
            min_inlier_fraction: 0.1,
            max_rms_m: 0.03,
            max_source_points: usize::MAX,
        }
    }
}

/// Why a registration is not trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IcpFailure {
    /// Too few inlier correspondences.
    TooFewInliers,
    /// Too small a fraction of the source overlaps the target.
    LowOverlap,
    /// The inlier residuals are too large.
    HighRms,
    /// Every direction is unconstrained (no usable geometry).
    Degenerate,
}

/// The outcome of [`register_planar`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Registration {
    /// `target_from_source`.
    pub target_from_source: Pose2,
    /// Iterations run.
    pub iterations: usize,
    /// Inlier correspondences at the end.
    pub inliers: usize,
    /// Inliers over source points.
    pub inlier_fraction: f64,
    /// RMS of the inlier point-to-plane residuals, m.
    pub rms_m: f64,
    /// `Σ JᵀJ` over the inliers in (x, y, θ) (unweighted, un-normalised).
    pub hessian: Matrix3<f64>,
    /// Eigenvalues of the per-point Hessian with θ scaled by the lever, ascending.
    pub constraint: [f64; 3],
    /// Number of directions below [`IcpConfig::min_constraint`] (0: fully constrained).
    pub degenerate_directions: usize,
    /// The information matrix of the estimate: the Hessian projected on the
    /// constrained directions, scaled by the residual variance and a correlation
    /// allowance (see [`Registration::information`]).
    pub information: Matrix3<f64>,
    /// Why it is not trusted, or `None`.
    pub failure: Option<IcpFailure>,
}

impl Registration {
    /// Whether the checks passed (the estimate may still be partial: see
    /// [`Registration::degenerate_directions`]).
    pub fn is_trusted(&self) -> bool {
        self.failure.is_none()
    }
}

/// Points whose residuals share a surface are not independent: the covariance is taken
/// as if at most this many independent residuals had been measured.
const INDEPENDENT_RESIDUALS: f64 = 5.0;

/// Registers `source` (points in the source frame) onto `target` (points and normals in
/// the target frame) from `initial` = `target_from_source`, in (x, y, θ) about z.
///
/// Each iteration pairs every transformed source point (or an even subsample of
/// [`IcpConfig::max_source_points`]) with the nearest target point
/// within the gate (shrinking linearly from the initial to the final distance over
/// the first half of the iterations) and minimises the Huber-weighted
/// `Σ (n · (R p + t − q))²`. Steps are taken only along the directions the geometry
/// constrains (eigenvalues of the per-point Hessian above
/// [`IcpConfig::min_constraint`]), so a corridor does not slide the estimate
/// along its length.
pub fn register_planar(
    source: &[[f64; 3]],
    target: &PlaneCloud,
    initial: Pose2,
    config: &IcpConfig,
) -> Registration {
    let stride = source
        .len()
        .div_ceil(config.max_source_points.max(1))
        .max(1);
    let sampled: Vec<[f64; 3]>;
    let source = if stride > 1 {
        sampled = source.iter().step_by(stride).copied().collect();
        &sampled[..]
    } else {
        source
    };
    let mut estimate = initial;
    let mut iterations = 0;
    let mut last = Accumulated::default();
    for iteration in 0..config.max_iterations {
        iterations = iteration + 1;
        let progress = (iteration as f64 / (0.5 * config.max_iterations as f64)).min(1.0);
        let gate = config.initial_max_distance_m
            + (config.final_max_distance_m - config.initial_max_distance_m) * progress;
        let acc = accumulate(source, target, &estimate, gate, config.huber_m);
        if acc.count < 3 {
            last = acc;
            break;
        }
        let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.0 / config.lever_m));
        let count = acc.count.max(1) as f64;
        let step = truncated_step(&acc.h, &acc.g, &scale, count, config.min_constraint);
        estimate = Pose2::new(
            estimate.x_m + step.x,
            estimate.y_m + step.y,
            estimate.yaw_rad + step.z,
        );
        last = acc;
        let moved = step.x.hypot(step.y) + step.z.abs() * config.lever_m;
        if progress >= 1.0 && moved < config.convergence_m {
            break;
        }
    }
    // Score the final estimate with the final gate.
    let acc = accumulate(
        source,
        target,
        &estimate,
        config.final_max_distance_m,
        config.huber_m,
    );
    let acc = if acc.count >= 3 { acc } else { last };
    finish(source.len(), estimate, iterations, &acc, config)
}

#[derive(Debug, Clone, Copy, Default)]
struct Accumulated {
    /// Weighted normal equations.
    h: Matrix3<f64>,
    g: Vector3<f64>,
    /// Unweighted Hessian of the inliers.
    h_plain: Matrix3<f64>,
    count: usize,
    sum_sq_m2: f64,
}

fn accumulate(
    source: &[[f64; 3]],
    target: &PlaneCloud,
    estimate: &Pose2,
    gate_m: f64,
    huber_m: f64,
) -> Accumulated {
    let (sin, cos) = estimate.yaw_rad.sin_cos();
    let mut acc = Accumulated::default();
    for p in source {
        let moved = estimate.transform_point(p);
        let Some((q, n)) = target.nearest_plane(&moved, gate_m) else {
            continue;
        };
        let r = n.dot(&(Vector3::from(moved) - q));
        // ∂(R p)/∂θ = (−sin px − cos py, cos px − sin py, 0).
        let dtheta = n.x * (-sin * p[0] - cos * p[1]) + n.y * (cos * p[0] - sin * p[1]);
        let j = Vector3::new(n.x, n.y, dtheta);
        let w = if r.abs() <= huber_m {
            1.0
        } else {
            huber_m / r.abs()
        };
        acc.h += w * j * j.transpose();
        acc.g += w * r * j;
        acc.h_plain += j * j.transpose();
        acc.count += 1;
        acc.sum_sq_m2 += r * r;
    }
    acc
}

fn finish(
    source_len: usize,
    estimate: Pose2,
    iterations: usize,
    acc: &Accumulated,
    config: &IcpConfig,
) -> Registration {
    let count = acc.count.max(1) as f64;
    let rms_m = (acc.sum_sq_m2 / count).sqrt();
    let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.0 / config.lever_m));
    let per_point = scale * acc.h_plain * scale / count;
    let eigen = SymmetricEigen::new(per_point);
    let mut constraint = [
        eigen.eigenvalues[0],
        eigen.eigenvalues[1],
        eigen.eigenvalues[2],
    ];
    constraint.sort_by(f64::total_cmp);
    let degenerate_directions = constraint
        .iter()
        .filter(|&&l| l.is_nan() || l < config.min_constraint)
        .count();
    // Information: σ⁻² Σ JᵀJ projected on the constrained directions, with the point
    // count capped (correlated residuals), back in (x, y, θ).
    let sigma2 = rms_m.max(0.003).powi(2);
    let effective = count.min(INDEPENDENT_RESIDUALS);
    let mut projected = Matrix3::zeros();
    for k in 0..3 {
        let lambda = eigen.eigenvalues[k];
        if lambda >= config.min_constraint {
            let v = eigen.eigenvectors.column(k);
            projected += v * v.transpose() * lambda;
        }
    }
    let information = scale * projected * scale * (effective / sigma2);
    let inlier_fraction = acc.count as f64 / source_len.max(1) as f64;
    let failure = if acc.count < config.min_inliers {
        Some(IcpFailure::TooFewInliers)
    } else if inlier_fraction < config.min_inlier_fraction {
        Some(IcpFailure::LowOverlap)
    } else if rms_m.is_nan() || rms_m > config.max_rms_m {
        Some(IcpFailure::HighRms)
    } else if degenerate_directions == 3 {
        Some(IcpFailure::Degenerate)
    } else {
        None
    };
    Registration {
        target_from_source: estimate,
        iterations,
        inliers: acc.count,
        inlier_fraction,
        rms_m,
        hessian: acc.h_plain,
        constraint,
        degenerate_directions,
        information,
        failure,
    }
}
