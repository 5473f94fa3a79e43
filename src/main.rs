//! `scantwin`: the command line of the scanner's digital twin.
//!
//! One file per subcommand under `cmd/`, each thin: parse, call the library
//! ([`scantwin`]), print. Errors end up in `cmd::main` and are printed as one line
//! naming the file, key or argument.

mod cmd;

fn main() -> std::process::ExitCode {
    cmd::main()
}
