//! The planar constraint of calibration, as a small residual struct with analytic
//! Jacobians, and the local parametrisation of a plane it is solved with.

use nalgebra::{Matrix3, Vector3};

use crate::calibrate::PosedBeam;
use crate::frames::MountAngles;

/// The mount rotation and its derivatives at given angles, computed once for many beams.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MountFrame {
    pub(crate) rotation: Matrix3<f64>,
    /// `∂R/∂α = [e_z]× R`, `∂R/∂β = Rz [e_y]× Ry Rx`, `∂R/∂γ = R [e_x]×`.
    pub(crate) derivatives: [Matrix3<f64>; 3],
}

impl MountFrame {
    pub(crate) fn new(angles: &MountAngles) -> Self {
        use nalgebra::Rotation3;
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), angles.alpha_rad).into_inner();
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), angles.beta_rad).into_inner();
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), angles.gamma_rad).into_inner();
        let rotation = rz * ry * rx;
        Self {
            rotation,
            derivatives: [
                Vector3::<f64>::z().cross_matrix() * rotation,
                rz * Vector3::<f64>::y().cross_matrix() * ry * rx,
                rotation * Vector3::<f64>::x().cross_matrix(),
            ],
        }
    }

    /// `∂p_W/∂(α, β, γ)` of `beam`, as [`PosedBeam::jacobian`].
    fn beam_jacobian(&self, beam: &PosedBeam) -> Matrix3<f64> {
        let a = beam
            .world_from_base
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let p = beam.point_in_lidar.coords;
        a * Matrix3::from_columns(&self.derivatives.map(|d| d * p))
    }
}

/// A plane `n·p = d` with a local two-parameter update of its normal,
/// `n(a, b) = normalize(n₀ + a t₁ + b t₂)`, `t₁, t₂` unit and orthogonal to `n₀`: a
/// minimal parametrisation around the current normal, free of the singularities of
/// spherical angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalPlane {
    /// The normal the update starts from (unit).
    pub base_normal: Vector3<f64>,
    /// Two unit tangents, orthogonal to the base normal and to each other.
    pub tangents: [Vector3<f64>; 2],
}

impl LocalPlane {
    /// The local parametrisation around unit `normal`.
    pub fn new(normal: &Vector3<f64>) -> Self {
        let n = normal.normalize();
        // The axis least aligned with n gives a well-conditioned first tangent.
        let axis = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
            Vector3::x()
        } else if n.y.abs() <= n.z.abs() {
            Vector3::y()
        } else {
            Vector3::z()
        };
        let t1 = n.cross(&axis).normalize();
        let t2 = n.cross(&t1);
        Self {
            base_normal: n,
            tangents: [t1, t2],
        }
    }

    /// `n(a, b)`.
    pub fn normal(&self, a: f64, b: f64) -> Vector3<f64> {
        (self.base_normal + a * self.tangents[0] + b * self.tangents[1]).normalize()
    }

    /// `∂n/∂a` and `∂n/∂b`: with `m = n₀ + a t₁ + b t₂`, `∂n/∂a = (I − n nᵀ) t₁ / |m|`.
    pub fn normal_derivatives(&self, a: f64, b: f64) -> [Vector3<f64>; 2] {
        let m = self.base_normal + a * self.tangents[0] + b * self.tangents[1];
        let norm = m.norm();
        let n = m / norm;
        self.tangents.map(|t| (t - n * n.dot(&t)) / norm)
    }
}

/// The planar constraint of So et al. (2013): a beam lies on a plane of the scene,
///
/// `r(α, β, γ, a, b, d) = n(a, b) · p_W(beam; α, β, γ) − d`.
///
/// Both views constrain the same plane, so the angles are what make them agree. The
/// residual's noise is the beam's range noise projected on the normal: zero-mean, and
/// no other noisy point enters it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointOnPlane {
    /// The beam.
    pub beam: PosedBeam,
    /// Index of the plane it lies on.
    pub plane: usize,
}

impl PointOnPlane {
    /// The signed distance of the beam's point from the plane `(n, d)`, m.
    pub fn residual(
        &self,
        rotation: &Matrix3<f64>,
        lever_arm: &Vector3<f64>,
        normal: &Vector3<f64>,
        offset_m: f64,
    ) -> f64 {
        normal.dot(&self.beam.point_in_world(rotation, lever_arm).coords) - offset_m
    }

    /// `∂r/∂(α, β, γ, a, b, d)` at `angles` and the plane's `(a, b)`:
    /// `(nᵀ J_beam, ∂n/∂a · p, ∂n/∂b · p, −1)`.
    pub fn jacobian(
        &self,
        angles: &MountAngles,
        lever_arm: &Vector3<f64>,
        plane: &LocalPlane,
        ab: [f64; 2],
    ) -> [f64; 6] {
        self.jacobian_with(&MountFrame::new(angles), lever_arm, plane, ab)
    }

