//! `scantwin sweep`: a grid of pipeline runs in parallel into one CSV row per run, a
//! summary table, and baselines for a team's CI (see `cli::SweepArgs` for the
//! contract); one shard of the grid (`--shard K/N`), the Slurm array job of its shards
//! (`--emit slurm DIR`), and `sweep merge` of the shards into the whole sweep's results.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, anyhow, bail};
use rayon::prelude::*;
use scantwin_scenes::Scene;
use scantwin_scenes::robot::RobotSpec;

use crate::bag::BagArgs;
use crate::cli::{BaselineArgs, MergeArgs, SweepArgs, SweepCommand, SweepSubcommand};
use crate::cmd::UsageError;
use crate::cmd::map::CalibrationFile;
use scantwin::output::Staged;
use crate::pipeline;
use scantwin::progress;
use scantwin::robot_file::resolve_robot;
use crate::sweep::baseline::{self, Baseline, Tolerances};
use crate::sweep::grid::{Grid, GridPoint, key};
use crate::sweep::merge;
use crate::sweep::shard::GridIdentity;
use crate::sweep::slurm::{self, LOG_DIR, MERGE_SCRIPT, SWEEP_SCRIPT, SlurmJob};
use crate::sweep::table::{self, Row, ShardColumns};

fn usage(message: String) -> anyhow::Error {
    anyhow::Error::from(UsageError(message))
}

pub fn run(command: SweepCommand) -> anyhow::Result<()> {
    match (command.merge, command.run) {
        (Some(SweepSubcommand::Merge(args)), _) => merge(args),
        (None, args) => match (args.scene.clone(), args.out.clone()) {
            (Some(scene), Some(out)) => sweep(&args, &scene, &out),
            _ => Err(usage(
                "sweep: give --scene and --out, or `sweep merge`".to_owned(),
            )),
        },
    }
}

/// What the baseline options ask for, checked before any work.
struct BaselinePlan {
    write: Option<PathBuf>,
    compare: Option<(PathBuf, Baseline)>,
    tolerances: Tolerances,
}

impl BaselinePlan {
    /// Loads the baseline and checks the directories and the tolerances' metrics.
    fn new(args: &BaselineArgs, metric_names: &[String]) -> anyhow::Result<Self> {
        let tolerances = Tolerances::new(&args.tolerance, metric_names).map_err(usage)?;
        let compare = args
            .baseline
            .as_deref()
            .map(|path| Baseline::load(path).map(|b| (path.to_owned(), b)))
            .transpose()?;
        if let Some(path) = &args.write_baseline {
            directory_of(path)?;
        }
        Ok(Self {
            write: args.write_baseline.clone(),
            compare,
            tolerances,
        })
    }
}

