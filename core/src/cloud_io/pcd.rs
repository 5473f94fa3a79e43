//! [`read_pcd`]: Point Cloud Library (PCD v0.5–0.7) files into points.

use std::path::Path;

use super::error::CloudIoError;
use super::ply_reader::{Cloud, StoredPoint};

/// Whether `head` (the first bytes of a file) looks like a PCD header.
pub fn is_pcd(head: &[u8]) -> bool {
    let text = String::from_utf8_lossy(head);
    let first = text
        .lines()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .trim_start();
    first.starts_with("# .PCD") || first.starts_with("VERSION") || first.starts_with("FIELDS")
}

#[derive(Debug, Clone, Copy)]
struct Field {
    size: usize,
    kind: u8,
    count: usize,
    /// Byte offset in a binary record.
    offset: usize,
}

impl Field {
    /// The first element's value at the start of `bytes` (little-endian, as PCL writes).
    fn decode(&self, bytes: &[u8]) -> Option<f64> {
        let b = bytes.get(..self.size)?;
        Some(match (self.kind, self.size) {
            (b'F', 4) => f64::from(f32::from_le_bytes(b.try_into().ok()?)),
            (b'F', 8) => f64::from_le_bytes(b.try_into().ok()?),
            (b'I', 1) => f64::from(b[0] as i8),
            (b'U', 1) => f64::from(b[0]),
            (b'I', 2) => f64::from(i16::from_le_bytes(b.try_into().ok()?)),
            (b'U', 2) => f64::from(u16::from_le_bytes(b.try_into().ok()?)),
            (b'I', 4) => f64::from(i32::from_le_bytes(b.try_into().ok()?)),
            (b'U', 4) => f64::from(u32::from_le_bytes(b.try_into().ok()?)),
            (b'I', 8) => i64::from_le_bytes(b.try_into().ok()?) as f64,
            (b'U', 8) => u64::from_le_bytes(b.try_into().ok()?) as f64,
            _ => return None,
        })
    }
}

/// Reads a whole PCD file: `DATA ascii`, `binary` or `binary_compressed` (LZF), fields
/// `x`, `y`, `z` of any numeric type among any others; `time` and `scan` when present.
/// Points with a non-finite coordinate (PCL's "no return" of organised clouds) are kept
/// as they are; `measure` drops them. Errors name the file and what is wrong, in one line.
pub fn read_pcd(path: impl AsRef<Path>) -> Result<Cloud, CloudIoError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| CloudIoError::Io {
        path: path.to_owned(),
        action: "cannot read",
        source,
    })?;
    parse_pcd(&bytes, path)
}

