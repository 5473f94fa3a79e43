//! One module per subcommand; `run` dispatches.

use std::fmt;

use crate::cli::Command;

mod bench;
pub(crate) mod calibrate;
mod calibrate_odometry;
mod demo;
mod devices;
mod emulate;
mod live;
pub(crate) mod map;
pub(crate) mod measure;
mod record;
mod robot;
mod scenes;
pub(crate) mod simulate;
mod sweep;

/// Arguments that parse but do not fit together (`--seeds` with `--param seed=…`, a
/// parameter given twice): one line, exit code 2 like clap's own usage errors, nothing
/// written.
#[derive(Debug)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// An input file whose content cannot be used (a bad line, data that determine
/// nothing): one line naming the file (and line), exit code 2, nothing written.
#[derive(Debug)]
pub struct InputError(pub String);

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// Runs one subcommand.
pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Scenes(args) => scenes::run(args),
        Command::Robot(command) => robot::run(command),
        Command::Demo(args) => demo::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::CalibrateOdometry(args) => calibrate_odometry::run(args),
        Command::Map(args) => map::run(args),
        Command::Measure(args) => measure::run(args),
        Command::Record(args) => record::run(args),
        Command::Emulate(args) => emulate::run(args),
        Command::Live(args) => live::run(args),
        Command::Sweep(command) => sweep::run(*command),
        Command::Bench(args) => bench::run(args),
    }
}
