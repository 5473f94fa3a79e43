//! `sweep merge`: reads shard CSVs back, checks that they are shards of one sweep and one
//! cut and that every run of the grid is there exactly once, and gives the rows of the
//! whole sweep. Errors name the files and lines, the runs missing or doubled, the shards
//! to run again and how.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};

use crate::pipeline::RunMetrics;
use crate::sweep::grid::{Grid, Param, ROOMS_SCENE, key, run_scene_name};
use crate::sweep::shard::{GridIdentity, IDENTITY_COLUMNS, Shard, parse_shard};
use crate::sweep::slurm::SWEEP_SCRIPT;
use crate::sweep::table::{Row, metrics_from_cells, parse_csv};

/// A shard CSV read back.
#[derive(Debug, Clone)]
pub struct ShardFile {
    /// Where it was read.
    pub path: PathBuf,
    /// Its grid.
    pub identity: GridIdentity,
    /// Which shard it is.
    pub shard: Shard,
    /// Its metric columns.
    pub metric_names: Vec<String>,
    /// Its runs.
    pub rows: Vec<ShardRow>,
}

/// One run of a shard CSV.
#[derive(Debug, Clone)]
pub struct ShardRow {
    /// The line it is on.
    pub line: usize,
    /// Its index in the grid.
    pub run: usize,
    /// Its scene cell (the run's scene: `generated:N` in a sweep over rooms).
    pub scene: String,
    /// Its parameter cells, in [`Param::ALL`]'s order.
    pub params: Vec<String>,
    /// Its metrics.
    pub metrics: RunMetrics,
}

/// Reads one shard CSV; errors name the file, the line and the column.
pub fn read_shard(path: &Path) -> anyhow::Result<ShardFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let at = |line: usize, what: String| anyhow!("{} line {line}: {what}", path.display());
    let mut records = parse_csv(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    if records.is_empty() {
        bail!("{}: empty, not a shard CSV", path.display());
    }
    let (_, header) = records.remove(0);
    let fixed: Vec<&str> = IDENTITY_COLUMNS
        .iter()
        .copied()
        .chain(["run", "scene"])
        .chain(Param::ALL.iter().map(|p| p.name()))
        .collect();
    if header.len() < fixed.len() + 1
        || header[..fixed.len()] != fixed[..]
        || header.last().map(String::as_str) != Some("notes")
    {
        return Err(at(
            1,
            format!(
                "not a shard CSV of `sweep --shard` (its header starts {}, …, ends notes)",
                fixed.join(",")
            ),
        ));
    }
    let metric_names: Vec<String> = header[fixed.len()..header.len() - 1].to_vec();
    let Some((first_line, first)) = records.first() else {
        bail!("{}: no runs, not a shard CSV", path.display());
    };
    let identity_of = |line: usize, cells: &[String]| -> anyhow::Result<(GridIdentity, Shard)> {
        let duration_s = match cells[3].as_str() {
            "" => None,
            d => Some(
                d.parse::<f64>()
                    .map_err(|_| at(line, format!("column `duration_s`: `{d}` is not a number")))?,
            ),
        };
        let shard = parse_shard(&cells[1]).map_err(|e| at(line, format!("column `shard`: {e}")))?;
        Ok((
            GridIdentity {
                fingerprint: cells[0].clone(),
                axes: cells[2].clone(),
                duration_s,
            },
            shard,
        ))
    };
    if first.len() != header.len() {
        return Err(at(
            *first_line,
            "not as many cells as the header".to_owned(),
        ));
    }
    let (identity, shard) = identity_of(*first_line, first)?;
    let mut rows = Vec::new();
    for (line, cells) in &records {
        let line = *line;
        if cells.len() != header.len() {
            return Err(at(
                line,
                format!("{} cells, the header has {}", cells.len(), header.len()),
            ));
        }
        if identity_of(line, cells)? != (identity.clone(), shard) {
            return Err(at(
                line,
                format!(
                    "columns grid, shard, axes, duration_s differ from line {first_line}'s: one shard per file"
                ),
            ));
        }
        let run_cell = &cells[IDENTITY_COLUMNS.len()];
        let run: usize = run_cell.parse().map_err(|_| {
            at(
                line,
                format!("column `run`: `{run_cell}` is not a run index"),
            )
        })?;
        let params_at = IDENTITY_COLUMNS.len() + 2;
        let metrics_at = params_at + Param::ALL.len();
        let metrics = metrics_from_cells(
            &metric_names,
            &cells[metrics_at..cells.len() - 1],
            &cells[cells.len() - 1],
        )
        .map_err(|e| at(line, e))?;
        rows.push(ShardRow {
            line,
            run,
            scene: cells[IDENTITY_COLUMNS.len() + 1].clone(),
            params: cells[params_at..metrics_at].to_vec(),
            metrics,
        });
    }
    Ok(ShardFile {
        path: path.to_owned(),
        identity,
        shard,
        metric_names,
        rows,
    })
}

