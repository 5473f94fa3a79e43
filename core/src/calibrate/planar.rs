//! The planar-constraint calibration (So et al. 2013, cited by the paper): segment the
//! cloud of both views into large planes, assign beams to them, and solve jointly for the
//! mount angles and the planes; re-segment with a shrinking gate until the angles settle.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::joint::{CompressedProblem, Information, JointProblem, polish, reduce};
use super::segment::{
    AssignSettings, Assigned, RansacSettings, assign, ransac, robust_range_weights,
};
use super::uncertainty::{ANGLE_NAMES, jackknife_sigma, time_blocks, verdict};
use super::{
    CalibrationConfig, CalibrationError, CalibrationReport, CostKind, HeadingScaleCorrection,
    IterationRecord, Observability, PosedBeam,
};
use crate::frames::MountAngles;
use crate::lsq::{self, mad_sigma, median};
use crate::planar_constraint::{DriftPrior, DriftProblem, TrajectoryBasis};
use crate::planes::Plane;
use crate::rng::SplitMix64;

/// Planes with fewer residuals than this are left out of σ (their parameters would be
/// poorly determined and only add noise to the elimination).
const MIN_PLANE_RESIDUALS: usize = 20;

/// Large planes of the cloud of `beams` reconstructed under `angles`.
fn segment(
    beams: &[PosedBeam],
    angles: MountAngles,
    lever: &Vector3<f64>,
    threshold_m: f64,
    config: &CalibrationConfig,
    rng: &mut SplitMix64,
) -> Vec<Plane> {
    let rotation: Matrix3<f64> = *angles.rotation().matrix();
    let points: Vec<Vector3<f64>> = subsample(beams, config.ransac_points)
        .iter()
        .map(|b| b.point_in_world(&rotation, lever).coords)
        .collect();
    let settings = RansacSettings {
        threshold_m,
        hypotheses: config.ransac_hypotheses,
        min_inliers: ((config.min_plane_fraction * points.len() as f64).ceil() as usize).max(3),
        max_planes: config.max_planes,
    };
    ransac(&points, &settings, rng)
}

/// The assignment at `angles` with Huber weights on the range residuals standardised by
/// the noise model (a fraction of the range): `u = (ρ − ρ̂) / ρ̂`, whose robust scale `s`
/// sets both the Huber threshold and the next gate; the weights are `huber(u) / ρ̂²`.
struct Association {
    assigned: Vec<Assigned>,
    weights: Vec<f64>,
    relative_sigma: f64,
    record: IterationRecord,
}

fn associate(
    beams: &[PosedBeam],
    angles: MountAngles,
    lever: &Vector3<f64>,
    planes: &[Plane],
    gate: f64,
    config: &CalibrationConfig,
) -> Result<Association, CalibrationError> {
    let rotation: Matrix3<f64> = *angles.rotation().matrix();
    let settings = AssignSettings {
        gate,
        min_incidence_cos: config.min_incidence_cos,
    };
    let assigned = assign(beams, &rotation, lever, planes, &settings);
    if assigned.len() < config.min_correspondences {
        return Err(CalibrationError::TooFewCorrespondences {
            found: assigned.len(),
            needed: config.min_correspondences,
        });
    }
    let ones = vec![1.0; assigned.len()];
    let residuals =
        JointProblem::new(beams, &assigned, &ones, *lever, angles, planes).raw_residuals();
    let (weights, relative_sigma) =
        robust_range_weights(&residuals, &assigned, config.huber_threshold);
    let n = residuals.len() as f64;
    let record = IterationRecord {
        iteration: 0,
        angles_rad: angles.to_array(),
        cost: residuals
            .iter()
            .zip(&weights)
            .map(|(r, w)| w * r * r)
            .sum::<f64>()
            / n,
        rmse_m: (residuals.iter().map(|r| r * r).sum::<f64>() / n).sqrt(),
        robust_sigma_m: mad_sigma(&residuals),
        correspondences: assigned.len(),
        max_distance_m: gate * median(assigned.iter().map(|a| a.range_m).collect()),
        planes: planes.len(),
    };
    Ok(Association {
        assigned,
        weights,
        relative_sigma,
        record,
    })
}

