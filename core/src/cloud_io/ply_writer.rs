//! [`PlyWriter`]: a point cloud streamed to binary little-endian PLY.

use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::error::CloudIoError;
use super::layout::{MAX_POINTS, POINT_SIZE, count_field, header_parts};

/// Bytes of encoded points held before they are written: 256 KiB.
const BUFFER_BYTES: usize = 256 * 1024;

/// Streams points to a PLY file (`docs/formats.md`: binary little-endian, float `x y z`, per-point
/// `double time` and `uint scan`; Open3D, CloudCompare, PDAL and plyfile read it).
///
/// - **Streaming**: each point's 24 bytes are appended to a 256 KiB buffer written out
///   whenever it fills; memory does not grow.
/// - **Vertex count**: the header is written first with a fixed-width, zero-padded count
///   (`element vertex 0000000000`, 10 digits); [`PlyWriter::finish`] seeks back and
///   patches in the real count. No temporary copy of the data is needed.
/// - **The file it is given**: the writer creates `PATH` and writes there; it does not
///   stage. Until [`PlyWriter::finish`] the header says 0 points, so an unfinished file
///   never reads as a complete cloud. Writing under a temporary name and renaming it once
///   complete is the caller's (the CLI stages every output in one place).
/// - **time**: the beam's time in seconds on the recording's clock, `stamp_ns × 1e-9`
///   (absolute, like the MCAP log times, not relative to the first stamp); `f64` keeps
///   sub-microsecond resolution even for Unix-epoch stamps.
///
/// ```
/// use scantwin_core::cloud_io::{PlyWriter, read_ply};
///
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("cloud.ply");
/// let mut writer = PlyWriter::create(&path)?;
/// writer.push(1.0, 2.0, 0.5, 1_700_000_000.000_2, 0)?;
/// assert_eq!(writer.finish()?, 1);
/// let cloud = read_ply(&path)?;
/// assert_eq!(cloud.points[0].position_m, [1.0, 2.0, 0.5]);
/// assert_eq!(cloud.points[0].time_s, 1_700_000_000.000_2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct PlyWriter {
    file: Option<File>,
    /// Encoded points not yet written (a plain byte buffer: a point is one append, with
    /// no per-write bookkeeping of a general buffered writer).
    buffer: Vec<u8>,
    path: PathBuf,
    count_offset: u64,
    points: u64,
}

impl PlyWriter {
    /// Creates `path` and writes the header (see the type's docs).
    pub fn create(path: impl AsRef<Path>) -> Result<Self, CloudIoError> {
        let path = path.as_ref().to_owned();
        let io = |action| {
            let p = path.clone();
            move |source| CloudIoError::Io {
                path: p,
                action,
                source,
            }
        };
        let mut file = File::create(&path).map_err(io("cannot create"))?;
        let (head, tail) = header_parts();
        let header = [head.as_str(), &count_field(0), &tail].concat();
        file.write_all(header.as_bytes())
            .map_err(io("cannot write"))?;
        Ok(Self {
            file: Some(file),
            buffer: Vec::with_capacity(BUFFER_BYTES),
            path,
            count_offset: head.len() as u64,
            points: 0,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Points pushed so far.
    pub fn len(&self) -> u64 {
        self.points
    }

    /// Whether no point was pushed.
    pub fn is_empty(&self) -> bool {
        self.points == 0
    }

    fn io_error(&self, action: &'static str, source: std::io::Error) -> CloudIoError {
        CloudIoError::Io {
            path: self.path.clone(),
            action,
            source,
        }
    }

    /// Appends one point: position (m, world frame), beam time (s, see the type's docs),
    /// scan (revolution) index.
    #[inline]
    pub fn push(
        &mut self,
        x: f32,
        y: f32,
        z: f32,
        time: f64,
        scan: u32,
    ) -> Result<(), CloudIoError> {
        if self.points >= MAX_POINTS {
            return Err(CloudIoError::TooManyPoints {
                path: self.path.clone(),
                max: MAX_POINTS,
            });
        }
        let mut record = [0u8; POINT_SIZE];
        record[0..4].copy_from_slice(&x.to_le_bytes());
        record[4..8].copy_from_slice(&y.to_le_bytes());
        record[8..12].copy_from_slice(&z.to_le_bytes());
        record[12..20].copy_from_slice(&time.to_le_bytes());
        record[20..24].copy_from_slice(&scan.to_le_bytes());
        self.buffer.extend_from_slice(&record);
        self.points += 1;
        if self.buffer.len() >= BUFFER_BYTES {
            self.write_buffer()?;
        }
        Ok(())
    }

    /// Writes the buffered points to the file and empties the buffer.
    fn write_buffer(&mut self) -> Result<(), CloudIoError> {
        let result = match &mut self.file {
            Some(file) => file.write_all(&self.buffer),
            None => Err(std::io::ErrorKind::BrokenPipe.into()),
        };
        self.buffer.clear();
        result.map_err(|e| self.io_error("cannot write", e))
    }

    /// Patches the vertex count, flushes and syncs. Returns the number of points written.
    pub fn finish(mut self) -> Result<u64, CloudIoError> {
        self.write_buffer()?;
        let Some(mut file) = self.file.take() else {
            return Err(self.io_error("cannot write", std::io::ErrorKind::BrokenPipe.into()));
        };
        file.seek(SeekFrom::Start(self.count_offset))
            .and_then(|_| file.write_all(count_field(self.points).as_bytes()))
            .and_then(|()| file.sync_all())
            .map_err(|e| self.io_error("cannot write", e))?;
        Ok(self.points)
    }
}

impl Drop for PlyWriter {
    /// A writer dropped before [`PlyWriter::finish`] still writes its buffered points
    /// into the file (whose header says 0 points), as a buffered file would; an error
    /// here has no one to go to and the file is incomplete anyway.
    fn drop(&mut self) {
        if let Some(file) = &mut self.file {
            let _ = file.write_all(&self.buffer);
        }
    }
}
