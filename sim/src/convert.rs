//! The only place where physics types (rapier/parry: glam, `f32`) meet core's nalgebra
//! `f64` types. Nothing else in the crate converts, and no physics type leaves the crate.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Rotation, Vector};

/// A world vector or point for the physics (`f64` → `f32`, rounded to nearest).
pub(crate) fn vector_to_physics(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// An array for the physics.
pub(crate) fn array_to_physics(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

/// A physics vector as `f64` (exact).
pub(crate) fn vector_from_physics(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// A physics rotation as a unit quaternion (renormalised in `f64`).
pub(crate) fn rotation_from_physics(q: Rotation) -> UnitQuaternion<f64> {
    let [x, y, z, w] = q.to_array();
    UnitQuaternion::new_normalize(Quaternion::new(
        f64::from(w),
        f64::from(x),
        f64::from(y),
        f64::from(z),
    ))
}

/// A rotation for the physics.
pub(crate) fn rotation_to_physics(q: &UnitQuaternion<f64>) -> Rotation {
    let c = q.coords;
    Rotation::from_xyzw(c.x as f32, c.y as f32, c.z as f32, c.w as f32).normalize()
}

/// A physics pose as an isometry.
pub(crate) fn pose_from_physics(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(vector_from_physics(p.translation)),
        rotation_from_physics(p.rotation),
    )
}

/// An isometry for the physics.
pub(crate) fn pose_to_physics(iso: &Isometry3<f64>) -> Pose {
    Pose::from_parts(
        vector_to_physics(&iso.translation.vector),
        rotation_to_physics(&iso.rotation),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_round_trips_within_f32() {
        let iso = Isometry3::new(
            Vector3::new(1.5, -2.25, 0.035),
            Vector3::new(0.1, -0.2, 2.9),
        );
        let back = pose_from_physics(&pose_to_physics(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
        // The physics' quaternion is (x, y, z, w); nalgebra's constructor is (w, x, y, z).
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
        let p = rotation_to_physics(&q);
        assert!((p.z - (0.25_f32).sin()).abs() < 1e-6 && (p.w - 0.25_f32.cos()).abs() < 1e-6);
    }
}
