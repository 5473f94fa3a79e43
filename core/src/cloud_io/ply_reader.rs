//! [`PlyReader`] and [`read_ply`]: scantwin's own PLY files back into points.

use std::fs::File;
use std::io::{BufRead, BufReader, ErrorKind, Read};
use std::path::{Path, PathBuf};

use super::error::CloudIoError;
use super::layout::{LAYOUT_TEXT, PLY_FORMAT, POINT_SIZE, VERTEX_PROPERTIES, canonical_type};

/// Longest header read before giving up (a binary file without newlines stops here).
const MAX_HEADER_BYTES: usize = 64 * 1024;

/// One point of a cloud.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CloudPoint {
    /// Position in the world frame, m.
    pub position_m: [f32; 3],
    /// Beam time, s on the recording's clock (`stamp_ns × 1e-9`).
    pub time_s: f64,
    /// Index of the lidar revolution the point was measured in.
    pub scan: u32,
}

/// A whole cloud in memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cloud {
    /// The points, in file order.
    pub points: Vec<CloudPoint>,
}

/// Reads a whole PLY file written by [`super::PlyWriter`].
pub fn read_ply(path: impl AsRef<Path>) -> Result<Cloud, CloudIoError> {
    let reader = PlyReader::open(path)?;
    let mut points = Vec::with_capacity(usize::try_from(reader.len()).unwrap_or(0).min(1 << 26));
    for point in reader {
        points.push(point?);
    }
    Ok(Cloud { points })
}

/// Streams the points of a PLY file with scantwin's layout
/// (`binary_little_endian 1.0`, one element `vertex` with `float x, float y, float z,
/// double time, uint scan`; `float32`/`float64`/`uint32` are accepted as the same types).
///
/// The header is checked on open: not PLY, ASCII or big-endian PLY, and other layouts
/// are errors naming the file. A file whose data stops short of the declared count yields
/// its complete points, then [`CloudIoError::Truncated`]; bytes after the last point give
/// [`CloudIoError::TrailingData`] as the last item.
#[derive(Debug)]
pub struct PlyReader<R: BufRead = BufReader<File>> {
    source: R,
    path: PathBuf,
    points: u64,
    read: u64,
    done: bool,
}

impl PlyReader<BufReader<File>> {
    /// Opens `path` and checks its header.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, CloudIoError> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|source| CloudIoError::Io {
            path: path.to_owned(),
            action: "cannot open",
            source,
        })?;
        Self::new(BufReader::with_capacity(256 * 1024, file), path)
    }
}

impl<R: BufRead> PlyReader<R> {
    /// Reads and checks the header from `source`; `name` names it in errors.
    pub fn new(mut source: R, name: impl Into<PathBuf>) -> Result<Self, CloudIoError> {
        let path = name.into();
        let points = read_header(&mut source, &path)?;
        Ok(Self {
            source,
            path,
            points,
            read: 0,
            done: false,
        })
    }

    /// Points the header declares.
    pub fn len(&self) -> u64 {
        self.points
    }

    /// Whether the header declares no points.
    pub fn is_empty(&self) -> bool {
        self.points == 0
    }

    fn io_error(&self, source: std::io::Error) -> CloudIoError {
        CloudIoError::Io {
            path: self.path.clone(),
            action: "cannot read",
            source,
        }
    }
}

impl<R: BufRead> Iterator for PlyReader<R> {
    type Item = Result<CloudPoint, CloudIoError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        if self.read == self.points {
            self.done = true;
            let mut byte = [0u8; 1];
            return match read_full(&mut self.source, &mut byte) {
                Ok(0) => None,
                Ok(_) => Some(Err(CloudIoError::TrailingData {
                    path: self.path.clone(),
                    points: self.points,
                })),
                Err(e) => Some(Err(self.io_error(e))),
            };
        }
        let mut record = [0u8; POINT_SIZE];
        match read_full(&mut self.source, &mut record) {
            Ok(POINT_SIZE) => {}
            Ok(_) => {
                self.done = true;
                return Some(Err(CloudIoError::Truncated {
                    path: self.path.clone(),
                    expected: self.points,
                    found: self.read,
                }));
            }
            Err(e) => {
                self.done = true;
                return Some(Err(self.io_error(e)));
            }
        }
        self.read += 1;
        let f32_at =
            |i: usize| f32::from_le_bytes([record[i], record[i + 1], record[i + 2], record[i + 3]]);
        let mut time = [0u8; 8];
        time.copy_from_slice(&record[12..20]);
        Some(Ok(CloudPoint {
            position_m: [f32_at(0), f32_at(4), f32_at(8)],
            time_s: f64::from_le_bytes(time),
            scan: u32::from_le_bytes([record[20], record[21], record[22], record[23]]),
        }))
    }
}

