//! [`PlyReader`] and [`read_ply`]: PLY point clouds — scantwin's own and other tools' —
//! back into points.

use std::fs::File;
use std::io::{BufRead, BufReader, ErrorKind, Read};
use std::path::{Path, PathBuf};

use super::error::CloudIoError;

/// Longest header read before giving up (a binary file without newlines stops here).
const MAX_HEADER_BYTES: usize = 64 * 1024;

/// One point of a stored cloud, as a file holds it (scantwin's PLY, or another tool's
/// PLY, PCD or LAS): `f32` positions (half the memory of a [`crate::assemble::CloudPoint`]
/// for the large clouds that are read back to be measured) and the beam time in seconds
/// as foreign files give it, without the assembled point's beam index.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StoredPoint {
    /// Position in the world frame, m.
    pub position_m: [f32; 3],
    /// Beam time, s on the recording's clock (`stamp_ns × 1e-9`); 0 for clouds without.
    pub time_s: f64,
    /// Index of the lidar revolution the point was measured in; 0 for clouds without.
    pub scan: u32,
}

/// A whole cloud in memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cloud {
    /// The points, in file order.
    pub points: Vec<StoredPoint>,
}

/// Reads a whole PLY file (see [`PlyReader`] for what it accepts).
pub fn read_ply(path: impl AsRef<Path>) -> Result<Cloud, CloudIoError> {
    let reader = PlyReader::open(path)?;
    let mut points = Vec::with_capacity(usize::try_from(reader.len()).unwrap_or(0).min(1 << 26));
    for point in reader {
        points.push(point?);
    }
    Ok(Cloud { points })
}

