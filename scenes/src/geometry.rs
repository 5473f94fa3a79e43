//! The scene's geometry flattened into solids, for the simulator and for truth.

use nalgebra::Isometry3;

/// A solid of the scene, ready to become a collider.
#[derive(Debug, Clone, PartialEq)]
pub struct Solid {
    /// The name of the scene element it came from (`room`, a box's name, `<stairs>[i]`
    /// for step `i` of a flight, …).
    pub name: String,
    /// Its shape and pose.
    pub shape: Shape,
    /// Lidar reflectivity of its material, 0–1.
    pub reflectivity: f64,
}

/// The shape of a [`Solid`], in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// The room: an axis-aligned hollow box seen from inside (floor, ceiling, four walls).
    Room {
        /// Lower corner, m.
        min_m: [f64; 3],
        /// Upper corner, m.
        max_m: [f64; 3],
    },
    /// A solid box.
    Cuboid {
        /// Pose of the box centre (`world_from_box`).
        world_from_box: Isometry3<f64>,
        /// Half the box's size along its own axes, m.
        half_extents_m: [f64; 3],
    },
    /// A triangle mesh in world coordinates: a ramp's wedge (convex, six vertices) or
    /// a mesh file's triangles.
    TriMesh {
        /// Vertices, m.
        vertices_m: Vec<[f64; 3]>,
        /// Triangles as vertex indices, counter-clockwise seen from outside (mesh files:
        /// as the file winds them).
        triangles: Vec<[u32; 3]>,
    },
}
