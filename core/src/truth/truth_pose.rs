//! The true pose of the base, as ROS `geometry_msgs/PoseStamped` on `/truth/pose`.

use nalgebra::Isometry3;

/// The base's true pose in the world at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPose {
    /// Time, ns.
    pub stamp_ns: i64,
    /// `world_from_base`.
    pub world_from_base: Isometry3<f64>,
}

impl TruthPose {
    /// The pose a fraction `t` ∈ [0, 1] of the way to `other` (lerp + slerp).
    pub fn interpolate(&self, other: &Self, t: f64) -> Isometry3<f64> {
        self.world_from_base.lerp_slerp(&other.world_from_base, t)
    }
}
