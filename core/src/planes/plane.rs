//! [`Plane`]: the points `p` with `normal · p = offset_m`.

use serde::{Deserialize, Serialize};

/// A plane in the world frame: the points `p` with `normal · p = offset_m`, `normal` a
/// unit vector (the convention of [`crate::truth::TruthPlane`]).
///
/// ```
/// use scantwin_core::planes::Plane;
/// let floor = Plane::from_normal_and_point([0.0, 0.0, 2.0], [5.0, 1.0, 0.25]).unwrap();
/// assert_eq!(floor.normal, [0.0, 0.0, 1.0]);
/// assert_eq!(floor.offset_m, 0.25);
/// assert_eq!(floor.signed_distance_m([0.0, 0.0, 1.0]), 0.75);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal.
    pub normal: [f64; 3],
    /// Offset along the normal, m: `normal · p` for every point `p` of the plane.
    pub offset_m: f64,
}

impl Plane {
    /// The unit normal as a vector.
    pub fn normal_vector(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from(self.normal)
    }

    /// The plane through `point` with normal `normal` (normalised); `None` for a zero or
    /// non-finite normal.
    pub fn from_normal_and_point(normal: [f64; 3], point: [f64; 3]) -> Option<Self> {
        let norm = dot(normal, normal).sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        let normal = normal.map(|c| c / norm);
        Some(Self {
            normal,
            offset_m: dot(normal, point),
        })
    }

    /// The plane through three points; `None` when they are (nearly) collinear: the
    /// cross product of the edges is below `1e-12` of the product of their lengths.
    pub fn through_points(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<Self> {
        let u = sub(b, a);
        let v = sub(c, a);
        let n = cross(u, v);
        let scale = dot(u, u).sqrt() * dot(v, v).sqrt();
        let area = dot(n, n).sqrt();
        if area.is_nan() || area <= 1e-12 * scale {
            return None;
        }
        Self::from_normal_and_point(n, a)
    }

    /// `normal · p − offset_m`: positive on the side the normal points to, m.
    pub fn signed_distance_m(&self, p: [f64; 3]) -> f64 {
        dot(self.normal, p) - self.offset_m
    }

    /// The same plane with the normal reversed.
    pub fn flipped(&self) -> Self {
        Self {
            normal: self.normal.map(|c| -c),
            offset_m: -self.offset_m,
        }
    }

    /// The same plane with its normal toward `point` (unchanged if `point` lies on it).
    pub fn facing(&self, point: [f64; 3]) -> Self {
        if self.signed_distance_m(point) < 0.0 {
            self.flipped()
        } else {
            *self
        }
    }

    /// Angle between the two normals, rad in `[0, π]`.
    pub fn angle_to_rad(&self, other: &Self) -> f64 {
        // atan2 of |a × b| and a · b is accurate near 0 and π, unlike acos.
        let c = cross(self.normal, other.normal);
        dot(c, c).sqrt().atan2(dot(self.normal, other.normal))
    }

    /// The plane in coordinates relative to `origin_m` (`p_local = p − origin_m`).
    pub(crate) fn relative_to(&self, origin_m: [f64; 3]) -> Self {
        Self {
            normal: self.normal,
            offset_m: self.offset_m - dot(self.normal, origin_m),
        }
    }
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_points_give_the_plane_and_collinear_ones_none() {
        let p = Plane::through_points([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]).unwrap();
        assert_eq!(p.normal, [0.0, 0.0, 1.0]);
        assert_eq!(p.offset_m, 1.0);
        assert!(Plane::through_points([0.0; 3], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]).is_none());
        assert!(Plane::through_points([0.0; 3], [0.0; 3], [1.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn facing_flips_toward_the_point_and_angles_are_exact_at_the_ends() {
        let wall = Plane::from_normal_and_point([1.0, 0.0, 0.0], [3.0, 0.0, 0.0]).unwrap();
        let faced = wall.facing([0.0, 0.0, 0.0]);
        assert_eq!(faced.normal, [-1.0, 0.0, 0.0]);
        assert_eq!(faced.offset_m, -3.0);
        assert_eq!(wall.angle_to_rad(&wall), 0.0);
        assert_eq!(wall.angle_to_rad(&faced), std::f64::consts::PI);
        let relative = wall.relative_to([1.0, 5.0, 5.0]);
        assert_eq!(relative.signed_distance_m([2.0, 0.0, 0.0]), 0.0);
    }
}
