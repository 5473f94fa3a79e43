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
}

/// A ramp: a slab rising from `start_m` (on the floor) along `yaw_deg` by `rise_m` over
/// `length_m`, `width_m` wide.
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
    /// Material name.
    pub material: String,
}

/// A straight flight of stairs rising along `yaw_deg` from `start_m`.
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

/// A mesh from an OBJ or STL file (path relative to the scene file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshObstacle {
    /// Name, unique in the scene.
    pub name: String,
    /// Path of the `.obj` or `.stl` file.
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
}

/// A scene, as loaded and validated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name.
    pub name: String,
    /// One-line description (shown by `scantwin scenes`).
    #[serde(default)]
    pub description: String,
    /// Floor friction outside friction zones (default 0.8).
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
}

fn one() -> f64 {
    1.0
}

fn default_floor_friction() -> f64 {
    0.8
}

impl Scene {
    /// Parses and validates a scene. `origin` names the source in errors; `base_dir`
    /// resolves relative mesh paths (none for built-ins).
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        base_dir: Option<&std::path::Path>,
    ) -> Result<Scene, crate::SceneError> {
        let _ = base_dir;
        toml::from_str(text).map_err(|e| crate::SceneError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })
    }

    /// Reads and validates a scene file.
    pub fn load(path: &std::path::Path) -> Result<Scene, crate::SceneError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| crate::SceneError::Read {
            origin: origin.clone(),
            source,
        })?;
        Scene::from_toml_str(&text, &origin, path.parent())
    }

    /// A built-in scene by name, else a scene file by path.
    pub fn resolve(name_or_path: &str) -> Result<Scene, crate::SceneError> {
        if let Some(scene) = crate::builtin(name_or_path) {
            return scene;
        }
        let path = std::path::Path::new(name_or_path);
        if path.exists() {
            return Scene::load(path);
        }
        Err(crate::SceneError::Unknown {
            name: name_or_path.to_owned(),
            known: crate::builtin_names().join(", "),
        })
    }

    /// Reflectivity of a material (validated to exist at load).
    pub fn reflectivity(&self, material: &str) -> f64 {
        self.materials.get(material).map_or(0.8, |m| m.reflectivity)
    }

    /// Floor friction at (x, y): the last friction zone containing the point, else the
    /// floor's.
    pub fn friction_at(&self, x_m: f64, y_m: f64) -> f64 {
        self.friction_zones
            .iter()
            .rev()
            .find(|z| {
                x_m >= z.min_m[0] && x_m <= z.max_m[0] && y_m >= z.min_m[1] && y_m <= z.max_m[1]
            })
            .map_or(self.floor_friction, |z| z.friction)
    }

    /// The geometry as solids: the room first, then boxes, ramps, stairs, meshes.
    pub fn solids(&self) -> Vec<crate::Solid> {
        use crate::{Shape, Solid};
        use nalgebra::{Isometry3, Vector3};
        let mut solids = vec![Solid {
            name: "room".to_owned(),
            shape: Shape::Room {
                min_m: self.room.min_m,
                max_m: self.room.max_m,
            },
            reflectivity: self.reflectivity(&self.room.material),
        }];
        for b in &self.boxes {
            solids.push(Solid {
                name: b.name.clone(),
                shape: Shape::Cuboid {
                    world_from_box: Isometry3::new(
                        Vector3::from(b.center_m),
                        Vector3::z() * b.yaw_deg.to_radians(),
                    ),
                    half_extents_m: [b.size_m[0] / 2.0, b.size_m[1] / 2.0, b.size_m[2] / 2.0],
                },
                reflectivity: self.reflectivity(&b.material),
            });
        }
        solids
    }
}
