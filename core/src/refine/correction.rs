//! The correction of a whole trajectory from corrected anchor poses.

use super::Pose2;
use crate::frames::PlanarPose;

/// One anchor: its stamp, its estimated pose and its corrected pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectedAnchor {
    /// Stamp, ns.
    pub stamp_ns: i64,
    /// `world_from_anchor` before.
    pub estimated: Pose2,
    /// `world_from_anchor` after.
    pub corrected: Pose2,
}

/// Corrects any estimated pose from the corrected submap anchors around it (the pose
/// graph's result; not the calibration's [`crate::calibrate::HeadingScaleCorrection`],
/// a heading and scale smooth in time).
///
/// Between anchors a and b, a pose `T(t)` is carried rigidly by each:
/// `P_a = C_a ∘ E_a⁻¹ ∘ T(t)` and `P_b = C_b ∘ E_b⁻¹ ∘ T(t)` (E estimated, C
/// corrected), then blended `P_a → P_b` by `(t − t_a)/(t_b − t_a)`. At an anchor the
/// result is exactly its corrected pose; before the first anchor and after the last,
/// the nearest one carries the pose. Roll and pitch pass through.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AnchorCorrection {
    anchors: Vec<CorrectedAnchor>,
}

impl AnchorCorrection {
    /// From anchors in stamp order (unsorted input is sorted).
    pub fn new(mut anchors: Vec<CorrectedAnchor>) -> Self {
        anchors.sort_by_key(|a| a.stamp_ns);
        anchors.dedup_by_key(|a| a.stamp_ns);
        Self { anchors }
    }

    /// No correction at all.
    pub fn identity() -> Self {
        Self::default()
    }

    /// The anchors.
    pub fn anchors(&self) -> &[CorrectedAnchor] {
        &self.anchors
    }

    /// The corrected pose of the estimated `pose` at `stamp_ns`.
    pub fn apply(&self, stamp_ns: i64, pose: &PlanarPose) -> PlanarPose {
        if self.anchors.is_empty() {
            return *pose;
        }
        let estimated = Pose2::from_planar(pose);
        let carry = |a: &CorrectedAnchor| a.corrected.compose(&a.estimated.between(&estimated));
        let after = self.anchors.partition_point(|a| a.stamp_ns <= stamp_ns);
        let corrected = match (
            after.checked_sub(1).map(|i| &self.anchors[i]),
            self.anchors.get(after),
        ) {
            (None, None) => estimated,
            (Some(a), None) => carry(a),
            (None, Some(b)) => carry(b),
            (Some(a), Some(b)) => {
                let t = (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
                carry(a).interpolate(&carry(b), t)
            }
        };
        corrected.to_planar(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchors_map_exactly_and_between_blends() {
        let correction = AnchorCorrection::new(vec![
            CorrectedAnchor {
                stamp_ns: 0,
                estimated: Pose2::new(0.0, 0.0, 0.0),
                corrected: Pose2::new(0.0, 0.0, 0.0),
            },
            CorrectedAnchor {
                stamp_ns: 100,
                estimated: Pose2::new(2.0, 0.0, 0.0),
                corrected: Pose2::new(1.8, 0.1, 0.05),
            },
        ]);
        let at = correction.apply(100, &PlanarPose::new(2.0, 0.0, 0.0));
        assert!((at.x_m - 1.8).abs() < 1e-12 && (at.y_m - 0.1).abs() < 1e-12);
        assert!((at.yaw_rad - 0.05).abs() < 1e-12);
        // Half way: the estimate 1.0 is carried to 1.0 by the first anchor and to
        // 1.8 + R(0.05)(−1, 0) by the second; the blend is their midpoint.
        let mid = correction.apply(50, &PlanarPose::new(1.0, 0.0, 0.0));
        let (s, c) = 0.05_f64.sin_cos();
        assert!((mid.x_m - 0.5 * (1.0 + 1.8 - c)).abs() < 1e-12);
        assert!((mid.y_m - 0.5 * (0.1 - s)).abs() < 1e-12);
        let late = correction.apply(200, &PlanarPose::new(3.0, 0.0, 0.0));
        assert!((late.x_m - (1.8 + c)).abs() < 1e-12);
        assert_eq!(
            AnchorCorrection::identity().apply(5, &PlanarPose::new(1.0, 2.0, 0.3)),
            PlanarPose::new(1.0, 2.0, 0.3)
        );
    }
}
