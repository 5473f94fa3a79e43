//! A finished sweep's summary and baselines, and `sweep merge`.

use std::path::PathBuf;

use anyhow::bail;
use scantwin::sweep::baseline::{self, Baseline, Tolerances};
use scantwin::sweep::grid::{Grid, GridPoint, key};
use scantwin::sweep::merge;
use scantwin::sweep::runner::directory_of;
use scantwin::sweep::table::{self, Row};

use super::usage;
use crate::cmd::cli::{BaselineArgs, MergeArgs};

/// What the baseline options ask for, checked before any work.
pub(super) struct BaselinePlan {
    write: Option<PathBuf>,
    compare: Option<(PathBuf, Baseline)>,
    tolerances: Tolerances,
}

impl BaselinePlan {
    /// Loads the baseline and checks the directories and the tolerances' metrics.
    pub(super) fn new(args: &BaselineArgs, metric_names: &[String]) -> anyhow::Result<Self> {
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

/// The summary, the notes, the baseline written and the baseline verdict of a finished
/// sweep (`sweep` in one piece and `sweep merge` alike).
pub(super) fn report(
    plan: &BaselinePlan,
    scene: &str,
    grid: &Grid,
    rows: &[Row],
) -> anyhow::Result<()> {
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
pub(super) fn merge(args: MergeArgs) -> anyhow::Result<()> {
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