fn parse_pcd(bytes: &[u8], path: &Path) -> Result<Cloud, CloudIoError> {
    let bad = |line: usize, reason: String| CloudIoError::BadHeader {
        path: path.to_owned(),
        line,
        reason,
    };
    let missing = |what: String| CloudIoError::Missing {
        path: path.to_owned(),
        what,
    };
    let mut names: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut kinds: Vec<u8> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let (mut width, mut height, mut points) = (None, None, None);
    let mut at = 0usize;
    let mut line_no = 0usize;
    let data = loop {
        line_no += 1;
        let Some(end) = bytes[at..].iter().position(|&b| b == b'\n') else {
            return Err(bad(
                line_no,
                "file ends inside the header (no DATA line)".to_owned(),
            ));
        };
        let line = std::str::from_utf8(&bytes[at..at + end])
            .map_err(|_| bad(line_no, "not UTF-8 text".to_owned()))?
            .trim();
        at += end + 1;
        let words: Vec<&str> = line.split_whitespace().collect();
        let numbers = |words: &[&str]| -> Result<Vec<usize>, CloudIoError> {
            words
                .iter()
                .map(|w| {
                    w.parse()
                        .map_err(|_| bad(line_no, format!("`{w}` is not a whole number")))
                })
                .collect()
        };
        match words.as_slice() {
            [] => {}
            [first, ..] if first.starts_with('#') => {}
            ["VERSION", ..] | ["VIEWPOINT", ..] => {}
            ["FIELDS", rest @ ..] => names = rest.iter().map(|s| (*s).to_owned()).collect(),
            ["SIZE", rest @ ..] => sizes = numbers(rest)?,
            ["TYPE", rest @ ..] => {
                kinds = rest
                    .iter()
                    .map(|t| match *t {
                        "F" | "I" | "U" => Ok(t.as_bytes()[0]),
                        other => Err(bad(line_no, format!("unknown TYPE `{other}`"))),
                    })
                    .collect::<Result<_, _>>()?;
            }
            ["COUNT", rest @ ..] => counts = numbers(rest)?,
            ["WIDTH", w] => width = Some(numbers(&[*w])?[0]),
            ["HEIGHT", h] => height = Some(numbers(&[*h])?[0]),
            ["POINTS", n] => points = Some(numbers(&[*n])?[0]),
            ["DATA", kind] => break (*kind).to_owned(),
            _ => return Err(bad(line_no, format!("unexpected `{line}`"))),
        }
    };
    if counts.is_empty() {
        counts = vec![1; names.len()];
    }
    if names.is_empty()
        || sizes.len() != names.len()
        || kinds.len() != names.len()
        || counts.len() != names.len()
    {
        return Err(missing(format!(
            "FIELDS ({}), SIZE ({}), TYPE ({}) and COUNT ({}) differ in length",
            names.len(),
            sizes.len(),
            kinds.len(),
            counts.len()
        )));
    }
    let points = match (points, width, height) {
        (Some(n), _, _) => n,
        (None, Some(w), h) => w * h.unwrap_or(1),
        _ => return Err(missing("no POINTS (nor WIDTH) line".to_owned())),
    };
    let mut offset = 0;
    let mut fields = Vec::with_capacity(names.len());
    for i in 0..names.len() {
        let field = Field {
            size: sizes[i],
            kind: kinds[i],
            count: counts[i],
            offset,
        };
        if field.decode(&[0; 8]).is_none() {
            return Err(missing(format!(
                "field `{}`: TYPE {} of SIZE {} is not a number type",
                names[i], kinds[i] as char, sizes[i]
            )));
        }
        offset += field.size * field.count;
        fields.push(field);
    }
    let record = offset;
    let find = |name: &str| names.iter().position(|n| n == name);
    let mut xyz = [0usize; 3];
    for (slot, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
        *slot = find(name).ok_or_else(|| {
            missing(format!(
                "no field `{name}` (FIELDS {})",
                if names.is_empty() {
                    "none".to_owned()
                } else {
                    names.join(" ")
                }
            ))
        })?;
    }
    let (time, scan) = (find("time"), find("scan"));
    let point_from = |value: &dyn Fn(usize) -> f64| StoredPoint {
        position_m: xyz.map(|i| value(i) as f32),
        time_s: time.map_or(0.0, value),
        scan: scan.map_or(0, |i| value(i) as u32),
    };
    let truncated = |found: usize| CloudIoError::Truncated {
        path: path.to_owned(),
        expected: points as u64,
        found: found as u64,
    };
    let body = &bytes[at..];
    let mut cloud = Vec::with_capacity(points.min(1 << 26));
    match data.as_str() {
        "ascii" => {
            let mut lines = std::str::from_utf8(body)
                .map_err(|_| missing("DATA ascii: the data is not text".to_owned()))?
                .lines()
                .filter(|l| !l.trim().is_empty());
            for index in 0..points {
                let line = lines.next().ok_or_else(|| truncated(index))?;
                let words: Vec<&str> = line.split_whitespace().collect();
                // Each field's first element: its position among the words.
                let mut first = Vec::with_capacity(fields.len());
                let mut word = 0;
                for f in &fields {
                    first.push(word);
                    word += f.count;
                }
                if words.len() < word {
                    return Err(CloudIoError::BadValue {
                        path: path.to_owned(),
                        element: "point".to_owned(),
                        index: index as u64,
                        reason: format!("{} values, the fields need {word}", words.len()),
                    });
                }
                let mut values = vec![0.0; fields.len()];
                for (i, slot) in values.iter_mut().enumerate() {
                    let w = words[first[i]];
                    *slot = w.parse().map_err(|_| CloudIoError::BadValue {
                        path: path.to_owned(),
                        element: "point".to_owned(),
                        index: index as u64,
                        reason: format!("{} `{w}` is not a number", names[i]),
                    })?;
                }
                cloud.push(point_from(&|i| values[i]));
            }
        }
        "binary" => {
            for index in 0..points {
                let Some(r) = body.get(index * record..(index + 1) * record) else {
                    return Err(truncated(index));
                };
                cloud.push(point_from(&|i| {
                    fields[i].decode(&r[fields[i].offset..]).unwrap_or(f64::NAN)
                }));
            }
        }
        "binary_compressed" => {
            let word = |k: usize| {
                body.get(4 * k..4 * k + 4)
                    .and_then(|b| b.try_into().ok())
                    .map(u32::from_le_bytes)
            };
            let (Some(compressed), Some(raw)) = (word(0), word(1)) else {
                return Err(truncated(0));
            };
            let compressed = body
                .get(8..8 + compressed as usize)
                .ok_or_else(|| truncated(0))?;
            let raw_len = raw as usize;
            if raw_len != record * points {
                return Err(missing(format!(
                    "DATA binary_compressed: {raw_len} bytes uncompressed, the fields of {points} points need {}",
                    record * points
                )));
            }
            let columns = lzf_decompress(compressed, raw_len).ok_or_else(|| {
                missing("DATA binary_compressed: the LZF data is corrupt".to_owned())
            })?;
            // Column-major: every point's value of field 0, then field 1, …
            let starts: Vec<usize> = fields.iter().map(|f| f.offset * points).collect();
            for index in 0..points {
                cloud.push(point_from(&|i| {
                    let f = &fields[i];
                    let at = starts[i] + index * f.size * f.count;
                    f.decode(&columns[at..]).unwrap_or(f64::NAN)
                }));
            }
        }
        other => {
            return Err(missing(format!(
                "DATA `{other}` is not supported: scantwin reads ascii, binary and binary_compressed"
            )));
        }
    }
    Ok(Cloud { points: cloud })
}

