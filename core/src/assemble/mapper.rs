//! The streaming pipeline of `scantwin map`: messages in, world points out.

use serde::Serialize;

use super::truth_score::TruthScore;
use super::{Assembler, AssemblerStats, CloudError, CloudPoint, PoseMode};
use crate::collate::{Collator, CollatorStats};
use crate::ekf::{Ekf, EkfConfig, EkfStats};
use crate::frames::LidarMount;
use crate::robot::RobotDescription;
use crate::sensor::Message;
use crate::trajectory::{StampedPose, Trajectory, TrajectoryError};
use crate::truth::TruthPose;

/// Settings of [`Mapper`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapperConfig {
    /// The collator's reorder window, ns.
    pub reorder_window_ns: i64,
    /// The estimator (EKF or odometry only).
    pub ekf: EkfConfig,
    /// Per-beam (deskewed) or per-scan poses.
    pub pose_mode: PoseMode,
    /// The mount: the robot's nominal one or a calibrated one.
    pub mount: LidarMount,
    /// Keep the estimated and true poses to score the trajectory at the end (memory
    /// grows with the drive: ~150 poses a second).
    pub keep_trajectory: bool,
    /// Score every point against `/truth/hits` when the recording has them.
    pub score_cloud: bool,
}

impl MapperConfig {
    /// The EKF with `robot`'s figures, its nominal mount, per-beam poses, a 200 ms
    /// reorder window, scoring on.
    pub fn from_robot(robot: &RobotDescription) -> Self {
        Self {
            reorder_window_ns: 200_000_000,
            ekf: EkfConfig::from_robot(robot),
            pose_mode: PoseMode::PerBeam,
            mount: robot.lidar_mount,
            keep_trajectory: true,
            score_cloud: true,
        }
    }
}

/// What a mapping run did and, with truth, how good it was.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapReport {
    /// The collator's counts (late drops per topic).
    pub collator: CollatorStats,
    /// The estimator's counts (gated, non-finite, backwards per sensor).
    pub ekf: EkfStats,
    /// The assembler's counts.
    pub assembler: AssemblerStats,
    /// Poses the trajectory store rejected as out of order.
    pub trajectory_rejected: u64,
    /// The estimated trajectory against `/truth/pose`, when kept and present.
    pub trajectory_error: Option<TrajectoryError>,
    /// The cloud against `/truth/hits`, when scored and present.
    pub cloud_error: Option<CloudError>,
}

/// Recording → collator → estimator → trajectory → assembler → points.
///
/// Push the messages of a recording in the order they are stored; each point goes to
/// the sink as soon as the trajectory covers its beam, so a recording streams to a PLY
/// without the cloud in memory. Memory stays bounded by the reorder window and the
/// scans waiting for poses (plus the kept trajectory, see
/// [`MapperConfig::keep_trajectory`]).
#[derive(Debug)]
pub struct Mapper {
    config: MapperConfig,
    collator: Collator,
    /// The messages the collator released on the current push (empty between pushes).
    released: Vec<Message>,
    ekf: Ekf,
    trajectory: Trajectory,
    assembler: Assembler,
    /// The scoring against truth, apart from the estimate (which never sees it).
    score: TruthScore,
    estimated: Vec<StampedPose>,
    replacement: Option<(Vec<StampedPose>, usize)>,
}

impl Mapper {
    /// A mapper for `robot` with `config`.
    pub fn new(robot: &RobotDescription, config: MapperConfig) -> Self {
        Self {
            config,
            collator: Collator::new(config.reorder_window_ns),
            released: Vec::new(),
            ekf: Ekf::new(robot, config.ekf),
            trajectory: Trajectory::new(),
            assembler: Assembler::new(config.mount, config.pose_mode),
            score: TruthScore::new(config.keep_trajectory, config.score_cloud),
            estimated: Vec::new(),
            replacement: None,
        }
    }

    /// A mapper that places beams with `poses` instead of the estimator's own (a
    /// refined trajectory computed on an earlier pass over the same recording): each
    /// pose the estimator emits is replaced by the one of `poses` with the same stamp
    /// (kept when there is none). The estimator still runs, for its counters.
    pub fn with_poses(
        robot: &RobotDescription,
        config: MapperConfig,
        mut poses: Vec<StampedPose>,
    ) -> Self {
        poses.sort_by_key(|p| p.stamp_ns);
        Self {
            replacement: Some((poses, 0)),
            ..Self::new(robot, config)
        }
    }

