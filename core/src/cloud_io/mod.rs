//! Point clouds as binary little-endian PLY (`docs/formats.md`: float `x y z`, per-point
//! `double time` and `uint scan`), streamed in both directions.
//!
//! [`PlyWriter`] writes to `PATH.partial` and renames on [`PlyWriter::finish`], so an
//! unfinished cloud never looks complete; [`PlyReader`] / [`read_ply`] read scantwin's own
//! files back and reject any other layout with an error naming the file.

mod error;
mod layout;
mod ply_reader;
mod ply_writer;

pub use error::CloudIoError;
pub use layout::{MAX_POINTS, POINT_SIZE};
pub use ply_reader::{Cloud, CloudPoint, PlyReader, read_ply};
pub use ply_writer::{PlyWriter, partial_path};

#[cfg(test)]
mod tests;
