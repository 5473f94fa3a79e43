//! The refinement: submaps, registration candidates, checks, pose graph, correction.

use std::collections::{HashMap, HashSet};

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
    /// Most registrations on average per submap: beyond it each submap keeps only the
    /// earlier submaps it overlaps most (see `candidates`).
    pub registrations_per_submap: usize,
    /// Most source points over all registrations: a drive with more registrations than
    /// this allows at [`IcpConfig::max_source_points`] each registers every pair on
    /// fewer points (never under 1000), its many registrations of
    /// each place averaging them.
    pub source_points_budget: usize,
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

/// Fewest source points a registration is given however many there are (see
/// [`RefineConfig::source_points_budget`]): enough for the ICP estimate's σ to stay well
/// under the lidar's range noise.
const MIN_SOURCE_POINTS: usize = 1000;

impl Default for RefineConfig {
    fn default() -> Self {
        Self {
            submap: SubmapConfig::default(),
            icp: IcpConfig::default(),
            solver: SolverConfig::default(),
            overlap_voxel_m: 0.25,
            min_overlap: 0.2,
            registrations_per_submap: 6,
            source_points_budget: 5_000_000,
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
    let travel = Travel::of(poses);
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
            information: invert(&covariance_with_travel(
                a,
                b,
                travel.between(a.anchor_pose, b.anchor_pose),
                config,
            )),
            kind: EdgeKind::Odometry,
        });
    }
    let odometry_edges = graph.edges.len();

    let targets: Vec<PlaneCloud> = parallel_map(&submaps, |s| {
        PlaneCloud::new(
            s.points_in_anchor.clone(),
            config.normal_neighbours,
            config.planarity,
        )
    });
    let voxels = Voxels::of(&submaps, config.overlap_voxel_m);
    let candidates = candidates(submaps.len(), |i, j| voxels.overlap(i, j), config);
    let per_registration = (config.source_points_budget / candidates.len().max(1))
        .max(MIN_SOURCE_POINTS)
        .min(config.icp.max_source_points);
    let config = &RefineConfig {
        icp: IcpConfig {
            max_source_points: per_registration,
            ..config.icp
        },
        ..*config
    };
    let evaluated = parallel_map(&candidates, |&(i, j, overlap)| {
        let initial = submaps[i]
            .world_from_anchor
            .between(&submaps[j].world_from_anchor);
        evaluate(&travel, &submaps, &targets, i, j, initial, overlap, config)
    });
    let mut records = Vec::with_capacity(evaluated.len());
    let mut edge_of_record = Vec::new();
    for (record, edge) in evaluated {
        if let Some(edge) = edge {
            edge_of_record.push((records.len(), graph.edges.len()));
            graph.edges.push(edge);
        }
        records.push(record);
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
    evaluate(
        &Travel::of(poses),
        submaps,
        targets,
        i,
        j,
        initial,
        overlap,
        config,
    )
}

/// [`evaluate_candidate`] with the trajectory's travel precomputed.
fn evaluate(
    travel: &Travel,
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
    let travel_m = travel.between(submaps[i].anchor_pose, submaps[j].anchor_pose);
    let covariance = covariance_with_travel(&submaps[i], &submaps[j], travel_m, config);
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
    let travel_m = Travel::of(poses).between(first.anchor_pose, last.anchor_pose);
    covariance_with_travel(a, b, travel_m, config)
}

/// The distance travelled along a trajectory up to each pose, m: the travel between
/// two anchors in constant time.
struct Travel(Vec<f64>);

impl Travel {
    fn of(poses: &[StampedPose]) -> Self {
        let mut sum = 0.0;
        let mut cumulative = Vec::with_capacity(poses.len());
        for (k, p) in poses.iter().enumerate() {
            if k > 0 {
                let q = &poses[k - 1].pose;
                sum += (p.pose.x_m - q.x_m).hypot(p.pose.y_m - q.y_m);
            }
            cumulative.push(sum);
        }
        Self(cumulative)
    }

    /// Travel between poses `a` and `b` (either order; indices past the end are the end).
    fn between(&self, a: usize, b: usize) -> f64 {
        let at = |k: usize| self.0.get(k).or(self.0.last()).copied().unwrap_or(0.0);
        (at(b) - at(a)).abs()
    }
}

