//! The physics world: rapier3d, z up, the scene's static geometry as fixed colliders.
//!
//! The room becomes six slabs (floor, ceiling, four walls, 0.5 m thick, outside the
//! room); boxes become cuboids; meshes trimeshes (never inside a `Compound`, which
//! panics on a `TriMesh`). Static colliders get a high friction: the wheels use
//! `CoefficientCombineRule::Min`, so the wheel's own friction (set each step from the
//! scene's friction zones) decides, and a zone needs no extra floor collider (extra
//! floor pieces make the wheels hop at their seams).
//!
//! **Floating origin.** rapier integrates poses in `f32`: a body at x ≈ 5 m has a
//! resolution of 0.48 µm, and with a nearly constant velocity every substep rounds its
//! 0.2 mm advance the same way, so the body's travel is off by a systematic ±0.1 %
//! that depends on which power-of-two band it is in (measured along the lab: encoder/true
//! distance −1.3·10⁻³ at x ∈ [2, 4) m, −0.4·10⁻³ at x ∈ [4, 8) m). The physics
//! therefore runs in a frame whose origin follows the robot: [`World::rebase`] moves the
//! origin (on a 1/32 m grid, so the shift is exact in `f32`) and every body and static
//! collider with it, keeping the robot's bodies within ≈ 0.3 m of the physics origin
//! (resolution ≤ 30 nm). Poses leave this module in the scene frame, in `f64`.

use ::nalgebra::{Isometry3, Translation3, Vector3};
use rapier3d::prelude::*;
use scantwin_scenes::{Shape, Solid};

use crate::SimError;
use crate::convert::{array_to_physics, pose_to_physics};

/// The floating origin moves in steps of this size (a power of two: exact in `f32`), m.
const ORIGIN_GRID_M: f64 = 1.0 / 32.0;

/// The origin is moved when the robot is farther than this from it, m.
pub(crate) const REBASE_DISTANCE_M: f64 = 0.125;

/// Friction of every static collider; above any friction zone, so `Min` picks the zone.
pub(crate) const STATIC_FRICTION: f32 = 10.0;

/// Natural frequency of contacts with fixed colliders, Hz.
const STATIC_CONTACT_HZ: f32 = 200.0;

/// PGS iterations inside each solver iteration.
const PGS_ITERATIONS: usize = 4;

/// Thickness of the room's slabs, m.
const SLAB_M: f64 = 0.5;

/// The rapier world and its parameters.
pub(crate) struct World {
    /// The rapier state (bodies, colliders, joints, pipeline), in the physics frame.
    pub(crate) physics: PhysicsWorld,
    /// Where the physics frame's origin is in the scene (x, y; z = 0), m.
    origin_m: Vector3<f64>,
    /// Every static collider and its pose in the scene.
    statics: Vec<(ColliderHandle, Isometry3<f64>)>,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("bodies", &self.physics.bodies.len())
            .field("colliders", &self.physics.colliders.len())
            .finish()
    }
}

impl World {
    /// A world with gravity −z, `rate_hz` steps per second and the scene's solids, its
    /// physics origin near `origin_xy_m` (scene frame).
    pub(crate) fn new(
        solids: &[Solid],
        rate_hz: f64,
        solver_iterations: usize,
        origin_xy_m: [f64; 2],
    ) -> Result<Self, SimError> {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = (1.0 / rate_hz) as f32;
        physics.integration_parameters.num_solver_iterations = solver_iterations;
        // Stiffer contacts against fixed bodies (rapier's default is 60 Hz): the ball
        // wheels then sink 0.08 mm instead of 0.9 mm and roll within 0.1 % of their
        // nominal radius instead of 1.3 % below it (measured, see robot.rs).
        physics
            .integration_parameters
            .static_contact_softness
            .natural_frequency = STATIC_CONTACT_HZ;
        // Four PGS sweeps per solver iteration: with one, the Gauss–Seidel order (left
        // wheel before right) makes a straight drive yaw 10 mrad/m; with four, 0.4 mrad/m.
        physics.integration_parameters.num_internal_pgs_iterations = PGS_ITERATIONS;
        let origin_m = snap(origin_xy_m);
        let mut statics = Vec::new();
        for solid in solids {
            for (collider, scene_pose) in colliders_of(solid)? {
                let handle = physics.colliders.insert(
                    collider
                        .position(pose_to_physics(&physics_from(&origin_m, &scene_pose)))
                        .friction(STATIC_FRICTION)
                        .build(),
                );
                statics.push((handle, scene_pose));
            }
        }
        Ok(Self {
            physics,
            origin_m,
            statics,
        })
    }

    /// A scene pose in the physics frame.
    pub(crate) fn to_physics(&self, scene_pose: &Isometry3<f64>) -> Isometry3<f64> {
        physics_from(&self.origin_m, scene_pose)
    }

    /// A physics-frame pose in the scene frame.
    pub(crate) fn to_scene(&self, physics_pose: &Isometry3<f64>) -> Isometry3<f64> {
        Translation3::from(self.origin_m) * physics_pose
    }

