//! The refinement: submaps, registration candidates, checks, pose graph, correction.

use std::collections::HashSet;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::{
    AnchorCorrection, ConstraintRecord, CorrectedAnchor, Edge, EdgeKind, IcpConfig, PlaneCloud,
    Pose2, PoseGraph, RefineReport, Rejections, SolverConfig, SolverReport, StopReason, Submap,
    SubmapConfig, Verdict, build_submaps, register_planar,
};
use crate::frames::wrap_angle;
use crate::trajectory::{StampedPoint, StampedPose};

/// Settings of [`refine_trajectory`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineConfig {
    /// How submaps are cut.
    pub submap: SubmapConfig,
    /// Registration.
    pub icp: IcpConfig,
    /// Pose-graph solver.
    pub solver: SolverConfig,
    /// Coarse voxel size of the overlap test between submaps, m.
    pub overlap_voxel_m: f64,
    /// Smallest shared fraction of coarse voxels for a registration candidate.
    pub min_overlap: f64,
    /// Candidates whose anchors are further apart in time are loop closures, ns.
    pub loop_min_gap_ns: i64,
    /// Neighbours of the target's normal fits.
    pub normal_neighbours: usize,
    /// Planarity of a normal fit (smallest over middle scatter eigenvalue).
    pub planarity: f64,
    /// χ² gate (3 degrees of freedom) of a registration against the estimator's
    /// relative pose, and of an edge in the optimised graph.
    pub gate_chi2: f64,
    /// Floor of the estimator's relative position σ, m, plus `floor_per_m` per metre
    /// travelled.
    pub floor_position_m: f64,
    /// See `floor_position_m`.
    pub floor_per_m: f64,
    /// Floor of the estimator's relative heading σ, rad.
    pub floor_yaw_rad: f64,
}

impl Default for RefineConfig {
    fn default() -> Self {
        Self {
            submap: SubmapConfig::default(),
            icp: IcpConfig::default(),
            solver: SolverConfig::default(),
            overlap_voxel_m: 0.25,
            min_overlap: 0.2,
            loop_min_gap_ns: 20_000_000_000,
            normal_neighbours: 20,
            planarity: 0.1,
            // χ²(3) at p = 0.001.
            gate_chi2: 16.27,
            floor_position_m: 0.005,
            floor_per_m: 0.005,
            floor_yaw_rad: 0.002,
        }
    }
}

/// The corrected trajectory and the report.
#[derive(Debug, Clone)]
pub struct RefineOutcome {
    /// Applies to every estimated pose.
    pub correction: AnchorCorrection,
    /// What was done.
    pub report: RefineReport,
    /// The submaps (anchors as estimated).
    pub submaps: Vec<Submap>,
}

/// Refines `poses` (the estimator's trajectory, time order) with `points`
/// (world positions with their stamps, placed with `poses`, stamp order): cuts submaps,
/// registers every pair whose clouds overlap (and only those: the estimator proposes
/// them), keeps the matches that pass ICP's checks and agree with the estimator within
/// its uncertainty, optimises the pose graph and returns the correction.
pub fn refine_trajectory(
    poses: &[StampedPose],
    points: &[StampedPoint],
    config: &RefineConfig,
) -> RefineOutcome {
    let submaps = build_submaps(poses, points, &config.submap);
    let mut graph = PoseGraph {
        nodes: submaps.iter().map(|s| s.world_from_anchor).collect(),
        edges: Vec::new(),
    };
    for k in 1..submaps.len() {
        let (a, b) = (&submaps[k - 1], &submaps[k]);
        graph.edges.push(Edge {
            from: k - 1,
            to: k,
            measurement: a.world_from_anchor.between(&b.world_from_anchor),
            information: invert(&relative_covariance(poses, a, b, config)),
            kind: EdgeKind::Odometry,
        });
    }
    let odometry_edges = graph.edges.len();

    let targets: Vec<PlaneCloud> = submaps
        .iter()
        .map(|s| {
            PlaneCloud::new(
                s.points_in_anchor.clone(),
                config.normal_neighbours,
                config.planarity,
            )
        })
        .collect();
    let voxels: Vec<HashSet<(i64, i64, i64)>> = submaps
        .iter()
        .map(|s| coarse_voxels(s, config.overlap_voxel_m))
        .collect();
    let mut records = Vec::new();
    let mut edge_of_record = Vec::new();
    for j in 0..submaps.len() {
        for i in 0..j {
            let overlap = overlap(&voxels[i], &voxels[j]);
            if overlap < config.min_overlap {
                continue;
            }
            let initial = submaps[i]
                .world_from_anchor
                .between(&submaps[j].world_from_anchor);
            let (record, edge) =
                evaluate_candidate(poses, &submaps, &targets, i, j, initial, overlap, config);
            if let Some(edge) = edge {
                edge_of_record.push((records.len(), graph.edges.len()));
                graph.edges.push(edge);
            }
            records.push(record);
        }
    }

    let mut solver = graph.optimize(&config.solver);
    // Edges the optimum still cannot explain are left out, and the graph solved again.
    let outliers: Vec<(usize, usize)> = edge_of_record
        .iter()
        .copied()
        .filter(|&(_, e)| graph.edges[e].chi2(&graph.nodes) > config.gate_chi2)
        .collect();
    if !outliers.is_empty() {
        for &(r, _) in &outliers {
            records[r].verdict = Verdict::OutlierInGraph;
        }
        let drop: HashSet<usize> = outliers.iter().map(|&(_, e)| e).collect();
        let edges = std::mem::take(&mut graph.edges);
        graph.edges = edges
            .into_iter()
            .enumerate()
            .filter(|(e, _)| !drop.contains(e))
            .map(|(_, edge)| edge)
            .collect();
        graph.nodes = submaps.iter().map(|s| s.world_from_anchor).collect();
        let again = graph.optimize(&config.solver);
        solver = SolverReport {
            iterations: solver.iterations + again.iterations,
            initial_cost: solver.initial_cost,
            final_cost: again.final_cost,
            stop: again.stop,
        };
    }
    if graph.edges.len() == odometry_edges {
        solver.stop = StopReason::Trivial;
        graph.nodes = submaps.iter().map(|s| s.world_from_anchor).collect();
    }

    let anchors: Vec<CorrectedAnchor> = submaps
        .iter()
        .zip(&graph.nodes)
        .map(|(s, corrected)| CorrectedAnchor {
            stamp_ns: s.anchor_stamp_ns,
            estimated: s.world_from_anchor,
            corrected: *corrected,
        })
        .collect();
    let report = summarise(&submaps, &anchors, odometry_edges, records, solver);
    RefineOutcome {
        correction: AnchorCorrection::new(anchors),
        report,
        submaps,
    }
}

