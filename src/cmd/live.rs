//! `scantwin live`: record and map online ([`scantwin::twin::live`]): the recording
//! written as `record` writes it, and the same messages mapped through `map`'s pipeline
//! into `--out` (streamed) and, with the `viewer` feature, rerun. The closing lines give
//! the recording's summary, then the points, the measured delay behind the beams and the
//! messages too late for the reorder window.

use scantwin::twin::{self, LiveRequest, StopFlag};
use scantwin_core::sensor::Topic;

use super::record::{device_request, print_recorded};
use crate::cmd::cli::LiveArgs;

pub fn run(args: LiveArgs) -> anyhow::Result<()> {
    let request = LiveRequest {
        devices: device_request(args.devices, StopFlag::on_signals()?),
        recording: args.recording,
        out: args.out,
        rrd: args.rrd,
    };
    let outcome = twin::live(&request)?;
    print_recorded(&outcome.recording);
    let mapping = outcome.mapping?;
    let report = &mapping.report;
    let late = report.collator.dropped_late;
    let window_s = mapping.reorder_window_ns as f64 * 1e-9;
    let lag = match (mapping.lag_median_ns, mapping.lag_max_ns) {
        (Some(median), Some(max)) => format!(
            "points appeared {:.2} s after their beams (median; max {:.2} s; reorder window {window_s:.2} s)",
            median as f64 * 1e-9,
            max as f64 * 1e-9
        ),
        _ => format!("reorder window {window_s:.2} s"),
    };
    let mut outputs: Vec<String> = Vec::new();
    outputs.extend(mapping.cloud.iter().map(|p| p.display().to_string()));
    outputs.extend(mapping.rrd.iter().map(|p| p.display().to_string()));
    if mapping.spawned_viewer {
        outputs.push("the viewer".to_owned());
    }
    println!(
        "mapped {} points of {} scans online to {}; {lag}; {} messages too late for the window ({} scans)",
        mapping.points,
        report.assembler.scans,
        outputs.join(" and "),
        late.total(),
        late.get(Topic::Scan),
    );
    Ok(())
}
