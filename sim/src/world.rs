//! The physics world: rapier3d, z up, the scene's static geometry as fixed colliders.
//!
//! The room becomes six slabs (floor, ceiling, four walls, 0.5 m thick, outside the
//! room); boxes become cuboids; meshes trimeshes (never inside a `Compound`, which
//! panics on a `TriMesh`). Static colliders get a high friction: the wheels use
//! `CoefficientCombineRule::Min`, so the wheel's own friction (set each step from the
//! scene's friction zones) decides, and a zone needs no extra floor collider (extra
//! floor pieces make the wheels hop at their seams).

use rapier3d::prelude::*;
use scantwin_scenes::{Shape, Solid};

use crate::SimError;
use crate::convert::{array_to_physics, pose_to_physics};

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
    /// The rapier state (bodies, colliders, joints, pipeline).
    pub(crate) physics: PhysicsWorld,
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
    /// A world with gravity −z, `rate_hz` steps per second and the scene's solids.
    pub(crate) fn new(
        solids: &[Solid],
        rate_hz: f64,
        solver_iterations: usize,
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
        for solid in solids {
            for collider in colliders_of(solid)? {
                physics
                    .colliders
                    .insert(collider.friction(STATIC_FRICTION).build());
            }
        }
        Ok(Self { physics })
    }

    /// Advances the physics by one step.
    pub(crate) fn step(&mut self) {
        self.physics.step();
    }
}

/// The fixed colliders of one solid.
fn colliders_of(solid: &Solid) -> Result<Vec<ColliderBuilder>, SimError> {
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
                ColliderBuilder::cuboid(half[0] as f32, half[1] as f32, half[2] as f32)
                    .translation(array_to_physics(center))
            })
            .collect()),
        Shape::Cuboid {
            world_from_box,
            half_extents_m: h,
        } => Ok(vec![
            ColliderBuilder::cuboid(h[0] as f32, h[1] as f32, h[2] as f32)
                .position(pose_to_physics(world_from_box)),
        ]),
        Shape::TriMesh {
            vertices_m,
            triangles,
        } => {
            let vertices = vertices_m.iter().map(|v| array_to_physics(*v)).collect();
            ColliderBuilder::trimesh(vertices, triangles.clone())
                .map(|c| vec![c])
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
