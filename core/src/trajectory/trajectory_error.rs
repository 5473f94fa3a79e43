//! The error of an estimated trajectory against the true one.

use serde::Serialize;

use super::StampedPose;
use crate::frames::wrap_angle;
use crate::truth::TruthPose;

/// How far an estimated trajectory is from the truth, over the estimate's stamps that
/// lie within the truth's span (truth interpolated at each).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajectoryError {
    /// Estimated poses matched with truth.
    pub matched: usize,
    /// RMS of the planar position error, m.
    pub rms_position_m: f64,
    /// Largest planar position error, m.
    pub max_position_m: f64,
    /// RMS of the heading error, rad.
    pub rms_yaw_rad: f64,
    /// Largest heading error, rad.
    pub max_yaw_rad: f64,
    /// Planar position error at the last matched stamp (the drift at the end), m.
    pub final_position_m: f64,
    /// Heading error at the last matched stamp, rad.
    pub final_yaw_rad: f64,
    /// RMS of the height error, m.
    pub rms_z_m: f64,
    /// Largest height error, m.
    pub max_z_m: f64,
}

/// Scores `estimate` against `truth` (both in time order); `None` when no estimated
/// stamp lies within the truth's span.
///
/// ```
/// use nalgebra::Isometry3;
/// use scantwin_core::frames::PlanarPose;
/// use scantwin_core::trajectory::{StampedPose, trajectory_error};
/// use scantwin_core::truth::TruthPose;
/// let truth = [0, 100].map(|stamp_ns| TruthPose {
///     stamp_ns,
///     world_from_base: Isometry3::translation(stamp_ns as f64 / 100.0, 0.0, 0.0),
/// });
/// let estimate = [StampedPose::exact(50, PlanarPose::new(0.5, 0.3, 0.0))];
/// let error = trajectory_error(&estimate, &truth).unwrap();
/// assert!((error.rms_position_m - 0.3).abs() < 1e-12);
/// ```
pub fn trajectory_error(estimate: &[StampedPose], truth: &[TruthPose]) -> Option<TrajectoryError> {
    let mut matched = 0_usize;
    let (mut sum_sq_position, mut sum_sq_yaw, mut sum_sq_z) = (0.0, 0.0, 0.0);
    let mut max_z_m = 0.0_f64;
    let (mut max_position_m, mut max_yaw_rad) = (0.0_f64, 0.0_f64);
    let (mut final_position_m, mut final_yaw_rad) = (0.0, 0.0);
    let mut segment = 0_usize;
    for estimated in estimate {
        let stamp_ns = estimated.stamp_ns;
        let (Some(first), Some(last)) = (truth.first(), truth.last()) else {
            return None;
        };
        if stamp_ns < first.stamp_ns || stamp_ns > last.stamp_ns {
            continue;
        }
        if truth[segment].stamp_ns > stamp_ns {
            segment = 0;
        }
        while truth
            .get(segment + 1)
            .is_some_and(|t| t.stamp_ns <= stamp_ns)
        {
            segment += 1;
        }
        let a = &truth[segment];
        let world_from_base = match truth.get(segment + 1) {
            Some(b) if stamp_ns > a.stamp_ns => {
                let t = (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
                a.interpolate(b, t)
            }
            _ => a.world_from_base,
        };
        let true_xy = world_from_base.translation.vector;
        let (_, _, true_yaw) = world_from_base.rotation.euler_angles();
        let position_m = (estimated.pose.x_m - true_xy.x).hypot(estimated.pose.y_m - true_xy.y);
        let yaw_rad = wrap_angle(estimated.pose.yaw_rad - true_yaw).abs();
        let z_m = (estimated.pose.z_m - true_xy.z).abs();
        sum_sq_z += z_m * z_m;
        max_z_m = max_z_m.max(z_m);
        matched += 1;
        sum_sq_position += position_m * position_m;
        sum_sq_yaw += yaw_rad * yaw_rad;
        max_position_m = max_position_m.max(position_m);
        max_yaw_rad = max_yaw_rad.max(yaw_rad);
        final_position_m = position_m;
        final_yaw_rad = yaw_rad;
    }
    (matched > 0).then(|| TrajectoryError {
        matched,
        rms_position_m: (sum_sq_position / matched as f64).sqrt(),
        max_position_m,
        rms_yaw_rad: (sum_sq_yaw / matched as f64).sqrt(),
        max_yaw_rad,
        final_position_m,
        final_yaw_rad,
        rms_z_m: (sum_sq_z / matched as f64).sqrt(),
        max_z_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::PlanarPose;
    use nalgebra::{Isometry3, Vector3};

    #[test]
    fn errors_against_interpolated_truth() {
        // Truth: straight along x at 1 m per 100 ns, heading 0.
        let truth: Vec<TruthPose> = (0..=10)
            .map(|i| TruthPose {
                stamp_ns: i * 100,
                world_from_base: Isometry3::translation(i as f64, 0.0, 0.0),
            })
            .collect();
        // Estimates: 0.1 m to the side and 0.02 rad off at 250 (between samples),
        // 0.3 m behind at 1000, one outside the truth's span.
        let estimate = [
            StampedPose::exact(250, PlanarPose::new(2.5, 0.1, 0.02)),
            StampedPose::exact(1000, PlanarPose::new(9.7, 0.0, 0.0)),
            StampedPose::exact(1100, PlanarPose::new(0.0, 0.0, 0.0)),
        ];
        let e = trajectory_error(&estimate, &truth).unwrap();
        assert_eq!(e.matched, 2);
        assert!((e.rms_position_m - ((0.01 + 0.09) / 2.0_f64).sqrt()).abs() < 1e-12);
        assert!((e.max_position_m - 0.3).abs() < 1e-12);
        assert!((e.final_position_m - 0.3).abs() < 1e-12);
        assert!((e.max_yaw_rad - 0.02).abs() < 1e-12);
        assert_eq!(e.final_yaw_rad, 0.0);
        assert_eq!((e.rms_z_m, e.max_z_m), (0.0, 0.0));
    }

    #[test]
    fn heading_error_wraps() {
        let truth = [0, 10].map(|stamp_ns| TruthPose {
            stamp_ns,
            world_from_base: Isometry3::new(Vector3::zeros(), Vector3::z() * 3.1),
        });
        let estimate = [StampedPose::exact(5, PlanarPose::new(0.0, 0.0, -3.1))];
        let e = trajectory_error(&estimate, &truth).unwrap();
        assert!((e.rms_yaw_rad - (std::f64::consts::TAU - 6.2)).abs() < 1e-9);
    }

    #[test]
    fn no_overlap_gives_none() {
        let truth = [TruthPose {
            stamp_ns: 0,
            world_from_base: Isometry3::identity(),
        }];
        let estimate = [StampedPose::exact(5, PlanarPose::default())];
        assert!(trajectory_error(&estimate, &truth).is_none());
        assert!(trajectory_error(&estimate, &[]).is_none());
    }
}
