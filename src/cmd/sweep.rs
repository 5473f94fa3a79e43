//! `scantwin sweep`: a grid of pipeline runs in parallel into one CSV row per run, a
//! summary table, and baselines for a team's CI (see `cli::SweepArgs` for the
//! contract).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, anyhow, bail};
use rayon::prelude::*;
use scantwin_scenes::Scene;

use crate::cli::SweepArgs;
use crate::cmd::UsageError;
use crate::pipeline;
use crate::progress;
use crate::sweep::baseline::{self, Baseline, Tolerances};
use crate::sweep::grid::{Grid, GridPoint, key};
use crate::sweep::table::{self, Row};

pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    // Every check on the arguments comes before any work or file.
    let usage = |message: String| anyhow::Error::from(UsageError(message));
    let grid = Grid::new(&args.params, args.seeds, args.duration).map_err(usage)?;
    let jobs = match args.jobs {
        Some(0) => return Err(usage("--jobs 0: expected at least one".to_owned())),
        Some(jobs) => jobs,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let scene = Scene::resolve(&args.scene)?;
    let dimensions: Vec<String> = scene
        .truth_dimensions()
        .into_iter()
        .map(|d| d.name)
        .collect();
    let tolerances =
        Tolerances::new(&args.tolerance, &table::metric_names(&dimensions)).map_err(usage)?;
    let csv_dir = directory_of(&args.out)?;
    let baseline = args
        .baseline
        .as_deref()
        .map(|path| Baseline::load(path).map(|b| (path, b)))
        .transpose()?;
    if let Some(path) = &args.write_baseline {
        directory_of(path)?;
    }

    // Every run works in its own directory: under --keep, else in a temporary one next
    // to the CSV (removed run by run, and as a whole when the sweep ends or fails).
    let temporary;
    let work: PathBuf = match &args.keep {
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create directory", dir.display()))?;
            dir.clone()
        }
        None => {
            temporary = crate::output::TempDir::new(
                tempfile::Builder::new()
                    .prefix(".scantwin-sweep-")
                    .tempdir_in(&csv_dir)
                    .with_context(|| format!("{}: cannot create a directory", csv_dir.display()))?,
            );
            temporary.path().to_owned()
        }
    };

    let varied = grid.varied();
    let label = |point: &GridPoint| -> String {
        format!("run {} ({})", point.index, key(&point.settings, &varied))
    };

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start the sweep's threads")?;
    let common = grid.common();
    println!(
        "sweeping `{}`: {} runs on {jobs} threads{}",
        scene.name,
        grid.points.len(),
        if common.is_empty() {
            String::new()
        } else {
            format!(", all with {common}")
        }
    );
    #[allow(clippy::disallowed_methods)] // the sweep reports its own wall time
    let started = Instant::now();
    progress::hide_step_bars();
    let bar = progress::overall_bar(grid.points.len() as u64, "sweep");
    let rows: anyhow::Result<Vec<Row>> = pool.install(|| {
        grid.points
            .par_iter()
            .map(|point| {
                let dir = work.join(format!("run-{}", point.index));
                let metrics =
                    pipeline::run(&scene, &point.settings, &dir).with_context(|| label(point))?;
                if args.keep.is_none() {
                    let _ = std::fs::remove_dir_all(&dir);
                }
                tracing::debug!("{} done in {:.1} s", label(point), metrics.wall_s);
                bar.inc(1);
                Ok(Row {
                    point: *point,
                    metrics,
                })
            })
            .collect()
    });
    bar.finish_and_clear();
    let rows = rows?;
    let wall_s = started.elapsed().as_secs_f64();

    table::write_csv(&args.out, &scene.name, &rows)?;
    println!(
        "{} runs in {wall_s:.1} s; wrote {}",
        rows.len(),
        args.out.display()
    );
    if let Some(dir) = &args.keep {
        println!("kept every run's files under {}", dir.display());
    }
    println!();
    print!("{}", table::summary(&grid, &rows));
    for row in rows.iter().filter(|r| !r.metrics.notes.is_empty()) {
        println!(
            "note: {}: {}",
            label(&row.point),
            row.metrics.notes.join("; ")
        );
    }

    if let Some(path) = &args.write_baseline {
        Baseline::of(&scene.name, &grid, &rows).write(path)?;
        println!("wrote the baseline {}", path.display());
    }
    if let Some((path, baseline)) = &baseline {
        let comparison = baseline::compare(
            baseline,
            path,
            &scene.name,
            &grid,
            &rows,
            &tolerances,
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
