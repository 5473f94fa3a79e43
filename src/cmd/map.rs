//! `scantwin map`: a recording through the collator, the estimator and the per-beam
//! assembly into a cloud, with a report (and errors against truth when present).

use scantwin::calibration::CalibrationFile;
use scantwin::mapping::{MapRequest, map};
use scantwin::output::write_file;

use crate::cmd::cli::MapArgs;

pub fn run(args: MapArgs) -> anyhow::Result<()> {
    let calibration = args
        .calibration
        .as_deref()
        .map(CalibrationFile::load)
        .transpose()?;
    let outcome = map(&MapRequest {
        input: args.recording,
        out: args.out,
        calibration,
        fusion: args.fusion.map(Into::into),
        voxel_m: args.voxel,
        refine: !args.no_refine,
        bag: args.bag.options()?,
        truth_from: args.truth_from,
        rrd: args.rrd,
    })?;
    let summary = &outcome.summary;
    for warning in &summary.warnings {
        tracing::warn!("{warning}");
    }
    print!("{summary}");
    if let Some(path) = &args.report {
        write_file(path, serde_json::to_string_pretty(summary)? + "\n")?;
    }
    Ok(())
}