    pub(crate) fn jacobian_with(
        &self,
        frame: &MountFrame,
        lever_arm: &Vector3<f64>,
        plane: &LocalPlane,
        ab: [f64; 2],
    ) -> [f64; 6] {
        let p = self.beam.point_in_world(&frame.rotation, lever_arm).coords;
        let n = plane.normal(ab[0], ab[1]);
        let angle_row = n.transpose() * frame.beam_jacobian(&self.beam);
        let [dn_a, dn_b] = plane.normal_derivatives(ab[0], ab[1]);
        [
            angle_row[0],
            angle_row[1],
            angle_row[2],
            dn_a.dot(&p),
            dn_b.dot(&p),
            -1.0,
        ]
    }

    /// The world direction of the beam, `b = A R p_L / |p_L|`.
    fn direction(&self, rotation: &Matrix3<f64>) -> Vector3<f64> {
        let p = self.beam.point_in_lidar.coords;
        self.beam.world_from_base.rotation * (rotation * (p / p.norm()))
    }

    /// The same constraint in range space, `e = r / (n · b) = ρ − ρ̂`, with `ρ̂` the range
    /// at which the beam's ray meets the plane, m.
    ///
    /// The noise of a range finder is additive in `ρ`, so `e` carries it unchanged,
    /// while `r` carries it scaled by `n · b`, which depends on the parameters: the
    /// expected cost `Σ w r²` then holds a term `σ² ρ² (n · b)²` whose gradient biases
    /// the angles by O(σ²) (an errors-in-variables bias). `Σ w e²` has none.
    pub fn range_residual(
        &self,
        rotation: &Matrix3<f64>,
        lever_arm: &Vector3<f64>,
        normal: &Vector3<f64>,
        offset_m: f64,
    ) -> f64 {
        self.residual(rotation, lever_arm, normal, offset_m) / normal.dot(&self.direction(rotation))
    }

    /// `∂e/∂(α, β, γ, a, b, d) = (∂r − e ∂(n · b)) / (n · b)`, with
    /// `∂(n · b)/∂(α, β, γ) = nᵀ J_beam / ρ` (the origin does not move with the angles),
    /// `∂(n · b)/∂(a, b) = ∂n/∂(a, b) · b` and `∂(n · b)/∂d = 0`.
    pub fn range_jacobian(
        &self,
        angles: &MountAngles,
        lever_arm: &Vector3<f64>,
        plane: &LocalPlane,
        ab: [f64; 2],
        offset_m: f64,
    ) -> [f64; 6] {
        self.range_jacobian_with(&MountFrame::new(angles), lever_arm, plane, ab, offset_m)
    }

    pub(crate) fn range_jacobian_with(
        &self,
        frame: &MountFrame,
        lever_arm: &Vector3<f64>,
        plane: &LocalPlane,
        ab: [f64; 2],
        offset_m: f64,
    ) -> [f64; 6] {
        let rotation = frame.rotation;
        let n = plane.normal(ab[0], ab[1]);
        let b = self.direction(&rotation);
        let nb = n.dot(&b);
        let rho = self.beam.point_in_lidar.coords.norm();
        let e = self.residual(&rotation, lever_arm, &n, offset_m) / nb;
        let dr = self.jacobian_with(frame, lever_arm, plane, ab);
        let [dn_a, dn_b] = plane.normal_derivatives(ab[0], ab[1]);
        let dnb = [
            dr[0] / rho,
            dr[1] / rho,
            dr[2] / rho,
            dn_a.dot(&b),
            dn_b.dot(&b),
            0.0,
        ];
        std::array::from_fn(|k| (dr[k] - e * dnb[k]) / nb)
    }