/// Registers submap `j` onto submap `i` from `initial` (`i_from_j`), checks the match
/// and, if it is trusted, returns its constraint.
///
/// The checks, in order: ICP's own (inliers, overlap, RMS, at least one constrained
/// direction), then agreement with the estimator: the change `z_est⁻¹ ∘ z_icp` must
/// pass `gate_chi2` under the estimator's relative covariance of the two anchors. A
/// proposal that is not the estimator's own guess (a place-recognition candidate, or
/// the wrong one of two identical rooms) is judged the same way.
pub fn evaluate_candidate(
    poses: &[StampedPose],
    submaps: &[Submap],
    targets: &[PlaneCloud],
    i: usize,
    j: usize,
    initial: Pose2,
    overlap: f64,
    config: &RefineConfig,
) -> (ConstraintRecord, Option<Edge>) {
    let registration = register_planar(
        &submaps[j].points_in_anchor,
        &targets[i],
        initial,
        &config.icp,
    );
    let estimated = submaps[i]
        .world_from_anchor
        .between(&submaps[j].world_from_anchor);
    let change = estimated.between(&registration.target_from_source);
    let covariance = relative_covariance(poses, &submaps[i], &submaps[j], config);
    let d = Vector3::new(change.x_m, change.y_m, change.yaw_rad);
    let odometry_chi2 = (d.transpose() * invert(&covariance) * d)[(0, 0)];
    let gap_ns = submaps[j].anchor_stamp_ns - submaps[i].anchor_stamp_ns;
    let kind = if gap_ns >= config.loop_min_gap_ns {
        EdgeKind::Loop
    } else {
        EdgeKind::Sequential
    };
    let verdict = match registration.failure {
        Some(failure) => Verdict::Rejected(failure),
        None if odometry_chi2.is_nan() || odometry_chi2 > config.gate_chi2 => {
            Verdict::InconsistentWithOdometry
        }
        None if registration.degenerate_directions > 0 => Verdict::AcceptedPartial,
        None => Verdict::Accepted,
    };
    let record = ConstraintRecord {
        from: i,
        to: j,
        kind,
        overlap,
        verdict,
        inliers: registration.inliers,
        inlier_fraction: registration.inlier_fraction,
        rms_m: registration.rms_m,
        constraint: registration.constraint,
        change,
        odometry_chi2,
    };
    let edge = verdict.is_accepted().then_some(Edge {
        from: i,
        to: j,
        measurement: registration.target_from_source,
        information: registration.information,
        kind,
    });
    (record, edge)
}

