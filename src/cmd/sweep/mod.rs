//! `scantwin sweep`: a grid of simulated runs (or recorded drives) of one scene or of
//! generated rooms, scored against their truth into a CSV, with baselines, shards and Slurm array jobs; `sweep
//! merge` joins the shards. One run is [`scantwin::pipeline`]; the table, the grid and
//! the baselines are [`scantwin::sweep`].

mod grid;
mod recordings;
mod report;
mod slurm;

use scantwin::error::UsageError;

use crate::cmd::cli::{SweepCommand, SweepSubcommand};

fn usage(message: String) -> anyhow::Error {
    anyhow::Error::from(UsageError(message))
}

pub fn run(command: SweepCommand) -> anyhow::Result<()> {
    match (command.merge, command.run) {
        (Some(SweepSubcommand::Merge(args)), _) => report::merge(args),
        (None, args) => match args.out.clone() {
            Some(out) => grid::sweep(&args, &out),
            None => Err(usage(
                "sweep: give --out (and --scene or --param room=…), or `sweep merge`".to_owned(),
            )),
        },
    }
}
