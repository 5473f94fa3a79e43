//! A rigid motion of the plane (x, y, θ), acting on 3D points about z.
//!
//! Not [`PlanarPose`]: that is the base's pose in the world as the estimator reports it,
//! with its height, roll and pitch, its heading as integrated (not wrapped), and no
//! composition. `Pose2` is an element of SE(2): `a_from_b` between any two frames
//! (submap anchors, a registration's relative motion), composed, inverted and
//! interpolated with its angle kept in (−π, π]; the refinement moves and corrects
//! planar poses by it ([`Pose2::from_planar`], [`Pose2::to_planar`]).

use serde::Serialize;

use crate::frames::{PlanarPose, wrap_angle};

/// `a_from_b` in the plane: a point `p_b` maps to `R(θ) p_b + t` (z unchanged).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Pose2 {
    /// Translation x, m.
    pub x_m: f64,
    /// Translation y, m.
    pub y_m: f64,
    /// Rotation about z, rad, in (−π, π].
    pub yaw_rad: f64,
}

impl Pose2 {
    /// The motion (x, y, θ); θ is wrapped.
    pub fn new(x_m: f64, y_m: f64, yaw_rad: f64) -> Self {
        Self {
            x_m,
            y_m,
            yaw_rad: wrap_angle(yaw_rad),
        }
    }

    /// The planar part of a pose (roll and pitch dropped).
    pub fn from_planar(pose: &PlanarPose) -> Self {
        Self::new(pose.x_m, pose.y_m, pose.yaw_rad)
    }

    /// `self ∘ other`: `a_from_b · b_from_c = a_from_c`.
    pub fn compose(&self, other: &Self) -> Self {
        let (sin, cos) = self.yaw_rad.sin_cos();
        Self::new(
            self.x_m + cos * other.x_m - sin * other.y_m,
            self.y_m + sin * other.x_m + cos * other.y_m,
            self.yaw_rad + other.yaw_rad,
        )
    }

    /// `b_from_a` for `self = a_from_b`.
    pub fn inverse(&self) -> Self {
        let (sin, cos) = self.yaw_rad.sin_cos();
        Self::new(
            -(cos * self.x_m + sin * self.y_m),
            sin * self.x_m - cos * self.y_m,
            -self.yaw_rad,
        )
    }

    /// `self⁻¹ ∘ other`: for `world_from_i` and `world_from_j`, `i_from_j`.
    pub fn between(&self, other: &Self) -> Self {
        self.inverse().compose(other)
    }

    /// `R p + t` (z kept).
    pub fn transform_point(&self, p: &[f64; 3]) -> [f64; 3] {
        let (sin, cos) = self.yaw_rad.sin_cos();
        [
            self.x_m + cos * p[0] - sin * p[1],
            self.y_m + sin * p[0] + cos * p[1],
            p[2],
        ]
    }

    /// The pose a fraction `t` of the way to `other` (translation linear, angle the
    /// short way round).
    pub fn interpolate(&self, other: &Self, t: f64) -> Self {
        Self::new(
            self.x_m + (other.x_m - self.x_m) * t,
            self.y_m + (other.y_m - self.y_m) * t,
            self.yaw_rad + wrap_angle(other.yaw_rad - self.yaw_rad) * t,
        )
    }

    /// As a [`PlanarPose`] with the height, roll and pitch of `like`.
    pub fn to_planar(self, like: &PlanarPose) -> PlanarPose {
        PlanarPose {
            x_m: self.x_m,
            y_m: self.y_m,
            yaw_rad: self.yaw_rad,
            ..*like
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_inverse_and_between_agree() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(-0.3, 0.5, -2.9);
        let id = a.compose(&a.inverse());
        assert!(id.x_m.abs() < 1e-12 && id.y_m.abs() < 1e-12 && id.yaw_rad.abs() < 1e-12);
        let ab = a.between(&b);
        let back = a.compose(&ab);
        assert!((back.x_m - b.x_m).abs() < 1e-12 && (back.y_m - b.y_m).abs() < 1e-12);
        assert!(wrap_angle(back.yaw_rad - b.yaw_rad).abs() < 1e-12);
        let p = [0.4, 0.2, 1.5];
        let q = a.transform_point(&b.transform_point(&p));
        let r = a.compose(&b).transform_point(&p);
        for k in 0..3 {
            assert!((q[k] - r[k]).abs() < 1e-12);
        }
    }
}
