//! The scene schema: what a scene TOML file holds.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use crate::plan::{PlanSegment, StartPose};

/// A material's lidar-facing property.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Fraction of light returned, 0–1 (drives dropout in the lidar model).
    pub reflectivity: f64,
}

/// The axis-aligned room, seen from inside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Room {
    /// Lower corner, m (its z is the floor).
    pub min_m: [f64; 3],
    /// Upper corner, m (its z is the ceiling).
    pub max_m: [f64; 3],
    /// Material name (a key of `[materials]`).
    pub material: String,
    /// The floor out of level: its rise toward +x and toward +y, mrad (m per km;
    /// default level, each within ±50). The floor is the plane with this gradient
    /// whose lowest corner is at `min_m`'s z; walls and ceiling stay plumb and level,
    /// and every other element stands on `min_m`'s z ([`Room::floor_z_at`]).
    #[serde(default, skip_serializing_if = "is_level")]
    pub floor_tilt_mrad: [f64; 2],
}

fn is_level(tilt: &[f64; 2]) -> bool {
    *tilt == [0.0; 2]
}

impl Room {
    /// The floor's rise per metre toward +x and +y.
    pub fn floor_gradient(&self) -> [f64; 2] {
        self.floor_tilt_mrad.map(|t| t * 1e-3)
    }

    /// Whether the floor is out of level.
    pub fn floor_is_tilted(&self) -> bool {
        !is_level(&self.floor_tilt_mrad)
    }

    /// The room's centre (x, y), m.
    pub fn center_xy_m(&self) -> [f64; 2] {
        [0, 1].map(|k| 0.5 * (self.min_m[k] + self.max_m[k]))
    }

    /// The floor's height at (x, y), m: `min_m`'s z where level.
    pub fn floor_z_at(&self, x_m: f64, y_m: f64) -> f64 {
        let [gx, gy] = self.floor_gradient();
        let [cx, cy] = self.center_xy_m();
        let lift_m = 0.5
            * (gx.abs() * (self.max_m[0] - self.min_m[0])
                + gy.abs() * (self.max_m[1] - self.min_m[1]));
        self.min_m[2] + lift_m + gx * (x_m - cx) + gy * (y_m - cy)
    }
}

/// A box standing in the room, turned by `yaw_deg` about its vertical axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxObstacle {
    /// Name, unique in the scene.
    pub name: String,
    /// Centre, m.
    pub center_m: [f64; 3],
    /// Size along the box's own x, y, z, m (> 0).
    pub size_m: [f64; 3],
    /// Yaw about z, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Material name.
    pub material: String,
    /// Faces that become named truth planes `<name>_<face>` (default none), e.g.
    /// `["y_min"]` for the front of a target board.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub truth_faces: Vec<BoxFace>,
}

/// A face of a [`BoxObstacle`], in the box's own (yawed) frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxFace {
    /// The face at the box's −x.
    XMin,
    /// The face at the box's +x.
    XMax,
    /// The face at the box's −y.
    YMin,
    /// The face at the box's +y.
    YMax,
    /// The bottom face (−z).
    Bottom,
    /// The top face (+z).
    Top,
}

impl BoxFace {
    /// The face's name as written in TOML (`x_min`, …, `top`).
    pub fn name(self) -> &'static str {
        match self {
            BoxFace::XMin => "x_min",
            BoxFace::XMax => "x_max",
            BoxFace::YMin => "y_min",
            BoxFace::YMax => "y_max",
            BoxFace::Bottom => "bottom",
            BoxFace::Top => "top",
        }
    }

    /// The outward unit normal in the box's own frame.
    pub fn normal_in_box(self) -> [f64; 3] {
        match self {
            BoxFace::XMin => [-1.0, 0.0, 0.0],
            BoxFace::XMax => [1.0, 0.0, 0.0],
            BoxFace::YMin => [0.0, -1.0, 0.0],
            BoxFace::YMax => [0.0, 1.0, 0.0],
            BoxFace::Bottom => [0.0, 0.0, -1.0],
            BoxFace::Top => [0.0, 0.0, 1.0],
        }
    }
}

