//! The built-in scenes, compiled in from `scenes/builtin/*.toml`, and the mesh files
//! they use.

use crate::{Scene, SceneError};

const BUILTINS: &[(&str, &str)] = &[
    ("lab", include_str!("../builtin/lab.toml")),
    ("calibration", include_str!("../builtin/calibration.toml")),
    (
        "calibration-wide",
        include_str!("../builtin/calibration-wide.toml"),
    ),
    ("stairwell", include_str!("../builtin/stairwell.toml")),
    ("corridor", include_str!("../builtin/corridor.toml")),
    ("example", include_str!("../builtin/example.toml")),
    ("ramp", include_str!("../builtin/ramp.toml")),
    ("tilted", include_str!("../builtin/tilted.toml")),
];

/// Mesh files of the built-in scenes, by the `path` they are given in the TOML.
const BUILTIN_MESHES: &[(&str, &[u8])] = &[(
    "meshes/column.obj",
    include_bytes!("../builtin/meshes/column.obj"),
)];

/// The names of the built-in scenes.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTINS.iter().map(|(name, _)| *name).collect()
}

/// The built-in scene of this name, if there is one.
pub fn builtin(name: &str) -> Option<Result<Scene, SceneError>> {
    BUILTINS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, text)| Scene::from_toml_str(text, &format!("built-in scene `{n}`"), None))
}

/// The bytes of a mesh file compiled in for the built-in scenes.
pub(crate) fn builtin_mesh(path: &str) -> Option<&'static [u8]> {
    BUILTIN_MESHES
        .iter()
        .find(|(p, _)| *p == path)
        .map(|(_, bytes)| *bytes)
}
