//! Scoring against a simulation's truth: what the estimates would be judged by, kept
//! apart from the estimators (which never see truth).

use std::path::Path;

use scantwin_core::assemble::{CloudError, CloudPoint, Mapper, MapperConfig};
use scantwin_core::calibrate::CalibrationReport;
use scantwin_core::frames::PlanarPose;
use scantwin_core::refine::{CorrectedAnchor, Pose2};
use scantwin_core::robot::RobotDescription;
use scantwin_core::trajectory::StampedPose;
use scantwin_core::truth::{SimulationTruth, TruthPose, mount_relative_to_floor, resting_attitude};
use serde::Serialize;

use crate::mapping::{AnchorSummary, stream};

/// The cloud error with the true trajectory (interpolated at the estimator's stamps):
/// one more pass, no output; `None` without truth.
pub fn noise_floor(
    recording: &Path,
    robot: &RobotDescription,
    config: MapperConfig,
    stamps: &[StampedPose],
    truth: &[TruthPose],
) -> anyhow::Result<Option<CloudError>> {
    if truth.is_empty() {
        return Ok(None);
    }
    let true_poses: Vec<StampedPose> = stamps
        .iter()
        .filter_map(|p| {
            // The true (X, Y, θ) with the estimate's height and attitude: the part of
            // the error the refinement can correct.
            let t = true_pose_at(truth, p.stamp_ns)?;
            Some(StampedPose {
                pose: PlanarPose {
                    x_m: t.x_m,
                    y_m: t.y_m,
                    yaw_rad: t.yaw_rad,
                    ..p.pose
                },
                ..*p
            })
        })
        .collect();
    let mut mapper = Mapper::with_poses(robot, config, true_poses);
    let mut ignore = |_: CloudPoint| {};
    stream(recording, &mut mapper, &mut ignore, "noise floor")?;
    Ok(mapper.finish(&mut ignore).cloud_error)
}

/// The anchors with their errors against the true pose at their stamps.
pub fn anchor_summaries(anchors: &[CorrectedAnchor], truth: &[TruthPose]) -> Vec<AnchorSummary> {
    anchors
        .iter()
        .map(|a| {
            let true_pose = true_pose_at(truth, a.stamp_ns).map(|t| Pose2::from_planar(&t));
            let error = |p: &Pose2| true_pose.map(|t| (p.x_m - t.x_m).hypot(p.y_m - t.y_m));
            AnchorSummary {
                truth: true_pose,
                stamp_ns: a.stamp_ns,
                estimated: a.estimated,
                corrected: a.corrected,
                error_before_m: error(&a.estimated),
                error_after_m: error(&a.corrected),
            }
        })
        .collect()
}

/// The true pose at `stamp_ns`, interpolated; `None` outside the truth.
pub fn true_pose_at(truth: &[TruthPose], stamp_ns: i64) -> Option<PlanarPose> {
    let after = truth.partition_point(|t| t.stamp_ns <= stamp_ns);
    let a = truth.get(after.checked_sub(1)?)?;
    let pose = match truth.get(after) {
        Some(b) if b.stamp_ns > a.stamp_ns => a.interpolate(
            b,
            (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64,
        ),
        _ => a.world_from_base,
    };
    Some(PlanarPose::from_isometry(&pose))
}

/// The estimate against a simulated recording's truth.
#[derive(Debug, Clone, Serialize)]
pub struct TruthComparison {
    /// The injected mount (α, β, γ), rad.
    pub injected_rad: [f64; 3],
    /// The chassis' mean roll and pitch over the drive, rad.
    pub chassis_roll_pitch_rad: [f64; 2],
    /// What a calibration from planar poses should find: the injected mount relative to
    /// the floor-levelled base (`truth::mount_relative_to_floor`), rad.
    pub expected_rad: [f64; 3],
    /// Estimate − expected, rad.
    pub error_rad: [f64; 3],
    /// The errors in reported σ.
    pub error_sigmas: [f64; 3],
}

/// Scores `report` against a simulation's truth and its true poses (for the chassis'
/// resting attitude); `None` without poses.
pub fn score_calibration(
    truth: &SimulationTruth,
    poses: &[TruthPose],
    report: &CalibrationReport,
) -> Option<TruthComparison> {
    let injected = truth.mount;
    let (roll, pitch) = resting_attitude(poses)?;
    let expected = mount_relative_to_floor(injected, roll, pitch).to_array();
    let estimate = report.angles().to_array();
    let error_rad: [f64; 3] = std::array::from_fn(|k| estimate[k] - expected[k]);
    Some(TruthComparison {
        injected_rad: injected.to_array(),
        chassis_roll_pitch_rad: [roll, pitch],
        expected_rad: expected,
        error_rad,
        error_sigmas: std::array::from_fn(|k| error_rad[k] / report.sigma_rad[k]),
    })
}