/// Calibration by the planar-constraint cost; `beams` already checked for both views.
pub(super) fn calibrate_planes(
    beams: &[PosedBeam],
    lever: &Vector3<f64>,
    config: &CalibrationConfig,
) -> Result<CalibrationReport, CalibrationError> {
    let fit = subsample(beams, config.max_fit_beams);
    let mut rng = SplitMix64::new(config.seed);
    let mut angles = config.initial;
    let mut planes = segment(
        &fit,
        angles,
        lever,
        config.ransac_threshold_m,
        config,
        &mut rng,
    );
    let mut gate = config.initial_gate;
    let mut history = Vec::new();
    let mut converged = false;
    let mut iteration = 0;
    let association = loop {
        let association = associate(&fit, angles, lever, &planes, gate, config)?;
        if iteration == 0 {
            // Judge before solving: along an undetermined direction the solver could
            // slide anywhere. The residuals still hold the mount error, so judge by the
            // conditioning of the angles' information once the planes are eliminated.
            let problem = JointProblem::new(
                &fit,
                &association.assigned,
                &association.weights,
                *lever,
                angles,
                &planes,
            );
            let information = Information::new(&problem, 1, |_| 0);
            let (marginal, _) = reduce(&information.totals(), MIN_PLANE_RESIDUALS);
            let s2 = information.variance();
            let start = verdict(&marginal, s2, f64::INFINITY)?;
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
        history.push(IterationRecord {
            iteration,
            ..association.record.clone()
        });
        if converged || iteration >= config.max_iterations {
            break association;
        }
        let mut problem = JointProblem::new(
            &fit,
            &association.assigned,
            &association.weights,
            *lever,
            angles,
            &planes,
        );
        // LM on the point-to-plane form, compressed to its sufficient statistics (the
        // weights turned to distances by the incidence at the assignment), does the
        // bulk; Gauss–Newton on the range form then removes its O(σ²) bias.
        let distance_weights: Vec<f64> = association
            .weights
            .iter()
            .zip(&association.assigned)
            .map(|(w, a)| w / (a.cos * a.cos))
            .collect();
        let mut compressed = CompressedProblem::new(&problem, &distance_weights);
        let solved_compressed = compressed.solve();
        compressed.write_into(&mut problem);
        let polished = polish(&mut problem, config.polish_steps);
        let solved = problem.angles();
        let change = solved
            .to_array()
            .iter()
            .zip(angles.to_array())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        angles = solved;
        planes = problem.planes();
        if change > config.resegment_above_rad {
            let threshold = (4.0 * association.record.robust_sigma_m)
                .clamp(config.min_ransac_threshold_m, config.ransac_threshold_m);
            planes = segment(&fit, angles, lever, threshold, config, &mut rng);
        }
        gate = (config.gate_sigmas * association.relative_sigma).clamp(config.min_gate, gate);
        // With the trajectory still to be corrected, the angles only need to be near
        // enough for the association: the joint solve finishes them.
        let tolerance = if config.trajectory_knot_s.is_some() {
            config.trajectory_handover_rad
        } else {
            config.angle_tolerance_rad
        };
        converged = (solved_compressed || polished) && change < tolerance;
        iteration += 1;
    };

    let basis = config
        .trajectory_knot_s
        .and_then(|spacing| TrajectoryBasis::new(&fit, spacing))
        .map(|basis| {
            if config.heading_rate_sigma_rad_per_s.is_some() {
                basis.with_heading_rate()
            } else {
                basis
            }
        });
    if let Some(basis) = basis {
        return refine_with_trajectory(
            &fit,
            lever,
            config,
            &basis,
            Solved {
                angles,
                planes,
                association,
                gate,
                history,
                iteration,
            },
        );
    }

    // Uncertainty at the estimate, with the final association and weights.
    let problem = JointProblem::new(
        &fit,
        &association.assigned,
        &association.weights,
        *lever,
        angles,
        &planes,
    );
    let blocks = config.jackknife_blocks.max(1);
    let block = time_blocks(&assigned_stamps(&fit, &association), blocks);
    let information = Information::new(&problem, blocks, |i| block[i]);
    let s2 = information.variance();
    let (marginal, _) = reduce(&information.totals(), MIN_PLANE_RESIDUALS);
    let observability = verdict(&marginal, s2, config.sigma_limit_rad)?;
    let formal_sigma_rad = lsq::covariance(
        &DMatrix::from_iterator(3, 3, marginal.iter().copied()),
        s2,
    )
    .map_or([0.0; 3], |covariance| {
        let sigma = lsq::sigmas(&covariance);
        [sigma[0], sigma[1], sigma[2]]
    });
    let jackknife_sigma_rad = jackknife(&information, blocks);
    Ok(CalibrationReport::assemble(
        angles,
        [formal_sigma_rad, jackknife_sigma_rad],
        iteration,
        association.assigned.len(),
        history,
        converged,
        CostKind::Planes,
        observability,
        None,
    ))
}

/// The time of each assigned beam, in the assignment's order.
fn assigned_stamps(fit: &[PosedBeam], association: &Association) -> Vec<i64> {
    association
        .assigned
        .iter()
        .map(|a| fit[a.beam].stamp_ns)
        .collect()
}

/// Where the fixed-trajectory loop left off.
struct Solved {
    angles: MountAngles,
    planes: Vec<Plane>,
    association: Association,
    gate: f64,
    history: Vec<IterationRecord>,
    iteration: usize,
}

/// The angles, the trajectory correction and the planes solved jointly from the
/// fixed-trajectory estimate, re-associating with the corrected poses each round; σ from
/// the joint information with the planes and the correction eliminated, and the
/// jackknife over time blocks on the same system.
fn refine_with_trajectory(
    fit: &[PosedBeam],
    lever: &Vector3<f64>,
    config: &CalibrationConfig,
    basis: &TrajectoryBasis,
    start: Solved,
) -> Result<CalibrationReport, CalibrationError> {
    let Solved {
        mut angles,
        mut planes,
        mut association,
        gate,
        mut history,
        mut iteration,
        ..
    } = start;
    let prior = DriftPrior {
        scale_sigma: config.trajectory_scale_sigma,
        scale_step_sigma: config.scale_walk_per_sqrt_s * basis.spacing_s.sqrt(),
        step_sigma_rad: config.heading_walk_rad_per_sqrt_s * basis.spacing_s.sqrt(),
        rate_sigma_rad_per_s: config.heading_rate_sigma_rad_per_s.unwrap_or(f64::INFINITY),
        fix_angles: false,
    };
    let mut q = vec![0.0; basis.parameters()];
    let mut converged = false;
    // The angles a round started from two rounds back: a round that returns there has
    // met a cycle of the association (one beam in and out of a plane's gate), whose two
    // states differ by less than the tolerance; it has converged as far as the
    // association lets it.
    let mut two_rounds_back: Option<MountAngles> = None;
    for _ in 0..config.trajectory_rounds.max(1) {
        let started_from = angles;
        let mut problem = DriftProblem::new(
            fit,
            basis,
            &association.assigned,
            &association.weights,
            *lever,
            angles,
            &q,
            &planes,
            prior,
        );
        let solved = problem.solve(config.trajectory_steps, config.angle_tolerance_rad);
        let change = problem
            .angles()
            .to_array()
            .iter()
            .zip(angles.to_array())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        angles = problem.angles();
        q = problem.q();
        planes = problem.planes();
        let corrected = DriftProblem::corrected(basis, fit, &q);
        association = associate(&corrected, angles, lever, &planes, gate, config)?;
        iteration += 1;
        history.push(IterationRecord {
            iteration,
            ..association.record.clone()
        });
        let cycled = two_rounds_back
            .is_some_and(|back| largest_difference(back, angles) < config.angle_tolerance_rad);
        two_rounds_back = Some(started_from);
        converged = solved && (change < config.angle_tolerance_rad || cycled);
        if converged {
            break;
        }
    }

    let problem = DriftProblem::new(
        fit,
        basis,
        &association.assigned,
        &association.weights,
        *lever,
        angles,
        &q,
        &planes,
        prior,
    );
    let blocks = config.jackknife_blocks.max(1);
    let block = time_blocks(&assigned_stamps(fit, &association), blocks);
    let normal = problem.normal(blocks, |i| block[i]);
    let s2 = problem.variance();
    let (information, _) = problem.reduce(&normal.totals(), MIN_PLANE_RESIDUALS);
    let unobservable = |sigma_rad: f64| CalibrationError::Unobservable {
        angle: ANGLE_NAMES[0],
        sigma_rad,
        limit_rad: config.sigma_limit_rad,
        condition: f64::INFINITY,
    };
    // The angles' block of the inverse of the globals' information: their covariance
    // with the correction's freedom folded in.
    let inverse = lsq::covariance(&information, 1.0).ok_or_else(|| unobservable(f64::INFINITY))?;
    let angle_block: Matrix3<f64> = inverse.fixed_view::<3, 3>(0, 0).into_owned();
    let marginal = angle_block
        .try_inverse()
        .ok_or_else(|| unobservable(f64::INFINITY))?;
    let observability: Observability = verdict(&marginal, s2, config.sigma_limit_rad)?;
    let sigma = lsq::sigmas(&(inverse.view((0, 0), (3, 3)) * s2));
    let formal_sigma_rad = [sigma[0], sigma[1], sigma[2]];
    let jackknife_sigma_rad = drift_jackknife(&problem, &normal);
    Ok(CalibrationReport::assemble(
        angles,
        [formal_sigma_rad, jackknife_sigma_rad],
        iteration,
        association.assigned.len(),
        history,
        converged,
        CostKind::Planes,
        observability,
        Some(HeadingScaleCorrection {
            knot_spacing_s: basis.spacing_s,
            scale: basis.knot_scales(&q),
            heading_rad: basis.knot_headings(&q),
            heading_rate_rad_per_s: basis.heading_rate_index().map(|i| q[i]),
        }),
    ))
}

/// The delete-one-time-block jackknife of [`jackknife`] on the system with the
/// trajectory correction: each block's re-fit is one Gauss–Newton step of the globals.
fn drift_jackknife(problem: &DriftProblem<'_>, normal: &crate::lsq::BlockedNormal) -> [f64; 3] {
    let blocks = normal.len();
    if blocks < 2 {
        return [f64::NAN; 3];
    }
    let estimates: Vec<[f64; 3]> = (0..blocks)
        .filter_map(|b| {
            let (s, g) = problem.reduce(&normal.without(b), MIN_PLANE_RESIDUALS);
            s.cholesky().map(|c| {
                let step = -c.solve(&g);
                [step[0], step[1], step[2]]
            })
        })
        .collect();
    jackknife_sigma(&estimates)
}

/// Delete-one-block jackknife over time, each re-fit one Gauss–Newton step from the
/// estimate (the problem is nearly linear there, so one step is the re-fit to first
/// order): `θ_b = θ̂ − S_b⁻¹ g_b` with `S_b`, `g_b` the reduced information and gradient
/// without block `b`; `σ² = (B − 1)/B Σ (θ_b − θ̄)²`.
fn jackknife(information: &Information, blocks: usize) -> [f64; 3] {
    if blocks < 2 {
        return [f64::NAN; 3];
    }
    let estimates: Vec<[f64; 3]> = (0..blocks)
        .filter_map(|b| {
            let (s, g) = reduce(&information.without(b), MIN_PLANE_RESIDUALS);
            s.cholesky().map(|c| {
                let step = -c.solve(&g);
                [step[0], step[1], step[2]]
            })
        })
        .collect();
    jackknife_sigma(&estimates)
}

/// Every `n`-th beam so that at most `count` remain, spread evenly over the drive.
fn subsample(beams: &[PosedBeam], count: usize) -> Vec<PosedBeam> {
    let stride = beams.len().div_ceil(count.max(1)).max(1);
    beams.iter().step_by(stride).copied().collect()
}

/// The largest difference between two mounts' angles, rad.
fn largest_difference(a: MountAngles, b: MountAngles) -> f64 {
    a.to_array()
        .iter()
        .zip(b.to_array())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
