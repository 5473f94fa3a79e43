//! Running the twin's devices: recording them ([`record`]), recording and mapping them
//! online ([`live`]), and serving the simulated robot's devices on pseudo-terminals in
//! real time ([`Emulation`]).
//!
//! The devices are serial ports — the real lidar, IMU and base board, or the emulated
//! ones an [`Emulation`] links — run by hw's drivers: one thread per device, every
//! message stamped on one clock, the lidar's health queried, a lost port reopened. With a
//! [`DeviceRequest::drive`] plan the base board follows a scene's plan with the
//! simulator's own plan follower, fed with the measured odometry and, with an IMU, its
//! heading. A run ends when its [`StopFlag`] is raised (by another thread, or by SIGINT /
//! SIGTERM after [`StopFlag::on_signals`]), after [`DeviceRequest::duration_s`], a second
//! after the plan is done, or when every driver is gone. Stopping stops the motors first,
//! then the lidar, and keeps what the drivers still had.
//!
//! Each entry point checks its request before it opens or writes anything: a bad request
//! is a one-line error (its text names the command line's flag for the field) and no
//! file is left behind. The outcomes hold the counters the command line prints.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

mod devices;
mod emulate;
mod live;
mod record;

pub use devices::{DeviceCounters, DeviceRequest, Disconnect, Tally};
pub use emulate::{EmulateOutcome, EmulateRequest, Emulation, PtyLink, TruthWritten};
pub use live::{
    LIVE_WINDOW_MARGIN_NS, LiveMapping, LiveOutcome, LiveRequest, live, live_mapper_config,
};
pub use record::{RecordOutcome, RecordRequest, record};

/// Ends a run of the devices when raised. Clones share one flag: keep one to raise it
/// from another thread while the run holds the other.
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A flag not raised, that only [`StopFlag::raise`] raises.
    pub fn new() -> Self {
        Self::default()
    }

    /// A flag that SIGINT and SIGTERM raise, from now on and for the rest of the
    /// process: the signals no longer end the process, so a run finishes its files.
    pub fn on_signals() -> std::io::Result<Self> {
        let flag = Self::new();
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(signal, Arc::clone(&flag.0))?;
        }
        Ok(flag)
    }

    /// Raises the flag: the run stops at its next look (within a few milliseconds).
    pub fn raise(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether the flag is raised.
    pub fn is_raised(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}
