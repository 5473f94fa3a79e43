//! [`CloudFormat`]: which writer a cloud path's extension selects.

use std::path::Path;

/// A cloud file format, chosen by the file's extension (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    /// `.ply`: binary little-endian PLY (the layout of `docs/formats.md`), the default.
    Ply,
    /// `.las`: ASPRS LAS 1.2, point format 1.
    Las,
    /// `.laz`: the same LAS, LASzip-compressed.
    Laz,
}

impl CloudFormat {
    /// The extensions accepted, as usage messages list them.
    pub const EXTENSIONS: &'static str = ".ply, .las or .laz";

    /// The format `path`'s extension names, or a one-line reason why none.
    pub fn from_path(path: &Path) -> Result<Self, String> {
        let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        match extension.to_ascii_lowercase().as_str() {
            "ply" => Ok(Self::Ply),
            "las" => Ok(Self::Las),
            "laz" => Ok(Self::Laz),
            "" => Err(format!(
                "{}: no extension to choose the cloud format: expected {}",
                path.display(),
                Self::EXTENSIONS
            )),
            _ => Err(format!(
                "{}: unknown cloud format `.{extension}`: expected {}",
                path.display(),
                Self::EXTENSIONS
            )),
        }
    }
}