    /// A physics-frame point's scene (x, y).
    pub(crate) fn xy_to_scene(&self, x: f64, y: f64) -> [f64; 2] {
        [x + self.origin_m.x, y + self.origin_m.y]
    }

    /// Moves the physics origin to the grid point nearest `xy_m` (scene frame): every
    /// dynamic body and every static collider shifts by the same exact amount, so
    /// nothing moves relative to anything else (velocities and joints are untouched).
    pub(crate) fn rebase(&mut self, xy_m: [f64; 2]) {
        let origin_m = snap(xy_m);
        let shift = origin_m - self.origin_m;
        if shift == Vector3::zeros() {
            return;
        }
        let shift32 = Vector::new(shift.x as f32, shift.y as f32, 0.0);
        for (_, body) in self.physics.bodies.iter_mut() {
            if !body.is_fixed() {
                let t = body.translation();
                body.set_translation(t - shift32, true);
            }
        }
        for (handle, scene_pose) in &self.statics {
            if let Some(collider) = self.physics.colliders.get_mut(*handle) {
                collider.set_position(pose_to_physics(&physics_from(&origin_m, scene_pose)));
            }
        }
        self.origin_m = origin_m;
    }

    /// Advances the physics by one step.
    pub(crate) fn step(&mut self) {
        self.physics.step();
    }
}

/// `origin` (x, y) snapped to the grid, as a vector with z = 0.
fn snap(xy_m: [f64; 2]) -> Vector3<f64> {
    let g = |v: f64| (v / ORIGIN_GRID_M).round() * ORIGIN_GRID_M;
    Vector3::new(g(xy_m[0]), g(xy_m[1]), 0.0)
}

/// `physics_from_scene · scene_pose` for a physics origin at `origin_m`.
fn physics_from(origin_m: &Vector3<f64>, scene_pose: &Isometry3<f64>) -> Isometry3<f64> {
    Translation3::from(-origin_m) * scene_pose
}

/// The fixed colliders of one solid, each with its pose in the scene.
fn colliders_of(solid: &Solid) -> Result<Vec<(ColliderBuilder, Isometry3<f64>)>, SimError> {
    match &solid.shape {
        Shape::Room { min_m, max_m } => Ok(room_slabs(*min_m, *max_m)
            .into_iter()
            .map(|(lo, hi)| {
                let half = [
                    (hi[0] - lo[0]) / 2.0,
                    (hi[1] - lo[1]) / 2.0,
                    (hi[2] - lo[2]) / 2.0,
                ];
                let center = [
                    (hi[0] + lo[0]) / 2.0,
                    (hi[1] + lo[1]) / 2.0,
                    (hi[2] + lo[2]) / 2.0,
                ];
                (
                    ColliderBuilder::cuboid(half[0] as f32, half[1] as f32, half[2] as f32),
                    Isometry3::from(Translation3::from(Vector3::from(center))),
                )
            })
            .collect()),
        Shape::Cuboid {
            world_from_box,
            half_extents_m: h,
        } => Ok(vec![(
            ColliderBuilder::cuboid(h[0] as f32, h[1] as f32, h[2] as f32),
            *world_from_box,
        )]),
        Shape::TriMesh {
            vertices_m,
            triangles,
        } => {
            let vertices = vertices_m.iter().map(|v| array_to_physics(*v)).collect();
            // A wheel rolling across an edge between two triangles of one face (a
            // ramp's slope is two) would otherwise touch the edge as if it stood up:
            // measured on a 6 m ramp, a 3 rad/s roll kick and a 0.27 rad turn where
            // a wheel crossed the slope's diagonal. Fixed internal edges give the
            // face's normal there.
            ColliderBuilder::trimesh_with_flags(
                vertices,
                triangles.clone(),
                TriMeshFlags::FIX_INTERNAL_EDGES,
            )
            .map(|c| vec![(c, Isometry3::identity())])
            .map_err(|e| SimError::InvalidSolid {
                solid: solid.name.clone(),
                message: format!("cannot build a triangle mesh: {e:?}"),
            })
        }
    }
}

/// The six slabs `(lower, upper corner)` enclosing a room from outside.
fn room_slabs(lo: [f64; 3], hi: [f64; 3]) -> [([f64; 3], [f64; 3]); 6] {
    let t = SLAB_M;
    let (x0, y0, z0) = (lo[0] - t, lo[1] - t, lo[2] - t);
    let (x1, y1, z1) = (hi[0] + t, hi[1] + t, hi[2] + t);
    [
        ([x0, y0, z0], [x1, y1, lo[2]]),
        ([x0, y0, hi[2]], [x1, y1, z1]),
        ([x0, y0, lo[2]], [lo[0], y1, hi[2]]),
        ([hi[0], y0, lo[2]], [x1, y1, hi[2]]),
        ([lo[0], y0, lo[2]], [hi[0], lo[1], hi[2]]),
        ([lo[0], hi[1], lo[2]], [hi[0], y1, hi[2]]),
    ]
}
