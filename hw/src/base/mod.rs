//! The base board: the `ros_arduino_bridge` ASCII protocol (both directions) and the
//! conversion of encoder counts to [`WheelState`].
//!
//! [`WheelState`]: scantwin_core::sensor::WheelState

mod convert;
mod emulator;
mod error;
mod host;
mod message;
mod port;
mod protocol;

pub use convert::{AUTO_STOP_INTERVAL_MS, BaseConfig, DEFAULT_BAUD, PID_RATE_HZ, WheelOdometer};
pub use emulator::BaseEmulator;
pub use error::Error;
pub use host::{BaseHost, BaseHostCounters};
pub use message::{Command, Reply};
pub use port::spawn_driver;
pub use protocol::{
    BUFFER_BYTES, COMMAND_END, CommandDecoder, LineParser, MAX_LINE, REPLY_END, ReplyDecoder,
};
