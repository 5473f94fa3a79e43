//! `scantwin calibrate-odometry`: wheel radii, wheel separation and the sensor's planar
//! pose from a tuple file ([`scantwin::calibration::calibrate_tuples`]).

use scantwin::calibration::calibrate_tuples;

use crate::cmd::cli::CalibrateOdometryArgs;

pub fn run(args: CalibrateOdometryArgs) -> anyhow::Result<()> {
    let outcome = calibrate_tuples(&args.tuples, &args.report)?;
    print!("{outcome}");
    println!("wrote {}", args.report.display());
    Ok(())
}
