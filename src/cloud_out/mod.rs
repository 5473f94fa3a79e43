//! The clouds `scantwin map` writes, in the format its `--out` extension names:
//! binary PLY through scantwin-core's [`PlyWriter`](scantwin_core::cloud_io::PlyWriter),
//! ASPRS LAS / LAZ through the `las` crate ([`LasWriter`]); and every cloud read back
//! ([`read_cloud`]: PLY, LAS/LAZ, PCD, by content).
//!
//! LAS lives here rather than in core: the `las` crate depends on chrono's clock (its
//! default header date is today), and core never depends on a clock.

mod format;
mod las_writer;
mod reader;
mod writer;

pub use format::CloudFormat;
pub use las_writer::LasWriter;
pub use reader::read_cloud;
pub use writer::CloudWriter;

#[cfg(test)]
mod tests;
