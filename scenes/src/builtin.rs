//! The built-in scenes, compiled in from `scenes/builtin/*.toml`.

use crate::{Scene, SceneError};

const BUILTINS: &[(&str, &str)] = &[("example", include_str!("../builtin/example.toml"))];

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
