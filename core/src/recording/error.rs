//! [`RecordingError`]: everything that can go wrong writing or reading a recording.

use std::path::PathBuf;

use thiserror::Error;

use super::cdr::CdrError;
use crate::sensor::Topic;

/// An error writing or reading a recording. Every message names the file (the path, or
/// the name given to [`super::RecordingWriter::new`] / [`super::RecordingReader::new`]).
#[derive(Debug, Error)]
pub enum RecordingError {
    /// The file could not be opened, created, read or written.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done, e.g. "cannot open".
        action: &'static str,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{}: not an MCAP file (bad magic)", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The MCAP library failed writing, or found the file's structure corrupt.
    #[error("{}: MCAP {action}: {source}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What was being done, e.g. "write" or "read".
        action: &'static str,
        /// The MCAP library's error.
        #[source]
        source: mcap::McapError,
    },
    /// A chunk is corrupt (bad CRC, bad compression): its messages are skipped and reading
    /// goes on with the next chunk.
    #[error("{}: corrupt chunk #{chunk_index} skipped: {source}", path.display())]
    CorruptChunk {
        /// The file.
        path: PathBuf,
        /// Index of the chunk in the file (0 = first).
        chunk_index: u64,
        /// The MCAP library's error.
        #[source]
        source: mcap::McapError,
    },
    /// A message was given a stamp before 0 (MCAP log times are unsigned).
    #[error("{}: {} message stamped {stamp_ns} ns: stamps must be >= 0", path.display(), topic.name())]
    NegativeStamp {
        /// The file.
        path: PathBuf,
        /// The message's topic.
        topic: Topic,
        /// The rejected stamp, ns.
        stamp_ns: i64,
    },
    /// A message could not be serialised.
    #[error("{}: cannot encode {} message: {source}", path.display(), topic.name())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The message's topic.
        topic: Topic,
        /// What is wrong.
        #[source]
        source: CdrError,
    },
    /// A message's CDR bytes do not decode as its topic's type; the message is skipped.
    #[error(
        "{}: {} message at log time {log_time_ns} ns does not decode: {source}",
        path.display(),
        topic.name()
    )]
    Decode {
        /// The file.
        path: PathBuf,
        /// The message's topic.
        topic: Topic,
        /// The message's MCAP log time, ns.
        log_time_ns: u64,
        /// What is wrong.
        #[source]
        source: CdrError,
    },
    /// A channel carries one of scantwin's topics with another type or encoding; its
    /// messages are skipped (and counted).
    #[error(
        "{}: channel {topic} has schema `{schema}` in `{message_encoding}`, expected `{expected}` \
         in `cdr`; its messages are skipped",
        path.display()
    )]
    UnexpectedChannel {
        /// The file.
        path: PathBuf,
        /// The channel's topic.
        topic: String,
        /// The channel's schema name (empty: none).
        schema: String,
        /// The channel's message encoding.
        message_encoding: String,
        /// The schema scantwin writes on that topic.
        expected: &'static str,
    },
    /// A message refers to a channel no record defined; it is skipped.
    #[error("{}: message refers to undefined channel {channel_id}", path.display())]
    UnknownChannel {
        /// The file.
        path: PathBuf,
        /// The channel id.
        channel_id: u16,
    },
    /// A scantwin metadata record does not hold the expected JSON under key `json`.
    #[error("{}: metadata record `{name}`: {reason}", path.display())]
    BadMetadata {
        /// The file.
        path: PathBuf,
        /// The record's name, e.g. `scantwin.robot`.
        name: String,
        /// What is wrong.
        reason: String,
    },
}
