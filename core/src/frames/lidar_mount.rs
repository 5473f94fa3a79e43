//! The lidar mount: three assembly angles and a lever arm give `base_from_lidar`.

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The three mount (assembly) angles of the lidar, radians.
///
/// `R(α, β, γ) = Rz(α) · Ry(β) · Rx(γ)`: yaw α about z, pitch β about y, roll γ about x,
/// applied to the lidar's nominal axes (parallel to the base's). This is the composition
/// the paper means; its printed Eq. 13 misplaces two entries of the first row.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MountAngles {
    /// Yaw about the base's z axis.
    pub alpha_rad: f64,
    /// Pitch about the y axis.
    pub beta_rad: f64,
    /// Roll about the x axis.
    pub gamma_rad: f64,
}

impl MountAngles {
    /// Angles from `[α, β, γ]`.
    pub fn from_array(angles_rad: [f64; 3]) -> Self {
        Self {
            alpha_rad: angles_rad[0],
            beta_rad: angles_rad[1],
            gamma_rad: angles_rad[2],
        }
    }

    /// `[α, β, γ]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.alpha_rad, self.beta_rad, self.gamma_rad]
    }

    /// `R = Rz(α) · Ry(β) · Rx(γ)`.
    ///
    /// ```
    /// use scantwin_core::frames::MountAngles;
    /// let r = MountAngles { alpha_rad: std::f64::consts::FRAC_PI_2, ..Default::default() }
    ///     .rotation();
    /// let y = r * nalgebra::Vector3::x();
    /// assert!((y - nalgebra::Vector3::y()).norm() < 1e-15);
    /// ```
    pub fn rotation(self) -> Rotation3<f64> {
        // nalgebra's from_euler_angles(roll, pitch, yaw) is Rz(yaw) * Ry(pitch) * Rx(roll).
        Rotation3::from_euler_angles(self.gamma_rad, self.beta_rad, self.alpha_rad)
    }
}

/// Where the lidar sits on the base: the mount rotation and the lever arm `T1 = (l1, 0, h)`,
/// the lidar origin in the base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LidarMount {
    /// The mount angles (zero for the nominal mount).
    pub angles: MountAngles,
    /// The lidar origin in the base frame, metres.
    pub lever_arm_m: [f64; 3],
}

impl LidarMount {
    /// A mount with the given lever arm and angles.
    pub fn new(angles: MountAngles, lever_arm_m: [f64; 3]) -> Self {
        Self {
            angles,
            lever_arm_m,
        }
    }

    /// The same lever arm with other angles.
    pub fn with_angles(self, angles: MountAngles) -> Self {
        Self { angles, ..self }
    }

    /// The lever arm as a vector.
    pub fn lever_arm(&self) -> Vector3<f64> {
        Vector3::from(self.lever_arm_m)
    }

    /// `base_from_lidar`: `p_B = R p_L + T1`.
    pub fn base_from_lidar(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.lever_arm()),
            UnitQuaternion::from_rotation_matrix(&self.angles.rotation()),
        )
    }
}

/// The rotation `lidar_from_laser_scan` from a ROS `LaserScan` frame `S` (REP 103: the
/// scan in S's x–y plane, angles from +x toward +y, the head spinning about +z) to the
/// lidar frame `L` (the scan in L's y–z plane, angles from +y toward +z about +x, see
/// [`beam_point_in_lidar`]): the same angle is the same beam, so S's x is L's y, S's y
/// is L's z and S's z (the spin axis) is L's x.
///
/// A vertical push-broom mount is a `LaserScan` link whose z points along the base's x:
/// in a URDF, `rpy="1.5708 0 1.5708"` puts the scan's 0° along the base's +y, which is
/// the nominal mount (zero angles). The X4's top then faces −x: its raw angles turn
/// clockwise seen from the top, a `LaserScan`'s counter-clockwise about S's z.
///
/// ```
/// use scantwin_core::frames::{beam_point_in_lidar, lidar_from_laser_scan};
/// let beam = lidar_from_laser_scan() * nalgebra::Point3::new(0.6, 0.8, 0.0);
/// assert!((beam - beam_point_in_lidar(1.0, 0.8_f64.atan2(0.6))).norm() < 1e-15);
/// ```
pub fn lidar_from_laser_scan() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        0.0, 0.0, 1.0, //
        1.0, 0.0, 0.0, //
        0.0, 1.0, 0.0,
    ))
}

