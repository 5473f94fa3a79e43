//! `scantwin measure`: fit planes to a cloud, pair opposite ones and measure the room
//! (paper Table 3 and Fig. 12), against the simulation's truth when given.

use scantwin::measure::{MeasureRequest, measure};

use crate::cmd::cli::MeasureArgs;

pub fn run(args: MeasureArgs) -> anyhow::Result<()> {
    let outcome = measure(&MeasureRequest {
        cloud: args.cloud,
        truth: args.truth,
        report: args.report.clone(),
    })?;
    print!("{outcome}");
    println!("wrote {}", args.report.display());
    Ok(())
}
