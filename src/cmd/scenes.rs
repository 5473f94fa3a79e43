//! `scantwin scenes`: the built-in scenes, one line each.

use anyhow::Context;
use scantwin_scenes::{Scene, builtin_names};

pub fn run() -> anyhow::Result<()> {
    for name in builtin_names() {
        let scene = Scene::resolve(name).with_context(|| format!("built-in scene `{name}`"))?;
        let [x0, y0, z0] = scene.room.min_m;
        let [x1, y1, z1] = scene.room.max_m;
        println!(
            "{name:<12} {:>6.2} × {:>5.2} × {:>4.2} m  {}",
            x1 - x0,
            y1 - y0,
            z1 - z0,
            scene.description
        );
    }
    Ok(())
}
