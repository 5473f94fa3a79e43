//! Submaps: stretches of the trajectory whose points, placed with the EKF trajectory,
//! are held rigid in the frame of their anchor pose.

use std::collections::BTreeMap;

use nalgebra::{Matrix3, Point3};

use super::Pose2;
use crate::frames::wrap_angle;
use crate::trajectory::{StampedPoint, StampedPose, Trajectory};

/// How the trajectory is cut into submaps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubmapConfig {
    /// A submap ends after this much travel, m.
    pub max_length_m: f64,
    /// … or after this much turning, rad.
    pub max_turn_rad: f64,
    /// Voxel size of the submap's downsampled cloud, m.
    pub voxel_m: f64,
}

impl Default for SubmapConfig {
    fn default() -> Self {
        Self {
            max_length_m: 1.0,
            max_turn_rad: 1.0,
            voxel_m: 0.1,
        }
    }
}

/// One stretch of the trajectory and its cloud in the anchor's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Submap {
    /// First pose index (into the trajectory it was cut from).
    pub first_pose: usize,
    /// One past the last pose index.
    pub end_pose: usize,
    /// Points with stamps in `[start_ns, end_ns)` belong here.
    pub start_ns: i64,
    /// End of the stretch (exclusive), ns.
    pub end_ns: i64,
    /// Index of the anchor pose (the middle of the stretch).
    pub anchor_pose: usize,
    /// Stamp of the anchor, ns.
    pub anchor_stamp_ns: i64,
    /// `world_from_anchor` as estimated (EKF).
    pub world_from_anchor: Pose2,
    /// The estimator's covariance of the anchor pose (x, y, θ).
    pub anchor_covariance: Matrix3<f64>,
    /// Distance travelled along the stretch, m.
    pub length_m: f64,
    /// Heading change accumulated along the stretch (absolute), rad.
    pub turn_rad: f64,
    /// Voxel centroids of the points, in the anchor's frame.
    pub points_in_anchor: Vec<[f64; 3]>,
}

/// Cuts `poses` into stretches of at most `max_length_m` of travel or `max_turn_rad` of
/// turning: `(first, end)` index ranges covering every pose, consecutive ranges sharing
/// their boundary pose.
pub fn cut_stretches(poses: &[StampedPose], config: &SubmapConfig) -> Vec<(usize, usize)> {
    let mut stretches = Vec::new();
    if poses.len() < 2 {
        return stretches;
    }
    let (mut first, mut length, mut turn) = (0_usize, 0.0_f64, 0.0_f64);
    for k in 1..poses.len() {
        let (a, b) = (&poses[k - 1].pose, &poses[k].pose);
        length += (b.x_m - a.x_m).hypot(b.y_m - a.y_m);
        turn += wrap_angle(b.yaw_rad - a.yaw_rad).abs();
        if length >= config.max_length_m || turn >= config.max_turn_rad {
            stretches.push((first, k + 1));
            first = k;
            length = 0.0;
            turn = 0.0;
        }
    }
    if first + 1 < poses.len() {
        // A short tail joins the last stretch unless there is none.
        match stretches.last_mut() {
            Some(last)
                if length < 0.3 * config.max_length_m && turn < 0.3 * config.max_turn_rad =>
            {
                last.1 = poses.len();
            }
            _ => stretches.push((first, poses.len())),
        }
    }
    stretches
}

