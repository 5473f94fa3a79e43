//! A beam with the base pose at its instant: everything calibration needs to
//! reconstruct its point under any mount angles.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use crate::frames::MountAngles;

/// Which half of the vertical scan a beam belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Beams with a component toward the base's +y (left): scan angle in (−90°, 90°).
    Left,
    /// Beams toward −y (right).
    Right,
}

/// One beam: the base pose at its time and its point in the lidar frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PosedBeam {
    /// `world_from_base` at the beam's time (from the estimated trajectory).
    pub world_from_base: Isometry3<f64>,
    /// The beam's point in the lidar frame, `(0, ρ cos θ, ρ sin θ)`.
    pub point_in_lidar: Point3<f64>,
    /// The beam's time, ns.
    pub stamp_ns: i64,
}

impl PosedBeam {
    /// The half of the scan the beam belongs to.
    pub fn view(&self) -> View {
        if self.point_in_lidar.y >= 0.0 {
            View::Left
        } else {
            View::Right
        }
    }

    /// `p_W = A (R(α, β, γ) p_L + T1)`.
    pub fn point_in_world(&self, rotation: &Matrix3<f64>, lever_arm: &Vector3<f64>) -> Point3<f64> {
        self.world_from_base * Point3::from(rotation * self.point_in_lidar.coords + lever_arm)
    }

    /// `∂p_W/∂(α, β, γ)` as the columns of a 3×3 matrix.
    ///
    /// With `R = Rz(α) Ry(β) Rx(γ)` and `[e]×` the cross-product matrix:
    /// `∂R/∂α p = Rz (e_z × Ry Rx p)`, `∂R/∂β p = Rz Ry (e_y × Rx p)`,
    /// `∂R/∂γ p = Rz Ry Rx (e_x × p)`; each is then rotated by A.
    pub fn jacobian(&self, angles: &MountAngles) -> Matrix3<f64> {
        let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), angles.alpha_rad);
        let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), angles.beta_rad);
        let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), angles.gamma_rad);
        let p = self.point_in_lidar.coords;
        let rx_p = rx * p;
        let ry_rx_p = ry * rx_p;
        let d_alpha = rz * Vector3::z().cross(&ry_rx_p);
        let d_beta = rz * (ry * Vector3::y().cross(&rx_p));
        let d_gamma = rz * (ry * (rx * Vector3::x().cross(&p)));
        let a = self.world_from_base.rotation;
        Matrix3::from_columns(&[a * d_alpha, a * d_beta, a * d_gamma])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::beam_point_in_lidar;

    #[test]
    fn jacobian_matches_central_differences() {
        let beam = PosedBeam {
            world_from_base: Isometry3::new(Vector3::new(1.0, -2.0, 0.0), Vector3::z() * 2.1),
            point_in_lidar: beam_point_in_lidar(3.7, 0.9),
            stamp_ns: 0,
        };
        let lever = Vector3::new(0.15, 0.0, 0.3);
        for angles in [
            MountAngles::default(),
            MountAngles {
                alpha_rad: -0.0058,
                beta_rad: 0.0126,
                gamma_rad: 0.0355,
            },
            MountAngles {
                alpha_rad: 0.5,
                beta_rad: -0.4,
                gamma_rad: 1.2,
            },
        ] {
            let j = beam.jacobian(&angles);
            let h = 1e-6;
            for k in 0..3 {
                let mut plus = angles.to_array();
                let mut minus = angles.to_array();
                plus[k] += h;
                minus[k] -= h;
                let rot = |a: [f64; 3]| *MountAngles::from_array(a).rotation().matrix();
                let numeric = (beam.point_in_world(&rot(plus), &lever)
                    - beam.point_in_world(&rot(minus), &lever))
                    / (2.0 * h);
                assert!(
                    (j.column(k) - numeric).norm() < 1e-8,
                    "column {k}: {j} vs {numeric}"
                );
            }
        }
    }

    #[test]
    fn view_follows_the_sign_of_y() {
        let beam = |theta: f64| PosedBeam {
            world_from_base: Isometry3::identity(),
            point_in_lidar: beam_point_in_lidar(1.0, theta),
            stamp_ns: 0,
        };
        assert_eq!(beam(0.3).view(), View::Left);
        assert_eq!(beam(2.0).view(), View::Right);
        assert_eq!(beam(-2.0).view(), View::Right);
    }
}
