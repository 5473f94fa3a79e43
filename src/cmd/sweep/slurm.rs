//! `sweep --emit slurm DIR --shards N`: the Slurm array job of a sweep's shards.

use std::path::Path;

use anyhow::{Context, anyhow};
use scantwin::pipeline;
use scantwin::progress;
use scantwin::sweep::grid::{Grid, key};
use scantwin::sweep::runner::directory_of;
use scantwin::sweep::scenes::SweepScenes;
use scantwin::sweep::shard::GridIdentity;
use scantwin::sweep::slurm::{
    self, LOG_DIR, MERGE_SCRIPT, SWEEP_SCRIPT, SlurmJob, absolute_file, job_directory,
};
use scantwin_scenes::robot::RobotSpec;

use crate::cmd::cli::SweepArgs;

/// `--emit slurm DIR --shards N`: measures one run, then writes DIR/sweep.sbatch and
/// DIR/merge.sbatch (and DIR/logs/).
pub(super) fn emit_slurm(
    args: &SweepArgs,
    out_arg: &Path,
    scenes: &SweepScenes,
    robot: &RobotSpec,
    grid: &Grid,
    dir: &Path,
    shards: usize,
    cpus: usize,
) -> anyhow::Result<()> {
    let out = absolute_file(out_arg)?;
    let dir = job_directory(dir)?;
    let shown = dir.display().to_string();
    let program = std::env::current_exe().context("cannot find this program's path")?;

    // The sweep's own arguments, as every task runs them (paths made absolute); a
    // sweep over rooms has its rooms in its `--param room=…`.
    let mut sweep_args = Vec::new();
    if let Some(scene_arg) = args.scene.as_deref() {
        sweep_args.push("--scene".to_owned());
        let scene_path = Path::new(scene_arg);
        if scantwin_scenes::builtin(scene_arg).is_none() && scene_path.exists() {
            sweep_args.push(
                scene_path
                    .canonicalize()
                    .with_context(|| format!("{scene_arg}: cannot resolve"))?
                    .display()
                    .to_string(),
            );
        } else {
            sweep_args.push(scene_arg.to_owned());
        }
    }
    for axis in &grid.axes {
        let values: Vec<String> = axis.values.iter().map(|&v| axis.param.format(v)).collect();
        sweep_args.extend([
            "--param".to_owned(),
            format!("{}={}", axis.param, values.join(",")),
        ]);
    }
    if let Some(d) = args.duration {
        sweep_args.extend(["--duration".to_owned(), format!("{d}")]);
    }
    if let Some(robot) = &args.robot.robot {
        let path = robot
            .canonicalize()
            .with_context(|| format!("{}: cannot resolve", robot.display()))?;
        sweep_args.extend(["--robot".to_owned(), path.display().to_string()]);
    }
    if let Some(link) = &args.robot.lidar_link {
        sweep_args.extend(["--lidar-link".to_owned(), link.clone()]);
    }
    let mut merge_args = vec!["--out".to_owned(), out.display().to_string()];
    if let Some(path) = &args.baseline.write_baseline {
        merge_args.extend([
            "--write-baseline".to_owned(),
            absolute_file(path)?.display().to_string(),
        ]);
    }
    if let Some(path) = &args.baseline.baseline {
        merge_args.extend([
            "--baseline".to_owned(),
            absolute_file(path)?.display().to_string(),
        ]);
    }
    for tolerance in &args.baseline.tolerance {
        merge_args.extend(["--tolerance".to_owned(), tolerance.to_string()]);
    }

    // One run, timed, for the tasks' time limit.
    let first = grid
        .points
        .first()
        .ok_or_else(|| anyhow!("the grid has no runs"))?;
    println!(
        "timing run 0 ({}) for the time limit …",
        key(&first.settings, &grid.varied())
    );
    let csv_dir = directory_of(&out)?;
    let work = tempfile::Builder::new()
        .prefix(".scantwin-sweep-")
        .tempdir_in(&csv_dir)
        .with_context(|| format!("{}: cannot create a directory", csv_dir.display()))?;
    progress::hide_step_bars();
    let metrics = pipeline::run(
        scenes.of(&first.settings)?,
        &first.settings,
        robot,
        &work.path().join("run-0"),
    )
    .context("run 0, timed for the time limit")?;
    drop(work);
    std::fs::create_dir_all(dir.join(LOG_DIR))
        .with_context(|| format!("{shown}: cannot create directory"))?;

    let identity = GridIdentity::of(scenes, grid)?;
    let job = SlurmJob {
        dir: dir.clone(),
        program,
        sweep_args,
        merge_args,
        fingerprint: identity.fingerprint.clone(),
        scene: scenes.name.clone(),
        runs: grid.points.len(),
        shards,
        cpus,
        run_s: metrics.wall_s,
    };
    job.write()?;
    let script = dir.join(SWEEP_SCRIPT);
    println!(
        "run 0 took {:.1} s; wrote {} ({} runs of grid {} in {} shards of up to {} on {cpus} CPU{} each, time limit {}) and {}",
        metrics.wall_s,
        script.display(),
        job.runs,
        identity.fingerprint,
        shards,
        job.runs_per_shard(),
        if cpus == 1 { "" } else { "s" },
        slurm::slurm_time(job.time_limit_s()),
        MERGE_SCRIPT,
    );
    println!(
        "submit: sbatch {}   (the merge writes {}; shards go to {}/shard-K.csv, logs to {}/{LOG_DIR}/)",
        script.display(),
        out.display(),
        shown,
        shown
    );
    Ok(())
}
