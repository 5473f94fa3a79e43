//! [`read_cloud`]: a cloud file — scantwin's or another tool's — back into points, its
//! format told by its content.

use std::io::Read;
use std::path::Path;

use anyhow::{Context, anyhow, bail};
use scantwin_core::cloud_io::{StoredPoint, is_pcd, read_pcd, read_ply};

/// A cloud file's format, as its first bytes tell it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudContent {
    /// `ply` magic line: any encoding and layout.
    Ply,
    /// `LASF` signature: LAS, or LAZ when its point format says compressed.
    Las,
    /// A PCD header (`# .PCD`, `VERSION`, `FIELDS`).
    Pcd,
}

impl CloudContent {
    /// Reads the first bytes of `path`; an error names the file and says what it is not.
    pub fn detect(path: &Path) -> anyhow::Result<Self> {
        let mut head = Vec::with_capacity(256);
        std::fs::File::open(path)
            .with_context(|| format!("{}: cannot open", path.display()))?
            .take(256)
            .read_to_end(&mut head)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") {
            Ok(Self::Ply)
        } else if head.starts_with(b"LASF") {
            Ok(Self::Las)
        } else if is_pcd(&head) {
            Ok(Self::Pcd)
        } else if head.is_empty() {
            bail!("{}: empty file: not a point cloud", path.display())
        } else {
            bail!(
                "{}: not a point cloud: neither PLY (`ply` line), LAS/LAZ (`LASF`) nor PCD (`# .PCD`/`VERSION`/`FIELDS` header)",
                path.display()
            )
        }
    }
}

/// Reads a whole cloud: PLY (ASCII or binary, float or double, any property order),
/// LAS / LAZ (any point format; `time` from GPS time where the format has it, `scan` =
/// the point source id) or PCD, whichever the content is, whatever the extension.
pub fn read_cloud(path: &Path) -> anyhow::Result<Vec<StoredPoint>> {
    Ok(match CloudContent::detect(path)? {
        CloudContent::Ply => read_ply(path)?.points,
        CloudContent::Pcd => read_pcd(path)?.points,
        CloudContent::Las => read_las(path)?,
    })
}

fn read_las(path: &Path) -> anyhow::Result<Vec<StoredPoint>> {
    let bad = |e: las::Error| anyhow!("{}: cannot read as LAS: {e}", path.display());
    let mut reader = las::Reader::from_path(path).map_err(bad)?;
    let declared = reader.header().number_of_points();
    let mut points = Vec::with_capacity(usize::try_from(declared).unwrap_or(0).min(1 << 26));
    // In batches: the `las` crate's point data holds a copy of the raw records.
    loop {
        let batch = reader.read_points(1 << 20).map_err(bad)?;
        if batch.is_empty() {
            break;
        }
        for point in batch.points() {
            let point = point.map_err(bad)?;
            points.push(StoredPoint {
                position_m: [point.x as f32, point.y as f32, point.z as f32],
                time_s: point.gps_time.unwrap_or(0.0),
                scan: u32::from(point.point_source_id),
            });
        }
    }
    Ok(points)
}
