//! The calibration loop: associate, solve with LM under a robust loss, repeat; then the
//! uncertainty and the observability verdict.

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::correspond::{ViewCloud, associate, nearest_pairs};
use super::problem::{MountProblem, Terms};
use super::{CalibrationError, CalibrationReport, IterationRecord, Observability, PosedBeam, View};
use crate::frames::MountAngles;
use crate::robot::ImuSpec;

/// The cost calibration minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostKind {
    /// Planar constraints (So et al. 2013; default): both views segmented into large
    /// planes, every beam pulled onto its plane, angles and planes solved jointly.
    #[default]
    Planes,
    /// Patch-to-plane between the two views.
    PointToPlane,
    /// The paper's Eq. 17: distances of matched point pairs (matched automatically).
    PointPair,
}

/// Settings of [`calibrate_mount`]; the defaults suit the X4 on a room-sized circle.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationConfig {
    /// The cost.
    pub cost: CostKind,
    /// Starting angles.
    pub initial: MountAngles,
    /// Most outer iterations (re-associations).
    pub max_iterations: usize,
    /// Stop when no angle moves more than this in an iteration, rad.
    pub angle_tolerance_rad: f64,
    /// Patches per view (seeded at an even subsample of its points).
    pub patches_per_view: usize,
    /// Points in a source patch.
    pub patch_points: usize,
    /// Radius of a target patch, m.
    pub patch_radius_m: f64,
    /// A patch is planar when its smallest scatter eigenvalue is below this fraction of
    /// the middle one.
    pub planarity: f64,
    /// Distance gate of the first association, m.
    pub initial_max_distance_m: f64,
    /// Smallest distance gate, m.
    pub min_max_distance_m: f64,
    /// Huber threshold in robust σ.
    pub huber_threshold: f64,
    /// Time blocks of the jackknife.
    pub jackknife_blocks: usize,
    /// An angle whose σ would exceed this is refused as unobservable, rad.
    pub sigma_limit_rad: f64,
    /// Fewest correspondences to answer.
    pub min_correspondences: usize,
    /// Before solving, a normal matrix whose condition number exceeds this is refused.
    pub max_condition: f64,
    /// Planes: most beams in the fit (an even subsample over the drive).
    pub max_fit_beams: usize,
    /// Planes: points in the RANSAC subsample.
    pub ransac_points: usize,
    /// Planes: hypotheses per RANSAC plane.
    pub ransac_hypotheses: usize,
    /// Planes: RANSAC inlier distance of the first segmentation, m (also the largest).
    pub ransac_threshold_m: f64,
    /// Planes: smallest RANSAC inlier distance of a re-segmentation, m.
    pub min_ransac_threshold_m: f64,
    /// Planes: a plane needs this fraction of the RANSAC subsample.
    pub min_plane_fraction: f64,
    /// Planes: most planes.
    pub max_planes: usize,
    /// Planes: seed of the RANSAC generator (the result is deterministic).
    pub seed: u64,
    /// Planes: first gate of the assignment, as a fraction of the predicted range.
    pub initial_gate: f64,
    /// Planes: smallest gate, fraction of the predicted range.
    pub min_gate: f64,
    /// Planes: the gate shrinks to this many robust σ of the relative range error.
    pub gate_sigmas: f64,
    /// Planes: rays meeting their plane at a smaller |cos(incidence)| are not used.
    pub min_incidence_cos: f64,
    /// Planes: most Gauss–Newton steps on the range form after each LM solve.
    pub polish_steps: usize,
    /// Planes: re-run RANSAC after a solve that moved an angle more than this, rad.
    pub resegment_above_rad: f64,
    /// Planes: solve a correction of the trajectory with the angles (heading knots this
    /// far apart, s, and a distance scale); `None` trusts the trajectory as given.
    pub trajectory_knot_s: Option<f64>,
    /// Planes: prior σ of the heading correction's random walk, rad/√s (for a filtered
    /// trajectory weak: it keeps the correction regular, the lidar determines it; for a
    /// gyro-integrated heading the gyro's noise, see [`Self::for_gyro_odometry`]).
    pub heading_walk_rad_per_sqrt_s: f64,
    /// Planes: with a heading integrated from the gyro, prior σ of the constant rate its
    /// bias leaves, rad/s (the heading walk is then taken about that rate); `None`: no
    /// rate.
    pub heading_rate_sigma_rad_per_s: Option<f64>,
    /// Planes: prior σ of the distance scale correction at the start.
    pub trajectory_scale_sigma: f64,
    /// Planes: prior σ of the scale correction's random walk, 1/√s.
    pub scale_walk_per_sqrt_s: f64,
    /// Planes: with the correction on, the fixed-trajectory loop hands over to it once no
    /// angle moves more than this in an iteration, rad.
    pub trajectory_handover_rad: f64,
    /// Planes: rounds of (joint solve, re-association) with the correction.
    pub trajectory_rounds: usize,
    /// Planes: most LM steps of one joint solve with the correction.
    pub trajectory_steps: usize,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            cost: CostKind::Planes,
            initial: MountAngles::default(),
            max_iterations: 20,
            angle_tolerance_rad: 5e-6,
            patches_per_view: 8_000,
            patch_points: 30,
            patch_radius_m: 0.15,
            planarity: 0.1,
            initial_max_distance_m: 0.3,
            min_max_distance_m: 0.05,
            huber_threshold: 1.345,
            jackknife_blocks: 12,
            sigma_limit_rad: 2e-3,
            min_correspondences: 200,
            max_condition: 1e6,
            max_fit_beams: 1_000_000,
            ransac_points: 20_000,
            ransac_hypotheses: 300,
            ransac_threshold_m: 0.12,
            min_ransac_threshold_m: 0.03,
            min_plane_fraction: 0.02,
            max_planes: 12,
            seed: 0x5ca1_ab1e,
            initial_gate: 0.1,
            min_gate: 0.01,
            gate_sigmas: 4.0,
            min_incidence_cos: 0.2,
            resegment_above_rad: 1e-3,
            polish_steps: 2,
            trajectory_knot_s: Some(4.0),
            heading_walk_rad_per_sqrt_s: 0.005,
            heading_rate_sigma_rad_per_s: None,
            trajectory_scale_sigma: 0.05,
            scale_walk_per_sqrt_s: 0.01,
            trajectory_handover_rad: 1e-3,
            trajectory_rounds: 10,
            trajectory_steps: 20,
        }
    }
}