fn sweep(args: &SweepArgs, scene_arg: &str, out: &Path) -> anyhow::Result<()> {
    // Every check on the arguments comes before any work or file.
    let grid = Grid::new(&args.params, args.seeds, args.duration).map_err(usage)?;
    let jobs = match args.jobs {
        Some(0) => return Err(usage("--jobs 0: expected at least one".to_owned())),
        Some(jobs) => jobs,
        None if args.emit.is_some() => 1,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let scene = Scene::resolve(scene_arg)?;
    let robot = resolve_robot(
        args.robot.robot.as_deref(),
        args.robot.lidar_link.as_deref(),
        Some(&scene),
    )?;
    let dimensions: Vec<String> = scene
        .truth_dimensions()
        .into_iter()
        .map(|d| d.name)
        .collect();
    let plan = BaselinePlan::new(&args.baseline, &table::metric_names(&dimensions))?;
    let csv_dir = directory_of(out)?;
    let runs = grid.points.len();
    let check_count = |flag: &str, count: usize| {
        if count == 0 || count > runs {
            Err(usage(format!(
                "{flag}: expected 1 to {runs} shards (the grid has {runs} runs)"
            )))
        } else {
            Ok(())
        }
    };
    if let Some(shard) = args.shard {
        check_count(&format!("--shard {shard}"), shard.count)?;
    }
    if let Some(emit) = &args.emit {
        let count = args.shards.unwrap_or(0);
        check_count(&format!("--shards {count}"), count)?;
        let (kind, dir) = (&emit[0], &emit[1]);
        if kind != "slurm" {
            return Err(usage(format!(
                "--emit {kind}: unknown kind (known: slurm, as `--emit slurm DIR`)"
            )));
        }
        return emit_slurm(
            args,
            scene_arg,
            out,
            &scene,
            &robot,
            &grid,
            Path::new(dir),
            count,
            jobs,
        );
    }

    if !args.recordings.is_empty() {
        return sweep_recordings(args, &scene, out, &csv_dir, jobs);
    }
    let varied = grid.varied();
    let label = |point: &GridPoint| -> String {
        format!("run {} ({})", point.index, key(&point.settings, &varied))
    };
    let points: Vec<&GridPoint> = grid
        .points
        .iter()
        .filter(|p| args.shard.is_none_or(|s| s.holds(p.index)))
        .collect();
    let common = grid.common();
    println!(
        "sweeping `{}`: {}{} runs on {jobs} threads{}",
        scene.name,
        args.shard
            .map_or_else(String::new, |s| format!("shard {s}, {} of ", points.len())),
        runs,
        if common.is_empty() {
            String::new()
        } else {
            format!(", all with {common}")
        }
    );
    #[allow(clippy::disallowed_methods)] // the sweep reports its own wall time
    let started = Instant::now();
    let points: Vec<(usize, &GridPoint)> = points.into_iter().map(|p| (p.index, p)).collect();
    let rows = run_each(
        &points,
        args.keep.as_deref(),
        &csv_dir,
        jobs,
        |point| label(point),
        |point, dir| {
            let metrics = pipeline::run(&scene, &point.settings, &robot, dir)?;
            Ok(Row {
                point: **point,
                metrics,
            })
        },
    )?;
    let wall_s = started.elapsed().as_secs_f64();

    if let Some(shard) = args.shard {
        let identity = GridIdentity::of(&scene, &grid)?;
        table::write_csv(
            out,
            &scene.name,
            &rows,
            Some(ShardColumns {
                identity: &identity,
                shard,
            }),
        )?;
        println!(
            "shard {shard} of grid {}: {} runs in {wall_s:.1} s; wrote {}",
            identity.fingerprint,
            rows.len(),
            out.display()
        );
        if let Some(dir) = &args.keep {
            println!("kept every run's files under {}", dir.display());
        }
        return Ok(());
    }
    table::write_csv(out, &scene.name, &rows, None)?;
    println!(
        "{} runs in {wall_s:.1} s; wrote {}",
        rows.len(),
        out.display()
    );
    if let Some(dir) = &args.keep {
        println!("kept every run's files under {}", dir.display());
    }
    report(&plan, &scene.name, &grid, &rows)
}

/// Runs `work` on every item on `jobs` threads, each in its own directory `run-<i>`
/// (`i` the run's number, given with the item): under `keep`, else in a temporary directory in
/// `csv_dir` removed run by run and as a whole when the sweep ends or fails. SIGINT or
/// SIGTERM (Ctrl-C, scancel, a batch time limit) stops the sweep between runs, so that
/// the runs' directories are removed and no CSV appears; a second one ends the program
/// at once.
fn run_each<T: Sync, R: Send>(
    items: &[(usize, T)],
    keep: Option<&Path>,
    csv_dir: &Path,
    jobs: usize,
    label: impl Fn(&T) -> String + Sync,
    work: impl Fn(&T, &Path) -> anyhow::Result<R> + Sync,
) -> anyhow::Result<Vec<R>> {
    let temporary;
    let root: PathBuf = match keep {
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create directory", dir.display()))?;
            dir.to_owned()
        }
        None => {
            temporary = scantwin::output::TempDir::create_in(csv_dir, ".scantwin-sweep-")?;
            temporary.path().to_owned()
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start the sweep's threads")?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 1, Arc::clone(&stop))?;
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    progress::hide_step_bars();
    let bar = progress::overall_bar(items.len() as u64, "sweep");
    let results: anyhow::Result<Vec<R>> = pool.install(|| {
        items
            .par_iter()
            .map(|(i, item)| {
                if stop.load(Ordering::Relaxed) {
                    bail!("stopped by a signal before {}", label(item));
                }
                #[allow(clippy::disallowed_methods)] // the run's time for the log
                let started = Instant::now();
                let dir = root.join(format!("run-{i}"));
                let result = work(item, &dir).with_context(|| label(item))?;
                if keep.is_none() {
                    let _ = std::fs::remove_dir_all(&dir);
                }
                tracing::debug!(
                    "{} done in {:.1} s",
                    label(item),
                    started.elapsed().as_secs_f64()
                );
                bar.inc(1);
                Ok(result)
            })
            .collect()
    });
    bar.finish_and_clear();
    results
}

/// `sweep --recordings`: every recording or bag is one run of `scene`'s room, scored by
/// [`pipeline::score_recording`]; one CSV row each, and a line per run on the console.
fn sweep_recordings(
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
    let bag = BagArgs {
        topics: args.bag.clone(),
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

/// The summary, the notes, the baseline written and the baseline verdict of a finished
/// sweep (`sweep` in one piece and `sweep merge` alike).
fn report(plan: &BaselinePlan, scene: &str, grid: &Grid, rows: &[Row]) -> anyhow::Result<()> {
    let varied = grid.varied();
    let label = |point: &GridPoint| -> String {
        format!("run {} ({})", point.index, key(&point.settings, &varied))
    };
    println!();
    print!("{}", table::summary(grid, rows));
    for row in rows.iter().filter(|r| !r.metrics.notes.is_empty()) {
        println!(
            "note: {}: {}",
            label(&row.point),
            row.metrics.notes.join("; ")
        );
    }

    if let Some(path) = &plan.write {
        Baseline::of(scene, grid, rows).write(path)?;
        println!("wrote the baseline {}", path.display());
    }
    if let Some((path, baseline)) = &plan.compare {
        let comparison = baseline::compare(
            baseline,
            path,
            scene,
            grid,
            rows,
            &plan.tolerances,
            &|row: &Row| label(&row.point),
        )?;
        println!();
        println!("{}", comparison.report(path));
        if !comparison.worse.is_empty() {
            let mut metrics: Vec<&str> =
                comparison.worse.iter().map(|w| w.metric.as_str()).collect();
            metrics.sort_unstable();
            metrics.dedup();
            bail!(
                "regression against {}: {} got worse beyond tolerance",
                path.display(),
                metrics.join(", ")
            );
        }
    }
    Ok(())
}

/// `sweep merge SHARD.csv… --out RESULTS.csv`.
fn merge(args: MergeArgs) -> anyhow::Result<()> {
    directory_of(&args.out)?;
    let merged = merge::merge(&args.shards)?;
    let plan = BaselinePlan::new(&args.baseline, &merged.metric_names)?;
    table::write_csv(&args.out, &merged.scene, &merged.rows, None)?;
    println!(
        "merged {} runs of `{}` from {} shards; wrote {}",
        merged.rows.len(),
        merged.scene,
        merged.shards,
        args.out.display()
    );
    report(&plan, &merged.scene, &merged.grid, &merged.rows)
}

/// `--emit slurm DIR --shards N`: measures one run, then writes DIR/sweep.sbatch and
/// DIR/merge.sbatch (and DIR/logs/).
fn emit_slurm(
    args: &SweepArgs,
    scene_arg: &str,
    out_arg: &Path,
    scene: &Scene,
    robot: &RobotSpec,
    grid: &Grid,
    dir: &Path,
    shards: usize,
    cpus: usize,
) -> anyhow::Result<()> {
    let absolute = |path: &Path| -> anyhow::Result<PathBuf> {
        let dir = directory_of(path)?
            .canonicalize()
            .with_context(|| format!("{}: cannot resolve its directory", path.display()))?;
        let name = path
            .file_name()
            .ok_or_else(|| anyhow!("{}: not a file name", path.display()))?;
        Ok(dir.join(name))
    };
    let out = absolute(out_arg)?;
    let dir =
        std::path::absolute(dir).with_context(|| format!("{}: cannot resolve", dir.display()))?;
    let shown = dir.display().to_string();
    if shown.contains(|c: char| c.is_whitespace() || "%'\"\\".contains(c)) {
        bail!(
            "{shown}: sbatch's #SBATCH lines cannot carry this path: use a directory without spaces, quotes or %"
        );
    }
    if dir.is_dir() {
        let stale: Vec<String> = std::fs::read_dir(&dir)
            .with_context(|| format!("{shown}: cannot list"))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| name.starts_with("shard-") && name.ends_with(".csv"))
            .collect();
        if !stale.is_empty() {
            bail!(
                "{shown}: holds shard CSVs of an earlier sweep ({}): emit into another directory or remove them",
                stale.join(", ")
            );
        }
    }
    let program = std::env::current_exe().context("cannot find this program's path")?;

    // The sweep's own arguments, as every task runs them (paths made absolute).
    let mut sweep_args = vec!["--scene".to_owned()];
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
            absolute(path)?.display().to_string(),
        ]);
    }
    if let Some(path) = &args.baseline.baseline {
        merge_args.extend([
            "--baseline".to_owned(),
            absolute(path)?.display().to_string(),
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
    let metrics = pipeline::run(scene, &first.settings, robot, &work.path().join("run-0"))
        .context("run 0, timed for the time limit")?;
    drop(work);
    std::fs::create_dir_all(dir.join(LOG_DIR))
        .with_context(|| format!("{shown}: cannot create directory"))?;

    let identity = GridIdentity::of(scene, grid)?;
    let job = SlurmJob {
        dir: dir.clone(),
        program,
        sweep_args,
        merge_args,
        fingerprint: identity.fingerprint.clone(),
        scene: scene.name.clone(),
        runs: grid.points.len(),
        shards,
        cpus,
        run_s: metrics.wall_s,
    };
    for (name, text) in [
        (MERGE_SCRIPT, job.merge_script()),
        (SWEEP_SCRIPT, job.sweep_script()),
    ] {
        let path = dir.join(name);
        let staged = Staged::new(path.clone());
        std::fs::write(staged.staging(), text)
            .with_context(|| format!("{}: cannot write", path.display()))?;
        staged.commit()?;
    }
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

/// The directory an output goes into, which must exist (checked before any work).
fn directory_of(path: &Path) -> anyhow::Result<PathBuf> {
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_owned(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(anyhow!(
            "{}: directory {} does not exist",
            path.display(),
            dir.display()
        ));
    }
    Ok(dir)
}