/// The whole sweep, merged from its shards.
#[derive(Debug, Clone)]
pub struct Merged {
    /// The scene swept ([`ROOMS_SCENE`] for a sweep over generated rooms).
    pub scene: String,
    /// The grid.
    pub grid: Grid,
    /// Its metric names.
    pub metric_names: Vec<String>,
    /// The number of shards.
    pub shards: usize,
    /// Every run, in the grid's order.
    pub rows: Vec<Row>,
}

/// Merges the shard CSVs at `paths`. A path that does not exist is a shard that did not
/// finish: its runs are reported missing with the others.
pub fn merge(paths: &[PathBuf]) -> anyhow::Result<Merged> {
    for (i, path) in paths.iter().enumerate() {
        if paths[..i].contains(path) {
            bail!("{}: given twice", path.display());
        }
    }
    let mut not_found = Vec::new();
    let mut files = Vec::new();
    for path in paths {
        if path.exists() {
            files.push(read_shard(path)?);
        } else {
            not_found.push(path.clone());
        }
    }
    let hint_dir = paths
        .first()
        .map(|p| p.parent().unwrap_or(Path::new("")).to_owned());
    let Some(first) = files.first() else {
        let mut message = format!("no shard CSV found ({})", describe_not_found(&not_found));
        if let Some(script) = hint_dir.as_deref().and_then(|d| sweep_script(d, None)) {
            let _ = write!(
                message,
                ": submit the sweep with `sbatch {}`",
                script.display()
            );
        }
        bail!(message);
    };
    for file in &files[1..] {
        if file.identity.fingerprint != first.identity.fingerprint {
            bail!(
                "{}: a shard of grid {} ({}), but {} is of grid {} ({}): merge the shards of one sweep",
                file.path.display(),
                file.identity.fingerprint,
                file.identity.axes,
                first.path.display(),
                first.identity.fingerprint,
                first.identity.axes
            );
        }
        if file.shard.count != first.shard.count {
            bail!(
                "{}: shard {}, but {} is shard {}: merge the shards of one cut",
                file.path.display(),
                file.shard,
                first.path.display(),
                first.shard
            );
        }
        if file.metric_names != first.metric_names {
            bail!(
                "{}: metric columns differ from {}'s",
                file.path.display(),
                first.path.display()
            );
        }
    }
    let grid = first
        .identity
        .grid()
        .map_err(|e| anyhow!("{} line 2: column `axes`: {e}", first.path.display()))?;
    let count = first.shard.count;
    let varied = grid.varied();
    let runs = grid.points.len();
    // Every run's scene cell is its room's, or the one scene of the sweep.
    let rooms = grid.axes.iter().any(|a| a.param == Param::Room);
    let scene = if rooms {
        ROOMS_SCENE.to_owned()
    } else {
        first.rows[0].scene.clone()
    };
    let mut found: Vec<Vec<(&ShardFile, &ShardRow)>> = vec![Vec::new(); runs];
    for file in &files {
        for row in &file.rows {
            let at = |what: String| anyhow!("{} line {}: {what}", file.path.display(), row.line);
            let Some(point) = grid.points.get(row.run) else {
                return Err(at(format!("run {}: the grid has {runs} runs", row.run)));
            };
            if !file.shard.holds(row.run) {
                return Err(at(format!(
                    "run {} is in shard {}, not in this file's {}",
                    row.run,
                    Shard::of_run(row.run, count),
                    file.shard
                )));
            }
            let run_scene = run_scene_name(&scene, &point.settings);
            if row.scene != run_scene {
                return Err(at(format!(
                    "column `scene`: `{}`, but run {} of the grid drives `{run_scene}`",
                    row.scene, row.run
                )));
            }
            let expected: Vec<String> =
                Param::ALL.iter().map(|p| p.cell(&point.settings)).collect();
            if row.params != expected {
                return Err(at(format!(
                    "run {}: parameters {} are not the grid's ({})",
                    row.run,
                    row.params.join(","),
                    expected.join(",")
                )));
            }
            found[row.run].push((file, row));
        }
    }

    let label = |run: usize| {
        format!(
            "run {run} ({}; shard {})",
            key(&grid.points[run].settings, &varied),
            Shard::of_run(run, count)
        )
    };
    let doubled: Vec<String> = (0..runs)
        .filter(|&run| found[run].len() > 1)
        .map(|run| {
            let places: Vec<String> = found[run]
                .iter()
                .map(|(file, row)| format!("{} line {}", file.path.display(), row.line))
                .collect();
            format!("{} in {}", label(run), places.join(" and "))
        })
        .collect();
    if !doubled.is_empty() {
        bail!(
            "{} run{} more than once: {}: give each shard once",
            doubled.len(),
            if doubled.len() == 1 { "" } else { "s" },
            shorten(&doubled, 5)
        );
    }
    let missing: Vec<usize> = (0..runs).filter(|&run| found[run].is_empty()).collect();
    if !missing.is_empty() {
        let mut shards: Vec<Shard> = missing.iter().map(|&r| Shard::of_run(r, count)).collect();
        shards.dedup();
        shards.sort_unstable();
        shards.dedup();
        let per_shard: Vec<String> = shards
            .iter()
            .map(|shard| {
                let its: Vec<usize> = missing
                    .iter()
                    .copied()
                    .filter(|&r| shard.holds(r))
                    .collect();
                let all = (0..runs).filter(|&r| shard.holds(r)).count();
                if its.len() == all && all == 1 {
                    format!("shard {shard} (its one run)")
                } else if its.len() == all {
                    format!("shard {shard} (all its {all} runs)")
                } else {
                    let names: Vec<String> = its.iter().map(|&r| label(r)).collect();
                    format!("shard {shard} ({})", shorten(&names, 3))
                }
            })
            .collect();
        let mut message = format!(
            "{} of {runs} runs missing, of {}",
            missing.len(),
            per_shard.join(", ")
        );
        if !not_found.is_empty() {
            let _ = write!(message, "; {}", describe_not_found(&not_found));
        }
        let indices: Vec<String> = shards.iter().map(|s| s.index.to_string()).collect();
        match hint_dir
            .as_deref()
            .and_then(|d| sweep_script(d, Some(&first.identity.fingerprint)))
        {
            Some(script) => {
                let _ = write!(
                    message,
                    ": resubmit {} with `sbatch --array={} {}`",
                    if shards.len() == 1 { "it" } else { "them" },
                    indices.join(","),
                    script.display()
                );
            }
            None => {
                let params: Vec<String> = grid
                    .axes
                    .iter()
                    .map(|a| {
                        let values: Vec<String> =
                            a.values.iter().map(|&v| a.param.format(v)).collect();
                        format!("--param {}={}", a.param, values.join(","))
                    })
                    .collect();
                let duration = first
                    .identity
                    .duration_s
                    .map_or_else(String::new, |d| format!(" --duration {d}"));
                let scene_arg = if rooms {
                    String::new()
                } else {
                    format!("--scene {scene} ")
                };
                let _ = write!(
                    message,
                    ": run {} again: `scantwin sweep {scene_arg}{}{duration} --shard K/{count} --out SHARD.csv` for K = {}",
                    if shards.len() == 1 { "it" } else { "them" },
                    params.join(" "),
                    indices.join(", ")
                );
            }
        }
        bail!(message);
    }

    let rows = found
        .iter()
        .enumerate()
        .map(|(run, places)| Row {
            point: grid.points[run],
            metrics: places[0].1.metrics.clone(),
        })
        .collect();
    Ok(Merged {
        scene,
        grid,
        metric_names: first.metric_names.clone(),
        shards: count,
        rows,
    })
}

