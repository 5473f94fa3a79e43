//! Recording the devices: every message written to the recording as it comes.

use std::path::PathBuf;

use scantwin_core::recording::RecordingSummary;
use tracing::info;

use super::devices::{DeviceCounters, DeviceRequest, Devices, Poll, Recorder, Tally};

/// What to record and where (`scantwin record`).
#[derive(Debug, Clone)]
pub struct RecordRequest {
    /// The devices and how the run ends.
    pub devices: DeviceRequest,
    /// The recording to write (MCAP), for the devices' robot (`--out`).
    pub out: PathBuf,
}

/// A recording of the devices, finished.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordOutcome {
    /// The recording written.
    pub path: PathBuf,
    /// Its messages per topic and its first and last stamps.
    pub summary: RecordingSummary,
    /// The drivers' counters when they stopped.
    pub devices: DeviceCounters,
    /// Lost ports, warnings and dropped messages.
    pub tally: Tally,
}

impl RecordOutcome {
    /// The time the recording spans, first stamp to last, s (0 when it is empty).
    pub fn span_s(&self) -> f64 {
        match (self.summary.first_stamp_ns, self.summary.last_stamp_ns) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        }
    }
}

/// Records the devices of `request` until the run ends.
///
/// Every message is written as it comes, and a chunk is closed at least every second of
/// wall time, so a killed process leaves a recording readable up to its last second.
/// When the run ends the motors are stopped, then the lidar and the IMU, what the
/// drivers still had is written, and the recording is finished.
pub fn record(request: &RecordRequest) -> anyhow::Result<RecordOutcome> {
    let devices = Devices::check(&request.devices)?;
    let mut recorder = Recorder::create(&request.out, devices.robot())?;
    info!(
        "recording to {} ({})",
        request.out.display(),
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
    let (counters, tally) = session.stop(|message| recorder.write(&message))?;
    let summary = recorder.finish()?;
    Ok(RecordOutcome {
        path: request.out.clone(),
        summary,
        devices: counters,
        tally,
    })
}
