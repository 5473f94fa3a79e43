//! The clouds `scantwin map` writes, in the format its `--out` extension names:
//! binary PLY through scantwin-core's [`PlyWriter`](scantwin_core::cloud_io::PlyWriter),
//! ASPRS LAS / LAZ through the `las` crate ([`LasWriter`]).
//!
//! LAS lives here rather than in core: the `las` crate depends on chrono's clock (its
//! default header date is today), and core never depends on a clock.

mod format;
mod las_writer;
mod reader;
mod writer;

pub use format::CloudFormat;
pub use las_writer::LasWriter;
// Used by the rerun viewer (feature `viewer`) and the tests.
#[cfg_attr(not(feature = "viewer"), allow(unused_imports))]
pub use reader::read_cloud;
pub use writer::CloudWriter;

#[cfg(test)]
mod tests;