    /// Records what a smoothing pass needs, for [`Mapper::take_smoothed_poses`].
    pub fn record_for_smoothing(&mut self) {
        self.ekf.record_for_smoothing();
    }

    /// The estimator's poses smoothed with the whole recording (after
    /// [`Mapper::finish`]; empty unless [`Mapper::record_for_smoothing`] was called
    /// first). Recording stops and its memory is freed.
    pub fn take_smoothed_poses(&mut self) -> Vec<StampedPose> {
        self.ekf.take_smoothed_poses()
    }

    /// The trajectory window held now.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// Every estimated pose so far (empty unless [`MapperConfig::keep_trajectory`]).
    pub fn estimated_poses(&self) -> &[StampedPose] {
        &self.estimated
    }

    /// The estimated poses, taken out of the mapper (no copy: an hour is ~60 MB).
    pub fn into_estimated_poses(self) -> Vec<StampedPose> {
        self.estimated
    }

    /// Every true pose so far (empty unless [`MapperConfig::keep_trajectory`]).
    pub fn truth_poses(&self) -> &[TruthPose] {
        self.score.truth_poses()
    }

    /// Takes one message of the recording; points it completes go to `sink`.
    pub fn push(&mut self, message: Message, sink: &mut impl FnMut(CloudPoint)) {
        // The released messages go through a buffer kept between pushes (`process`
        // needs the whole mapper while the collator lends them out): no allocation per
        // message.
        let mut released = std::mem::take(&mut self.released);
        released.extend(self.collator.push(message));
        for message in released.drain(..) {
            self.process(message);
        }
        self.released = released;
        self.assemble(sink, false);
    }

    /// Ends the recording: flushes every stage and returns the report.
    pub fn finish(&mut self, sink: &mut impl FnMut(CloudPoint)) -> MapReport {
        let released: Vec<Message> = self.collator.flush().collect();
        for message in released {
            self.process(message);
        }
        self.ekf.finish();
        self.take_poses();
        self.assemble(sink, true);
        let trajectory_error = self.score.trajectory_error(&self.estimated);
        MapReport {
            collator: *self.collator.stats(),
            ekf: *self.ekf.stats(),
            assembler: *self.assembler.stats(),
            trajectory_rejected: self.trajectory.rejected(),
            trajectory_error,
            cloud_error: self.score.cloud_error(),
        }
    }

    fn process(&mut self, message: Message) {
        match message {
            Message::Scan(scan) => {
                let stamp_ns = scan.stamp_ns;
                let index = self.assembler.push_scan(scan);
                self.score.push_scan(index, stamp_ns);
            }
            Message::Wheels(_) | Message::Imu(_) => {
                self.ekf.push(&message);
                self.take_poses();
            }
            Message::TruthPose(truth) => self.score.push_truth_pose(truth),
            Message::TruthHits(hits) => self.score.push_truth_hits(hits),
        }
    }

    fn take_poses(&mut self) {
        for mut pose in self.ekf.poses() {
            if let Some((poses, next)) = self.replacement.as_mut() {
                while poses.get(*next).is_some_and(|p| p.stamp_ns < pose.stamp_ns) {
                    *next += 1;
                }
                if let Some(replacement) = poses.get(*next).filter(|p| p.stamp_ns == pose.stamp_ns)
                {
                    pose = *replacement;
                }
            }
            if self.trajectory.push(pose) && self.config.keep_trajectory {
                match self.estimated.last_mut() {
                    Some(last) if last.stamp_ns == pose.stamp_ns => *last = pose,
                    _ => self.estimated.push(pose),
                }
            }
        }
    }

    fn assemble(&mut self, sink: &mut impl FnMut(CloudPoint), at_end: bool) {
        let Self {
            trajectory,
            assembler,
            score,
            ..
        } = self;
        let mut scored_sink = |point: CloudPoint| {
            score.score_point(&point);
            sink(point);
        };
        if at_end {
            assembler.finish(trajectory, &mut scored_sink);
        } else {
            assembler.poll(trajectory, &mut scored_sink);
        }
        if let Some(keep_from_ns) = assembler.oldest_needed_ns().or(trajectory.end_stamp_ns()) {
            trajectory.forget_before(keep_from_ns);
        }
    }
}
