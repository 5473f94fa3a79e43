//! The two costs of calibration, as small residual structs with analytic Jacobians.

use nalgebra::{Matrix3, RowVector3, Vector3};

use super::PosedBeam;
use crate::frames::MountAngles;

/// Point-to-plane between the two views (scantwin's default):
///
/// `r(α, β, γ) = n · (p_W(a; α, β, γ) − p_W(b; α, β, γ)) − o`
///
/// with `a` a beam of one view, `b` the beam of the other view nearest the centroid of
/// its local surface patch, `n` the unit normal of that patch and `o` the offset of the
/// patch's plane from `b` along `n` (both held fixed within one association, so the plane
/// moves rigidly with `b` as the angles change).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointToPlane {
    /// The beam whose point is pulled onto the surface.
    pub a: PosedBeam,
    /// The beam of the other view the surface is attached to.
    pub b: PosedBeam,
    /// Unit normal of the other view's surface at `b`.
    pub normal: Vector3<f64>,
    /// Offset of the surface's plane from `b` along the normal, m.
    pub offset_m: f64,
}

impl PointToPlane {
    /// The signed distance, m.
    pub fn residual(&self, rotation: &Matrix3<f64>, lever_arm: &Vector3<f64>) -> f64 {
        self.normal.dot(
            &(self.a.point_in_world(rotation, lever_arm)
                - self.b.point_in_world(rotation, lever_arm)),
        ) - self.offset_m
    }

    /// `∂r/∂(α, β, γ) = nᵀ (J_a − J_b)`.
    pub fn jacobian(&self, angles: &MountAngles) -> RowVector3<f64> {
        self.normal.transpose() * (self.a.jacobian(angles) - self.b.jacobian(angles))
    }
}

/// The paper's point-pair cost (Eq. 17) with automatically matched points:
///
/// `r(α, β, γ) = p_W(a; α, β, γ) − p_W(b; α, β, γ)` (three components).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointPair {
    /// A beam of one view.
    pub a: PosedBeam,
    /// Its match in the other view.
    pub b: PosedBeam,
}

impl PointPair {
    /// The difference of the two points, m.
    pub fn residual(&self, rotation: &Matrix3<f64>, lever_arm: &Vector3<f64>) -> Vector3<f64> {
        self.a.point_in_world(rotation, lever_arm) - self.b.point_in_world(rotation, lever_arm)
    }

    /// `∂r/∂(α, β, γ) = J_a − J_b`.
    pub fn jacobian(&self, angles: &MountAngles) -> Matrix3<f64> {
        self.a.jacobian(angles) - self.b.jacobian(angles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::beam_point_in_lidar;
    use nalgebra::Isometry3;

    fn beams() -> (PosedBeam, PosedBeam) {
        let a = PosedBeam {
            world_from_base: Isometry3::new(Vector3::new(0.2, 0.8, 0.0), Vector3::z() * 0.4),
            point_in_lidar: beam_point_in_lidar(2.9, 0.7),
            stamp_ns: 0,
        };
        let b = PosedBeam {
            world_from_base: Isometry3::new(Vector3::new(-0.5, 1.1, 0.0), Vector3::z() * 3.5),
            point_in_lidar: beam_point_in_lidar(3.4, 2.6),
            stamp_ns: 1,
        };
        (a, b)
    }

    fn numeric<const N: usize>(
        f: impl Fn(&Matrix3<f64>) -> [f64; N],
        angles: MountAngles,
        k: usize,
    ) -> [f64; N] {
        let h = 1e-6;
        let (mut plus, mut minus) = (angles.to_array(), angles.to_array());
        plus[k] += h;
        minus[k] -= h;
        let fp = f(MountAngles::from_array(plus).rotation().matrix());
        let fm = f(MountAngles::from_array(minus).rotation().matrix());
        std::array::from_fn(|i| (fp[i] - fm[i]) / (2.0 * h))
    }

    #[test]
    fn point_to_plane_jacobian_matches_central_differences() {
        let (a, b) = beams();
        let cost = PointToPlane {
            a,
            b,
            normal: Vector3::new(0.3, -0.5, 0.8).normalize(),
            offset_m: 0.01,
        };
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let angles = MountAngles {
            alpha_rad: 0.01,
            beta_rad: -0.02,
            gamma_rad: 0.03,
        };
        let j = cost.jacobian(&angles);
        for k in 0..3 {
            let [d] = numeric(|r| [cost.residual(r, &lever)], angles, k);
            assert!((j[k] - d).abs() < 1e-8, "{k}: {} vs {d}", j[k]);
        }
    }

    #[test]
    fn point_pair_jacobian_matches_central_differences() {
        let (a, b) = beams();
        let cost = PointPair { a, b };
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let angles = MountAngles {
            alpha_rad: -0.0058,
            beta_rad: 0.0126,
            gamma_rad: 0.0355,
        };
        let j = cost.jacobian(&angles);
        for k in 0..3 {
            let d = numeric(|r| cost.residual(r, &lever).into(), angles, k);
            assert!((j.column(k) - Vector3::from(d)).norm() < 1e-8);
        }
    }
}