/// Reads until `buf` is full or the end; returns the bytes read.
fn read_full(source: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match source.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

struct Element {
    name: String,
    count: u64,
    properties: Vec<(String, String)>,
}

/// Parses the header; returns the vertex count.
fn read_header(source: &mut impl BufRead, path: &Path) -> Result<u64, CloudIoError> {
    let bad = |line: usize, reason: String| CloudIoError::BadHeader {
        path: path.to_owned(),
        line,
        reason,
    };
    let mut consumed = 0usize;
    let mut format_seen = false;
    let mut elements: Vec<Element> = Vec::new();
    let mut line_no = 0usize;
    loop {
        line_no += 1;
        let mut raw = Vec::new();
        let limit = (MAX_HEADER_BYTES - consumed) as u64;
        source
            .by_ref()
            .take(limit)
            .read_until(b'\n', &mut raw)
            .map_err(|source| CloudIoError::Io {
                path: path.to_owned(),
                action: "cannot read",
                source,
            })?;
        consumed += raw.len();
        let complete = raw.last() == Some(&b'\n');
        let text = std::str::from_utf8(&raw)
            .ok()
            .map(|t| t.trim_end_matches(['\n', '\r']));
        if line_no == 1 {
            if text != Some("ply") || !complete {
                return Err(CloudIoError::NotPly {
                    path: path.to_owned(),
                });
            }
            continue;
        }
        if !complete {
            return Err(bad(
                line_no,
                if consumed >= MAX_HEADER_BYTES {
                    format!("no end_header in the first {MAX_HEADER_BYTES} bytes")
                } else {
                    "file ends inside the header".to_owned()
                },
            ));
        }
        let Some(text) = text else {
            return Err(bad(line_no, "not UTF-8 text".to_owned()));
        };
        let words: Vec<&str> = text.split_whitespace().collect();
        match words.as_slice() {
            ["format", format @ ..] => {
                let format = format.join(" ");
                if format != PLY_FORMAT {
                    return Err(CloudIoError::UnsupportedFormat {
                        format,
                        path: path.to_owned(),
                    });
                }
                format_seen = true;
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count = count.parse().map_err(|_| {
                    bad(line_no, format!("element count `{count}` is not a number"))
                })?;
                elements.push(Element {
                    name: (*name).to_owned(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", rest @ ..] if rest.len() >= 2 => {
                let Some(element) = elements.last_mut() else {
                    return Err(bad(line_no, "property before any element".to_owned()));
                };
                let (ty, name) = rest.split_at(rest.len() - 1);
                let ty = match ty {
                    [single] => canonical_type(single).to_owned(),
                    list => list.join(" "),
                };
                element.properties.push((ty, name[0].to_owned()));
            }
            ["end_header"] => {
                if !format_seen {
                    return Err(bad(line_no, "no format line before end_header".to_owned()));
                }
                return check_layout(&elements, path);
            }
            _ => return Err(bad(line_no, format!("unexpected `{text}`"))),
        }
    }
}

fn check_layout(elements: &[Element], path: &Path) -> Result<u64, CloudIoError> {
    if let [vertex] = elements
        && vertex.name == "vertex"
        && vertex.properties.len() == VERTEX_PROPERTIES.len()
        && vertex
            .properties
            .iter()
            .zip(VERTEX_PROPERTIES)
            .all(|((ty, name), (want_ty, want_name))| ty == want_ty && name == want_name)
    {
        return Ok(vertex.count);
    }
    let found = elements
        .iter()
        .map(|e| {
            let properties: Vec<String> = e
                .properties
                .iter()
                .map(|(ty, name)| format!("{ty} {name}"))
                .collect();
            format!("{} {}: {}", e.name, e.count, properties.join(", "))
        })
        .collect::<Vec<_>>()
        .join("; ");
    Err(CloudIoError::WrongLayout {
        path: path.to_owned(),
        found,
        expected: LAYOUT_TEXT,
    })
}
