//! The refinement stage of a map: the estimator's trajectory, smoothed, corrected by a
//! pose graph of submap registrations and fitted to the room's large planes (heading
//! and distance scale free), before the cloud is assembled with it.
//!
//! Each candidate trajectory is judged by the same measure, [`plane_consistency`]: the
//! robust spread of the beams about the planes of its own cloud. The plane fit starts
//! from whichever of the smoothed and the registered trajectories is the more
//! consistent, and the refined trajectory is kept only when it is at least as
//! consistent as the estimator's own; otherwise the map is the estimator's and says
//! why.

use std::path::Path;

use scantwin_core::assemble::{CloudError, CloudPoint, MapReport, Mapper, MapperConfig};
use scantwin_core::frames::PlanarPose;
use scantwin_core::refine::{
    PlaneFitConfig, PlaneFitReport, PlaneFitSkipped, Pose2, RefineConfig, RefineReport,
    fit_to_planes, move_points, plane_consistency, refine_trajectory,
};
use scantwin_core::robot::RobotDescription;
use scantwin_core::trajectory::{StampedPoint, StampedPose, TrajectoryError, trajectory_error};
use serde::Serialize;

use super::stream::{EvenSample, stream};
use crate::score;

/// What the refinement did (`MAP.json`'s `refine` section).
#[derive(Debug, Serialize)]
pub struct RefineSummary {
    /// Wall time of the refinement: the first pass (EKF + smoothing), the submaps, the
    /// registrations and the solve; not the final assembly nor the truth scoring, s.
    pub time_s: f64,
    /// The estimator's trajectory against truth, before refinement.
    pub trajectory_error_before: Option<TrajectoryError>,
    /// The estimator's trajectory smoothed (Rauch–Tung–Striebel) against truth: the
    /// starting point of the pose graph.
    pub trajectory_error_smoothed: Option<TrajectoryError>,
    /// The smoothed trajectory corrected by the pose graph (before the plane fit)
    /// against truth.
    pub trajectory_error_registered: Option<TrajectoryError>,
    /// The refined trajectory (graph, then plane fit) against truth.
    pub trajectory_error_after: Option<TrajectoryError>,
    /// Whether the refinement worked on planar poses: the floor was level (the base's
    /// tilt from rest under 5 mrad RMS), so the height, roll and pitch are the start's;
    /// otherwise the estimator's 3D poses keep theirs.
    pub planar: bool,
    /// The last stage: the trajectory fitted to the room's large planes, or why not.
    pub plane_fit: PlaneFitOutcome,
    /// How consistent each trajectory's cloud is with its own planes, and which one the
    /// plane fit started from.
    pub consistency: Consistency,
    /// Why the refined trajectory was not used (the map is then the estimator's, as
    /// with `--no-refine`); `None` when it was.
    pub declined: Option<String>,
    /// The cloud assembled with the estimator's trajectory against the true hits.
    pub cloud_error_before: Option<CloudError>,
    /// The refined cloud against the true hits.
    pub cloud_error_after: Option<CloudError>,
    /// The cloud placed with the true trajectory against the true hits: the lidar's own
    /// noise (and the mount's error), the floor any trajectory can reach.
    pub cloud_error_true_trajectory: Option<CloudError>,
    /// Submaps, constraints accepted and rejected, loops, corrections.
    #[serde(flatten)]
    pub report: RefineReport,
    /// Each anchor: stamp, estimated and corrected `world_from_anchor`, and with truth
    /// the planar position error before and after, m.
    pub anchors: Vec<AnchorSummary>,
}

/// The consistency of the trajectories ([`plane_consistency`]: the robust σ of the
/// beams' range residuals about the planes of each one's cloud, relative to the
/// range); `None` where too few beams fell on planes to tell.
#[derive(Debug, Clone, Serialize)]
pub struct Consistency {
    /// The estimator's (filtered) trajectory: what `--no-refine` maps with.
    pub ekf: Option<f64>,
    /// The refined trajectory.
    pub refined: Option<f64>,
    /// The trajectory the kept plane fit started from: `smoothed` or `registered` (the
    /// pose graph's). The first start is the smoothed one when the fit's distance
    /// scale is free, the registered one when it is held.
    pub start: &'static str,
    /// Why the fit from the first start was not kept, when it was not.
    pub first_start_declined: Option<String>,
}

/// What the plane fit of the refinement did.
#[derive(Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneFitOutcome {
    /// The trajectory was fitted: rounds, planes, beams, residuals, corrections.
    Fitted(PlaneFitReport),
    /// The trajectory was left as the pose graph made it, and why.
    Skipped(PlaneFitSkipped),
}

