//! Host commands (`A5 xx`) and the device's reply headers (`A5 5A …`) with their
//! payloads: device info and health.
//!
//! ```text
//! command:      A5 | cmd
//! reply header: A5 5A | u32 LE: length (low 30 bits), mode (top 2 bits) | type
//!   type 04 device info (length 20): model u8 | firmware u16 | hardware u8 | serial 16 B
//!   type 06 health      (length 3):  status u8 | error code u16
//!   type 81 scan start  (continuous mode): no payload; scan packets follow
//! ```

/// The command sync byte.
pub const COMMAND_SYNC: u8 = 0xA5;
/// The reply header's first two bytes.
pub const REPLY_SYNC: [u8; 2] = [0xA5, 0x5A];
/// Bytes in a reply header.
pub const REPLY_HEADER_LEN: usize = 7;
/// Reply type: device info.
pub const REPLY_DEVICE_INFO: u8 = 0x04;
/// Reply type: health.
pub const REPLY_HEALTH: u8 = 0x06;
/// Reply type: scan start (scan packets follow).
pub const REPLY_SCAN: u8 = 0x81;
/// Payload bytes of a device-info reply.
pub const DEVICE_INFO_LEN: u32 = 20;
/// Payload bytes of a health reply.
pub const HEALTH_LEN: u32 = 3;

/// A host command, two bytes on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    /// `A5 60`: start scanning (reply header type 0x81, then scan packets).
    Scan,
    /// `A5 61`: start scanning whatever the state.
    ForceScan,
    /// `A5 65`: stop scanning (no reply).
    Stop,
    /// `A5 00`: stop whatever the state (no reply).
    ForceStop,
    /// `A5 90`: device info (reply type 0x04).
    DeviceInfo,
    /// `A5 92`: health (reply type 0x06).
    Health,
    /// `A5 80`: soft reset (no reply).
    Reset,
    /// Any other command byte (not `A5`, the sync byte).
    Other(u8),
}

impl Command {
    /// The command byte.
    pub fn code(self) -> u8 {
        match self {
            Command::Scan => 0x60,
            Command::ForceScan => 0x61,
            Command::Stop => 0x65,
            Command::ForceStop => 0x00,
            Command::DeviceInfo => 0x90,
            Command::Health => 0x92,
            Command::Reset => 0x80,
            Command::Other(c) => c,
        }
    }

    /// The command for a command byte.
    pub fn from_code(code: u8) -> Self {
        match code {
            0x60 => Command::Scan,
            0x61 => Command::ForceScan,
            0x65 => Command::Stop,
            0x00 => Command::ForceStop,
            0x90 => Command::DeviceInfo,
            0x92 => Command::Health,
            0x80 => Command::Reset,
            c => Command::Other(c),
        }
    }

    /// The two bytes on the wire.
    ///
    /// ```
    /// use scantwin_hw::x4::Command;
    /// assert_eq!(Command::Scan.encode(), [0xA5, 0x60]);
    /// ```
    pub fn encode(self) -> [u8; 2] {
        [COMMAND_SYNC, self.code()]
    }
}

/// How a reply goes on: one payload, or a stream (the scan).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReplyMode {
    /// Mode 0: one payload of `length` bytes follows.
    Single,
    /// Mode 1: a continuous stream follows (scan packets).
    Continuous,
    /// Modes 2 and 3 (undefined by the SDK).
    Other(u8),
}

impl ReplyMode {
    /// The two mode bits.
    pub fn bits(self) -> u8 {
        match self {
            ReplyMode::Single => 0,
            ReplyMode::Continuous => 1,
            ReplyMode::Other(b) => b & 3,
        }
    }

    /// The mode for two mode bits.
    pub fn from_bits(bits: u8) -> Self {
        match bits & 3 {
            0 => ReplyMode::Single,
            1 => ReplyMode::Continuous,
            b => ReplyMode::Other(b),
        }
    }
}

/// A reply header, seven bytes on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ReplyHeader {
    /// Payload length (30 bits).
    pub length: u32,
    /// The mode.
    pub mode: ReplyMode,
    /// The type byte.
    pub kind: u8,
}

impl ReplyHeader {
    /// The header the device sends after [`Command::Scan`]: `A5 5A 05 00 00 40 81`.
    pub const SCAN: ReplyHeader = ReplyHeader {
        length: 5,
        mode: ReplyMode::Continuous,
        kind: REPLY_SCAN,
    };

