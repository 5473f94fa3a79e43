//! Loading a scene: parse (serde), validate, load the meshes, validate the robot.

use std::borrow::Cow;
use std::path::Path;

use crate::mesh::{MeshFormat, MeshGeometry, parse_mesh};
use crate::parse_error::parse_error;
use crate::scene::{MeshObstacle, Scene};
use crate::validate::Validator;
use crate::{SceneError, builtin};

impl Scene {
    /// Parses and validates a scene and loads its meshes. `origin` names the source in
    /// errors; `base_dir` resolves relative mesh paths. Without one (built-ins, strings)
    /// a mesh path is first looked up among the meshes compiled into the crate, then
    /// taken as it is (relative to the working directory).
    ///
    /// ```
    /// use scantwin_scenes::Scene;
    /// let text = include_str!("../builtin/example.toml");
    /// let scene = Scene::from_toml_str(text, "example.toml", None).unwrap();
    /// assert_eq!(scene.truth_dimensions()[0].distance_m, 8.0);
    ///
    /// let broken = text.replace("size_m = [1.2, 0.5, 1.2]", "size_m = [1.2, -0.5, 1.2]");
    /// let error = Scene::from_toml_str(&broken, "example.toml", None).unwrap_err();
    /// assert_eq!(
    ///     error.to_string(),
    ///     "example.toml: `box[0].size_m`: expected every component > 0, got [1.2, -0.5, 1.2]"
    /// );
    /// ```
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        base_dir: Option<&Path>,
    ) -> Result<Scene, SceneError> {
        let mut scene: Scene = toml::from_str(text).map_err(|e| parse_error(&e, text, origin))?;
        Validator::new(&scene, origin).check_geometry()?;
        scene.mesh_geometry = scene
            .meshes
            .iter()
            .enumerate()
            .map(|(i, mesh)| {
                load_mesh(mesh, base_dir).map_err(|message| {
                    SceneError::invalid(origin, format!("mesh[{i}].path"), message)
                })
            })
            .collect::<Result<_, _>>()?;
        let validator = Validator::new(&scene, origin);
        validator.check_mesh_placement()?;
        validator.check_robot()?;
        Ok(scene)
    }

    /// Reads and validates a scene file; its meshes are found relative to its
    /// directory.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
            origin: origin.clone(),
            source,
        })?;
        let base_dir = path.parent().map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        });
        let mut scene = Scene::from_toml_str(&text, &origin, base_dir)?;
        scene.base_dir = base_dir.map(Path::to_path_buf);
        Ok(scene)
    }

    /// The robot description the scene names (`[robot] description`), relative to the
    /// scene file's directory (to the working directory for a scene not read from a
    /// file).
    pub fn robot_description_path(&self) -> Option<std::path::PathBuf> {
        let description = self.robot.description.as_deref()?;
        Some(match &self.base_dir {
            Some(dir) => dir.join(description),
            None => Path::new(description).to_path_buf(),
        })
    }

    /// A built-in scene by name, a generated room by `generated:N` (see
    /// [`crate::generated`]) and its calibration drive by `generated-circle:N` (see
    /// [`crate::generated_calibration`]), else a scene file by path.
    pub fn resolve(name_or_path: &str) -> Result<Scene, SceneError> {
        if let Some(scene) = crate::builtin(name_or_path) {
            return scene;
        }
        if let Some(seed) = crate::generated_seed(name_or_path) {
            return crate::generated(seed?);
        }
        if let Some(seed) = crate::generated_circle_seed(name_or_path) {
            return crate::generated_calibration(seed?);
        }
        let path = Path::new(name_or_path);
        if path.exists() {
            return Scene::load(path);
        }
        Err(SceneError::Unknown {
            name: name_or_path.to_owned(),
            known: format!(
                "{}, {}N, {}N",
                crate::builtin_names().join(", "),
                crate::GENERATED_PREFIX,
                crate::GENERATED_CIRCLE_PREFIX
            ),
        })
    }

    /// Reflectivity of a material (validated to exist at load; 0.8 for an unknown
    /// name).
    pub fn reflectivity(&self, material: &str) -> f64 {
        self.materials.get(material).map_or(0.8, |m| m.reflectivity)
    }

    /// Floor friction at (x, y): the last friction zone containing the point (edges
    /// included), else the floor's.
    pub fn friction_at(&self, x_m: f64, y_m: f64) -> f64 {
        self.friction_zones
            .iter()
            .rev()
            .find(|z| {
                x_m >= z.min_m[0] && x_m <= z.max_m[0] && y_m >= z.min_m[1] && y_m <= z.max_m[1]
            })
            .map_or(self.floor_friction, |z| z.friction)
    }
}

/// A mesh's triangles in the world, or why they cannot be had (one line).
fn load_mesh(mesh: &MeshObstacle, base_dir: Option<&Path>) -> Result<MeshGeometry, String> {
    let format = MeshFormat::of_path(&mesh.path).ok_or_else(|| {
        format!(
            "expected a file ending in .obj, .stl or .ply, got `{}`",
            mesh.path
        )
    })?;
    let bytes: Cow<'static, [u8]> = match (base_dir, builtin::builtin_mesh(&mesh.path)) {
        (None, Some(bytes)) => Cow::Borrowed(bytes),
        _ => {
            let path = base_dir.map_or_else(
                || Path::new(&mesh.path).to_path_buf(),
                |d| d.join(&mesh.path),
            );
            Cow::Owned(
                std::fs::read(&path)
                    .map_err(|e| format!("cannot read mesh file `{}`: {e}", path.display()))?,
            )
        }
    };
    parse_mesh(&bytes, format)
        .map(|geometry| geometry.placed(mesh))
        .map_err(|e| format!("mesh file `{}`: {e}", mesh.path))
}
