//! scantwin-scenes: the scene format (typed, validated TOML) and the built-in scenes.
//!
//! # Concepts
//!
//! ```text
//!   scene.toml ──serde──▶ Scene ──validate──▶ load meshes ──▶ check robot ──▶ Scene
//!   (or a built-in)       (types)  (numbers, names,   (OBJ/STL,      (start and whole
//!                                   materials, inside  relative to    path clear)
//!                                   the room)          the file)
//!
//!   Scene ─┬─ solids()              room, boxes, ramp wedges, stair blocks, meshes
//!          ├─ truth_planes()        floor, ceiling, four walls, box faces, ramp tops
//!          ├─ truth_dimensions()    L1 (x), L2 (y), L3 (z) of the room
//!          ├─ friction_at(x, y)     floor friction, by friction zone
//!          └─ robot.trajectory()    the plan as constant-twist legs: pose_at, twist_at
//! ```
//!
//! A [`Scene`] is static geometry (an axis-aligned room seen from inside, boxes with
//! yaw, ramps, stairs, meshes), materials (reflectivity), friction zones, the robot's
//! start pose and its motion [`PlanSegment`]s. Loading ([`Scene::from_toml_str`],
//! [`Scene::load`], [`Scene::resolve`], [`builtin`]) parses, validates, and loads mesh
//! files, so a `Scene` in hand is valid; every failure is one line naming the file, the
//! key and what was expected ([`SceneError`]). [`Scene::solids`] flattens the geometry
//! into [`Solid`]s the simulator turns into colliders; [`Scene::truth_planes`] and
//! [`Scene::truth_dimensions`] derive the ground truth from the same geometry.
//!
//! Plan angles follow the right-hand rule about z: a positive turn or arc goes left.
//! Files use degrees (`yaw_deg`, `angle_deg`); everything computed is in radians.

#![warn(missing_docs)]

mod builtin;
mod error;
mod generate;
mod geometry;
mod load;
mod mesh;
mod parse_error;
mod plan;
pub mod robot;
mod scene;
mod solids;
mod trajectory;
mod truth;
mod validate;

pub use builtin::{builtin, builtin_names};
pub use error::SceneError;
pub use generate::{
    CALIBRATION_RADIUS_MAX_M, CALIBRATION_RADIUS_MIN_M, CLEARANCE_M, GENERATED_CIRCLE_PREFIX,
    GENERATED_PREFIX, generate_calibration_toml, generate_toml, generated, generated_calibration,
    generated_circle_seed, generated_seed,
};
pub use geometry::{Shape, Solid};
pub use mesh::read_mesh_file;
pub use plan::{PlanSegment, StartPose, TurnDirection};
pub use scene::{
    BoxFace, BoxObstacle, FrictionZone, Material, MeshObstacle, Ramp, RobotPlan, Room, Scene,
    Stairs,
};
pub use trajectory::{Leg, Trajectory, Twist};
pub use validate::BLOCKING_HEIGHT_M;
