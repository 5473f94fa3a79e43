//! [`CloudIoError`]: everything that can go wrong writing or reading a cloud file.

use std::path::PathBuf;

use thiserror::Error;

/// An error writing or reading a PLY file; every message names the file.
#[derive(Debug, Error)]
pub enum CloudIoError {
    /// The file could not be created, opened, read, written or renamed.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done, e.g. "cannot create".
        action: &'static str,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the line `ply`.
    #[error("{}: not a PLY file (no `ply` magic line)", path.display())]
    NotPly {
        /// The file.
        path: PathBuf,
    },
    /// The PLY format line names an encoding or version scantwin does not read.
    #[error(
        "{}: PLY format `{format}` is not supported: scantwin reads ascii, binary_little_endian and binary_big_endian 1.0",
        path.display()
    )]
    UnsupportedFormat {
        /// The header's format line after `format `.
        format: String,
        /// The file.
        path: PathBuf,
    },
    /// The header is malformed.
    #[error("{}: PLY header line {line}: {reason}", path.display())]
    BadHeader {
        /// The file.
        path: PathBuf,
        /// The 1-based header line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The file lacks what a point cloud needs: no vertices, no `x`/`y`/`z`, a list where
    /// a scalar is needed.
    #[error("{}: {what}", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
        /// What is missing, in words.
        what: String,
    },
    /// A value of the data cannot be read (an ASCII word that is not a number).
    #[error("{}: {element} {index}: {reason}", path.display())]
    BadValue {
        /// The file.
        path: PathBuf,
        /// The element (`vertex`).
        element: String,
        /// The 0-based index of the record.
        index: u64,
        /// What is wrong.
        reason: String,
    },
    /// The data ends before the declared vertex count.
    #[error("{}: truncated: header declares {expected} points, data holds {found}", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Points the header declares.
        expected: u64,
        /// Complete points present.
        found: u64,
    },
    /// Bytes follow the last declared point.
    #[error("{}: data continues after the {points} points the header declares", path.display())]
    TrailingData {
        /// The file.
        path: PathBuf,
        /// Points the header declares.
        points: u64,
    },
    /// More points were pushed than the header's count field can hold.
    #[error("{}: more than {max} points", path.display())]
    TooManyPoints {
        /// The file.
        path: PathBuf,
        /// The most points a file can hold.
        max: u64,
    },
}
