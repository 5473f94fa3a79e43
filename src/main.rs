//! `scantwin`: the command line of the scanner's digital twin.
//!
//! One file per subcommand under `cmd/`, each thin: parse, call the crates, report.
//! Errors end up here and are printed as one line naming the file, key or argument.

use std::process::ExitCode;

use clap::Parser;

mod cli;
mod cmd;
mod output;
mod progress;
mod viewer;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    init_logging(cli.verbose);
    match cmd::run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            if let Some(not_yet) = err.downcast_ref::<cmd::NotImplemented>() {
                eprintln!("scantwin: {not_yet}");
                return ExitCode::from(2);
            }
            // `{:#}` prints the context chain on one line: "reading x.mcap: bad magic".
            eprintln!("scantwin: error: {err:#}");
            ExitCode::FAILURE
        }
    }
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
