//! [`read_cloud`]: a cloud file of any [`super::CloudFormat`] back into points.

use std::path::Path;

use anyhow::{Context, anyhow};
use scantwin_core::cloud_io::{CloudPoint, read_ply};

use super::CloudFormat;

/// Reads a whole cloud written by `scantwin map` (PLY, LAS or LAZ, by extension). From
/// LAS, `scan` is the point source id (the revolution index modulo 65536).
pub fn read_cloud(path: &Path) -> anyhow::Result<Vec<CloudPoint>> {
    let format = CloudFormat::from_path(path).map_err(|e| anyhow!(e))?;
    if format == CloudFormat::Ply {
        return Ok(read_ply(path)?.points);
    }
    let bad = |e: las::Error| anyhow!("{}: cannot read as LAS: {e}", path.display());
    let mut reader = las::Reader::from_path(path).map_err(bad)?;
    let data = reader.read_all().map_err(bad)?;
    data.points()
        .map(|point| {
            let point = point.map_err(bad)?;
            Ok(CloudPoint {
                position_m: [point.x as f32, point.y as f32, point.z as f32],
                time_s: point
                    .gps_time
                    .with_context(|| format!("{}: a point without GPS time", path.display()))?,
                scan: u32::from(point.point_source_id),
            })
        })
        .collect()
}
