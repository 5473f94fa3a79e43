//! `scantwin record`: the real (or emulated) devices into a recording.
//!
//! The devices run as [`super::devices`] sets them up (one driver thread each, stamps on
//! one clock, reconnect after an unplug, `--drive`); this thread writes every message to
//! the recording as it comes and closes a chunk at least every second of wall time, so a
//! killed `record` leaves a file readable up to its last second. SIGINT or SIGTERM stops
//! cleanly: the motors are stopped, the lidar is stopped, the recording is finished.

use tracing::info;

use super::devices::{Devices, Poll, Recorder};
use crate::cli::RecordArgs;

pub fn run(args: RecordArgs) -> anyhow::Result<()> {
    let devices = Devices::check(&args.devices)?;
    let mut recorder = Recorder::create(&args.out, devices.robot())?;
    info!(
        "recording to {} ({})",
        args.out.display(),
        devices.stop_hint()
    );
    let mut session = devices.start()?;
    loop {
        match session.poll() {
            Poll::Message(message) => recorder.write(&message)?,
            Poll::Idle => {}
            Poll::End => break,
        }
        recorder.tick(session.now_ns())?;
    }
    let closing = session.stop(|message| recorder.write(&message))?;
    let summary = recorder.finish()?;
    closing.print(&summary, &args.out);
    Ok(())
}