/// `not found: a.csv (a.csv.partial is an unfinished write), b.csv`.
fn describe_not_found(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths
        .iter()
        .map(|p| {
            let mut partial = p.as_os_str().to_owned();
            partial.push(".partial");
            if Path::new(&partial).exists() {
                format!(
                    "{} ({} is an unfinished write)",
                    p.display(),
                    Path::new(&partial).display()
                )
            } else {
                p.display().to_string()
            }
        })
        .collect();
    format!("not found: {}", shorten(&names, 5))
}

/// The first `keep` items joined by `, `, then how many more.
fn shorten(items: &[String], keep: usize) -> String {
    if items.len() <= keep {
        items.join(", ")
    } else {
        format!(
            "{}, and {} more",
            items[..keep].join(", "),
            items.len() - keep
        )
    }
}

/// `DIR/sweep.sbatch` of `--emit slurm DIR`, as an absolute path, when it exists (and
/// is of the grid `fingerprint` when given).
fn sweep_script(dir: &Path, fingerprint: Option<&str>) -> Option<PathBuf> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let script = dir.canonicalize().ok()?.join(SWEEP_SCRIPT);
    let text = std::fs::read_to_string(&script).ok()?;
    match fingerprint {
        Some(fingerprint) if !text.contains(fingerprint) => None,
        _ => Some(script),
    }
}
