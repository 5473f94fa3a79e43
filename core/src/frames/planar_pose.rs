//! The robot's pose in the world: (X, Y, θ) on the floor, with height and roll and pitch
//! where the floor is not level.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

use super::LidarMount;

/// Wraps an angle to (−π, π].
pub fn wrap_angle(angle_rad: f64) -> f64 {
    let shifted = angle_rad + PI;
    // `rem_euclid` returns a value already in [0, 2π) unchanged (fmod is exact there):
    // skip the call, the hot path of every per-beam interpolation.
    let reduced = if (0.0..TAU).contains(&shifted) {
        shifted
    } else {
        shifted.rem_euclid(TAU)
    };
    let wrapped = reduced - PI;
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

/// The base in the world: position (X, Y), heading θ and, going beyond the paper, the
/// height Z and roll and pitch (all zero on a level floor at the world's origin). The
/// name keeps the paper's planar pose; Z, roll and pitch come from the IMU's attitude
/// (`crate::ekf`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PlanarPose {
    /// X in the world, metres.
    pub x_m: f64,
    /// Y in the world, metres.
    pub y_m: f64,
    /// Heading θ about z, radians.
    pub yaw_rad: f64,
    /// Z in the world, metres (the base's origin: on the floor under the axle).
    #[serde(default)]
    pub z_m: f64,
    /// Roll about the base's x axis, radians.
    #[serde(default)]
    pub roll_rad: f64,
    /// Pitch about the base's y axis, radians.
    #[serde(default)]
    pub pitch_rad: f64,
}

impl PlanarPose {
    /// A level pose.
    pub fn new(x_m: f64, y_m: f64, yaw_rad: f64) -> Self {
        Self {
            x_m,
            y_m,
            yaw_rad,
            z_m: 0.0,
            roll_rad: 0.0,
            pitch_rad: 0.0,
        }
    }

    /// The pose of `world_from_base` (its rotation read as Rz(θ) · Ry(pitch) · Rx(roll)).
    pub fn from_isometry(world_from_base: &Isometry3<f64>) -> Self {
        let (roll_rad, pitch_rad, yaw_rad) = world_from_base.rotation.euler_angles();
        let t = world_from_base.translation.vector;
        Self {
            x_m: t.x,
            y_m: t.y,
            yaw_rad,
            z_m: t.z,
            roll_rad,
            pitch_rad,
        }
    }

