//! The X4 decoders: bytes in, typed frames out; no I/O, no clock.
//!
//! [`Decoder`] is the host side (reply headers, device info, health, scan packets);
//! [`CommandDecoder`] is the device side (host commands), for the emulator.
//!
//! Resync follows the YDLidar SDK: bytes are scanned one at a time for `AA 55` or
//! `A5 5A`; a candidate that fails a check (LSN, check bits, checksum, reply length)
//! is one error item, and scanning restarts at its second byte, so a corrupted packet
//! never hides the intact packet after it.

use super::packet::{
    MAX_SAMPLES, PACKET_HEADER, PACKET_HEADER_LEN, packet_from_wire, wire_checksum,
};
use super::reply::{
    COMMAND_SYNC, DEVICE_INFO_LEN, HEALTH_LEN, REPLY_DEVICE_INFO, REPLY_HEADER_LEN, REPLY_HEALTH,
    REPLY_SCAN, REPLY_SYNC,
};
use super::{Command, DeviceInfo, Error, Health, ReplyHeader, SampleLayout, ScanPacket};
use crate::stream::{FrameDecoder, FrameParser, Parse, next_sync};

/// Room for unconsumed bytes in the host decoder: many packets (a packet is at most
/// 250 bytes); a read of 4 KiB drained each time never overflows.
pub const HOST_BUFFER_BYTES: usize = 16 * 1024;
/// Room for unconsumed bytes in the command decoder.
pub const COMMAND_BUFFER_BYTES: usize = 1024;

/// A frame from the device.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Frame {
    /// A scan packet.
    Scan(ScanPacket),
    /// The reply to [`Command::DeviceInfo`].
    DeviceInfo(DeviceInfo),
    /// The reply to [`Command::Health`].
    Health(Health),
    /// The header that starts the scan stream (reply to [`Command::Scan`]).
    ScanStarted(ReplyHeader),
}

impl Frame {
    /// Appends the frame's bytes.
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Frame::Scan(p) => p.encode(out),
            Frame::DeviceInfo(i) => i.encode(out),
            Frame::Health(h) => h.encode(out),
            Frame::ScanStarted(h) => h.encode(out),
        }
    }
}

/// Recognises the device's frames ([`Decoder`]'s parser).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HostParser {
    layout: SampleLayout,
}

impl HostParser {
    /// A parser for scan packets of `layout`.
    pub fn new(layout: SampleLayout) -> Self {
        Self { layout }
    }

    /// The sample layout.
    pub fn layout(&self) -> SampleLayout {
        self.layout
    }

    fn parse_scan(&self, buf: &[u8]) -> Parse<Frame, Error> {
        let invalid = |error| Parse::Invalid { error, skip: 1 };
        // Reject as early as the bytes allow, so junk never stalls the stream.
        if let Some(&lsn) = buf.get(3)
            && (lsn == 0 || lsn > MAX_SAMPLES)
        {
            return invalid(Error::BadSampleCount {
                lsn,
                max: MAX_SAMPLES,
            });
        }
        if let Some(&b) = buf.get(4)
            && b & 1 == 0
        {
            return invalid(Error::BadCheckBit {
                field: "FSA",
                raw: u16::from_le_bytes([b, buf.get(5).copied().unwrap_or(0)]),
            });
        }
        if let Some(&b) = buf.get(6)
            && b & 1 == 0
        {
            return invalid(Error::BadCheckBit {
                field: "LSA",
                raw: u16::from_le_bytes([b, buf.get(7).copied().unwrap_or(0)]),
            });
        }
        if buf.len() < PACKET_HEADER_LEN {
            return Parse::NeedMore;
        }
        let len = self.layout.packet_len(usize::from(buf[3]));
        if buf.len() < len {
            return Parse::NeedMore;
        }
        let bytes = &buf[..len];
        let computed = wire_checksum(bytes, self.layout);
        let in_packet = u16::from_le_bytes([bytes[8], bytes[9]]);
        if computed != in_packet {
            return invalid(Error::BadChecksum {
                in_packet,
                computed,
            });
        }
        Parse::Frame {
            frame: Frame::Scan(packet_from_wire(bytes, self.layout)),
            len,
        }
    }
}

