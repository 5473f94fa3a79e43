//! The refinement stage of a map: the estimator's trajectory, smoothed, corrected by a
//! pose graph of submap registrations and fitted to the room's large planes, before
//! the cloud is assembled with it.

use std::path::Path;

use scantwin_core::assemble::{CloudError, CloudPoint, MapReport, Mapper, MapperConfig};
use scantwin_core::refine::{
    PlaneFitConfig, PlaneFitReport, PlaneFitSkipped, Pose2, RefineConfig, RefineReport,
    fit_to_planes, move_points, refine_trajectory,
};
use scantwin_core::robot::RobotDescription;
use scantwin_core::trajectory::{StampedPoint, StampedPose, TrajectoryError, trajectory_error};
use serde::Serialize;

use super::stream;
use crate::score;

/// What `--refine` did (`MAP.json`'s `refine` section).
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
    /// The last stage: the trajectory fitted to the room's large planes, or why not.
    pub plane_fit: PlaneFitOutcome,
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

/// What the plane fit of `--refine` did.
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
    /// The corrected trajectory the cloud is assembled with.
    pub poses: Vec<StampedPose>,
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
            plane_fit: self.plane_fit,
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
    let mut points: Vec<StampedPoint> = Vec::new();
    let mut collect = |point: CloudPoint| points.push(point.stamped());
    stream(recording, &mut first, &mut collect, "mapping (1/2)")?;
    let before = first.finish(&mut collect);
    let filtered = first.estimated_poses();
    let mut smoothed = first.smoothed_poses();
    smoothed.dedup_by_key(|p| p.stamp_ns);
    let base = if smoothed.is_empty() {
        filtered.to_vec()
    } else {
        smoothed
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
    let points = move_points(points, &base, &registered);
    let plane_fit = fit_to_planes(
        &registered,
        &points,
        &config.mount,
        &PlaneFitConfig::default(),
    );
    drop(points);
    let truth = first.truth_poses();
    let smoothed_error = trajectory_error(&base, truth);
    let registered_error = trajectory_error(&registered, truth);
    let (poses, plane_fit) = match plane_fit {
        Ok((poses, report)) => (poses, PlaneFitOutcome::Fitted(report)),
        Err(skipped) => (registered, PlaneFitOutcome::Skipped(skipped)),
    };
    let anchors = score::anchor_summaries(outcome.correction.anchors(), truth);
    let time_s = started.elapsed().as_secs_f64();
    // Scoring only (truth), not part of the refinement's time.
    let noise_floor = score::noise_floor(recording, robot, config, &base, truth)?;
    Ok(Refinement {
        poses,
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