impl LidarMount {
    /// The mount of a lidar whose `LaserScan` frame is at `base_from_scan` (for example
    /// a URDF link posed in the base frame): the angles are the rotation
    /// `base_from_scan · scan_from_lidar` as `Rz(α) · Ry(β) · Rx(γ)`, the lever arm the
    /// link's origin. The inverse of [`LidarMount::base_from_laser_scan`].
    pub fn from_laser_scan_pose(base_from_scan: &Isometry3<f64>) -> Self {
        let base_from_lidar =
            base_from_scan.rotation.to_rotation_matrix() * lidar_from_laser_scan().inverse();
        let (roll, pitch, yaw) = base_from_lidar.euler_angles();
        Self::new(
            MountAngles {
                alpha_rad: yaw,
                beta_rad: pitch,
                gamma_rad: roll,
            },
            base_from_scan.translation.vector.into(),
        )
    }

    /// `base_from_laser_scan`: where this mount puts a `LaserScan` frame in the base.
    pub fn base_from_laser_scan(&self) -> Isometry3<f64> {
        self.base_from_lidar()
            * Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_rotation_matrix(&lidar_from_laser_scan()),
            )
    }
}

/// A beam in the lidar frame (paper Eq. 1): scan angle θ about L's +x, measured from +y
/// toward +z, range ρ: `p_L = (0, ρ cos θ, ρ sin θ)`.
///
/// ```
/// use scantwin_core::frames::beam_point_in_lidar;
/// let p = beam_point_in_lidar(2.0, std::f64::consts::FRAC_PI_2);
/// assert!((p.z - 2.0).abs() < 1e-15 && p.y.abs() < 1e-15);
/// ```
pub fn beam_point_in_lidar(range_m: f64, angle_rad: f64) -> Point3<f64> {
    let (sin, cos) = angle_rad.sin_cos();
    Point3::new(0.0, range_m * cos, range_m * sin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    const EPS: f64 = 1e-12;

    fn rx(a: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::x_axis(), a)
    }
    fn ry(a: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::y_axis(), a)
    }
    fn rz(a: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), a)
    }

    #[test]
    fn rotation_is_rz_ry_rx() {
        let angles = MountAngles {
            alpha_rad: -0.0058,
            beta_rad: 0.0126,
            gamma_rad: 0.0355,
        };
        let expected = rz(angles.alpha_rad) * ry(angles.beta_rad) * rx(angles.gamma_rad);
        assert!((angles.rotation().matrix() - expected.matrix()).abs().max() < EPS);
        let large = MountAngles {
            alpha_rad: 0.7,
            beta_rad: -1.1,
            gamma_rad: 2.3,
        };
        let expected = rz(0.7) * ry(-1.1) * rx(2.3);
        assert!((large.rotation().matrix() - expected.matrix()).abs().max() < EPS);
    }

    #[test]
    fn rotation_matches_closed_form_entries() {
        // The intended Eq. 13 with the erratum fixed: (1,2) = cα sβ sγ − sα cγ,
        // (1,3) = cα sβ cγ + sα sγ.
        let (a, b, g) = (0.3, -0.2, 0.5);
        let m = MountAngles {
            alpha_rad: a,
            beta_rad: b,
            gamma_rad: g,
        }
        .rotation();
        let (sa, ca, sb, cb, sg, cg) = (a.sin(), a.cos(), b.sin(), b.cos(), g.sin(), g.cos());
        let expected = nalgebra::Matrix3::new(
            ca * cb,
            ca * sb * sg - sa * cg,
            ca * sb * cg + sa * sg,
            sa * cb,
            sa * sb * sg + ca * cg,
            sa * sb * cg - ca * sg,
            -sb,
            cb * sg,
            cb * cg,
        );
        assert!((m.matrix() - expected).abs().max() < EPS);
    }

    #[test]
    fn each_angle_alone_rotates_a_known_beam() {
        // The beam straight up in the scan plane: θ = 90°, ρ = 1 → p_L = (0, 0, 1).
        let up = beam_point_in_lidar(1.0, FRAC_PI_2).coords;
        // The beam to the left: θ = 0 → p_L = (0, 1, 0).
        let left = beam_point_in_lidar(1.0, 0.0).coords;
        let a = 0.1_f64;

        // Yaw α about z turns the left beam toward −x: (−sin α, cos α, 0); up stays up.
        let r = MountAngles {
            alpha_rad: a,
            ..Default::default()
        }
        .rotation();
        assert!((r * left - Vector3::new(-a.sin(), a.cos(), 0.0)).norm() < EPS);
        assert!((r * up - up).norm() < EPS);

        // Pitch β about y tilts the up beam forward: (sin β, 0, cos β); left stays.
        let r = MountAngles {
            beta_rad: a,
            ..Default::default()
        }
        .rotation();
        assert!((r * up - Vector3::new(a.sin(), 0.0, a.cos())).norm() < EPS);
        assert!((r * left - left).norm() < EPS);

        // Roll γ about x turns the scan plane in itself: left → (0, cos γ, sin γ).
        let r = MountAngles {
            gamma_rad: a,
            ..Default::default()
        }
        .rotation();
        assert!((r * left - Vector3::new(0.0, a.cos(), a.sin())).norm() < EPS);
        assert!((r * up - Vector3::new(0.0, -a.sin(), a.cos())).norm() < EPS);
    }

    #[test]
    fn beam_point_follows_eq_1() {
        let p = beam_point_in_lidar(3.0, 0.25);
        assert_eq!(p.x, 0.0);
        assert!((p.y - 3.0 * 0.25_f64.cos()).abs() < EPS);
        assert!((p.z - 3.0 * 0.25_f64.sin()).abs() < EPS);
    }

    /// A URDF pose `xyz rpy` as an isometry (`R = Rz(yaw) · Ry(pitch) · Rx(roll)`).
    fn urdf_pose(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(xyz)),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        )
    }

    #[test]
    #[allow(clippy::approx_constant)] // 1.5708: what a URDF writes, not π/2
    fn a_vertical_laser_scan_link_is_the_nominal_mount() {
        // rpy="1.5708 0 1.5708": the scan's 0° along the base's +y, its 90° up, its spin
        // axis along the base's +x.
        let scan = urdf_pose([0.15, 0.0, 0.3], [1.5708, 0.0, 1.5708]);
        let zero = scan * Point3::new(1.0, 0.0, 0.0) - scan.translation.vector;
        assert!((zero.coords - Vector3::y()).norm() < 1e-4);
        let ninety = scan * Point3::new(0.0, 1.0, 0.0) - scan.translation.vector;
        assert!((ninety.coords - Vector3::z()).norm() < 1e-4);
        let mount = LidarMount::from_laser_scan_pose(&scan);
        assert!(mount.angles.to_array().iter().all(|a| a.abs() < 1e-4));
        assert_eq!(mount.lever_arm_m, [0.15, 0.0, 0.3]);
        let exact = urdf_pose([0.0; 3], [FRAC_PI_2, 0.0, FRAC_PI_2]);
        let mount = LidarMount::from_laser_scan_pose(&exact);
        assert!(mount.angles.to_array().iter().all(|a| a.abs() < EPS));
    }

    #[test]
    fn laser_scan_and_lidar_frames_place_every_beam_alike_both_ways() {
        // Lidar frame → LaserScan frame → lidar frame, and each beam through both.
        let mount = LidarMount::new(
            MountAngles {
                alpha_rad: 0.02,
                beta_rad: -0.3,
                gamma_rad: 0.45,
            },
            [0.3, -0.01, 1.2],
        );
        let scan = mount.base_from_laser_scan();
        let back = LidarMount::from_laser_scan_pose(&scan);
        for (a, b) in mount.angles.to_array().iter().zip(back.angles.to_array()) {
            assert!((a - b).abs() < EPS, "{a} vs {b}");
        }
        assert!((back.lever_arm() - mount.lever_arm()).norm() < EPS);
        for phi in [-2.5_f64, -0.3, 0.0, 1.0, 3.0] {
            let in_scan = Point3::new(2.0 * phi.cos(), 2.0 * phi.sin(), 0.0);
            let via_lidar = mount.base_from_lidar() * beam_point_in_lidar(2.0, phi);
            assert!((scan * in_scan - via_lidar).norm() < EPS);
        }
        // LaserScan frame → lidar frame → LaserScan frame, for a tilted URDF link.
        let link = urdf_pose([0.1, 0.0, 0.2], [1.4, 0.1, 1.7]);
        let again = LidarMount::from_laser_scan_pose(&link).base_from_laser_scan();
        assert!((again.to_homogeneous() - link.to_homogeneous()).abs().max() < EPS);
    }

    #[test]
    fn base_from_lidar_is_rotation_then_lever_arm() {
        let mount = LidarMount::new(
            MountAngles {
                alpha_rad: 0.02,
                beta_rad: -0.01,
                gamma_rad: 0.03,
            },
            [0.12, 0.0, 0.35],
        );
        let p_l = beam_point_in_lidar(2.5, 1.0);
        let expected = mount.angles.rotation() * p_l + mount.lever_arm();
        assert!((mount.base_from_lidar() * p_l - expected).norm() < EPS);
    }
}