fn parse_reply(buf: &[u8]) -> Parse<Frame, Error> {
    if buf.len() < REPLY_HEADER_LEN {
        return Parse::NeedMore;
    }
    let header = ReplyHeader::from_wire(buf);
    let payload_len = match header.kind {
        REPLY_DEVICE_INFO => DEVICE_INFO_LEN,
        REPLY_HEALTH => HEALTH_LEN,
        REPLY_SCAN => 0,
        kind => {
            return Parse::Invalid {
                error: Error::UnknownReplyType { kind },
                skip: 1,
            };
        }
    };
    // The scan header's length is not a payload: packets follow it.
    if header.kind != REPLY_SCAN && header.length != payload_len {
        return Parse::Invalid {
            error: Error::BadReplyLength {
                kind: header.kind,
                length: header.length,
                expected: payload_len,
            },
            skip: 1,
        };
    }
    let len = REPLY_HEADER_LEN + payload_len as usize;
    if buf.len() < len {
        return Parse::NeedMore;
    }
    let payload = &buf[REPLY_HEADER_LEN..len];
    let frame = match header.kind {
        REPLY_DEVICE_INFO => Frame::DeviceInfo(DeviceInfo::from_payload(payload)),
        REPLY_HEALTH => Frame::Health(Health::from_payload(payload)),
        _ => Frame::ScanStarted(header),
    };
    Parse::Frame { frame, len }
}

impl FrameParser for HostParser {
    type Frame = Frame;
    type Error = Error;

    fn parse(&mut self, buf: &[u8]) -> Parse<Frame, Error> {
        let is_sync = |b| b == PACKET_HEADER[0] || b == REPLY_SYNC[0];
        match buf {
            [a, b, ..] if [*a, *b] == PACKET_HEADER => self.parse_scan(buf),
            [a, b, ..] if [*a, *b] == REPLY_SYNC => parse_reply(buf),
            [a] if is_sync(*a) => Parse::NeedMore,
            _ => Parse::Junk(next_sync(buf, 1, is_sync)),
        }
    }
}

/// Recognises host commands ([`CommandDecoder`]'s parser).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CommandParser;

impl FrameParser for CommandParser {
    type Frame = Command;
    type Error = Error;

    fn parse(&mut self, buf: &[u8]) -> Parse<Command, Error> {
        match buf {
            [COMMAND_SYNC] => Parse::NeedMore,
            // A doubled sync byte: the second may start the command.
            [COMMAND_SYNC, COMMAND_SYNC, ..] => Parse::Junk(1),
            [COMMAND_SYNC, code, ..] => Parse::Frame {
                frame: Command::from_code(*code),
                len: 2,
            },
            _ => Parse::Junk(next_sync(buf, 1, |b| b == COMMAND_SYNC)),
        }
    }
}

/// The host-side X4 decoder: push the port's bytes, iterate frames.
///
/// ```
/// use scantwin_hw::x4::{Decoder, Frame, ReplyHeader, SampleLayout};
/// let mut d = Decoder::new(SampleLayout::Plain);
/// d.push(&[0x00, 0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81]);
/// assert!(d.next().unwrap().is_err()); // one byte of junk
/// assert_eq!(d.next(), Some(Ok(Frame::ScanStarted(ReplyHeader::SCAN))));
/// assert_eq!(d.next(), None);
/// ```
pub type Decoder = FrameDecoder<HostParser>;

/// The device-side X4 decoder (host commands), for the emulator.
pub type CommandDecoder = FrameDecoder<CommandParser>;

impl FrameDecoder<HostParser> {
    /// A host decoder for scan packets of `layout` ([`SampleLayout::Plain`] for the X4).
    pub fn new(layout: SampleLayout) -> Self {
        FrameDecoder::with_parser(HostParser::new(layout), HOST_BUFFER_BYTES)
    }
}

impl FrameDecoder<CommandParser> {
    /// A command decoder.
    pub fn new() -> Self {
        FrameDecoder::with_parser(CommandParser, COMMAND_BUFFER_BYTES)
    }
}