    /// Appends the seven header bytes.
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&REPLY_SYNC);
        let word = (self.length & 0x3FFF_FFFF) | (u32::from(self.mode.bits()) << 30);
        out.extend_from_slice(&word.to_le_bytes());
        out.push(self.kind);
    }

    /// Reads a header from its seven bytes (sync not checked).
    pub(crate) fn from_wire(bytes: &[u8]) -> Self {
        let word = u32::from_le_bytes([bytes[2], bytes[3], bytes[4], bytes[5]]);
        Self {
            length: word & 0x3FFF_FFFF,
            mode: ReplyMode::from_bits((word >> 30) as u8),
            kind: bytes[6],
        }
    }
}

/// The device-info reply's payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct DeviceInfo {
    /// Model code (the X4 reports 6).
    pub model: u8,
    /// Firmware version: major in the high byte, minor in the low byte.
    pub firmware: u16,
    /// Hardware version.
    pub hardware: u8,
    /// Serial number, 16 bytes (digits 0–9 as byte values on the X4).
    pub serial: [u8; 16],
}

impl DeviceInfo {
    /// Appends header and payload.
    pub fn encode(&self, out: &mut Vec<u8>) {
        ReplyHeader {
            length: DEVICE_INFO_LEN,
            mode: ReplyMode::Single,
            kind: REPLY_DEVICE_INFO,
        }
        .encode(out);
        out.push(self.model);
        out.extend_from_slice(&self.firmware.to_le_bytes());
        out.push(self.hardware);
        out.extend_from_slice(&self.serial);
    }

    /// Reads the 20 payload bytes.
    pub(crate) fn from_payload(p: &[u8]) -> Self {
        let mut serial = [0u8; 16];
        serial.copy_from_slice(&p[4..20]);
        Self {
            model: p[0],
            firmware: u16::from_le_bytes([p[1], p[2]]),
            hardware: p[3],
            serial,
        }
    }
}

/// The health status byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HealthStatus {
    /// 0: running normally.
    Ok,
    /// 1: a warning.
    Warning,
    /// 2: an error.
    Error,
    /// Any other value.
    Other(u8),
}

impl HealthStatus {
    /// The status byte.
    pub fn code(self) -> u8 {
        match self {
            HealthStatus::Ok => 0,
            HealthStatus::Warning => 1,
            HealthStatus::Error => 2,
            HealthStatus::Other(c) => c,
        }
    }

    /// The status for a status byte.
    pub fn from_code(code: u8) -> Self {
        match code {
            0 => HealthStatus::Ok,
            1 => HealthStatus::Warning,
            2 => HealthStatus::Error,
            c => HealthStatus::Other(c),
        }
    }
}

/// The health reply's payload. Many X4 units never send one (they answer junk such as
/// `ff ff ff ff`); a driver treats a missing health reply as a warning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Health {
    /// The status.
    pub status: HealthStatus,
    /// The error code.
    pub error_code: u16,
}

impl Health {
    /// Appends header and payload.
    pub fn encode(&self, out: &mut Vec<u8>) {
        ReplyHeader {
            length: HEALTH_LEN,
            mode: ReplyMode::Single,
            kind: REPLY_HEALTH,
        }
        .encode(out);
        out.push(self.status.code());
        out.extend_from_slice(&self.error_code.to_le_bytes());
    }

    /// Reads the 3 payload bytes.
    pub(crate) fn from_payload(p: &[u8]) -> Self {
        Self {
            status: HealthStatus::from_code(p[0]),
            error_code: u16::from_le_bytes([p[1], p[2]]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_reply_header_bytes() {
        let mut v = Vec::new();
        ReplyHeader::SCAN.encode(&mut v);
        assert_eq!(v, [0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81]);
        assert_eq!(ReplyHeader::from_wire(&v), ReplyHeader::SCAN);
    }

    #[test]
    fn health_bytes() {
        let mut v = Vec::new();
        Health {
            status: HealthStatus::Warning,
            error_code: 0x0102,
        }
        .encode(&mut v);
        assert_eq!(v, [0xA5, 0x5A, 3, 0, 0, 0, 0x06, 1, 0x02, 0x01]);
    }

    #[test]
    fn command_codes_round_trip() {
        for code in 0..=255u8 {
            assert_eq!(Command::from_code(code).code(), code);
        }
    }
}
