//! A time-ordered store of poses that interpolates between them.

use std::collections::VecDeque;

use super::StampedPose;
use crate::frames::PlanarPose;

/// Poses in strictly increasing time order; [`Trajectory::pose_at`] interpolates
/// between the two around a stamp ([`PlanarPose::interpolate`]) and never extrapolates.
///
/// For streaming, the consumer calls [`Trajectory::forget_before`] with the oldest stamp
/// it may still ask for (the assembler: the first beam of its oldest held scan), so the
/// store keeps only a sliding window.
///
/// ```
/// use scantwin_core::frames::PlanarPose;
/// use scantwin_core::trajectory::{StampedPose, Trajectory};
/// let mut trajectory = Trajectory::new();
/// trajectory.push(StampedPose::exact(0, PlanarPose::new(0.0, 0.0, 0.0)));
/// trajectory.push(StampedPose::exact(10, PlanarPose::new(1.0, 0.0, 0.2)));
/// let mid = trajectory.pose_at(5).unwrap();
/// assert!((mid.x_m - 0.5).abs() < 1e-15 && (mid.yaw_rad - 0.1).abs() < 1e-15);
/// assert!(trajectory.pose_at(11).is_none());
/// ```
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    poses: VecDeque<StampedPose>,
    rejected: u64,
}

impl Trajectory {
    /// An empty trajectory.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a pose. A pose at the stamp of the last one replaces it; an older one is
    /// rejected (counted in [`Trajectory::rejected`]). Returns whether it was stored.
    pub fn push(&mut self, pose: StampedPose) -> bool {
        match self.poses.back_mut() {
            Some(last) if pose.stamp_ns < last.stamp_ns => {
                self.rejected += 1;
                false
            }
            Some(last) if pose.stamp_ns == last.stamp_ns => {
                *last = pose;
                true
            }
            _ => {
                self.poses.push_back(pose);
                true
            }
        }
    }

    /// Poses pushed out of order and not stored.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Number of poses held.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether no pose is held.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Stamp of the first pose held.
    pub fn start_stamp_ns(&self) -> Option<i64> {
        self.poses.front().map(|p| p.stamp_ns)
    }

    /// Stamp of the last pose held: no stamp after it can be answered yet.
    pub fn end_stamp_ns(&self) -> Option<i64> {
        self.poses.back().map(|p| p.stamp_ns)
    }

    /// The poses held, oldest first.
    pub fn poses(&self) -> impl ExactSizeIterator<Item = &StampedPose> + '_ {
        self.poses.iter()
    }

    /// The index of the last pose at or before `stamp_ns`, if `stamp_ns` lies within
    /// the held span.
    fn segment(&self, stamp_ns: i64) -> Option<usize> {
        let first = self.poses.front()?;
        let last = self.poses.back()?;
        if stamp_ns < first.stamp_ns || stamp_ns > last.stamp_ns {
            return None;
        }
        let after = self.poses.partition_point(|p| p.stamp_ns <= stamp_ns);
        Some(after - 1)
    }

    /// The pose at `stamp_ns`, interpolated between the poses around it; `None` outside
    /// the held span.
    pub fn pose_at(&self, stamp_ns: i64) -> Option<PlanarPose> {
        let i = self.segment(stamp_ns)?;
        Some(self.interpolate_in(i, stamp_ns))
    }

    /// A cursor for many look-ups at non-decreasing stamps (the beams of a scan): each
    /// look-up walks forward from the last instead of searching.
    pub fn cursor(&self) -> TrajectoryCursor<'_> {
        TrajectoryCursor {
            trajectory: self,
            index: 0,
        }
    }

    fn interpolate_in(&self, i: usize, stamp_ns: i64) -> PlanarPose {
        self.segment_in(i, stamp_ns).pose()
    }

    /// `stamp_ns` within the segment that starts at pose `i` (at or before it).
    fn segment_in(&self, i: usize, stamp_ns: i64) -> PoseSegment<'_> {
        let a = &self.poses[i];
        let end = self.poses.get(i + 1);
        let fraction = match end {
            Some(b) if stamp_ns > a.stamp_ns => {
                (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64
            }
            _ => 0.0,
        };
        PoseSegment {
            index: i,
            start: &a.pose,
            end: end.map(|b| &b.pose),
            start_stamp_ns: a.stamp_ns,
            end_stamp_ns: end.map(|b| b.stamp_ns),
            fraction,
        }
    }

    /// Drops the poses no longer needed to answer stamps at or after `stamp_ns` (keeps
    /// the last pose at or before it).
    pub fn forget_before(&mut self, stamp_ns: i64) {
        while self.poses.len() >= 2 && self.poses[1].stamp_ns <= stamp_ns {
            self.poses.pop_front();
        }
    }
}

/// Where a stamp falls in a [`Trajectory`]: a `fraction` of the way from the pose
/// `start` to the next one, `end` (none after the last pose); the fraction is 0 at
/// `start`'s own stamp. [`PoseSegment::pose`] is the interpolated pose.
#[derive(Debug, Clone, Copy)]
pub struct PoseSegment<'a> {
    /// Position of `start` among the poses held: the same for every stamp in the
    /// segment, for as long as the trajectory is borrowed.
    pub index: usize,
    /// The pose at or before the stamp.
    pub start: &'a PlanarPose,
    /// The pose after it, if any.
    pub end: Option<&'a PlanarPose>,
    /// `start`'s stamp, ns.
    pub start_stamp_ns: i64,
    /// `end`'s stamp, ns.
    pub end_stamp_ns: Option<i64>,
    /// In [0, 1).
    pub fraction: f64,
}

