//! `scantwin calibrate`: the lidar's mount angles (and the odometry's intrinsics) from a
//! circle-drive recording.

use scantwin::calibration::{CalibrateRequest, calibrate};

use crate::cmd::cli::CalibrateArgs;

pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    let outcome = calibrate(&CalibrateRequest {
        input: args.recording,
        bag: args.bag.options()?,
        out: args.out,
        report: args.report,
        rrd: args.rrd,
    })?;
    print!("{outcome}");
    Ok(())
}
