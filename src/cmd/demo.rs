//! `scantwin demo`: the paper's experiment end to end on the twin ([`scantwin::demo`]),
//! its steps and its summary on the console.

use crate::cmd::cli::DemoArgs;

pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let outcome = scantwin::demo::run_demo(&args.out, |step| println!("{step}"))?;
    print!("{outcome}");
    Ok(())
}
