//! `sweep --recordings FILE…`: recorded drives of a scene's room, scored against its
//! truth.

use std::path::{Path, PathBuf};
use std::time::Instant;

use scantwin::bag::BagOptions;
use scantwin::calibration::CalibrationFile;
use scantwin::pipeline;
use scantwin::sweep::runner::run_each;
use scantwin::sweep::table;
use scantwin_scenes::Scene;

use super::usage;
use crate::cmd::cli::SweepArgs;

/// `sweep --recordings`: every recording or bag is one run of `scene`'s room, scored by
/// [`pipeline::score_recording`]; one CSV row each, and a line per run on the console.
pub(super) fn sweep_recordings(
    args: &SweepArgs,
    scene: &Scene,
    out: &Path,
    csv_dir: &Path,
    jobs: usize,
) -> anyhow::Result<()> {
    let calibration = args
        .calibration
        .as_deref()
        .map(CalibrationFile::load)
        .transpose()?;
    let bag = BagOptions {
        topics: args.bag.topics()?,
        robot: args.robot.robot.clone(),
        lidar_link: args.robot.lidar_link.clone(),
    };
    let inputs: Vec<(usize, &Path)> = args
        .recordings
        .iter()
        .map(PathBuf::as_path)
        .enumerate()
        .collect();
    for (_, input) in &inputs {
        if !input.exists() {
            return Err(usage(format!(
                "--recordings {}: no such file or directory",
                input.display()
            )));
        }
    }
    println!(
        "sweeping {} recordings of `{}` on {jobs} threads",
        inputs.len(),
        scene.name
    );
    #[allow(clippy::disallowed_methods)] // the sweep reports its own wall time
    let started = Instant::now();
    let runs = run_each(
        &inputs,
        args.keep.as_deref(),
        csv_dir,
        jobs,
        |input| input.display().to_string(),
        |input, dir| pipeline::score_recording(input, &bag, calibration.as_ref(), scene, dir),
    )?;
    let runs: Vec<(String, pipeline::RunMetrics)> = inputs
        .iter()
        .map(|(_, input)| input.display().to_string())
        .zip(runs)
        .collect();
    table::write_recordings_csv(out, &scene.name, &runs)?;
    for (i, (input, metrics)) in runs.iter().enumerate() {
        let scores: Vec<String> = table::metrics(metrics)
            .into_iter()
            .filter(|(name, _)| name != "wall_s")
            .filter_map(|(name, value)| value.map(|v| format!("{name} {v:.4}")))
            .collect();
        println!("run {i} ({input}): {}", scores.join(", "));
        for note in &metrics.notes {
            println!("  note: {note}");
        }
    }
    println!(
        "{} runs in {:.1} s; wrote {}",
        runs.len(),
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
