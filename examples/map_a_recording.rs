//! Maps a recording with the EKF and the trajectory refinement through the library, and
//! prints the trajectory's RMS error against truth (a simulated recording carries it).
//!
//! cargo run --release --example map_a_recording -- REC.mcap OUT.ply

use scantwin::mapping::{MapSettings, map_recording};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args_os().skip(1);
    let (Some(recording), Some(out)) = (args.next(), args.next()) else {
        anyhow::bail!("usage: map_a_recording REC.mcap OUT.ply");
    };
    // The defaults: the recording's nominal mount, the EKF, the refinement.
    let outcome = map_recording(recording.as_ref(), &MapSettings::default(), out.as_ref())?;
    let summary = &outcome.summary;
    println!("{} points in {}", summary.points, out.to_string_lossy());
    match summary.report.trajectory_error.as_ref() {
        Some(error) => println!(
            "trajectory RMS against truth: {:.4} m",
            error.rms_position_m
        ),
        None => println!("no truth in the recording: nothing to score against"),
    }
    Ok(())
}
