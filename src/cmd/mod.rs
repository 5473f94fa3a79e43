//! One module per subcommand; `run` dispatches.

use crate::cli::Command;

mod bench;
mod calibrate;
mod calibrate_odometry;
mod demo;
mod emulate;
mod live;
mod map;
mod measure;
mod record;
mod robot;
mod scenes;
mod simulate;
mod sweep;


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