impl CalibrationConfig {
    /// The defaults with the trajectory's priors for [`super::gyro_odometry`] (heading
    /// from the gyro, distance from the wheels) on an IMU with `imu`'s figures:
    /// - the heading walks at the gyro's rate noise integrated, `σ_ω / √rate` per √s;
    /// - about a constant rate, σ 2 mrad/s: the bias the filter's heading slope leaves
    ///   (a few tenths of a mrad/s over a minute), with room;
    /// - the distance scale walks by 0.15 %/√s: on one floor the slip changes only in
    ///   bursts (a wheel over a seam: 0.3 s of up to 30 % extra on one wheel, a few per
    ///   minute, the simulator's figures), each a few mm of distance.
    pub fn for_gyro_odometry(imu: &ImuSpec) -> Self {
        Self {
            heading_walk_rad_per_sqrt_s: imu.gyro_sigma_rps / imu.rate_hz.sqrt(),
            heading_rate_sigma_rad_per_s: Some(2e-3),
            scale_walk_per_sqrt_s: 1.5e-3,
            ..Self::default()
        }
    }
}

pub(super) const ANGLE_NAMES: [&str; 3] = ["alpha (yaw)", "beta (pitch)", "gamma (roll)"];

/// Estimates the mount angles from the beams of a drive that sees its surfaces from both
/// sides of the scan plane (a circle), each beam posed by the estimated trajectory.
pub fn calibrate_mount(
    beams: &[PosedBeam],
    lever_arm_m: [f64; 3],
    config: &CalibrationConfig,
) -> Result<CalibrationReport, CalibrationError> {
    let lever = Vector3::from(lever_arm_m);
    let (left, right): (Vec<PosedBeam>, Vec<PosedBeam>) =
        beams.iter().partition(|b| b.view() == View::Left);
    let needed = config.min_correspondences;
    if left.len() < needed || right.len() < needed {
        return Err(CalibrationError::TooFewBeams {
            left: left.len(),
            right: right.len(),
            needed,
        });
    }
    if config.cost == CostKind::Planes {
        return super::planar::calibrate_planes(beams, &lever, config).map_err(|err| {
            // Too little shared surface on a drive that never turned round: say that
            // it is the drive, and that no angle is determined.
            let turned_deg = heading_span_rad(beams).to_degrees();
            match err {
                CalibrationError::TooFewCorrespondences { .. } if turned_deg < 180.0 => {
                    CalibrationError::Unturned { turned_deg }
                }
                other => other,
            }
        });
    }

    let mut angles = config.initial;
    let mut max_distance_m = config.initial_max_distance_m;
    let mut history = Vec::new();
    let mut converged = false;
    let mut iteration = 0;
    let (terms, weights) = loop {
        let (terms, weights, record) =
            associate_and_weigh(&left, &right, angles, &lever, max_distance_m, config)?;
        let record = IterationRecord {
            iteration,
            ..record
        };
        let robust_sigma_m = record.robust_sigma_m;
        if iteration == 0 {
            // Judge observability before solving: along an undetermined direction the
            // solver could slide to a degenerate answer whose residuals vanish.
            // The residuals here still hold the mount error, so judge by conditioning: a
            // direction the normal matrix barely sees cannot be determined.
            let (normal, s2) = normal_matrix(&terms, &weights, &lever, angles);
            let start = verdict(&normal, s2, f64::INFINITY)?;
            if start.condition_number > config.max_condition {
                let weakest = start.eigenvectors[0];
                let angle = (0..3)
                    .max_by(|&i, &j| weakest[i].abs().total_cmp(&weakest[j].abs()))
                    .unwrap_or(0);
                return Err(CalibrationError::Unobservable {
                    angle: ANGLE_NAMES[angle],
                    sigma_rad: (s2 / start.eigenvalues[0].max(f64::MIN_POSITIVE)).sqrt(),
                    limit_rad: config.sigma_limit_rad,
                    condition: start.condition_number,
                });
            }
        }
        history.push(record);
        if converged || iteration >= config.max_iterations {
            break (terms, weights);
        }
        let (solved, ok) = solve(&terms, &weights, &lever, angles);
        let change = solved
            .to_array()
            .iter()
            .zip(angles.to_array())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        angles = solved;
        converged = ok && change < config.angle_tolerance_rad;
        max_distance_m =
            (6.0 * robust_sigma_m).clamp(config.min_max_distance_m, config.initial_max_distance_m);
        iteration += 1;
    };

    // Uncertainty: the formal covariance of the weighted fit, and a jackknife over time.
    let (normal, s2) = normal_matrix(&terms, &weights, &lever, angles);
    let observability = verdict(&normal, s2, config.sigma_limit_rad)?;
    let covariance = normal
        .try_inverse()
        .map(|inv| inv * s2)
        .unwrap_or_else(Matrix3::zeros);
    let formal_sigma_rad = [0, 1, 2].map(|k| covariance[(k, k)].max(0.0).sqrt());
    let jackknife_sigma_rad = jackknife(&terms, &weights, &lever, angles, config.jackknife_blocks);
    Ok(CalibrationReport::assemble(
        angles,
        [formal_sigma_rad, jackknife_sigma_rad],
        iteration,
        terms.len(),
        history,
        converged,
        config.cost,
        observability,
        None,
    ))
}

