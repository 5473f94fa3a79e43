//! The mount as a planar trajectory sees it, and as the base does.
//!
//! The chassis does not sit exactly level: on its wheels and caster it rests pitched (and
//! rolled) by a fraction of a mrad. Mapping and calibration pose the base with a planar
//! pose (yaw only), so what they see of the lidar is its orientation relative to the
//! floor-levelled base: the chassis' resting attitude composed with the mount,
//! `R_eff = Ry(pitch) Rx(roll) R_mount`. That, not the injected mount alone, is what a
//! calibration from planar poses can and should recover.

use nalgebra::{Rotation3, UnitQuaternion};

use super::TruthPose;
use crate::frames::MountAngles;

/// The mean roll and pitch of the chassis over `poses`, rad.
pub fn resting_attitude<'a>(poses: impl IntoIterator<Item = &'a TruthPose>) -> Option<(f64, f64)> {
    let (mut roll, mut pitch, mut n) = (0.0, 0.0, 0usize);
    for pose in poses {
        let (r, p, _) = pose.world_from_base.rotation.euler_angles();
        roll += r;
        pitch += p;
        n += 1;
    }
    (n > 0).then(|| (roll / n as f64, pitch / n as f64))
}

/// The mount angles relative to the floor-levelled base of a chassis resting at `roll`,
/// `pitch` (rad): the angles of `Ry(pitch) Rx(roll) R(mount)`.
///
/// ```
/// use scantwin_core::frames::MountAngles;
/// use scantwin_core::truth::mount_relative_to_floor;
/// let mount = MountAngles::from_array([-0.0058, 0.0126, 0.0355]);
/// let seen = mount_relative_to_floor(mount, 0.0, 0.0005);
/// assert!((seen.beta_rad - (0.0126 + 0.0005)).abs() < 1e-5);
/// ```
pub fn mount_relative_to_floor(mount: MountAngles, roll_rad: f64, pitch_rad: f64) -> MountAngles {
    let chassis = UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, 0.0);
    let rotation: Rotation3<f64> = chassis.to_rotation_matrix() * mount.rotation();
    let (gamma, beta, alpha) = rotation.euler_angles();
    MountAngles::from_array([alpha, beta, gamma])
}

/// The inverse of [`mount_relative_to_floor`]: the mount relative to the base, from the
/// angles relative to the floor-levelled base (a calibration from planar poses) and the
/// chassis' resting `roll`, `pitch` (rad, from the IMU): the angles of
/// `(Ry(pitch) Rx(roll))ᵀ R(relative to floor)`. Poses that carry the base's attitude
/// place the beams with this mount.
pub fn mount_relative_to_base(
    relative_to_floor: MountAngles,
    roll_rad: f64,
    pitch_rad: f64,
) -> MountAngles {
    let chassis = UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, 0.0);
    let rotation: Rotation3<f64> =
        chassis.to_rotation_matrix().inverse() * relative_to_floor.rotation();
    let (gamma, beta, alpha) = rotation.euler_angles();
    MountAngles::from_array([alpha, beta, gamma])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3};

    #[test]
    fn a_level_chassis_leaves_the_mount_unchanged() {
        let mount = MountAngles::from_array([0.04, -0.03, -0.05]);
        let seen = mount_relative_to_floor(mount, 0.0, 0.0);
        for (a, b) in seen.to_array().iter().zip(mount.to_array()) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn relative_to_base_undoes_relative_to_floor() {
        let mount = MountAngles::from_array([-0.0058, 0.0126, 0.0355]);
        let seen = mount_relative_to_floor(mount, 2e-4, -6e-4);
        let back = mount_relative_to_base(seen, 2e-4, -6e-4);
        for (a, b) in back.to_array().iter().zip(mount.to_array()) {
            assert!((a - b).abs() < 1e-15, "{back:?} vs {mount:?}");
        }
    }

    #[test]
    fn resting_attitude_is_the_mean_roll_and_pitch() {
        let pose = |roll: f64, pitch: f64, yaw: f64| TruthPose {
            stamp_ns: 0,
            world_from_base: Isometry3::from_parts(
                Translation3::new(1.0, 2.0, 0.0),
                UnitQuaternion::from_euler_angles(roll, pitch, yaw),
            ),
        };
        let poses = [pose(1e-4, 4e-4, 0.3), pose(-1e-4, 6e-4, 2.9)];
        let (roll, pitch) = resting_attitude(&poses).unwrap();
        assert!(
            roll.abs() < 1e-12 && (pitch - 5e-4).abs() < 1e-12,
            "{roll} {pitch}"
        );
        assert!(resting_attitude(&[]).is_none());
    }
}