    /// `world_from_base` (paper Eq. 11, extended by roll and pitch):
    /// translation (X, Y, Z), rotation Rz(θ) · Ry(pitch) · Rx(roll).
    pub fn world_from_base(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.x_m, self.y_m, self.z_m),
            UnitQuaternion::from_euler_angles(self.roll_rad, self.pitch_rad, self.yaw_rad),
        )
    }

    /// `world_from_lidar = world_from_base · base_from_lidar`.
    pub fn world_from_lidar(&self, mount: &LidarMount) -> Isometry3<f64> {
        self.world_from_base() * mount.base_from_lidar()
    }

    /// A beam's point in the world (paper Eq. 14): `p_W = A (R p_L + T1)`.
    pub fn beam_point_in_world(
        &self,
        mount: &LidarMount,
        range_m: f64,
        angle_rad: f64,
    ) -> Point3<f64> {
        self.world_from_lidar(mount) * super::beam_point_in_lidar(range_m, angle_rad)
    }

    /// The pose a fraction `t` ∈ [0, 1] of the way from `self` to `other`, along the
    /// shorter way round for angles.
    pub fn interpolate(&self, other: &Self, t: f64) -> Self {
        let lerp = |a: f64, b: f64| a + (b - a) * t;
        let slerp = |a: f64, b: f64| wrap_angle(a + wrap_angle(b - a) * t);
        Self {
            x_m: lerp(self.x_m, other.x_m),
            y_m: lerp(self.y_m, other.y_m),
            yaw_rad: slerp(self.yaw_rad, other.yaw_rad),
            z_m: lerp(self.z_m, other.z_m),
            roll_rad: slerp(self.roll_rad, other.roll_rad),
            pitch_rad: slerp(self.pitch_rad, other.pitch_rad),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::MountAngles;
    use nalgebra::Vector3;
    use std::f64::consts::FRAC_PI_2;

    const EPS: f64 = 1e-12;

    /// The fast path gives the bits of the plain `rem_euclid` formula.
    #[test]
    fn wrap_angle_equals_the_rem_euclid_formula_to_the_bit() {
        let reference = |a: f64| {
            let wrapped = (a + PI).rem_euclid(TAU) - PI;
            if wrapped <= -PI {
                wrapped + TAU
            } else {
                wrapped
            }
        };
        let mut values = vec![0.0, -0.0, PI, -PI, TAU, -TAU, 3.0 * PI, f64::MAX, f64::MIN];
        values.extend(
            [PI, -PI, TAU]
                .iter()
                .flat_map(|&v: &f64| [v.next_up(), v.next_down(), -v.next_up(), -v.next_down()]),
        );
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            values.push((x >> 11) as f64 / (1_u64 << 53) as f64 * 40.0 - 20.0);
        }
        for a in values {
            assert_eq!(wrap_angle(a).to_bits(), reference(a).to_bits(), "{a:e}");
        }
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < EPS);
        assert!((wrap_angle(-PI) - PI).abs() < EPS);
        assert!((wrap_angle(0.5 + 4.0 * TAU) - 0.5).abs() < 1e-9);
        assert!((wrap_angle(-0.5 - TAU) + 0.5).abs() < 1e-9);
    }

    #[test]
    fn world_point_for_known_pose_mount_and_beam() {
        // Robot at (2, 1) facing +y (θ = 90°), lidar 0.1 m ahead and 0.3 m up, nominal
        // mount. The beam at θ_scan = 0 points along the lidar's +y, i.e. the base's
        // left, which in the world is −x. Range 1.5 m.
        let pose = PlanarPose::new(2.0, 1.0, FRAC_PI_2);
        let mount = LidarMount::new(MountAngles::default(), [0.1, 0.0, 0.3]);
        let p = pose.beam_point_in_world(&mount, 1.5, 0.0);
        // Lidar origin in world: (2, 1 + 0.1, 0.3); beam goes −x by 1.5.
        assert!((p.coords - Vector3::new(0.5, 1.1, 0.3)).norm() < EPS);

        // The beam straight up (θ_scan = 90°) from the same pose.
        let p = pose.beam_point_in_world(&mount, 1.5, FRAC_PI_2);
        assert!((p.coords - Vector3::new(2.0, 1.1, 1.8)).norm() < EPS);
    }

    #[test]
    fn world_point_with_mount_error_matches_hand_calculation() {
        // Identity pose, mount pitch β: the up beam tilts forward by β.
        let beta = 0.05_f64;
        let pose = PlanarPose::default();
        let mount = LidarMount::new(
            MountAngles {
                beta_rad: beta,
                ..Default::default()
            },
            [0.2, 0.0, 0.4],
        );
        let p = pose.beam_point_in_world(&mount, 2.0, FRAC_PI_2);
        let expected = Vector3::new(0.2 + 2.0 * beta.sin(), 0.0, 0.4 + 2.0 * beta.cos());
        assert!((p.coords - expected).norm() < EPS);
    }

    #[test]
    fn world_from_lidar_round_trips_to_identity() {
        let pose = PlanarPose {
            x_m: -3.2,
            y_m: 4.1,
            yaw_rad: 2.7,
            z_m: 0.12,
            roll_rad: 0.04,
            pitch_rad: -0.03,
        };
        let mount = LidarMount::new(
            MountAngles {
                alpha_rad: -0.0058,
                beta_rad: 0.0126,
                gamma_rad: 0.0355,
            },
            [0.15, 0.0, 0.42],
        );
        let world_from_lidar = pose.world_from_lidar(&mount);
        let back = PlanarPose::from_isometry(&pose.world_from_base());
        assert!((back.z_m - pose.z_m).abs() < EPS && (back.pitch_rad - pose.pitch_rad).abs() < EPS);
        assert!(
            (back.roll_rad - pose.roll_rad).abs() < EPS
                && (back.yaw_rad - pose.yaw_rad).abs() < EPS
        );
        let identity = world_from_lidar.inverse() * world_from_lidar;
        assert!(identity.translation.vector.norm() < EPS);
        assert!(identity.rotation.angle() < EPS);
        let q = Point3::new(0.3, -1.2, 2.2);
        assert!(
            (world_from_lidar.inverse_transform_point(&(world_from_lidar * q)) - q).norm() < EPS
        );
    }

    #[test]
    fn roll_and_pitch_compose_after_yaw() {
        let pose = PlanarPose {
            yaw_rad: FRAC_PI_2,
            pitch_rad: 0.1,
            ..Default::default()
        };
        // The base's forward axis pitched nose-down by 0.1 then turned to +y.
        let forward = pose.world_from_base() * Vector3::x();
        assert!((forward - Vector3::new(0.0, 0.1_f64.cos(), -0.1_f64.sin())).norm() < EPS);
    }

    #[test]
    fn interpolation_goes_the_short_way_round() {
        let a = PlanarPose::new(0.0, 0.0, PI - 0.1);
        let b = PlanarPose::new(1.0, 2.0, -PI + 0.1);
        let mid = a.interpolate(&b, 0.5);
        assert!((mid.x_m - 0.5).abs() < EPS && (mid.y_m - 1.0).abs() < EPS);
        assert!((wrap_angle(mid.yaw_rad - PI)).abs() < EPS);
    }
}
