//! One module per subcommand; `run` dispatches.

use std::process::ExitCode;

use clap::Parser;

use self::cli::{Cli, Command};

mod bench;
mod calibrate;
mod calibrate_odometry;
mod cli;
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

/// Parses the command line, runs the command, and turns its error into one line and an
/// exit code: 2 for bad input (usage, settings files), 1 for other failures.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return usage_error(&err),
    };
    init_logging(cli.verbose);
    // `record`, `live` and `emulate` finish their recordings on SIGINT / SIGTERM; every
    // other command is stopped by them, with its staging files removed.
    let handles_signals = matches!(
        cli.command,
        Command::Record(_) | Command::Live(_) | Command::Emulate(_)
    );
    if !handles_signals && let Err(err) = scantwin::output::remove_staged_on_signals() {
        eprintln!("scantwin: error: {err:#}");
        return ExitCode::FAILURE;
    }
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            if let Some(usage) = err.downcast_ref::<scantwin::error::UsageError>() {
                eprintln!("scantwin: {usage} (see --help)");
                return ExitCode::from(2);
            }
            if let Some(input) = err.downcast_ref::<scantwin::error::InputError>() {
                eprintln!("scantwin: error: {input}");
                return ExitCode::from(2);
            }
            // A bad robot description is bad input, like a usage error: exit code 2.
            if let Some(robot) = err.downcast_ref::<scantwin_scenes::robot::RobotError>() {
                eprintln!("scantwin: error: {robot}");
                return ExitCode::from(2);
            }
            // `{:#}` prints the context chain on one line: "reading x.mcap: bad magic".
            eprintln!("scantwin: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Help and version print as clap renders them; a usage error is one line (the
/// contract in the README), with clap's exit code 2.
fn usage_error(err: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match err.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = err.print();
            return ExitCode::SUCCESS;
        }
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = err.print();
            return ExitCode::from(2);
        }
        _ => {}
    }
    let text = err.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines.next().unwrap_or("invalid arguments");
    // "the following required arguments were not provided:" lists them below.
    let line = if first.ends_with(':') {
        let items: Vec<&str> = lines.take_while(|l| !l.starts_with("Usage:")).collect();
        format!("{first} {}", items.join(", "))
    } else {
        first.to_owned()
    };
    eprintln!(
        "scantwin: {} (see --help)",
        line.trim_start_matches("error: ")
    );
    ExitCode::from(2)
}

/// `-v` raises the level from `info` to `debug`, `-vv` to `trace`; `RUST_LOG` overrides.
fn init_logging(verbose: u8) {
    let level = match verbose {
        0 => "info",
        1 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .without_time()
        .init();
}
