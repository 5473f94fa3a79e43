//! Point clouds: scantwin's binary little-endian PLY (`docs/formats.md`: float `x y z`, per-point
//! `double time` and `uint scan`) written and read back, streamed in both directions,
//! and other tools' clouds read: PLY in any encoding and layout, PCD.
//!
//! [`PlyWriter`] writes the file it is given, its header saying 0 points until
//! [`PlyWriter::finish`], so an unfinished cloud never looks complete; [`PlyReader`] /
//! [`read_ply`] read ASCII and binary PLY with `x y z` among any properties;
//! [`read_pcd`] reads PCL's PCD (ascii, binary, binary_compressed).

mod error;
mod layout;
mod pcd;
mod ply_reader;
mod ply_writer;

pub use error::CloudIoError;
pub use layout::{MAX_POINTS, POINT_SIZE};
pub use pcd::{is_pcd, read_pcd};
pub use ply_reader::{Cloud, PlyReader, StoredPoint, read_ply};
pub use ply_writer::PlyWriter;

#[cfg(test)]
mod tests;