/// LZF (liblzf's format, which PCL's `binary_compressed` uses) into exactly `len` bytes;
/// `None` when the data is corrupt.
fn lzf_decompress(input: &[u8], len: usize) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(len);
    let mut ip = 0;
    while ip < input.len() {
        let ctrl = usize::from(input[ip]);
        ip += 1;
        if ctrl < 32 {
            let run = ctrl + 1;
            out.extend_from_slice(input.get(ip..ip + run)?);
            ip += run;
        } else {
            let mut run = ctrl >> 5;
            if run == 7 {
                run += usize::from(*input.get(ip)?);
                ip += 1;
            }
            let back = ((ctrl & 0x1f) << 8) + usize::from(*input.get(ip)?) + 1;
            ip += 1;
            let from = out.len().checked_sub(back)?;
            for k in 0..run + 2 {
                out.push(out[from + k]);
            }
        }
        if out.len() > len {
            return None;
        }
    }
    (out.len() == len).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &[u8]) -> Result<Cloud, CloudIoError> {
        parse_pcd(text, Path::new("c.pcd"))
    }

    const HEAD: &str = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 8 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n";

    #[test]
    fn ascii_binary_and_compressed_read_alike() {
        let want = [[1.5f32, -2.0, 0.25], [3.0, 4.5, -1.0]];
        let ascii = format!("{HEAD}DATA ascii\n1.5 -2 0.25 7\n3 4.5 -1 8\n");
        let mut binary = format!("{HEAD}DATA binary\n").into_bytes();
        let mut columns: [Vec<u8>; 4] = Default::default();
        for (i, p) in want.iter().enumerate() {
            let fields = [
                p[0].to_le_bytes().to_vec(),
                f64::from(p[1]).to_le_bytes().to_vec(),
                p[2].to_le_bytes().to_vec(),
                (7 + i as u32).to_le_bytes().to_vec(),
            ];
            for (c, f) in columns.iter_mut().zip(&fields) {
                binary.extend_from_slice(f);
                c.extend_from_slice(f);
            }
        }
        // LZF literal runs only (a valid stream): ctrl = run − 1, then the bytes.
        let raw: Vec<u8> = columns.concat();
        let mut lzf = Vec::new();
        for chunk in raw.chunks(32) {
            lzf.push(chunk.len() as u8 - 1);
            lzf.extend_from_slice(chunk);
        }
        let mut compressed = format!("{HEAD}DATA binary_compressed\n").into_bytes();
        compressed.extend_from_slice(&(lzf.len() as u32).to_le_bytes());
        compressed.extend_from_slice(&(raw.len() as u32).to_le_bytes());
        compressed.extend_from_slice(&lzf);
        for file in [ascii.into_bytes(), binary, compressed] {
            let cloud = parse(&file).unwrap();
            let got: Vec<[f32; 3]> = cloud.points.iter().map(|p| p.position_m).collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn lzf_back_references_copy_overlapping_runs() {
        // "abc" literal, then a back-reference of 6 bytes at distance 3: "abcabcabc".
        let input = [2, b'a', b'b', b'c', (4 << 5) as u8, 2];
        assert_eq!(lzf_decompress(&input, 9).unwrap(), b"abcabcabc");
        assert!(lzf_decompress(&input, 8).is_none());
        assert!(lzf_decompress(&[(1 << 5) as u8, 5], 3).is_none());
    }

    #[test]
    fn what_a_pcd_lacks_is_named() {
        let err = |text: &str| parse(text.as_bytes()).unwrap_err().to_string();
        assert_eq!(
            err("FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 0\nDATA ascii\n"),
            "c.pcd: no field `z` (FIELDS x y)"
        );
        assert_eq!(
            err("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_zipped\n"),
            "c.pcd: DATA `binary_zipped` is not supported: scantwin reads ascii, binary and binary_compressed"
        );
        assert!(
            err("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n")
                .contains("truncated: header declares 2 points, data holds 1")
        );
        assert!(
            err("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n")
                .contains("differ in length")
        );
        assert!(err("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n").contains("no DATA line"));
        assert!(is_pcd(HEAD.as_bytes()));
        assert!(!is_pcd(b"ply\nformat ascii 1.0\n"));
    }
}
