//! scantwin-scenes: the scene format (typed, validated TOML) and the built-in scenes.
//!
//! # Concepts
//!
//! A [`Scene`] is static geometry (an axis-aligned room seen from inside, boxes with
//! yaw, ramps, stairs, meshes), materials (reflectivity), friction zones, the robot's
//! start pose and its motion [`PlanSegment`]s. [`Scene::solids`] flattens the geometry
//! into [`Solid`]s the simulator turns into colliders; [`Scene::truth_planes`] and
//! [`Scene::truth_dimensions`] derive the ground truth from the same geometry.
//!
//! Plan angles follow the right-hand rule about z: a positive turn or arc goes left.

mod builtin;
mod error;
mod geometry;
mod plan;
mod scene;
mod truth;

pub use builtin::{builtin, builtin_names};
pub use error::SceneError;
pub use geometry::{Shape, Solid};
pub use plan::{PlanSegment, StartPose};
pub use scene::{
    BoxObstacle, FrictionZone, Material, MeshObstacle, Ramp, RobotPlan, Room, Scene, Stairs,
};
