//! One module per subcommand; `run` dispatches.

use std::fmt;

use crate::cli::Command;

mod bench;
mod calibrate;
mod demo;
mod emulate;
pub(crate) mod map;
mod measure;
mod record;
mod scenes;
mod simulate;

/// A subcommand whose issue is not done yet: reported with exit code 2, nothing written.
#[derive(Debug)]
pub struct NotImplemented(pub &'static str);

impl fmt::Display for NotImplemented {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}` is not implemented yet", self.0)
    }
}

impl std::error::Error for NotImplemented {}

/// Runs one subcommand.
pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Scenes => scenes::run(),
        Command::Demo(args) => demo::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Map(args) => map::run(args),
        Command::Measure(args) => measure::run(args),
        Command::Record(args) => record::run(args),
        Command::Emulate(args) => emulate::run(args),
        Command::Live(_) => Err(NotImplemented("live").into()),
        Command::Sweep(_) => Err(NotImplemented("sweep").into()),
        Command::Bench(args) => bench::run(args),
    }
}
