//! HiPNUC HI219 / HI229 IMU: the sans-IO codec (0x91 IMUSOL and the legacy items) and
//! the conversion to [`ImuSample`].
//!
//! [`ImuSample`]: scantwin_core::sensor::ImuSample

mod convert;
mod crc;
mod emulator;
mod error;
mod frame;
mod host;
mod port;
mod protocol;

pub use convert::{EulerConvention, ImuConfig, STANDARD_GRAVITY_MPS2};
pub use crc::{crc16_xmodem, frame_crc};
pub use emulator::{DEFAULT_BAUD, ImuEmulator, imusol_frame};
pub use error::Error;
pub use frame::{
    EulerDeg, EulerSource, Frame, IMUSOL_LEN, Imusol, Item, MAX_PAYLOAD, Reading, TAG_ACC,
    TAG_EULER, TAG_GYRO, TAG_ID, TAG_IMUSOL, TAG_MAG, TAG_PRESSURE, TAG_QUAT, item_len,
};
pub use host::{ImuHost, ImuHostCounters};
pub use port::spawn_driver;
pub use protocol::{BUFFER_BYTES, Decoder, HEADER_LEN, Parser, SYNC};
