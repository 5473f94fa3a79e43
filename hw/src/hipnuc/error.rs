//! The HiPNUC codec's one error type.

use crate::stream::{DecodeCounters, StreamError};

/// An error of the HiPNUC codec: a decoder item, a frame that cannot be built, or a
/// frame that cannot become an [`ImuSample`](scantwin_core::sensor::ImuSample).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// Bytes that could not start a frame were skipped.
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
    /// The CRC did not match.
    #[error("frame CRC {in_frame:#06x}, computed {computed:#06x}")]
    BadCrc {
        /// The CRC field.
        in_frame: u16,
        /// The CRC over the frame.
        computed: u16,
    },
    /// LEN is 0 or larger than any frame the device sends.
    #[error("frame payload length {length} (1..={max} allowed)")]
    BadLength {
        /// The LEN field.
        length: u16,
        /// The largest allowed.
        max: u16,
    },
    /// A known item runs past the end of the payload.
    #[error("item {tag:#04x} at payload offset {offset} needs {needed} bytes, {available} left")]
    TruncatedItem {
        /// The item's tag.
        tag: u8,
        /// Where it starts in the payload.
        offset: usize,
        /// Bytes the item takes.
        needed: usize,
        /// Bytes left in the payload.
        available: usize,
    },
    /// A frame to encode is invalid.
    #[error("cannot build a HiPNUC frame: {reason}")]
    InvalidFrame {
        /// What is wrong.
        reason: &'static str,
    },
    /// A frame lacks what an `ImuSample` needs.
    #[error("frame has no {what} for an IMU sample")]
    Missing {
        /// What is missing: "acceleration", "angular rate" or "orientation".
        what: &'static str,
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
            Error::BadCrc { .. } => counters.bad_checksum += 1,
            Error::BadLength { .. } => counters.bad_length += 1,
            Error::TruncatedItem { .. } => counters.bad_content += 1,
            Error::Junk { .. }
            | Error::Overflow { .. }
            | Error::InvalidFrame { .. }
            | Error::Missing { .. } => {}
        }
    }
}