/// The normal matrix `JᵀWJ` at `angles` and the weighted residual variance `s²`.
fn normal_matrix(
    terms: &Terms,
    weights: &[f64],
    lever: &Vector3<f64>,
    angles: MountAngles,
) -> (Matrix3<f64>, f64) {
    let residuals = terms.residuals(&angles, lever);
    let rows = terms.jacobian_rows(&angles);
    let mut normal = Matrix3::<f64>::zeros();
    let mut weighted_sq = 0.0;
    for ((row, r), w) in rows.iter().zip(&residuals).zip(weights) {
        let j = Vector3::from(*row);
        normal += *w * j * j.transpose();
        weighted_sq += w * r * r;
    }
    let dof = (residuals.len() as f64 - 3.0).max(1.0);
    (normal, weighted_sq / dof)
}

/// Refuses when some direction of the angles would have σ above `limit_rad` given the
/// residual variance `s2`, naming the angle that direction is mostly made of.
pub(super) fn verdict(
    normal: &Matrix3<f64>,
    s2: f64,
    limit_rad: f64,
) -> Result<Observability, CalibrationError> {
    let eigen = SymmetricEigen::new(*normal);
    let mut order = [0_usize, 1, 2];
    order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
    let eigenvalues = order.map(|i| eigen.eigenvalues[i]);
    let eigenvectors = order.map(|i| {
        let v = eigen.eigenvectors.column(i);
        [v[0], v[1], v[2]]
    });
    // No positive eigenvalue at all: the information is zero to rounding, nothing is
    // determined (the ratio of two rounding errors could come out small or negative).
    let condition = if eigenvalues[2] > 0.0 {
        eigenvalues[2] / eigenvalues[0].max(f64::MIN_POSITIVE)
    } else {
        f64::INFINITY
    };
    for (value, vector) in eigenvalues.iter().zip(&eigenvectors) {
        let sigma_rad = (s2 / value.max(f64::MIN_POSITIVE)).sqrt();
        if sigma_rad > limit_rad || !sigma_rad.is_finite() {
            let weakest = (0..3)
                .max_by(|&i, &j| vector[i].abs().total_cmp(&vector[j].abs()))
                .unwrap_or(0);
            return Err(CalibrationError::Unobservable {
                angle: ANGLE_NAMES[weakest],
                sigma_rad,
                limit_rad,
                condition,
            });
        }
    }
    Ok(Observability {
        eigenvalues,
        eigenvectors,
        condition_number: condition,
    })
}

