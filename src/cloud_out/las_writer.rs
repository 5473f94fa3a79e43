//! [`LasWriter`]: a point cloud streamed to ASPRS LAS 1.2 / LAZ through the `las` crate.

use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, anyhow, bail};
use las::point::Format;
use las::{Builder, Point, Transform, Vector, Version};

/// The coordinate scale, m: 0.1 mm. A coordinate is stored as
/// `offset + round((x − offset) / scale) · scale`, within half a scale (50 µm) of the
/// value pushed.
pub const LAS_SCALE_M: f64 = 1e-4;

/// Streams points to an ASPRS LAS 1.2 file (point format 1), LASzip-compressed for
/// `.laz`, for survey tools (PDAL, CloudCompare, LAStools, laspy).
///
/// - **Coordinates**: scale `LAS_SCALE_M` (0.1 mm) on every axis; the offset is the
///   first point rounded to whole metres, so the points may lie up to ±214 km
///   (`i32::MAX × 0.1 mm`) from the first one; one farther away is an error naming the
///   file. Non-finite coordinates (which LAS cannot hold) are errors too.
/// - **GPS time** = the beam's time in seconds on the recording's clock,
///   `stamp_ns × 1e-9`, the PLY's `time`: absolute, not GPS week seconds nor adjusted
///   standard GPS time (the global encoding's GPS-time bit stays 0, "week time", which
///   readers take as a plain number). `f64` keeps it to better than 1 µs.
/// - **Point source id** = the lidar revolution (`scan`) index modulo 65536 (LAS's
///   16-bit field; the PLY keeps the whole `u32`). Return 1 of 1, class 0, intensity 0.
/// - **Header**: counts, per-return counts and bounds are accumulated point by point
///   and the header rewritten on [`LasWriter::finish`] (the `las` crate's `close`).
///   The creation date is left 0 so the same recording gives a byte-identical file.
/// - **The file it is given**: like the PLY writer it writes `PATH` and does not stage
///   (the caller writes under [`crate::output::Staged`]'s name and renames). A writer
///   dropped before `finish` writes nothing more (no header rewrite).
pub struct LasWriter {
    state: State,
    compressed: bool,
    path: PathBuf,
    finished: bool,
    abandoned: Arc<AtomicBool>,
    offset_m: [f64; 3],
    points: u64,
}

enum State {
    /// The file exists; the `las` writer starts at the first point (the offset is
    /// taken from it).
    Pending(Sink),
    Open(Box<las::Writer<Sink>>),
    Done,
}

impl fmt::Debug for LasWriter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LasWriter")
            .field("path", &self.path)
            .field("compressed", &self.compressed)
            .field("offset_m", &self.offset_m)
            .field("points", &self.points)
            .finish_non_exhaustive()
    }
}

/// The file under the `las` writer. Once abandoned (an error, or a writer dropped before
/// `finish`) every write and seek succeeds without touching the file: the `las` writer
/// rewrites its header when dropped and panics if that fails, and scantwin never panics.
#[derive(Debug)]
struct Sink {
    file: BufWriter<File>,
    abandoned: Arc<AtomicBool>,
    /// The stream position as the writers above see it; kept on after abandonment, so
    /// the positions they subtract stay consistent (LAZ's chunk table does).
    position: u64,
}

impl Sink {
    fn abandoned(&self) -> bool {
        self.abandoned.load(Ordering::Relaxed)
    }

    /// A failed write or seek abandons the file at once: the `las` writer closes itself
    /// again when dropped after a failed close (a full disk at `finish`), and that second
    /// close must not fail.
    fn check<T>(&self, result: std::io::Result<T>) -> std::io::Result<T> {
        if result.is_err() {
            self.abandoned.store(true, Ordering::Relaxed);
        }
        result
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.abandoned() {
            self.position += buf.len() as u64;
            return Ok(buf.len());
        }
        let result = self.file.write(buf);
        let written = self.check(result)?;
        self.position += written as u64;
        Ok(written)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.abandoned() {
            return Ok(());
        }
        let result = self.file.flush();
        self.check(result)
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        if self.abandoned() {
            self.position = match pos {
                SeekFrom::Start(at) => at,
                SeekFrom::Current(by) | SeekFrom::End(by) => {
                    self.position.saturating_add_signed(by)
                }
            };
            return Ok(self.position);
        }
        let result = self.file.seek(pos);
        self.position = self.check(result)?;
        Ok(self.position)
    }
}

impl LasWriter {
    /// Creates `path`; `compressed` selects LAZ (see the type's docs).
    pub fn create(path: impl AsRef<Path>, compressed: bool) -> anyhow::Result<Self> {
        let path = path.as_ref().to_owned();
        let file =
            File::create(&path).with_context(|| format!("{}: cannot create", path.display()))?;
        let abandoned = Arc::new(AtomicBool::new(false));
        Ok(Self {
            state: State::Pending(Sink {
                file: BufWriter::with_capacity(256 * 1024, file),
                abandoned: abandoned.clone(),
                position: 0,
            }),
            compressed,
            path,
            finished: false,
            abandoned,
            offset_m: [0.0; 3],
            points: 0,
        })
    }