impl PoseSegment<'_> {
    /// The pose at the stamp ([`PlanarPose::interpolate`]; `start` itself at its stamp).
    pub fn pose(&self) -> PlanarPose {
        match self.end {
            Some(end) if self.fraction > 0.0 => self.start.interpolate(end, self.fraction),
            _ => *self.start,
        }
    }
}

/// Look-ups at non-decreasing stamps in a [`Trajectory`]; see [`Trajectory::cursor`].
#[derive(Debug, Clone)]
pub struct TrajectoryCursor<'a> {
    trajectory: &'a Trajectory,
    index: usize,
}

impl<'a> TrajectoryCursor<'a> {
    /// The pose at `stamp_ns` (as [`Trajectory::pose_at`]). A stamp older than the
    /// previous look-up falls back to a search.
    pub fn pose_at(&mut self, stamp_ns: i64) -> Option<PlanarPose> {
        self.segment_at(stamp_ns).map(|segment| segment.pose())
    }

    /// The segment around `stamp_ns`, for callers that place many points in one
    /// segment; `None` outside the held span.
    pub fn segment_at(&mut self, stamp_ns: i64) -> Option<PoseSegment<'a>> {
        let poses = &self.trajectory.poses;
        let first = poses.front()?;
        let last = poses.back()?;
        if stamp_ns < first.stamp_ns || stamp_ns > last.stamp_ns {
            return None;
        }
        if poses.get(self.index).is_none_or(|p| p.stamp_ns > stamp_ns) {
            self.index = self.trajectory.segment(stamp_ns)?;
        }
        while poses
            .get(self.index + 1)
            .is_some_and(|p| p.stamp_ns <= stamp_ns)
        {
            self.index += 1;
        }
        Some(self.trajectory.segment_in(self.index, stamp_ns))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn pose(stamp_ns: i64, x: f64, yaw: f64) -> StampedPose {
        StampedPose::exact(stamp_ns, PlanarPose::new(x, 2.0 * x, yaw))
    }

    #[test]
    fn interpolates_between_neighbours_and_hits_the_samples() {
        let mut t = Trajectory::new();
        t.push(pose(100, 0.0, 0.0));
        t.push(pose(200, 1.0, 0.4));
        t.push(pose(400, 3.0, 0.0));
        assert_eq!(t.pose_at(100), Some(PlanarPose::new(0.0, 0.0, 0.0)));
        assert_eq!(t.pose_at(200), Some(PlanarPose::new(1.0, 2.0, 0.4)));
        assert_eq!(t.pose_at(400), Some(PlanarPose::new(3.0, 6.0, 0.0)));
        let p = t.pose_at(150).unwrap();
        assert!((p.x_m - 0.5).abs() < 1e-15 && (p.y_m - 1.0).abs() < 1e-15);
        assert!((p.yaw_rad - 0.2).abs() < 1e-15);
        let p = t.pose_at(300).unwrap();
        assert!((p.x_m - 2.0).abs() < 1e-15 && (p.yaw_rad - 0.2).abs() < 1e-15);
        assert_eq!(t.pose_at(99), None);
        assert_eq!(t.pose_at(401), None);
    }

    #[test]
    fn interpolation_wraps_the_heading() {
        let mut t = Trajectory::new();
        t.push(pose(0, 0.0, PI - 0.1));
        t.push(pose(10, 0.0, -PI + 0.1));
        let p = t.pose_at(5).unwrap();
        assert!((p.yaw_rad.abs() - PI).abs() < 1e-12);
    }

    #[test]
    fn out_of_order_poses_are_rejected_and_equal_stamps_replace() {
        let mut t = Trajectory::new();
        assert!(t.push(pose(10, 0.0, 0.0)));
        assert!(!t.push(pose(5, 1.0, 0.0)));
        assert!(t.push(pose(10, 2.0, 0.0)));
        assert_eq!(t.len(), 1);
        assert_eq!(t.rejected(), 1);
        assert_eq!(t.pose_at(10).unwrap().x_m, 2.0);
    }

    #[test]
    fn forgetting_keeps_what_later_stamps_need() {
        let mut t = Trajectory::new();
        for i in 0..10 {
            t.push(pose(i * 10, i as f64, 0.0));
        }
        t.forget_before(35);
        assert_eq!(t.start_stamp_ns(), Some(30));
        assert!((t.pose_at(35).unwrap().x_m - 3.5).abs() < 1e-15);
        assert_eq!(t.pose_at(29), None);
        t.forget_before(1000);
        assert_eq!(t.len(), 1);
    }

    #[test]
    fn cursor_agrees_with_search() {
        let mut t = Trajectory::new();
        for i in 0..50 {
            t.push(pose(i * 7 + (i * i) % 5, (i as f64).sin(), 0.01 * i as f64));
        }
        let mut cursor = t.cursor();
        for stamp in (-5..400).chain([3, 100, 2, 355]) {
            assert_eq!(cursor.pose_at(stamp), t.pose_at(stamp), "stamp {stamp}");
        }
    }
}
