//! scantwin-hw: the devices' wire protocols, sans-IO.
//!
//! # Concepts
//!
//! ```text
//!  serial port ──bytes──► Decoder::push ──► next(): Result<Frame, Error> ──► convert ──► core
//!  (port.rs, later)        bounded buffer,   errors are items,               SI units    LidarScan
//!                          byte-by-byte      never the end                               ImuSample
//!                          resync                                                        WheelState
//!
//!  emulator ◄──Command── CommandDecoder ◄──bytes── host        (device side, for the sim)
//!  emulator ──encode()──► device bytes ──► the same Decoder as on the robot
//! ```
//!
//! Each device has a folder: [`x4`] (YDLIDAR X4 lidar), [`hipnuc`] (HiPNUC HI219/HI229
//! IMU), [`base`] (the base board's `ros_arduino_bridge` ASCII protocol). Each has a
//! `protocol` (framing, decoders for both directions) and encoders for every frame, so
//! emulators produce the device's bytes and the real decode path runs in simulation too.
//! Decoders share one engine ([`stream::FrameDecoder`]): push bytes as they arrive, drain
//! items until `None`; counters ([`stream::DecodeCounters`]) are readable at any time.
//! Nothing here reads a clock: stamps are passed in by the caller, which owns the port.
//! Raw device units become SI exactly once, in each device's `convert`.

#![warn(missing_docs)]

pub mod base;
pub mod hipnuc;
pub mod port;
pub mod pty;
pub mod stream;
pub mod x4;