/// One anchor of the pose graph.
#[derive(Debug, Serialize)]
pub struct AnchorSummary {
    /// Stamp, ns.
    pub stamp_ns: i64,
    /// Before refinement.
    pub estimated: Pose2,
    /// After.
    pub corrected: Pose2,
    /// The true `world_from_base` at the stamp, when known.
    pub truth: Option<Pose2>,
    /// Position error against truth before, m.
    pub error_before_m: Option<f64>,
    /// Position error against truth after, m.
    pub error_after_m: Option<f64>,
}

/// What the refinement stage made: the corrected trajectory, and how it got there.
#[derive(Debug)]
pub(super) struct Refinement {
    /// Whether the refinement worked on planar poses (a level floor).
    pub planar: bool,
    /// The corrected trajectory the cloud is assembled with; `None` when the refinement
    /// declined (see `declined`) and the map is the estimator's.
    pub poses: Option<Vec<StampedPose>>,
    consistency: Consistency,
    declined: Option<String>,
    /// The first pass (the estimator's trajectory): counters and errors against truth.
    before: MapReport,
    smoothed: Option<TrajectoryError>,
    registered: Option<TrajectoryError>,
    noise_floor: Option<CloudError>,
    report: RefineReport,
    plane_fit: PlaneFitOutcome,
    anchors: Vec<AnchorSummary>,
    time_s: f64,
}

impl Refinement {
    /// The `refine` section of `MAP.json`, with `after`, the report of the cloud
    /// assembled with the corrected trajectory.
    pub fn summary(self, after: &MapReport) -> RefineSummary {
        RefineSummary {
            time_s: self.time_s,
            cloud_error_true_trajectory: self.noise_floor,
            trajectory_error_before: self.before.trajectory_error,
            trajectory_error_smoothed: self.smoothed,
            trajectory_error_registered: self.registered,
            planar: self.planar,
            plane_fit: self.plane_fit,
            consistency: self.consistency,
            declined: self.declined,
            trajectory_error_after: after.trajectory_error,
            cloud_error_before: self.before.cloud_error,
            cloud_error_after: after.cloud_error,
            report: self.report,
            anchors: self.anchors,
        }
    }
}

/// The refinement of `recording`'s trajectory: a first pass assembles the cloud with the
/// estimator's trajectory (smoothed, Rauch–Tung–Striebel), [`refine_trajectory`] corrects
/// it from submap registrations, and [`fit_to_planes`] fits it to the room's planes.
pub(super) fn refine(
    recording: &Path,
    robot: &RobotDescription,
    config: MapperConfig,
) -> anyhow::Result<Refinement> {
    #[allow(clippy::disallowed_methods)] // the report gives the refinement's wall time
    let started = std::time::Instant::now();
    let mut first = Mapper::new(robot, config);
    first.record_for_smoothing();
    let mut sample = EvenSample::new(REFINE_MAX_POINTS);
    let mut collect = |point: CloudPoint| sample.push(point.stamped());
    stream(recording, &mut first, &mut collect, "mapping (1/2)")?;
    let before = first.finish(&mut collect);
    let points = sample.points;
    let mut smoothed = first.take_smoothed_poses();
    let filtered = first.estimated_poses();
    smoothed.dedup_by_key(|p| p.stamp_ns);
    let base = if smoothed.is_empty() {
        filtered.to_vec()
    } else {
        smoothed
    };
    // On a level floor the refinement works on planar poses: the IMU's attitude noise
    // (≈ 0.7 mrad) and the height it integrates scatter each wall's sheet for nothing.
    let planar = floor_is_level(filtered, config.ekf.resting_roll_pitch_rad);
    let base = if planar {
        flatten(&base, &config.ekf.start_pose)
    } else {
        base
    };
    let points = move_points(points, filtered, &base);
    let outcome = refine_trajectory(&base, &points, &RefineConfig::default());
    let registered: Vec<StampedPose> = base
        .iter()
        .map(|p| StampedPose {
            pose: outcome.correction.apply(p.stamp_ns, &p.pose),
            ..*p
        })
        .collect();
    // The distance scale is the walls' to correct only where the estimator's is fixed
    // (the calibrated wheels); an EKF that learns k at each turn keeps its own.
    let fit_config = PlaneFitConfig {
        free_scale: !config.ekf.estimate_odometry_scale,
        ..PlaneFitConfig::default()
    };
    // The plane stages use an even sample of the beams; the rest are not needed again.
    let step = points.len().div_ceil(fit_config.max_beams.max(1)).max(1);
    let points: Vec<StampedPoint> = {
        let all = points;
        all.iter().step_by(step).copied().collect()
    };
    let consistency_of = |poses: &[StampedPose], points: &[StampedPoint]| {
        plane_consistency(poses, points, &config.mount, &fit_config)
    };
    let ekf_consistency = consistency_of(filtered, &move_points(points.clone(), &base, filtered));
    let truth = first.truth_poses();
    let smoothed_error = trajectory_error(&base, truth);
    let registered_error = trajectory_error(&registered, truth);
    // With the scale free the fit starts from the smoothed trajectory: its error is the
    // estimator's (a heading walk and a distance scale), the form of the fit's
    // correction, where the pose graph's piecewise corrections are not a scale. With
    // the scale held it starts from the registered one, whose loop closures it keeps.
    // The other is the second start, when the first fit is skipped or leaves the cloud
    // less consistent than the estimator's.
    let starts = if fit_config.free_scale {
        [("smoothed", &base), ("registered", &registered)]
    } else {
        [("registered", &registered), ("smoothed", &base)]
    };
    let attempt = |(start, start_poses): (&'static str, &Vec<StampedPose>)| {
        let start_points = move_points(points.clone(), &base, start_poses);
        let (poses, outcome) =
            match fit_to_planes(start_poses, &start_points, &config.mount, &fit_config) {
                Ok((poses, report)) => (poses, PlaneFitOutcome::Fitted(report)),
                Err(skipped) => (start_poses.clone(), PlaneFitOutcome::Skipped(skipped)),
            };
        let refined = consistency_of(&poses, &move_points(start_points, start_poses, &poses));
        // A skipped fit leaves its start, which is kept or declined as any candidate.
        let declined = decline_reason(refined, ekf_consistency);
        (start, poses, outcome, refined, declined)
    };
    let (start, poses, plane_fit, refined_consistency, declined) = attempt(starts[0]);
    // The second start when the first fit was skipped or declined.
    let retry = match &plane_fit {
        PlaneFitOutcome::Skipped(why) => Some(format!("the plane fit was skipped ({why:?})")),
        PlaneFitOutcome::Fitted(_) => declined.clone(),
    };
    let (first_declined, (start, poses, plane_fit, refined_consistency, declined)) = match retry {
        None => (
            None,
            (start, poses, plane_fit, refined_consistency, declined),
        ),
        Some(why) => (Some(why), attempt(starts[1])),
    };
    drop(points);
    let consistency = Consistency {
        ekf: ekf_consistency,
        refined: refined_consistency,
        start,
        first_start_declined: first_declined,
    };
    let anchors = score::anchor_summaries(outcome.correction.anchors(), truth);
    let time_s = started.elapsed().as_secs_f64();
    // Scoring only (truth), not part of the refinement's time.
    let noise_floor = score::noise_floor(recording, robot, config, &base, truth)?;
    Ok(Refinement {
        planar,
        poses: declined.is_none().then_some(poses),
        consistency,
        declined,
        before,
        smoothed: smoothed_error,
        registered: registered_error,
        noise_floor,
        report: outcome.report,
        plane_fit,
        anchors,
        time_s,
    })
}