/// The estimator's covariance of anchor `b` relative to anchor `a`, in `a`'s frame:
/// the growth of the filter's covariance between them, `R_aᵀ (P_b − P_a) R_a`, with its
/// negative part (where an update shrank it) clipped, plus a floor of
/// `(floor_position_m + floor_per_m · travel)²` and `floor_yaw_rad²`.
pub fn relative_covariance(
    poses: &[StampedPose],
    a: &Submap,
    b: &Submap,
    config: &RefineConfig,
) -> Matrix3<f64> {
    let (first, last) = if a.anchor_pose <= b.anchor_pose {
        (a, b)
    } else {
        (b, a)
    };
    let travel_m: f64 = poses[first.anchor_pose..=last.anchor_pose.min(poses.len() - 1)]
        .windows(2)
        .map(|w| (w[1].pose.x_m - w[0].pose.x_m).hypot(w[1].pose.y_m - w[0].pose.y_m))
        .sum();
    let (sin, cos) = a.world_from_anchor.yaw_rad.sin_cos();
    let rotation = Matrix3::new(cos, -sin, 0.0, sin, cos, 0.0, 0.0, 0.0, 1.0);
    let growth =
        rotation.transpose() * (last.anchor_covariance - first.anchor_covariance) * rotation;
    let growth = 0.5 * (growth + growth.transpose());
    let eigen = SymmetricEigen::new(growth);
    let mut clipped = Matrix3::zeros();
    for k in 0..3 {
        let v = eigen.eigenvectors.column(k);
        clipped += v * v.transpose() * eigen.eigenvalues[k].max(0.0);
    }
    let position = config.floor_position_m + config.floor_per_m * travel_m;
    clipped
        + Matrix3::from_diagonal(&Vector3::new(
            position.powi(2),
            position.powi(2),
            config.floor_yaw_rad.powi(2),
        ))
}

fn invert(covariance: &Matrix3<f64>) -> Matrix3<f64> {
    covariance
        .try_inverse()
        .map(|m| 0.5 * (m + m.transpose()))
        .unwrap_or_else(Matrix3::zeros)
}

fn coarse_voxels(submap: &Submap, voxel_m: f64) -> HashSet<(i64, i64, i64)> {
    let inv = 1.0 / voxel_m;
    submap
        .points_in_anchor
        .iter()
        .map(|p| {
            let w = submap.world_from_anchor.transform_point(p);
            (
                (w[0] * inv).floor() as i64,
                (w[1] * inv).floor() as i64,
                (w[2] * inv).floor() as i64,
            )
        })
        .collect()
}

fn overlap(a: &HashSet<(i64, i64, i64)>, b: &HashSet<(i64, i64, i64)>) -> f64 {
    let (small, large) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    if small.is_empty() {
        return 0.0;
    }
    small.iter().filter(|v| large.contains(v)).count() as f64 / small.len() as f64
}

fn summarise(
    submaps: &[Submap],
    anchors: &[CorrectedAnchor],
    odometry_edges: usize,
    constraints: Vec<ConstraintRecord>,
    solver: SolverReport,
) -> RefineReport {
    let mut rejected_by = Rejections::default();
    let (mut accepted, mut accepted_partial, mut loops_closed) = (0, 0, 0);
    for record in &constraints {
        match record.verdict {
            Verdict::Accepted => accepted += 1,
            Verdict::AcceptedPartial => accepted_partial += 1,
            Verdict::Rejected(super::IcpFailure::TooFewInliers) => rejected_by.too_few_inliers += 1,
            Verdict::Rejected(super::IcpFailure::LowOverlap) => rejected_by.low_overlap += 1,
            Verdict::Rejected(super::IcpFailure::HighRms) => rejected_by.high_rms += 1,
            Verdict::Rejected(super::IcpFailure::Degenerate) => rejected_by.degenerate += 1,
            Verdict::InconsistentWithOdometry => rejected_by.inconsistent_with_odometry += 1,
            Verdict::OutlierInGraph => rejected_by.outlier_in_graph += 1,
        }
        if record.verdict.is_accepted() && record.kind == EdgeKind::Loop {
            loops_closed += 1;
        }
    }
    let rejected = constraints.len() - accepted - accepted_partial;
    let loop_note = if loops_closed == 0 {
        "no loop was closed: no revisited place passed the checks; the trajectory is corrected by the sequential matches only".to_owned()
    } else {
        format!("{loops_closed} loop closures accepted")
    };
    let mut sum_sq = 0.0;
    let (mut max_m, mut max_yaw) = (0.0_f64, 0.0_f64);
    for a in anchors {
        let d = (a.corrected.x_m - a.estimated.x_m).hypot(a.corrected.y_m - a.estimated.y_m);
        sum_sq += d * d;
        max_m = max_m.max(d);
        max_yaw = max_yaw.max(wrap_angle(a.corrected.yaw_rad - a.estimated.yaw_rad).abs());
    }
    RefineReport {
        submaps: submaps.len(),
        odometry_edges,
        candidates: constraints.len(),
        accepted,
        accepted_partial,
        rejected,
        rejected_by,
        loops_closed,
        loop_note,
        solver,
        correction_rms_m: (sum_sq / anchors.len().max(1) as f64).sqrt(),
        correction_max_m: max_m,
        correction_max_yaw_rad: max_yaw,
        constraints,
    }
}