/// A ramp: a wedge on the floor rising from `start_m` along `yaw_deg` by `rise_m` over
/// `length_m`, `width_m` wide; then a flat landing `landing_m` long (default none) and
/// a slope back down to the floor over `descent_m` (default none: a vertical back
/// face at the high end). One solid, so a wheel rolls across its edges without a
/// seam. Its sloped top is the truth plane `<name>_surface`, the landing
/// `<name>_landing`, the slope down `<name>_descent`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ramp {
    /// Name, unique in the scene.
    pub name: String,
    /// Foot of the ramp's centre line, m (x, y).
    pub start_m: [f64; 2],
    /// Direction of ascent, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Horizontal length, m (> 0).
    pub length_m: f64,
    /// Width, m (> 0).
    pub width_m: f64,
    /// Height gained, m (> 0).
    pub rise_m: f64,
    /// Length of the flat landing at the top, m (≥ 0).
    #[serde(default)]
    pub landing_m: f64,
    /// Horizontal length of the slope back down after the landing, m (≥ 0; 0: a
    /// vertical back face).
    #[serde(default)]
    pub descent_m: f64,
    /// Material name.
    pub material: String,
}

/// A straight flight of stairs rising along `yaw_deg` from `start_m`: step `i` (from 0)
/// is a solid block from the floor to `(i + 1) · riser_m`, `tread_m` deep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stairs {
    /// Name, unique in the scene.
    pub name: String,
    /// Front edge of the first step's centre line, m (x, y).
    pub start_m: [f64; 2],
    /// Direction of ascent, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Number of steps (≥ 1).
    pub steps: u32,
    /// Tread depth, m (> 0).
    pub tread_m: f64,
    /// Riser height, m (> 0).
    pub riser_m: f64,
    /// Width, m (> 0).
    pub width_m: f64,
    /// Material name.
    pub material: String,
}

/// A mesh from an OBJ or STL file (path relative to the scene file's directory),
/// scaled, then turned by `yaw_deg` about z, then moved to `position_m`. It is loaded
/// when the scene loads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshObstacle {
    /// Name, unique in the scene.
    pub name: String,
    /// Path of the `.obj` or `.stl` file (ASCII or binary STL).
    pub path: String,
    /// Where the mesh's origin goes, m.
    #[serde(default)]
    pub position_m: [f64; 3],
    /// Yaw about z, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Uniform scale (> 0; default 1).
    #[serde(default = "one")]
    pub scale: f64,
    /// Material name.
    pub material: String,
}

/// A patch of floor with its own friction coefficient (where the wheels slip).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionZone {
    /// Lower corner, m (x, y).
    pub min_m: [f64; 2],
    /// Upper corner, m (x, y).
    pub max_m: [f64; 2],
    /// Coulomb friction coefficient (≥ 0).
    pub friction: f64,
}

/// The robot's start and plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotPlan {
    /// Start pose on the floor.
    pub start: StartPose,
    /// Segments, driven in order.
    pub plan: Vec<PlanSegment>,
    /// The robot description file (`robot.toml` or a URDF) this scene is driven with,
    /// relative to the scene file ([`Scene::robot_description_path`]); none: the
    /// reference robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

/// A scene, as loaded and validated.
///
/// Get one from [`Scene::from_toml_str`], [`Scene::load`], [`Scene::resolve`] or
/// [`crate::builtin`]: they validate it and load its meshes. Deserializing it by other
/// means skips both (its meshes then have no triangles).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name.
    pub name: String,
    /// One-line description (shown by `scantwin scenes`).
    #[serde(default)]
    pub description: String,
    /// Floor friction outside friction zones (≥ 0; default 0.8).
    #[serde(default = "default_floor_friction")]
    pub floor_friction: f64,
    /// Materials by name.
    #[serde(default)]
    pub materials: BTreeMap<String, Material>,
    /// The room.
    pub room: Room,
    /// Boxes.
    #[serde(default, rename = "box")]
    pub boxes: Vec<BoxObstacle>,
    /// Ramps.
    #[serde(default, rename = "ramp")]
    pub ramps: Vec<Ramp>,
    /// Stairs.
    #[serde(default)]
    pub stairs: Vec<Stairs>,
    /// Meshes.
    #[serde(default, rename = "mesh")]
    pub meshes: Vec<MeshObstacle>,
    /// Friction zones.
    #[serde(default, rename = "friction_zone")]
    pub friction_zones: Vec<FrictionZone>,
    /// The robot.
    pub robot: RobotPlan,
    /// The meshes' triangles in world coordinates, one per `meshes` entry, filled at
    /// load.
    #[serde(skip)]
    pub(crate) mesh_geometry: Vec<crate::mesh::MeshGeometry>,
    /// The directory of the scene file (relative paths are resolved against it), set by
    /// [`Scene::load`].
    #[serde(skip)]
    pub(crate) base_dir: Option<std::path::PathBuf>,
}

fn one() -> f64 {
    1.0
}

fn default_floor_friction() -> f64 {
    0.8
}
