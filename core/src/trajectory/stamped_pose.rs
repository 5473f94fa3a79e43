//! One estimated pose at one instant, with its covariance.

use nalgebra::Matrix3;

use crate::frames::PlanarPose;

/// The estimated pose of the base at `stamp_ns`, with the covariance of (X, Y, θ)
/// (m², m·rad, rad²). Roll and pitch, when present, are taken from the IMU unfiltered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPose {
    /// Time, ns.
    pub stamp_ns: i64,
    /// `world_from_base`.
    pub pose: PlanarPose,
    /// Covariance of (X, Y, θ).
    pub covariance: Matrix3<f64>,
}

impl StampedPose {
    /// A pose with zero covariance.
    pub fn exact(stamp_ns: i64, pose: PlanarPose) -> Self {
        Self {
            stamp_ns,
            pose,
            covariance: Matrix3::zeros(),
        }
    }
}