/// Why a refined trajectory is not kept: its cloud must be at least as consistent
/// with its planes as the estimator's.
fn decline_reason(refined: Option<f64>, ekf: Option<f64>) -> Option<String> {
    match (refined, ekf) {
        (Some(refined), Some(ekf)) if refined > ekf => Some(format!(
            "the refined cloud is less consistent with its planes than the estimator's \
             (relative range residual σ {refined:.5} against {ekf:.5})"
        )),
        (None, _) => {
            Some("too few beams fell on large planes to judge the refined trajectory".to_owned())
        }
        _ => None,
    }
}

/// Most points the refinement keeps of the first pass (an even subsample, 128 MB): a
/// room-sized drive of a few minutes keeps every point; an hour's 18 M keep one in
/// eight, still hundreds in each 0.1 m voxel of a submap, so memory stays bounded
/// however long the recording.
const REFINE_MAX_POINTS: usize = 4_000_000;

/// RMS of the base's tilt from its resting attitude under which a floor counts as level
/// and the refinement works on planar poses, rad: seven times the filtered attitude's
/// σ (≈ 0.7 mrad), and a third of a 1.5 % ramp's slope.
const LEVEL_TILT_RMS_RAD: f64 = 5e-3;

/// Whether `poses` stay level: the RMS of their roll and pitch from `resting` (the
/// chassis' attitude at rest) is under [`LEVEL_TILT_RMS_RAD`].
fn floor_is_level(poses: &[StampedPose], resting: [f64; 2]) -> bool {
    let n = poses.len().max(1) as f64;
    let mean_square = poses
        .iter()
        .map(|p| (p.pose.roll_rad - resting[0]).powi(2) + (p.pose.pitch_rad - resting[1]).powi(2))
        .sum::<f64>()
        / n;
    mean_square.sqrt() < LEVEL_TILT_RMS_RAD
}

/// `poses` with the height, roll and pitch of `start` (planar poses).
fn flatten(poses: &[StampedPose], start: &PlanarPose) -> Vec<StampedPose> {
    poses
        .iter()
        .map(|p| StampedPose {
            pose: PlanarPose {
                z_m: start.z_m,
                roll_rad: start.roll_rad,
                pitch_rad: start.pitch_rad,
                ..p.pose
            },
            ..*p
        })
        .collect()
}