/// [`relative_covariance`] with the travel between the anchors given.
fn covariance_with_travel(
    a: &Submap,
    b: &Submap,
    travel_m: f64,
    config: &RefineConfig,
) -> Matrix3<f64> {
    let (first, last) = if a.anchor_pose <= b.anchor_pose {
        (a, b)
    } else {
        (b, a)
    };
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

/// Each submap's occupied coarse voxels (world frame): a bit set over the voxels any
/// submap occupies, so the overlap of two submaps is a count of the bits they share.
struct Voxels {
    /// One bit set per submap, `words` words each.
    bits: Vec<u64>,
    words: usize,
    /// Occupied voxels of each submap.
    counts: Vec<u32>,
}

impl Voxels {
    fn of(submaps: &[Submap], voxel_m: f64) -> Self {
        let inv = 1.0 / voxel_m;
        let mut index: HashMap<(i64, i64, i64), usize> = HashMap::new();
        let occupied: Vec<Vec<usize>> = submaps
            .iter()
            .map(|submap| {
                let mut ids: Vec<usize> = submap
                    .points_in_anchor
                    .iter()
                    .map(|p| {
                        let w = submap.world_from_anchor.transform_point(p);
                        let key = (
                            (w[0] * inv).floor() as i64,
                            (w[1] * inv).floor() as i64,
                            (w[2] * inv).floor() as i64,
                        );
                        let next = index.len();
                        *index.entry(key).or_insert(next)
                    })
                    .collect();
                ids.sort_unstable();
                ids.dedup();
                ids
            })
            .collect();
        let words = index.len().div_ceil(64).max(1);
        let mut bits = vec![0_u64; words * submaps.len()];
        for (k, ids) in occupied.iter().enumerate() {
            for &id in ids {
                bits[k * words + id / 64] |= 1 << (id % 64);
            }
        }
        let counts = occupied.iter().map(|ids| ids.len() as u32).collect();
        Self {
            bits,
            words,
            counts,
        }
    }

    /// The fraction of the smaller of submaps `i` and `j`'s voxels the other also holds.
    fn overlap(&self, i: usize, j: usize) -> f64 {
        let small = self.counts[i].min(self.counts[j]);
        if small == 0 {
            return 0.0;
        }
        let (a, b) = (
            &self.bits[i * self.words..(i + 1) * self.words],
            &self.bits[j * self.words..(j + 1) * self.words],
        );
        let shared: u32 = a.iter().zip(b).map(|(x, y)| (x & y).count_ones()).sum();
        f64::from(shared) / f64::from(small)
    }
}

/// The registration candidates `(i, j, overlap)`, `i < j`, in the order `(j, i)`: the
/// pairs whose coarse voxels overlap by `min_overlap`, at most `K` for each `j` (the
/// earlier submaps it overlaps most), with `K` the largest that keeps the total within
/// `registrations_per_submap` times the submaps. A room-sized drive registers every
/// overlapping pair; a drive that revisits one place for an hour registers in proportion
/// to its length, not its square.
fn candidates(
    submaps: usize,
    overlap: impl Fn(usize, usize) -> f64,
    config: &RefineConfig,
) -> Vec<(usize, usize, f64)> {
    let mut per_j: Vec<Vec<(usize, usize, f64)>> = (0..submaps)
        .map(|j| {
            let mut of_j: Vec<(usize, usize, f64)> = (0..j)
                .map(|i| (i, j, overlap(i, j)))
                .filter(|&(_, _, overlap)| overlap >= config.min_overlap)
                .collect();
            of_j.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
            of_j
        })
        .collect();
    let budget = config.registrations_per_submap * submaps;
    let total = |k: usize| per_j.iter().map(|c| c.len().min(k)).sum::<usize>();
    let longest = per_j.iter().map(Vec::len).max().unwrap_or(0);
    // The largest per-submap bound within the budget (the totals grow with it).
    let (mut low, mut high) = (0, longest);
    while low < high {
        let mid = (low + high).div_ceil(2);
        if total(mid) <= budget {
            low = mid;
        } else {
            high = mid - 1;
        }
    }
    let bound = low.max(1);
    let mut out = Vec::new();
    for of_j in &mut per_j {
        of_j.truncate(bound);
        of_j.sort_by_key(|c| c.0);
        out.extend_from_slice(of_j);
    }
    out
}

/// `f` of every item, in the items' order, on the machine's cores: the items are taken
/// one at a time from a shared counter, so the result is the same whatever the number of
/// threads.
fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len());
    if threads <= 1 {
        return items.iter().map(&f).collect();
    }
    let next = AtomicUsize::new(0);
    let work = || {
        let mut done = Vec::new();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let Some(item) = items.get(k) else { break };
            done.push((k, f(item)));
        }
        done
    };
    let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
        let others: Vec<_> = (1..threads).map(|_| scope.spawn(work)).collect();
        let mut done = work();
        for other in others {
            done.extend(
                other
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e)),
            );
        }
        done
    });
    done.sort_unstable_by_key(|&(k, _)| k);
    done.into_iter().map(|(_, r)| r).collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A short drive keeps every overlapping pair; a long one that overlaps itself
    /// everywhere keeps the budget, each submap its best-overlapping earlier ones.
    #[test]
    fn candidates_keep_every_pair_of_a_short_drive_and_the_budget_of_a_long_one() {
        let config = RefineConfig::default();
        // Every pair overlaps, the nearer in time the more.
        let closeness = |i: usize, j: usize| 1.0 - (j - i) as f64 / 1000.0;
        let short = candidates(6, closeness, &config);
        assert_eq!(short.len(), 6 * 5 / 2);
        // Pairs too far apart to overlap are never candidates.
        let apart = candidates(6, |i, j| if j - i > 2 { 0.0 } else { 0.5 }, &config);
        assert!(apart.iter().all(|&(i, j, _)| j - i <= 2));
        assert_eq!(apart.len(), 5 + 4);

        let n = 400;
        let long = candidates(n, closeness, &config);
        assert!(long.len() <= config.registrations_per_submap * n);
        assert!(long.len() > (config.registrations_per_submap - 1) * n);
        for j in 0..n {
            let of_j: Vec<usize> = long.iter().filter(|c| c.1 == j).map(|c| c.0).collect();
            // The nearest earlier submaps (the largest overlaps), in index order.
            let kept = of_j.len();
            assert_eq!(of_j, (j - kept..j).collect::<Vec<_>>(), "submap {j}");
        }
    }

    #[test]
    fn parallel_map_keeps_the_items_order() {
        let items: Vec<u64> = (0..1000).collect();
        let squares = parallel_map(&items, |x| x * x);
        assert_eq!(squares, items.iter().map(|x| x * x).collect::<Vec<_>>());
        assert!(parallel_map(&[] as &[u64], |x| *x).is_empty());
    }
}
