//! [`CloudIoError`]: everything that can go wrong writing or reading a PLY cloud.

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
    /// The PLY is ASCII or big-endian; scantwin reads `binary_little_endian 1.0` only.
    #[error(
        "{}: PLY format `{format}` is not supported: scantwin reads binary_little_endian 1.0",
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
    /// The header does not declare scantwin's point layout.
    #[error(
        "{}: PLY layout `{found}` is not scantwin's `{expected}`",
        path.display()
    )]
    WrongLayout {
        /// The file.
        path: PathBuf,
        /// The layout declared, e.g. `vertex 10: float x, float y, float z`.
        found: String,
        /// scantwin's layout.
        expected: &'static str,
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