/// Every `n`-th beam so that at most `count` remain, spread evenly over the drive.
/// How far the heading ranges over the drive (unwrapped, in time order), rad.
fn heading_span_rad(beams: &[PosedBeam]) -> f64 {
    let mut order: Vec<&PosedBeam> = beams.iter().collect();
    order.sort_by_key(|b| b.stamp_ns);
    let mut previous: Option<f64> = None;
    let (mut heading, mut low, mut high) = (0.0_f64, 0.0_f64, 0.0_f64);
    for beam in order {
        let yaw = beam.world_from_base.rotation.euler_angles().2;
        if let Some(p) = previous {
            let step = (yaw - p + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            heading += step;
            low = low.min(heading);
            high = high.max(heading);
        }
        previous = Some(yaw);
    }
    high - low
}

pub(super) fn subsample(beams: &[PosedBeam], count: usize) -> Vec<PosedBeam> {
    let stride = beams.len().div_ceil(count.max(1)).max(1);
    beams.iter().step_by(stride).copied().collect()
}

/// One association at `angles` with Huber weights from the robust residual scale.
fn associate_and_weigh(
    left: &[PosedBeam],
    right: &[PosedBeam],
    angles: MountAngles,
    lever: &Vector3<f64>,
    max_distance_m: f64,
    config: &CalibrationConfig,
) -> Result<(Terms, Vec<f64>, IterationRecord), CalibrationError> {
    let rotation: Matrix3<f64> = *angles.rotation().matrix();
    let cloud_left = ViewCloud::new(left, &rotation, lever);
    let cloud_right = ViewCloud::new(right, &rotation, lever);
    let terms = match config.cost {
        CostKind::PointToPlane => {
            let (n, k, radius, planarity) = (
                config.patches_per_view,
                config.patch_points,
                config.patch_radius_m,
                config.planarity,
            );
            let mut t = associate(
                &cloud_left,
                &cloud_right,
                n,
                k,
                radius,
                planarity,
                max_distance_m,
            );
            t.extend(associate(
                &cloud_right,
                &cloud_left,
                n,
                k,
                radius,
                planarity,
                max_distance_m,
            ));
            Terms::Plane(t)
        }
        CostKind::Planes | CostKind::PointPair => {
            let queries_left = subsample(left, config.patches_per_view);
            let queries_right = subsample(right, config.patches_per_view);
            let mut t = nearest_pairs(
                &queries_left,
                &cloud_right,
                &rotation,
                lever,
                max_distance_m,
            );
            t.extend(nearest_pairs(
                &queries_right,
                &cloud_left,
                &rotation,
                lever,
                max_distance_m,
            ));
            Terms::Pair(t)
        }
    };
    if terms.len() < config.min_correspondences {
        return Err(CalibrationError::TooFewCorrespondences {
            found: terms.len(),
            needed: config.min_correspondences,
        });
    }
    let residuals = terms.residuals(&angles, lever);
    let rmse_m = (residuals.iter().map(|r| r * r).sum::<f64>() / residuals.len() as f64).sqrt();
    let robust_sigma_m = 1.4826 * median(residuals.iter().map(|r| r.abs()).collect());
    let threshold = config.huber_threshold * robust_sigma_m.max(1e-9);
    let weights: Vec<f64> = residuals
        .iter()
        .map(|r| {
            if r.abs() <= threshold {
                1.0
            } else {
                threshold / r.abs()
            }
        })
        .collect();
    let cost = residuals
        .iter()
        .zip(&weights)
        .map(|(r, w)| w * r * r)
        .sum::<f64>()
        / residuals.len() as f64;
    let record = IterationRecord {
        iteration: 0,
        angles_rad: angles.to_array(),
        cost,
        planes: 0,
        rmse_m,
        robust_sigma_m,
        correspondences: terms.len(),
        max_distance_m,
    };
    Ok((terms, weights, record))
}

/// LM on fixed terms and weights from `start`; whether it converged.
fn solve(
    terms: &Terms,
    weights: &[f64],
    lever: &Vector3<f64>,
    start: MountAngles,
) -> (MountAngles, bool) {
    let problem = MountProblem {
        terms,
        weights,
        lever: *lever,
        angles: start,
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    (problem.angles, report.termination.was_successful())
}

/// Delete-one-block jackknife over time blocks of the query beams:
/// `σ² = (B − 1)/B Σ (θ_i − θ̄)²`.
fn jackknife(
    terms: &Terms,
    weights: &[f64],
    lever: &Vector3<f64>,
    angles: MountAngles,
    blocks: usize,
) -> [f64; 3] {
    let stamps = terms.stamps_ns();
    let (Some(&t0), Some(&t1)) = (stamps.iter().min(), stamps.iter().max()) else {
        return [f64::NAN; 3];
    };
    if blocks < 2 || t1 <= t0 {
        return [f64::NAN; 3];
    }
    let block = time_blocks(&stamps, blocks);
    let block_of = |i: usize| block[i];
    let arity = terms.arity();
    let estimates: Vec<[f64; 3]> = (0..blocks)
        .map(|b| {
            let kept = terms.filter(|i| block_of(i) != b);
            let kept_weights: Vec<f64> = (0..terms.len())
                .filter(|&i| block_of(i) != b)
                .flat_map(|i| weights[i * arity..(i + 1) * arity].iter().copied())
                .collect();
            solve(&kept, &kept_weights, lever, angles).0.to_array()
        })
        .collect();
    jackknife_sigma(&estimates)
}

/// The block of each of `stamps` when their time span is cut into `blocks` equal parts.
pub(super) fn time_blocks(stamps: &[i64], blocks: usize) -> Vec<usize> {
    let blocks = blocks.max(1);
    let t0 = stamps.iter().copied().min().unwrap_or(0);
    let t1 = stamps.iter().copied().max().unwrap_or(0);
    let span = (t1 - t0).max(1) as f64;
    stamps
        .iter()
        .map(|&t| (((t - t0) as f64 / span * blocks as f64) as usize).min(blocks - 1))
        .collect()
}

/// The delete-one-block jackknife's σ of each angle from the `B` re-fits:
/// `σ² = (B − 1)/B Σ (θ_b − θ̄)²`; NaN with fewer than two re-fits.
pub(super) fn jackknife_sigma(estimates: &[[f64; 3]]) -> [f64; 3] {
    if estimates.len() < 2 {
        return [f64::NAN; 3];
    }
    let n = estimates.len() as f64;
    [0, 1, 2].map(|k| {
        let mean = estimates.iter().map(|e| e[k]).sum::<f64>() / n;
        ((n - 1.0) / n * estimates.iter().map(|e| (e[k] - mean).powi(2)).sum::<f64>()).sqrt()
    })
}

pub(crate) fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mid = values.len() / 2;
    values.select_nth_unstable_by(mid, f64::total_cmp);
    values[mid]
}
