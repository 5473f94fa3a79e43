//! [`CloudWriter`]: one streaming interface over the PLY and LAS/LAZ writers.

use std::path::Path;

use scantwin_core::assemble::CloudPoint;
use scantwin_core::cloud_io::PlyWriter;

use super::{CloudFormat, LasWriter};

/// A cloud being streamed to a file in one of the [`CloudFormat`]s. Both write the path
/// they are given: callers write under a [`crate::output::Staged`] name and commit it
/// after [`CloudWriter::finish`].
#[derive(Debug)]
pub enum CloudWriter {
    /// Binary PLY (positions as `f32`).
    Ply(PlyWriter),
    /// LAS or LAZ (positions at 0.1 mm).
    Las(LasWriter),
}

impl CloudWriter {
    /// Starts a cloud at `path` in `format` (the format is passed, not read from `path`:
    /// callers write under a staging name).
    pub fn create(format: CloudFormat, path: &Path) -> anyhow::Result<Self> {
        Ok(match format {
            CloudFormat::Ply => Self::Ply(PlyWriter::create(path)?),
            CloudFormat::Las => Self::Las(LasWriter::create(path, false)?),
            CloudFormat::Laz => Self::Las(LasWriter::create(path, true)?),
        })
    }

    /// Appends one point: position (m, world frame), beam time (s on the recording's
    /// clock, `stamp_ns × 1e-9`), scan (revolution) index.
    pub fn push(&mut self, position_m: [f64; 3], time_s: f64, scan: u32) -> anyhow::Result<()> {
        match self {
            Self::Ply(ply) => {
                let [x, y, z] = position_m;
                Ok(ply.push(x as f32, y as f32, z as f32, time_s, scan)?)
            }
            Self::Las(las) => las.push(position_m, time_s, scan),
        }
    }

    /// Appends an assembled point as `map` writes it: beam time `stamp_ns × 1e-9` s, the
    /// scan index (saturating at `u32::MAX`).
    pub fn push_point(&mut self, point: &CloudPoint) -> anyhow::Result<()> {
        let time_s = point.stamp_ns as f64 * 1e-9;
        let scan = u32::try_from(point.scan_index).unwrap_or(u32::MAX);
        self.push(point.position_m, time_s, scan)
    }

    /// Whether no point was pushed.
    pub fn is_empty(&self) -> bool {
        match self {
            Self::Ply(ply) => ply.is_empty(),
            Self::Las(las) => las.is_empty(),
        }
    }

    /// Completes the file (see each writer's `finish`); returns the points written.
    pub fn finish(self) -> anyhow::Result<u64> {
        match self {
            Self::Ply(ply) => Ok(ply.finish()?),
            Self::Las(las) => las.finish(),
        }
    }
}