impl Default for FrameDecoder<CommandParser> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::x4::{HealthStatus, RawSample, angle_to_raw};

    fn packet(ct: u8, n: usize) -> ScanPacket {
        let samples = (0..n)
            .map(|k| RawSample {
                distance: 4000 + k as u16,
                intensity: 0,
            })
            .collect();
        ScanPacket::new(
            ct,
            angle_to_raw(100.0),
            angle_to_raw(110.0),
            SampleLayout::Plain,
            samples,
        )
        .unwrap()
    }

    #[test]
    fn bad_checksum_is_an_item_and_decoding_continues() {
        let a = packet(1, 1);
        let b = packet(0, 40);
        let mut bytes = a.to_bytes();
        let mut bad = b.to_bytes();
        bad[20] ^= 0x10;
        bytes.extend_from_slice(&bad);
        b.encode(&mut bytes);
        let mut d = Decoder::new(SampleLayout::Plain);
        d.push(&bytes);
        let items: Vec<_> = d.by_ref().collect();
        assert_eq!(items[0], Ok(Frame::Scan(a)));
        assert!(
            matches!(items[1], Err(Error::BadChecksum { .. })),
            "{items:?}"
        );
        // The rest of the bad packet is junk, then the good packet.
        assert_eq!(items[2], Err(Error::Junk { skipped: 89 }));
        assert_eq!(items[3], Ok(Frame::Scan(b)));
        assert_eq!(items.len(), 4);
        let c = d.counters();
        assert_eq!((c.frames_ok, c.bad_checksum, c.bytes_skipped), (2, 1, 90));
        assert_eq!(c.frame_bytes + c.bytes_skipped, bytes.len() as u64);
    }

    #[test]
    fn check_bits_and_sample_counts_are_checked() {
        let mut bytes = packet(0, 2).to_bytes();
        bytes[4] &= 0xFE;
        let mut d = Decoder::new(SampleLayout::Plain);
        d.push(&bytes);
        assert!(matches!(
            d.next(),
            Some(Err(Error::BadCheckBit { field: "FSA", .. }))
        ));
        let mut d = Decoder::new(SampleLayout::Plain);
        d.push(&[0xAA, 0x55, 0x00, 81]);
        assert_eq!(
            d.next(),
            Some(Err(Error::BadSampleCount { lsn: 81, max: 80 }))
        );
        assert_eq!(d.counters().bad_length, 1);
    }

    #[test]
    fn replies_decode_and_a_wrong_length_is_refused() {
        let info = DeviceInfo {
            model: 6,
            firmware: 0x0105,
            hardware: 1,
            serial: *b"2019010100000001",
        };
        let health = Health {
            status: HealthStatus::Ok,
            error_code: 0,
        };
        let mut bytes = Vec::new();
        info.encode(&mut bytes);
        health.encode(&mut bytes);
        bytes.extend_from_slice(&[0xA5, 0x5A, 4, 0, 0, 0, 0x06]);
        let mut d = Decoder::new(SampleLayout::Plain);
        d.push(&bytes);
        assert_eq!(d.next(), Some(Ok(Frame::DeviceInfo(info))));
        assert_eq!(d.next(), Some(Ok(Frame::Health(health))));
        assert!(matches!(
            d.next(),
            Some(Err(Error::BadReplyLength {
                kind: 6,
                length: 4,
                expected: 3
            }))
        ));
    }

    #[test]
    fn junk_is_reported_per_kib_as_the_sdk_caps_it() {
        let mut bytes = vec![0x00u8; 3000];
        let p = packet(1, 1);
        p.encode(&mut bytes);
        let mut d = Decoder::new(SampleLayout::Plain);
        d.push(&bytes);
        let items: Vec<_> = d.by_ref().collect();
        assert_eq!(
            items,
            vec![
                Err(Error::Junk { skipped: 1024 }),
                Err(Error::Junk { skipped: 1024 }),
                Err(Error::Junk { skipped: 952 }),
                Ok(Frame::Scan(p)),
            ]
        );
        let c = d.counters();
        assert_eq!((c.junk_items, c.bytes_skipped, c.frames_ok), (3, 3000, 1));
        assert_eq!(d.pending_len(), 0);
    }

    #[test]
    fn commands_decode_through_junk() {
        let mut d = CommandDecoder::new();
        d.push(&[0x11, 0xA5, 0xA5, 0x60, 0xA5]);
        assert_eq!(d.next(), Some(Err(Error::Junk { skipped: 2 })));
        assert_eq!(d.next(), Some(Ok(Command::Scan)));
        assert_eq!(d.next(), None);
        d.push(&[0x65]);
        assert_eq!(d.next(), Some(Ok(Command::Stop)));
    }
}
