//! `scantwin scenes`: the built-in scenes, one line each; `scenes generate`: a generated
//! room (or its calibration drive) written as a scene file.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context;
use scantwin_scenes::{
    GENERATED_CIRCLE_PREFIX, GENERATED_PREFIX, Scene, builtin_names, generate_calibration_toml,
    generate_toml, generated, generated_calibration,
};

use crate::cmd::cli::{ScenesAction, ScenesArgs};
use scantwin::output::Staged;

pub fn run(args: ScenesArgs) -> anyhow::Result<()> {
    match args.action {
        None => list(),
        Some(ScenesAction::Generate {
            seed,
            calibration,
            out,
        }) => write_generated(seed, calibration, &out),
    }
}

fn list() -> anyhow::Result<()> {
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
    println!("{GENERATED_PREFIX}N  a generated room of seed N (`scantwin scenes generate`)");
    println!(
        "{GENERATED_CIRCLE_PREFIX}N  its calibration drive (`scantwin scenes generate --calibration`)"
    );
    Ok(())
}

/// Writes the room of `seed` (its calibration drive with `calibration`), staged, after
/// checking it loads as a scene.
fn write_generated(seed: u64, calibration: bool, out: &Path) -> anyhow::Result<()> {
    let (scene, text) = if calibration {
        (
            generated_calibration(seed)?,
            generate_calibration_toml(seed)?,
        )
    } else {
        (generated(seed)?, generate_toml(seed))
    };
    let staged = Staged::new(out.to_path_buf());
    let mut file = std::fs::File::create(staged.staging())
        .with_context(|| format!("{}: cannot create", staged.staging().display()))?;
    file.write_all(text.as_bytes())
        .and_then(|()| file.sync_all())
        .with_context(|| format!("{}: cannot write", staged.staging().display()))?;
    let path = staged.commit()?;
    println!("{}: {}", path.display(), scene.description);
    Ok(())
}