    /// Whether no point was pushed.
    pub fn is_empty(&self) -> bool {
        self.points == 0
    }

    fn header(&self) -> anyhow::Result<las::Header> {
        let mut builder = Builder::from(Version::new(1, 2));
        let mut format = Format::new(1).map_err(|e| anyhow!("LAS point format 1: {e}"))?;
        format.is_compressed = self.compressed;
        builder.point_format = format;
        builder.date = None;
        builder.system_identifier = "scantwin".to_owned();
        builder.generating_software = format!("scantwin {}", env!("CARGO_PKG_VERSION"));
        let [x, y, z] = self.offset_m;
        let transform = |offset| Transform {
            scale: LAS_SCALE_M,
            offset,
        };
        builder.transforms = Vector {
            x: transform(x),
            y: transform(y),
            z: transform(z),
        };
        builder
            .into_header()
            .map_err(|e| anyhow!("{}: cannot build the LAS header: {e}", self.path.display()))
    }

    fn fail(&self, action: &str, err: impl fmt::Display) -> anyhow::Error {
        self.abandoned.store(true, Ordering::Relaxed);
        anyhow!("{}: {action}: {err}", self.path.display())
    }

    /// Starts the `las` writer (the header goes out) if it has not started yet.
    fn open(&mut self) -> anyhow::Result<&mut las::Writer<Sink>> {
        if matches!(self.state, State::Pending(_)) {
            let header = self.header()?;
            if let State::Pending(sink) = std::mem::replace(&mut self.state, State::Done) {
                let writer =
                    las::Writer::new(sink, header).map_err(|e| self.fail("cannot write", e))?;
                self.state = State::Open(Box::new(writer));
            }
        }
        match &mut self.state {
            State::Open(writer) => Ok(writer),
            _ => bail!("{}: the writer is finished", self.path.display()),
        }
    }

    /// Appends one point: position (m, world frame), beam time (s on the recording's
    /// clock), scan (revolution) index.
    pub fn push(&mut self, position_m: [f64; 3], time_s: f64, scan: u32) -> anyhow::Result<()> {
        if !position_m.iter().all(|c| c.is_finite()) || !time_s.is_finite() {
            bail!(
                "{}: point {} ({position_m:?} m, {time_s} s) is not finite: LAS cannot store it",
                self.path.display(),
                self.points
            );
        }
        if self.points == 0 {
            self.offset_m = position_m.map(f64::round);
        }
        let mut quantized = [0.0; 3];
        for axis in 0..3 {
            let offset = self.offset_m[axis];
            let steps = ((position_m[axis] - offset) / LAS_SCALE_M).round();
            if steps.abs() > f64::from(i32::MAX) {
                bail!(
                    "{}: point {} lies {:.0} m from the LAS offset {offset} m (axis {axis}): more than the ±214 km a 0.1 mm scale can hold",
                    self.path.display(),
                    self.points,
                    position_m[axis] - offset
                );
            }
            quantized[axis] = offset + steps * LAS_SCALE_M;
        }
        let [x, y, z] = quantized;
        let point = Point {
            x,
            y,
            z,
            return_number: 1,
            number_of_returns: 1,
            gps_time: Some(time_s),
            point_source_id: (scan & 0xffff) as u16,
            ..Point::default()
        };
        let writer = self.open()?;
        if let Err(e) = writer.write_point(point) {
            return Err(self.fail("cannot write", e));
        }
        self.points += 1;
        Ok(())
    }

    /// Closes the `las` writer (counts and bounds go into the header), flushes and syncs.
    /// Returns the number of points written.
    pub fn finish(mut self) -> anyhow::Result<u64> {
        self.open()?;
        let State::Open(writer) = std::mem::replace(&mut self.state, State::Done) else {
            bail!("{}: the writer is finished", self.path.display())
        };
        let sink = writer
            .into_inner()
            .map_err(|e| self.fail("cannot write", e))?;
        let file = sink
            .file
            .into_inner()
            .map_err(|e| self.fail("cannot write", e.into_error()))?;
        file.sync_all().map_err(|e| self.fail("cannot write", e))?;
        self.finished = true;
        Ok(self.points)
    }
}

impl Drop for LasWriter {
    fn drop(&mut self) {
        if self.finished {
            return;
        }
        // Unfinished: the `las` writer's own drop would write a header; let it write
        // into nothing (the caller removes the file).
        self.abandoned.store(true, Ordering::Relaxed);
        self.state = State::Done;
    }
}
