//! Scoring a map against a simulation's truth: the estimated trajectory against
//! `/truth/pose`, every point against the true hit of its beam (`/truth/hits`). The
//! [`Mapper`](super::Mapper) hands the truth messages and its points here; nothing of
//! the estimate reads them.

use std::collections::VecDeque;

use super::{CloudError, CloudErrorAccumulator, CloudPoint};
use crate::trajectory::{StampedPose, TrajectoryError, trajectory_error};
use crate::truth::{BeamHits, TruthPose};

/// The truth a mapping run is scored against, and the scores so far.
#[derive(Debug)]
pub struct TruthScore {
    /// Keep the true poses, to score the trajectory at the end.
    keep_trajectory: bool,
    /// Score every point against its beam's true hit.
    score_cloud: bool,
    truth: Vec<TruthPose>,
    /// The assembler's scan indices and their stamps, in order.
    scan_stamps: VecDeque<(u64, i64)>,
    hits: VecDeque<BeamHits>,
    /// The hits of the scan being scored.
    current_hits: Option<(u64, Option<BeamHits>)>,
    cloud_error: CloudErrorAccumulator,
}

impl TruthScore {
    /// A score that keeps the true poses (`keep_trajectory`) and scores the points
    /// (`score_cloud`), as asked.
    pub fn new(keep_trajectory: bool, score_cloud: bool) -> Self {
        Self {
            keep_trajectory,
            score_cloud,
            truth: Vec::new(),
            scan_stamps: VecDeque::new(),
            hits: VecDeque::new(),
            current_hits: None,
            cloud_error: CloudErrorAccumulator::new(),
        }
    }

    /// The assembler took scan `index`, stamped `stamp_ns`.
    pub fn push_scan(&mut self, index: u64, stamp_ns: i64) {
        if self.score_cloud {
            self.scan_stamps.push_back((index, stamp_ns));
        }
    }

    /// A true pose of the recording.
    pub fn push_truth_pose(&mut self, pose: TruthPose) {
        if self.keep_trajectory {
            self.truth.push(pose);
        }
    }

    /// The true hits of one scan.
    pub fn push_truth_hits(&mut self, hits: BeamHits) {
        if self.score_cloud {
            self.hits.push_back(hits);
        }
    }

    /// Scores one point of the cloud against its beam's true hit.
    pub fn score_point(&mut self, point: &CloudPoint) {
        if !self.score_cloud {
            return;
        }
        let hits = scan_hits(
            point.scan_index,
            &mut self.scan_stamps,
            &mut self.hits,
            &mut self.current_hits,
        );
        match hits {
            Some(h) => self.cloud_error.add_with_hits(point, h),
            None => self.cloud_error.add_without_truth(),
        }
    }

    /// Every true pose kept.
    pub fn truth_poses(&self) -> &[TruthPose] {
        &self.truth
    }

    /// `estimated` against the true poses, when they were kept and there are some.
    pub fn trajectory_error(&self, estimated: &[StampedPose]) -> Option<TrajectoryError> {
        if self.keep_trajectory {
            trajectory_error(estimated, &self.truth)
        } else {
            None
        }
    }

    /// The cloud's error against the true hits, when scored and present.
    pub fn cloud_error(&mut self) -> Option<CloudError> {
        self.cloud_error.summary()
    }
}

/// The truth hits of scan `scan_index`: scans are assembled in order, so the queues
/// advance monotonically.
fn scan_hits<'a>(
    scan_index: u64,
    scan_stamps: &mut VecDeque<(u64, i64)>,
    hits: &mut VecDeque<BeamHits>,
    current: &'a mut Option<(u64, Option<BeamHits>)>,
) -> Option<&'a BeamHits> {
    if current
        .as_ref()
        .is_none_or(|(index, _)| *index != scan_index)
    {
        while scan_stamps
            .front()
            .is_some_and(|(index, _)| *index < scan_index)
        {
            scan_stamps.pop_front();
        }
        let stamp_ns = scan_stamps
            .front()
            .filter(|(index, _)| *index == scan_index)
            .map(|(_, stamp)| *stamp);
        let found = stamp_ns.and_then(|stamp_ns| {
            while hits.front().is_some_and(|h| h.stamp_ns < stamp_ns) {
                hits.pop_front();
            }
            hits.front()
                .is_some_and(|h| h.stamp_ns == stamp_ns)
                .then(|| hits.pop_front())
                .flatten()
        });
        *current = Some((scan_index, found));
    }
    current.as_ref().and_then(|(_, h)| h.as_ref())
}
