//! The X4 codec's one error type.

use crate::stream::{DecodeCounters, StreamError};

/// An error of the X4 codec: a decoder item, or a frame that cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// Bytes that could not start any frame were skipped.
    #[error("skipped {skipped} bytes of junk")]
    Junk {
        /// Bytes skipped.
        skipped: usize,
    },
    /// The decoder's buffer was full; the oldest bytes were dropped.
    #[error("buffer full: dropped {dropped} bytes")]
    Overflow {
        /// Bytes dropped.
        dropped: usize,
    },
    /// A scan packet's checksum did not match.
    #[error("scan packet checksum {in_packet:#06x}, computed {computed:#06x}")]
    BadChecksum {
        /// The CS field of the packet.
        in_packet: u16,
        /// The XOR of the packet's words.
        computed: u16,
    },
    /// A scan packet announced no samples or more than [`super::MAX_SAMPLES`].
    #[error("scan packet with {lsn} samples (1..={max} allowed)")]
    BadSampleCount {
        /// The LSN field.
        lsn: u8,
        /// The largest allowed.
        max: u8,
    },
    /// FSA or LSA had its check bit (bit 0) clear.
    #[error("scan packet {field} {raw:#06x} has its check bit clear")]
    BadCheckBit {
        /// `"FSA"` or `"LSA"`.
        field: &'static str,
        /// The raw field.
        raw: u16,
    },
    /// A reply header's length does not fit its type.
    #[error("reply type {kind:#04x} with length {length}, expected {expected}")]
    BadReplyLength {
        /// The type byte.
        kind: u8,
        /// The length field (low 30 bits).
        length: u32,
        /// The length this type has.
        expected: u32,
    },
    /// A reply header of a type this codec does not know.
    #[error("unknown reply type {kind:#04x}")]
    UnknownReplyType {
        /// The type byte.
        kind: u8,
    },
    /// A scan that has no X4 encoding (see `x4::encode_scan`).
    #[error("cannot encode the scan: {reason}")]
    Unencodable {
        /// What is wrong.
        reason: &'static str,
    },
    /// A packet to encode has an invalid field.
    #[error("cannot build a scan packet: {reason}")]
    InvalidPacket {
        /// What is wrong.
        reason: &'static str,
    },
}

impl StreamError for Error {
    fn junk(skipped: usize) -> Self {
        Error::Junk { skipped }
    }

    fn overflow(dropped: usize) -> Self {
        Error::Overflow { dropped }
    }

    fn count(&self, counters: &mut DecodeCounters) {
        match self {
            Error::BadChecksum { .. } => counters.bad_checksum += 1,
            Error::BadSampleCount { .. } | Error::BadReplyLength { .. } => counters.bad_length += 1,
            Error::BadCheckBit { .. } => counters.bad_check_bit += 1,
            Error::UnknownReplyType { .. } => counters.bad_content += 1,
            Error::Junk { .. }
            | Error::Overflow { .. }
            | Error::InvalidPacket { .. }
            | Error::Unencodable { .. } => {}
        }
    }
}