/// A PLY scalar type (`char`/`int8` … `double`/`float64`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// The value at the start of `bytes` (at least [`Scalar::size`] long).
    fn decode(self, bytes: &[u8], big_endian: bool) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let mut b = [0u8; $n];
                b.copy_from_slice(&bytes[..$n]);
                if big_endian {
                    <$t>::from_be_bytes(b) as f64
                } else {
                    <$t>::from_le_bytes(b) as f64
                }
            }};
        }
        match self {
            Self::I8 => f64::from(bytes[0] as i8),
            Self::U8 => f64::from(bytes[0]),
            Self::I16 => num!(i16, 2),
            Self::U16 => num!(u16, 2),
            Self::I32 => num!(i32, 4),
            Self::U32 => num!(u32, 4),
            Self::F32 => num!(f32, 4),
            Self::F64 => num!(f64, 8),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PropertyType {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<(PropertyType, String)>,
}

impl Element {
    /// Bytes of one binary record, when every property is a scalar.
    fn fixed_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .map(|(ty, _)| match ty {
                PropertyType::Scalar(s) => Some(s.size()),
                PropertyType::List { .. } => None,
            })
            .sum()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

/// Which vertex properties become a [`StoredPoint`]'s fields: their indices.
#[derive(Debug, Clone, Copy)]
struct Fields {
    xyz: [usize; 3],
    time: Option<usize>,
    scan: Option<usize>,
}

/// Streams the vertices of a PLY file as [`StoredPoint`]s.
///
/// - **Encodings**: `ascii`, `binary_little_endian` and `binary_big_endian` (version 1.0).
/// - **Properties**: `x`, `y`, `z` of the element `vertex`, of any scalar type (`float`,
///   `double`, the integer types, and their `float32`/`uint8`… names), in any order
///   among any other properties; `time` and `scan` (scantwin's beam time and revolution)
///   when present, else 0. Other properties, list properties (`vertex_indices` of faces,
///   or lists inside the vertex) and other elements before or after the vertices are
///   skipped. scantwin's own layout (`float x y z`, `double time`, `uint scan`) is read
///   at the same speed as before any of that.
/// - **Errors**, each naming the file: not PLY, an unknown encoding, a malformed header
///   line (with its number), no `element vertex`, a missing `x`/`y`/`z` or one that is a
///   list where a scalar is needed, an ASCII value that is not a number (with the
///   vertex). A file whose data stops short of the declared count yields its complete
///   points, then [`CloudIoError::Truncated`]; in binary files whose last element is the
///   vertices, bytes after the last one give [`CloudIoError::TrailingData`] as the last
///   item (an unfinished scantwin file, whose header says 0 points, reads so).
#[derive(Debug)]
pub struct PlyReader<R: BufRead = BufReader<File>> {
    source: R,
    path: PathBuf,
    encoding: Encoding,
    vertex: Element,
    fields: Fields,
    /// Bytes of a binary vertex record without lists, and each property's offset in it.
    fixed: Option<(usize, Vec<usize>)>,
    /// Elements before the vertices, not yet skipped.
    before: Vec<Element>,
    /// Whether the vertices are the last element (trailing bytes are then an error).
    vertex_is_last: bool,
    record: Vec<u8>,
    values: Vec<f64>,
    tokens: AsciiTokens,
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
        let (encoding, mut elements) = read_header(&mut source, &path)?;
        let Some(at) = elements.iter().position(|e| e.name == "vertex") else {
            return Err(CloudIoError::Missing {
                path,
                what: "no `element vertex`: not a point cloud".to_owned(),
            });
        };
        let vertex_is_last = at + 1 == elements.len();
        let vertex = elements.remove(at);
        elements.truncate(at);
        let fields = find_fields(&vertex, &path)?;
        let fixed = (encoding != Encoding::Ascii)
            .then(|| {
                let size = vertex.fixed_size()?;
                let mut offset = 0;
                let offsets = vertex
                    .properties
                    .iter()
                    .map(|(ty, _)| {
                        let at = offset;
                        if let PropertyType::Scalar(s) = ty {
                            offset += s.size();
                        }
                        at
                    })
                    .collect();
                Some((size, offsets))
            })
            .flatten();
        Ok(Self {
            source,
            path,
            encoding,
            vertex,
            fields,
            fixed,
            before: elements,
            vertex_is_last,
            record: Vec::new(),
            values: Vec::new(),
            tokens: AsciiTokens::default(),
            read: 0,
            done: false,
        })
    }

    /// Points the header declares.
    pub fn len(&self) -> u64 {
        self.vertex.count
    }

    /// Whether the header declares no points.
    pub fn is_empty(&self) -> bool {
        self.vertex.count == 0
    }

    fn io_error(&self, source: std::io::Error) -> CloudIoError {
        CloudIoError::Io {
            path: self.path.clone(),
            action: "cannot read",
            source,
        }
    }

    fn truncated(&self) -> CloudIoError {
        CloudIoError::Truncated {
            path: self.path.clone(),
            expected: self.vertex.count,
            found: self.read,
        }
    }

    /// Skips the elements before the vertices (comments, materials…).
    fn skip_before(&mut self) -> Result<(), CloudIoError> {
        for element in std::mem::take(&mut self.before) {
            for _ in 0..element.count {
                if !self.read_record(&element, &mut Vec::new())? {
                    return Err(CloudIoError::Missing {
                        path: self.path.clone(),
                        what: format!(
                            "data ends inside element `{}`, before the vertices",
                            element.name
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Reads one record of `element`, each scalar's value into `values` (a list gives
    /// NaN); `false` at the end of the data.
    fn read_record(
        &mut self,
        element: &Element,
        values: &mut Vec<f64>,
    ) -> Result<bool, CloudIoError> {
        values.clear();
        let big_endian = self.encoding == Encoding::BinaryBigEndian;
        for (ty, name) in &element.properties {
            match self.encoding {
                Encoding::Ascii => {
                    let mut number = |what: &str| -> Result<Option<f64>, CloudIoError> {
                        let token = self
                            .tokens
                            .next(&mut self.source)
                            .map_err(|e| io_error(&self.path, e))?;
                        let Some(token) = token else { return Ok(None) };
                        token
                            .parse::<f64>()
                            .map(Some)
                            .map_err(|_| CloudIoError::BadValue {
                                path: self.path.clone(),
                                element: element.name.clone(),
                                index: self.read,
                                reason: format!("{what} `{token}` is not a number"),
                            })
                    };
                    match ty {
                        PropertyType::Scalar(_) => match number(name)? {
                            Some(v) => values.push(v),
                            None => return Ok(false),
                        },
                        PropertyType::List { .. } => {
                            let Some(n) = number(name)? else {
                                return Ok(false);
                            };
                            for _ in 0..(n.max(0.0) as u64) {
                                if number(name)?.is_none() {
                                    return Ok(false);
                                }
                            }
                            values.push(f64::NAN);
                        }
                    }
                }
                _ => {
                    let scalar = match ty {
                        PropertyType::Scalar(s) => *s,
                        PropertyType::List { count, .. } => *count,
                    };
                    let mut buf = [0u8; 8];
                    let size = scalar.size();
                    if read_full(&mut self.source, &mut buf[..size])
                        .map_err(|e| io_error(&self.path, e))?
                        < size
                    {
                        return Ok(false);
                    }
                    let value = scalar.decode(&buf, big_endian);
                    match ty {
                        PropertyType::Scalar(_) => values.push(value),
                        PropertyType::List { item, .. } => {
                            let bytes = value.max(0.0) as u64 * item.size() as u64;
                            let skipped = std::io::copy(
                                &mut self.source.by_ref().take(bytes),
                                &mut std::io::sink(),
                            )
                            .map_err(|e| io_error(&self.path, e))?;
                            if skipped < bytes {
                                return Ok(false);
                            }
                            values.push(f64::NAN);
                        }
                    }
                }
            }
        }
        Ok(true)
    }

    fn point_from(&self, value: impl Fn(usize) -> f64) -> StoredPoint {
        let [x, y, z] = self.fields.xyz.map(&value);
        StoredPoint {
            position_m: [x as f32, y as f32, z as f32],
            time_s: self.fields.time.map_or(0.0, &value),
            // `as` saturates: a negative or huge index cannot wrap.
            scan: self.fields.scan.map_or(0, |i| value(i) as u32),
        }
    }

    fn next_point(&mut self) -> Result<Option<StoredPoint>, CloudIoError> {
        if !self.before.is_empty() {
            self.skip_before()?;
        }
        if let Some((size, offsets)) = &self.fixed {
            let size = *size;
            self.record.resize(size, 0);
            let got = read_full(&mut self.source, &mut self.record)
                .map_err(|e| io_error(&self.path, e))?;
            if got < size {
                return Err(self.truncated());
            }
            let big_endian = self.encoding == Encoding::BinaryBigEndian;
            let record = &self.record;
            let properties = &self.vertex.properties;
            let value = |i: usize| match properties[i].0 {
                PropertyType::Scalar(s) => s.decode(&record[offsets[i]..], big_endian),
                PropertyType::List { .. } => f64::NAN,
            };
            return Ok(Some(self.point_from(value)));
        }
        // Taken out for the call (the record is read through `self`), then put back.
        let vertex = std::mem::replace(
            &mut self.vertex,
            Element {
                name: String::new(),
                count: 0,
                properties: Vec::new(),
            },
        );
        let mut values = std::mem::take(&mut self.values);
        let complete = self.read_record(&vertex, &mut values);
        self.vertex = vertex;
        let point = match complete {
            Ok(true) => Ok(Some(self.point_from(|i| values[i]))),
            Ok(false) => Err(self.truncated()),
            Err(e) => Err(e),
        };
        self.values = values;
        point
    }
}

impl<R: BufRead> Iterator for PlyReader<R> {
    type Item = Result<StoredPoint, CloudIoError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        if self.read == self.vertex.count {
            self.done = true;
            if self.encoding == Encoding::Ascii || !self.vertex_is_last {
                return None;
            }
            let mut byte = [0u8; 1];
            return match read_full(&mut self.source, &mut byte) {
                Ok(0) => None,
                Ok(_) => Some(Err(CloudIoError::TrailingData {
                    path: self.path.clone(),
                    points: self.vertex.count,
                })),
                Err(e) => Some(Err(self.io_error(e))),
            };
        }
        match self.next_point() {
            Ok(Some(point)) => {
                self.read += 1;
                Some(Ok(point))
            }
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

fn io_error(path: &Path, source: std::io::Error) -> CloudIoError {
    CloudIoError::Io {
        path: path.to_owned(),
        action: "cannot read",
        source,
    }
}

/// The whitespace-separated words of an ASCII body, line by line.
#[derive(Debug, Default)]
struct AsciiTokens {
    line: String,
    at: usize,
}

impl AsciiTokens {
    fn next(&mut self, source: &mut impl BufRead) -> std::io::Result<Option<String>> {
        loop {
            let rest = &self.line[self.at..];
            let trimmed = rest.trim_start();
            if !trimmed.is_empty() {
                let start = self.at + (rest.len() - trimmed.len());
                let end = trimmed
                    .find(char::is_whitespace)
                    .map_or(self.line.len(), |n| start + n);
                self.at = end;
                return Ok(Some(self.line[start..end].to_owned()));
            }
            self.line.clear();
            self.at = 0;
            if source.read_line(&mut self.line)? == 0 {
                return Ok(None);
            }
        }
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

/// `x`, `y`, `z` (required, scalar) and `time`, `scan` (optional, scalar) of the vertex.
fn find_fields(vertex: &Element, path: &Path) -> Result<Fields, CloudIoError> {
    let find = |name: &str, required: bool| -> Result<Option<usize>, CloudIoError> {
        match vertex.properties.iter().position(|(_, n)| n == name) {
            None if required => Err(CloudIoError::Missing {
                path: path.to_owned(),
                what: format!(
                    "element vertex has no property `{name}` (it has: {})",
                    property_names(vertex)
                ),
            }),
            None => Ok(None),
            Some(i) => match vertex.properties[i].0 {
                PropertyType::Scalar(_) => Ok(Some(i)),
                PropertyType::List { .. } => Err(CloudIoError::Missing {
                    path: path.to_owned(),
                    what: format!(
                        "property `{name}` of element vertex is a list: a scalar is needed"
                    ),
                }),
            },
        }
    };
    let mut xyz = [0; 3];
    for (slot, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
        *slot = find(name, true)?.unwrap_or(0);
    }
    Ok(Fields {
        xyz,
        time: find("time", false)?,
        scan: find("scan", false)?,
    })
}

fn property_names(element: &Element) -> String {
    if element.properties.is_empty() {
        return "none".to_owned();
    }
    element
        .properties
        .iter()
        .map(|(_, n)| n.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parses the header; returns the encoding and the elements.
fn read_header(
    source: &mut impl BufRead,
    path: &Path,
) -> Result<(Encoding, Vec<Element>), CloudIoError> {
    let bad = |line: usize, reason: String| CloudIoError::BadHeader {
        path: path.to_owned(),
        line,
        reason,
    };
    let mut consumed = 0usize;
    let mut encoding = None;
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
            .map_err(|e| io_error(path, e))?;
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
            ["format", format, version] => {
                encoding = Some(match (*format, *version) {
                    ("ascii", "1.0") => Encoding::Ascii,
                    ("binary_little_endian", "1.0") => Encoding::BinaryLittleEndian,
                    ("binary_big_endian", "1.0") => Encoding::BinaryBigEndian,
                    _ => {
                        return Err(CloudIoError::UnsupportedFormat {
                            format: format!("{format} {version}"),
                            path: path.to_owned(),
                        });
                    }
                });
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
            ["property", rest @ ..] => {
                let Some(element) = elements.last_mut() else {
                    return Err(bad(line_no, "property before any element".to_owned()));
                };
                let scalar = |name: &str| {
                    Scalar::parse(name)
                        .ok_or_else(|| bad(line_no, format!("unknown property type `{name}`")))
                };
                let property = match rest {
                    ["list", count, item, name] => (
                        PropertyType::List {
                            count: scalar(count)?,
                            item: scalar(item)?,
                        },
                        (*name).to_owned(),
                    ),
                    [ty, name] if *ty != "list" => {
                        (PropertyType::Scalar(scalar(ty)?), (*name).to_owned())
                    }
                    _ => return Err(bad(line_no, format!("unexpected `{text}`"))),
                };
                element.properties.push(property);
            }
            ["end_header"] => {
                let Some(encoding) = encoding else {
                    return Err(bad(line_no, "no format line before end_header".to_owned()));
                };
                return Ok((encoding, elements));
            }
            _ => return Err(bad(line_no, format!("unexpected `{text}`"))),
        }
    }
}
