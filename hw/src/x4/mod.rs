//! YDLIDAR X4 (and the other triangulation models of the YDLidar SDK protocol): the
//! sans-IO codec, the revolution assembler and the conversion to [`LidarScan`].
//!
//! [`LidarScan`]: scantwin_core::sensor::LidarScan

mod convert;
mod emulator;
mod error;
mod host;
mod packet;
mod port;
mod protocol;
mod reply;
mod revolution;

pub use convert::{AngleSense, ScanConfig};
pub use emulator::{
    EmulatorConfig, EmulatorCounters, EncodeConfig, TimedPacket, X4Emulator, encode_scan,
    wire_scan_angles_rad,
};
pub use error::Error;
pub use host::{X4Host, X4HostCounters};
pub use packet::{
    AngleCorrection, MAX_SAMPLES, PACKET_HEADER, PACKET_HEADER_LEN, RawSample, SampleLayout,
    ScanPacket, angle_from_raw, angle_to_raw, triangulation_correction_deg,
};
pub use port::spawn_driver;
pub use protocol::{
    COMMAND_BUFFER_BYTES, CommandDecoder, CommandParser, Decoder, Frame, HOST_BUFFER_BYTES,
    HostParser,
};
pub use reply::{
    COMMAND_SYNC, Command, DEVICE_INFO_LEN, DeviceInfo, HEALTH_LEN, Health, HealthStatus,
    REPLY_DEVICE_INFO, REPLY_HEADER_LEN, REPLY_HEALTH, REPLY_SCAN, REPLY_SYNC, ReplyHeader,
    ReplyMode,
};
pub use revolution::{
    AssemblerConfig, AssemblerCounters, Revolution, RevolutionAssembler, RevolutionSample,
};