/// The submaps of `poses` with the world `points` (in stamp order, placed with the same `poses`) moved into their anchor's frame and voxel
/// downsampled.
pub fn build_submaps(
    poses: &[StampedPose],
    points: &[StampedPoint],
    config: &SubmapConfig,
) -> Vec<Submap> {
    let stretches = cut_stretches(poses, config);
    let count = stretches.len();
    let mut submaps: Vec<Submap> = stretches
        .iter()
        .enumerate()
        .map(|(k, &(first, end))| {
            let anchor_pose = (first + end - 1) / 2;
            let anchor = &poses[anchor_pose];
            let start_ns = if k == 0 {
                i64::MIN
            } else {
                poses[first].stamp_ns
            };
            let end_ns = if k + 1 == count {
                i64::MAX
            } else {
                poses[end - 1].stamp_ns
            };
            let (mut length_m, mut turn_rad) = (0.0, 0.0);
            for i in first + 1..end {
                let (a, b) = (&poses[i - 1].pose, &poses[i].pose);
                length_m += (b.x_m - a.x_m).hypot(b.y_m - a.y_m);
                turn_rad += wrap_angle(b.yaw_rad - a.yaw_rad).abs();
            }
            Submap {
                first_pose: first,
                end_pose: end,
                start_ns,
                end_ns,
                anchor_pose,
                anchor_stamp_ns: anchor.stamp_ns,
                world_from_anchor: Pose2::from_planar(&anchor.pose),
                anchor_covariance: anchor.covariance,
                length_m,
                turn_rad,
                points_in_anchor: Vec::new(),
            }
        })
        .collect();
    let mut k = 0;
    let mut voxels: BTreeMap<(i64, i64, i64), ([f64; 3], u32)> = BTreeMap::new();
    let inv = 1.0 / config.voxel_m;
    for &StampedPoint {
        position_m,
        stamp_ns,
    } in points
    {
        while k < submaps.len() && stamp_ns >= submaps[k].end_ns {
            submaps[k].points_in_anchor = drain(&mut voxels);
            k += 1;
        }
        let Some(submap) = submaps.get(k) else { break };
        if stamp_ns < submap.start_ns {
            continue;
        }
        let p = submap
            .world_from_anchor
            .inverse()
            .transform_point(&position_m);
        let key = (
            (p[0] * inv).floor() as i64,
            (p[1] * inv).floor() as i64,
            (p[2] * inv).floor() as i64,
        );
        let entry = voxels.entry(key).or_insert(([0.0; 3], 0));
        for a in 0..3 {
            entry.0[a] += p[a];
        }
        entry.1 += 1;
    }
    if let Some(submap) = submaps.get_mut(k) {
        submap.points_in_anchor = drain(&mut voxels);
    }
    submaps
}

/// Moves points placed with the trajectory `from` onto the trajectory `to` (both in
/// time order, covering the points' stamps): `p' = A_to(t) A_from(t)⁻¹ p` with both
/// poses interpolated at the point's stamp. Points outside either trajectory are
/// dropped. `points` must be in stamp order.
pub fn move_points(
    points: Vec<StampedPoint>,
    from: &[StampedPose],
    to: &[StampedPose],
) -> Vec<StampedPoint> {
    let (mut a, mut b) = (Trajectory::new(), Trajectory::new());
    for pose in from {
        a.push(*pose);
    }
    for pose in to {
        b.push(*pose);
    }
    let (mut from_cursor, mut to_cursor) = (a.cursor(), b.cursor());
    points
        .into_iter()
        .filter_map(
            |StampedPoint {
                 position_m,
                 stamp_ns,
             }| {
                let world_from_old = from_cursor.pose_at(stamp_ns)?.world_from_base();
                let world_from_new = to_cursor.pose_at(stamp_ns)?.world_from_base();
                let moved = world_from_new
                    * world_from_old.inverse_transform_point(&Point3::from(position_m));
                Some(StampedPoint {
                    position_m: [moved.x, moved.y, moved.z],
                    stamp_ns,
                })
            },
        )
        .collect()
}

fn drain(voxels: &mut BTreeMap<(i64, i64, i64), ([f64; 3], u32)>) -> Vec<[f64; 3]> {
    let points = voxels
        .values()
        .map(|(sum, n)| {
            let n = f64::from(*n);
            [sum[0] / n, sum[1] / n, sum[2] / n]
        })
        .collect();
    voxels.clear();
    points
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::PlanarPose;

    #[test]
    fn stretches_cover_every_pose_and_cut_on_length_and_turn() {
        // 5 m straight in 0.1 m steps, then a 90° turn in place in 0.05 rad steps.
        let mut poses = Vec::new();
        for i in 0..=50 {
            poses.push(StampedPose::exact(
                i,
                PlanarPose::new(0.1 * i as f64, 0.0, 0.0),
            ));
        }
        for i in 1..=31 {
            poses.push(StampedPose::exact(
                50 + i,
                PlanarPose::new(5.0, 0.0, 0.05 * i as f64),
            ));
        }
        let config = SubmapConfig::default();
        let stretches = cut_stretches(&poses, &config);
        assert_eq!(stretches.first().map(|s| s.0), Some(0));
        assert_eq!(stretches.last().map(|s| s.1), Some(poses.len()));
        for pair in stretches.windows(2) {
            assert_eq!(pair[0].1, pair[1].0 + 1);
        }
        assert!(stretches.len() >= 6, "{stretches:?}");
    }
}
