//! The base-board codec's one error type.

use crate::stream::{DecodeCounters, StreamError};

/// An error of the base-board codec: a decoder item.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// Bytes that could not be part of a line were skipped.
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
    /// A line longer than the protocol allows (the rest of it is dropped too).
    #[error("line longer than {max} bytes")]
    LineTooLong {
        /// The longest allowed, terminator excluded.
        max: usize,
    },
    /// A reply line that is none of "OK", "Invalid Command", one or two integers.
    #[error("unrecognised reply line {line:?}")]
    BadReply {
        /// The line (lossily decoded).
        line: String,
    },
    /// A command line with an unknown letter (the firmware answers "Invalid Command").
    #[error("unknown command {line:?}")]
    UnknownCommand {
        /// The line (lossily decoded).
        line: String,
    },
    /// A command line with a known letter whose arguments do not parse.
    #[error("bad arguments in command {line:?}: {expected}")]
    BadArguments {
        /// The line (lossily decoded).
        line: String,
        /// What the command takes.
        expected: &'static str,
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
            Error::LineTooLong { .. } => counters.bad_length += 1,
            Error::BadReply { .. } | Error::UnknownCommand { .. } | Error::BadArguments { .. } => {
                counters.bad_content += 1
            }
            Error::Junk { .. } | Error::Overflow { .. } => {}
        }
    }
}