    /// `∂e/∂(x, y, θ)` of the range-space residual under a change of the base pose: a
    /// shift of the base in the world's x and y, and a turn `θ` of the base about the
    /// world's z through its own origin. A shift moves the point, not the ray's
    /// direction: `∂r = n_x, n_y`; a turn moves both: `∂p = e_z × (p − c)`,
    /// `∂b = e_z × b`, with `c` the base's origin.
    pub fn range_pose_jacobian(
        &self,
        rotation: &Matrix3<f64>,
        lever_arm: &Vector3<f64>,
        normal: &Vector3<f64>,
        offset_m: f64,
    ) -> [f64; 3] {
        let p = self.beam.point_in_world(rotation, lever_arm).coords;
        let b = self.direction(rotation);
        let nb = normal.dot(&b);
        let e = (normal.dot(&p) - offset_m) / nb;
        let arm = p - self.beam.world_from_base.translation.vector;
        let dp_turn = Vector3::z().cross(&arm);
        let db_turn = Vector3::z().cross(&b);
        [
            normal.x / nb,
            normal.y / nb,
            (normal.dot(&dp_turn) - e * normal.dot(&db_turn)) / nb,
        ]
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

    #[test]
    fn point_on_plane_jacobian_matches_central_differences() {
        let (a, _) = beams();
        let cost = PointOnPlane { beam: a, plane: 0 };
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let plane = LocalPlane::new(&Vector3::new(0.2, 0.9, -0.3));
        let x0 = [-0.0058, 0.0126, 0.0355, 0.02, -0.03, 1.7];
        let r = |x: [f64; 6]| {
            let angles = MountAngles::from_array([x[0], x[1], x[2]]);
            let n = plane.normal(x[3], x[4]);
            cost.residual(angles.rotation().matrix(), &lever, &n, x[5])
        };
        let j = cost.jacobian(
            &MountAngles::from_array([x0[0], x0[1], x0[2]]),
            &lever,
            &plane,
            [x0[3], x0[4]],
        );
        let h = 1e-6;
        for k in 0..6 {
            let (mut plus, mut minus) = (x0, x0);
            plus[k] += h;
            minus[k] -= h;
            let d = (r(plus) - r(minus)) / (2.0 * h);
            assert!((j[k] - d).abs() < 1e-8, "{k}: {} vs {d}", j[k]);
        }
    }

    #[test]
    fn range_form_is_the_range_gap_and_its_jacobian_matches_central_differences() {
        let (a, _) = beams();
        let cost = PointOnPlane { beam: a, plane: 0 };
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let plane = LocalPlane::new(&Vector3::new(0.2, 0.9, -0.3));
        let x0 = [-0.0058, 0.0126, 0.0355, 0.02, -0.03, 1.7];
        let e = |x: [f64; 6]| {
            let angles = MountAngles::from_array([x[0], x[1], x[2]]);
            let n = plane.normal(x[3], x[4]);
            cost.range_residual(angles.rotation().matrix(), &lever, &n, x[5])
        };
        // e = ρ − ρ̂: moving the point by δ along its ray changes e by δ.
        let mut longer = cost;
        longer.beam.point_in_lidar *= 1.0 + 0.01 / a.point_in_lidar.coords.norm();
        let (angles, n) = (
            MountAngles::from_array([x0[0], x0[1], x0[2]]),
            plane.normal(x0[3], x0[4]),
        );
        let r = angles.rotation();
        let gap = longer.range_residual(r.matrix(), &lever, &n, x0[5])
            - cost.range_residual(r.matrix(), &lever, &n, x0[5]);
        assert!((gap - 0.01).abs() < 1e-12, "{gap}");
        let j = cost.range_jacobian(&angles, &lever, &plane, [x0[3], x0[4]], x0[5]);
        let h = 1e-6;
        for k in 0..6 {
            let (mut plus, mut minus) = (x0, x0);
            plus[k] += h;
            minus[k] -= h;
            let d = (e(plus) - e(minus)) / (2.0 * h);
            assert!(
                (j[k] - d).abs() < 1e-7 * d.abs().max(1.0),
                "{k}: {} vs {d}",
                j[k]
            );
        }
    }

    #[test]
    fn range_pose_jacobian_matches_central_differences() {
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let angles = MountAngles::from_array([-0.0058, 0.0126, 0.0355]);
        let rotation = *angles.rotation().matrix();
        let (n, d) = (Vector3::new(0.2, 0.9, -0.3).normalize(), 1.7);
        let (a, b) = beams();
        for beam in [a, b] {
            let cost = PointOnPlane { beam, plane: 0 };
            let moved = |pose: [f64; 3]| {
                let mut term = cost;
                let w = &mut term.beam.world_from_base;
                w.translation.vector += Vector3::new(pose[0], pose[1], 0.0);
                w.rotation = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), pose[2])
                    * w.rotation;
                term.range_residual(&rotation, &lever, &n, d)
            };
            let j = cost.range_pose_jacobian(&rotation, &lever, &n, d);
            let h = 1e-6;
            for k in 0..3 {
                let (mut plus, mut minus) = ([0.0; 3], [0.0; 3]);
                plus[k] = h;
                minus[k] = -h;
                let numeric = (moved(plus) - moved(minus)) / (2.0 * h);
                assert!(
                    (j[k] - numeric).abs() < 1e-7 * numeric.abs().max(1.0),
                    "{k}: {} vs {numeric}",
                    j[k]
                );
            }
        }
    }

    #[test]
    fn local_plane_tangents_are_orthonormal_to_the_normal() {
        for n in [
            Vector3::x(),
            Vector3::new(0.0, -1.0, 0.0),
            Vector3::new(0.01, 0.02, 1.0),
            Vector3::new(0.6, -0.6, 0.5),
        ] {
            let p = LocalPlane::new(&n);
            let [t1, t2] = p.tangents;
            assert!((p.base_normal - n.normalize()).norm() < 1e-15);
            assert!(t1.dot(&p.base_normal).abs() < 1e-15 && t2.dot(&p.base_normal).abs() < 1e-15);
            assert!(t1.dot(&t2).abs() < 1e-15);
            assert!((t1.norm() - 1.0).abs() < 1e-15 && (t2.norm() - 1.0).abs() < 1e-15);
            assert!((p.normal(0.0, 0.0) - p.base_normal).norm() < 1e-15);
        }
    }
}
