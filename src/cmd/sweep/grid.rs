//! `sweep --scene S --out CSV` (or `sweep --param room=A..B --out CSV`): the grid's runs
//! (or one shard of them), or the Slurm job of its shards.

use std::path::Path;
use std::time::Instant;

use scantwin::pipeline;
use scantwin::robot_file::resolve_robot;
use scantwin::sweep::grid::{Grid, GridPoint, key};
use scantwin::sweep::runner::{directory_of, run_each};
use scantwin::sweep::scenes::SweepScenes;
use scantwin::sweep::shard::GridIdentity;
use scantwin::sweep::table::{self, Row, ShardColumns};

use super::report::{BaselinePlan, report};
use super::usage;
use crate::cmd::cli::SweepArgs;

pub(super) fn sweep(args: &SweepArgs, out: &Path) -> anyhow::Result<()> {
    // Every check on the arguments comes before any work or file.
    let grid = Grid::new(&args.params, args.seeds, args.duration).map_err(usage)?;
    let jobs = match args.jobs {
        Some(0) => return Err(usage("--jobs 0: expected at least one".to_owned())),
        Some(jobs) => jobs,
        None if args.emit.is_some() => 1,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let scenes = SweepScenes::new(args.scene.as_deref(), &grid)?;
    // Generated rooms name no robot description: the robot is --robot's or the
    // reference robot in every room.
    let robot = resolve_robot(
        args.robot.robot.as_deref(),
        args.robot.lidar_link.as_deref(),
        Some(&scenes.first().scene),
    )?;
    let dimensions = scenes.dimension_names()?;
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
        return super::slurm::emit_slurm(
            args,
            out,
            &scenes,
            &robot,
            &grid,
            Path::new(dir),
            count,
            jobs,
        );
    }

    if !args.recordings.is_empty() {
        return super::recordings::sweep_recordings(
            args,
            &scenes.first().scene,
            out,
            &csv_dir,
            jobs,
        );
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
        scenes.name,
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
            let metrics = pipeline::run(scenes.of(&point.settings)?, &point.settings, &robot, dir)?;
            Ok(Row {
                point: **point,
                metrics,
            })
        },
    )?;
    let wall_s = started.elapsed().as_secs_f64();

    if let Some(shard) = args.shard {
        let identity = GridIdentity::of(&scenes, &grid)?;
        table::write_csv(
            out,
            &scenes.name,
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
    table::write_csv(out, &scenes.name, &rows, None)?;
    println!(
        "{} runs in {wall_s:.1} s; wrote {}",
        rows.len(),
        out.display()
    );
    if let Some(dir) = &args.keep {
        println!("kept every run's files under {}", dir.display());
    }
    report(&plan, &scenes.name, &grid, &rows)
}
