//! A small CDR codec: the subset of XCDR1 little-endian that ROS 2 messages use.
//!
//! A serialised message opens with the 4-byte encapsulation header `00 01 00 00`
//! (representation `CDR_LE`, options 0). Every primitive is aligned to its own size
//! (1, 2, 4 or 8 bytes), counted from the first byte *after* that header; padding bytes
//! are zero. A string is a `u32` length that counts the terminating NUL, the bytes and the
//! NUL. A sequence (`T[]`) is a `u32` element count and the elements; a fixed array
//! (`T[9]`) is the elements alone.

use thiserror::Error;

/// The encapsulation header of XCDR1 little-endian (`CDR_LE`).
pub const ENCAPSULATION_CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// What can go wrong turning a message into CDR bytes or back.
///
/// Offsets count bytes from the start of the serialised message, header included.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CdrError {
    /// The message ended before a field did.
    #[error("message ends at byte {available}, but a field needs bytes up to {needed}")]
    Truncated {
        /// The end of the field that did not fit.
        needed: usize,
        /// The message's length.
        available: usize,
    },
    /// The encapsulation header is not `00 01 00 00` (only XCDR1 little-endian is read).
    #[error(
        "encapsulation header {found:02x?} is not CDR little-endian (00 01 00 00); \
         only XCDR1 little-endian is supported"
    )]
    UnsupportedEncapsulation {
        /// The first bytes of the message (up to 4).
        found: Vec<u8>,
    },
    /// A string is not NUL-terminated UTF-8.
    #[error("string at byte {offset} is not NUL-terminated UTF-8")]
    BadString {
        /// Where the string's length field starts.
        offset: usize,
    },
    /// A sequence claims more elements than the rest of the message can hold.
    #[error("sequence at byte {offset} claims {count} elements, more than the message holds")]
    SequenceTooLong {
        /// Where the sequence's count field starts.
        offset: usize,
        /// The claimed element count.
        count: u32,
    },
    /// A time stamp does not fit `builtin_interfaces/Time` (0 ≤ seconds ≤ 2³¹ − 1).
    #[error("stamp {stamp_ns} ns does not fit builtin_interfaces/Time (0 to 2^31 - 1 s)")]
    StampOutOfRange {
        /// The stamp, ns.
        stamp_ns: i64,
    },
    /// The bytes decode, but the message's content does not fit scantwin's type.
    #[error("{reason}")]
    Content {
        /// What is wrong, e.g. "joint `left_wheel_joint` missing".
        reason: String,
    },
}

/// Writes one CDR message.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// A message holding only the encapsulation header.
    pub fn new() -> Self {
        Self::with_capacity(64)
    }

    /// Like [`CdrWriter::new`], with room for `capacity` bytes of payload.
    pub fn with_capacity(capacity: usize) -> Self {
        let mut buf = Vec::with_capacity(capacity + ENCAPSULATION_CDR_LE.len());
        buf.extend_from_slice(&ENCAPSULATION_CDR_LE);
        Self { buf }
    }

    /// Zero padding up to the next multiple of `n` after the header.
    fn align(&mut self, n: usize) {
        let payload_len = self.buf.len() - ENCAPSULATION_CDR_LE.len();
        let padding = (n - payload_len % n) % n;
        self.buf.resize(self.buf.len() + padding, 0);
    }

    /// An `uint8` (or `bool`, `char`).
    pub fn write_u8(&mut self, value: u8) {
        self.buf.push(value);
    }

    /// An `int32`.
    pub fn write_i32(&mut self, value: i32) {
        self.align(4);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// An `uint32`.
    pub fn write_u32(&mut self, value: u32) {
        self.align(4);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// A `float32`.
    pub fn write_f32(&mut self, value: f32) {
        self.align(4);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// A `float64`.
    pub fn write_f64(&mut self, value: f64) {
        self.align(8);
        self.buf.extend_from_slice(&value.to_le_bytes());
    }

    /// A sequence's element count. Panics in debug builds past `u32::MAX` elements.
    pub fn write_len(&mut self, len: usize) {
        debug_assert!(
            u32::try_from(len).is_ok(),
            "CDR sequences hold < 2^32 elements"
        );
        self.write_u32(len as u32);
    }

    /// A `string`: length with the NUL, bytes, NUL.
    pub fn write_string(&mut self, value: &str) {
        self.write_len(value.len() + 1);
        self.buf.extend_from_slice(value.as_bytes());
        self.buf.push(0);
    }

    /// A `string[]`.
    pub fn write_string_seq(&mut self, values: &[&str]) {
        self.write_len(values.len());
        for value in values {
            self.write_string(value);
        }
    }

    /// A `float32[]`.
    pub fn write_f32_seq(&mut self, values: &[f32]) {
        self.write_len(values.len());
        for &value in values {
            self.write_f32(value);
        }
    }

    /// A `uint8[]` (or `byte[]`).
    pub fn write_u8_seq(&mut self, values: &[u8]) {
        self.write_len(values.len());
        self.buf.extend_from_slice(values);
    }

    /// A `float64[]`.
    pub fn write_f64_seq(&mut self, values: impl ExactSizeIterator<Item = f64>) {
        self.write_len(values.len());
        for value in values {
            self.write_f64(value);
        }
    }

    /// A fixed `float64[N]` (no count).
    pub fn write_f64_array(&mut self, values: &[f64]) {
        for &value in values {
            self.write_f64(value);
        }
    }

    /// The serialised message, header included.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR message.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    bytes: &'a [u8],
    /// Position in `bytes` (header included).
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header and starts after it.
    pub fn new(bytes: &'a [u8]) -> Result<Self, CdrError> {
        // Byte 0 is reserved; byte 1 selects the representation (1 = CDR_LE). The options
        // bytes 2..4 carry the padding count of XCDR2 and are ignored in XCDR1.
        match bytes {
            [0x00, 0x01, _, _, ..] => Ok(Self {
                bytes,
                pos: ENCAPSULATION_CDR_LE.len(),
            }),
            _ => Err(CdrError::UnsupportedEncapsulation {
                found: bytes.iter().take(4).copied().collect(),
            }),
        }
    }

    /// Bytes left after the current position.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// Skips padding up to the next multiple of `n` after the header.
    fn align(&mut self, n: usize) -> Result<(), CdrError> {
        let payload_pos = self.pos - ENCAPSULATION_CDR_LE.len();
        let padding = (n - payload_pos % n) % n;
        self.take(padding).map(|_| ())
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.bytes.len());
        let Some(end) = end else {
            return Err(CdrError::Truncated {
                needed: self.pos.saturating_add(n),
                available: self.bytes.len(),
            });
        };
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    /// The bytes of `count` consecutive primitives of `size` bytes (aligned to `size`),
    /// taken at once rather than one by one (a scan's ranges are hundreds), with the
    /// error the one-by-one reads give: the first element that does not fit.
    fn take_elements(&mut self, size: usize, count: usize) -> Result<&'a [u8], CdrError> {
        if count == 0 {
            return Ok(&[]);
        }
        self.align(size)?;
        let fitting = self.remaining() / size;
        if fitting < count {
            return Err(CdrError::Truncated {
                needed: self.pos + size * (fitting + 1),
                available: self.bytes.len(),
            });
        }
        self.take(size * count)
    }

    fn take_array<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        self.align(N)?;
        let mut out = [0; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    /// An `uint8`.
    pub fn read_u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1)?[0])
    }

    /// An `int32`.
    pub fn read_i32(&mut self) -> Result<i32, CdrError> {
        self.take_array().map(i32::from_le_bytes)
    }

    /// An `uint32`.
    pub fn read_u32(&mut self) -> Result<u32, CdrError> {
        self.take_array().map(u32::from_le_bytes)
    }

    /// A `float32`.
    pub fn read_f32(&mut self) -> Result<f32, CdrError> {
        self.take_array().map(f32::from_le_bytes)
    }

    /// A `float64`.
    pub fn read_f64(&mut self) -> Result<f64, CdrError> {
        self.take_array().map(f64::from_le_bytes)
    }

    /// A sequence's element count, checked against the bytes left (each element takes at
    /// least `min_element_size` bytes), so a corrupt count cannot make us allocate wildly.
    pub fn read_len(&mut self, min_element_size: usize) -> Result<usize, CdrError> {
        self.align(4)?;
        let offset = self.pos;
        let count = self.read_u32()?;
        let len = count as usize;
        if len.saturating_mul(min_element_size.max(1)) > self.remaining() {
            return Err(CdrError::SequenceTooLong { offset, count });
        }
        Ok(len)
    }

    /// A `string`.
    pub fn read_string(&mut self) -> Result<&'a str, CdrError> {
        self.align(4)?;
        let offset = self.pos;
        let len = self.read_len(1)?;
        let bytes = self.take(len)?;
        match bytes.split_last() {
            Some((0, text)) => {
                std::str::from_utf8(text).map_err(|_| CdrError::BadString { offset })
            }
            _ => Err(CdrError::BadString { offset }),
        }
    }

    /// A `string[]`.
    pub fn read_string_seq(&mut self) -> Result<Vec<&'a str>, CdrError> {
        let len = self.read_len(5)?;
        (0..len).map(|_| self.read_string()).collect()
    }

    /// A `float32[]`.
    pub fn read_f32_seq(&mut self) -> Result<Vec<f32>, CdrError> {
        let len = self.read_len(4)?;
        let (elements, _) = self.take_elements(4, len)?.as_chunks::<4>();
        Ok(elements.iter().map(|&b| f32::from_le_bytes(b)).collect())
    }

    /// A `uint8[]` (or `byte[]`), left in the message.
    pub fn read_u8_seq(&mut self) -> Result<&'a [u8], CdrError> {
        let len = self.read_len(1)?;
        self.take(len)
    }

    /// A `float64[]`.
    pub fn read_f64_seq(&mut self) -> Result<Vec<f64>, CdrError> {
        let len = self.read_len(8)?;
        let (elements, _) = self.take_elements(8, len)?.as_chunks::<8>();
        Ok(elements.iter().map(|&b| f64::from_le_bytes(b)).collect())
    }

    /// A `float64[]` left in the message, its elements read on demand (no allocation).
    pub fn read_f64_seq_in_place(&mut self) -> Result<F64Seq<'a>, CdrError> {
        let len = self.read_len(8)?;
        let (elements, _) = self.take_elements(8, len)?.as_chunks::<8>();
        Ok(F64Seq(elements))
    }

    /// A fixed `float64[N]`.
    pub fn read_f64_array<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let (elements, _) = self.take_elements(8, N)?.as_chunks::<8>();
        let mut out = [0.0; N];
        for (value, &b) in out.iter_mut().zip(elements) {
            *value = f64::from_le_bytes(b);
        }
        Ok(out)
    }
}

/// A `float64[]` in place in a message ([`CdrReader::read_f64_seq_in_place`]).
#[derive(Debug, Clone, Copy)]
pub struct F64Seq<'a>(&'a [[u8; 8]]);

impl F64Seq<'_> {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether the sequence is empty.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Element `i`, if there is one.
    pub fn get(&self, i: usize) -> Option<f64> {
        self.0.get(i).map(|&b| f64::from_le_bytes(b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_then_aligned_primitives() {
        let mut w = CdrWriter::new();
        w.write_u8(7); // payload offset 0
        w.write_u32(0x0102_0304); // padded to 4
        w.write_u8(9); // offset 8
        w.write_f64(1.5); // padded to 16
        w.write_f32(-2.0); // offset 24
        let bytes = w.into_bytes();
        let expected: Vec<u8> = [
            &ENCAPSULATION_CDR_LE[..],
            &[7, 0, 0, 0],
            &[4, 3, 2, 1],
            &[9, 0, 0, 0, 0, 0, 0, 0],
            &1.5f64.to_le_bytes(),
            &(-2.0f32).to_le_bytes(),
        ]
        .concat();
        assert_eq!(bytes, expected);

        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.read_u8().unwrap(), 7);
        assert_eq!(r.read_u32().unwrap(), 0x0102_0304);
        assert_eq!(r.read_u8().unwrap(), 9);
        assert_eq!(r.read_f64().unwrap(), 1.5);
        assert_eq!(r.read_f32().unwrap(), -2.0);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn alignment_counts_from_after_the_header() {
        // A u32 right after the header needs no padding: the header does not count.
        let mut w = CdrWriter::new();
        w.write_u32(1);
        w.write_f64(2.0);
        let bytes = w.into_bytes();
        assert_eq!(bytes.len(), 4 + 4 + 4 + 8);
        assert_eq!(&bytes[4..8], &[1, 0, 0, 0]);
        assert_eq!(&bytes[8..12], &[0, 0, 0, 0]);
    }

    #[test]
    fn strings_count_their_nul_and_sequences_their_elements() {
        let mut w = CdrWriter::new();
        w.write_string("laser");
        w.write_f64_seq([1.0, f64::NAN].into_iter());
        w.write_string_seq(&["a", ""]);
        w.write_f32_seq(&[]);
        let bytes = w.into_bytes();
        // "laser\0" = 6 bytes after a 4-byte length, 2 bytes pad, then the count 2.
        assert_eq!(&bytes[4..8], &6u32.to_le_bytes());
        assert_eq!(&bytes[8..14], b"laser\0");
        assert_eq!(&bytes[16..20], &2u32.to_le_bytes());

        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.read_string().unwrap(), "laser");
        let seq = r.read_f64_seq().unwrap();
        assert_eq!(seq[0], 1.0);
        assert!(seq[1].is_nan());
        assert_eq!(r.read_string_seq().unwrap(), vec!["a", ""]);
        assert!(r.read_f32_seq().unwrap().is_empty());
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn nan_payloads_keep_their_bits() {
        let odd_nan = f32::from_bits(0x7fc0_1234);
        let mut w = CdrWriter::new();
        w.write_f32_seq(&[odd_nan, f32::INFINITY]);
        let bytes = w.into_bytes();
        let got = CdrReader::new(&bytes).unwrap().read_f32_seq().unwrap();
        assert_eq!(got[0].to_bits(), odd_nan.to_bits());
        assert_eq!(got[1], f32::INFINITY);
    }

    #[test]
    fn rejects_big_endian_and_short_headers() {
        assert!(matches!(
            CdrReader::new(&[0, 0, 0, 0, 1]),
            Err(CdrError::UnsupportedEncapsulation { .. })
        ));
        assert!(matches!(
            CdrReader::new(&[0, 1]),
            Err(CdrError::UnsupportedEncapsulation { .. })
        ));
    }

    #[test]
    fn truncated_fields_and_wild_counts_are_errors() {
        let mut w = CdrWriter::new();
        w.write_u32(1_000_000); // a count with nothing behind it
        let bytes = w.into_bytes();
        assert_eq!(
            CdrReader::new(&bytes).unwrap().read_f64_seq(),
            Err(CdrError::SequenceTooLong {
                offset: 4,
                count: 1_000_000
            })
        );
        let mut r = CdrReader::new(&bytes[..6]).unwrap();
        assert_eq!(
            r.read_u32(),
            Err(CdrError::Truncated {
                needed: 8,
                available: 6
            })
        );
    }

    /// The sequences and arrays are read in one piece; the result or the error (and the
    /// position after a success) must be those of reading the elements one by one, at
    /// every cut of a message that puts them at odd offsets.
    #[test]
    fn bulk_reads_equal_element_by_element_reads_at_every_cut() {
        let mut w = CdrWriter::new();
        w.write_u8(1);
        w.write_f32_seq(&[1.5, -2.25, f32::from_bits(0x7fc0_1234)]);
        w.write_f64_seq([3.5, -0.125].into_iter());
        w.write_f64_array(&[7.0, 8.0, 9.0]);
        w.write_f64_seq(std::iter::empty());
        w.write_f64_seq([4.0].into_iter());
        let bytes = w.into_bytes();

        type Read<T> = Result<T, CdrError>;
        /// f32 bits, f64 sequence, f64 array, empty sequence, the in-place element.
        type Fields = (Vec<u32>, Vec<f64>, [f64; 3], Vec<f64>, f64);
        fn bulk(r: &mut CdrReader<'_>) -> Read<Fields> {
            r.read_u8()?;
            let f32s = r.read_f32_seq()?.iter().map(|v| v.to_bits()).collect();
            let f64s = r.read_f64_seq()?;
            let array = r.read_f64_array::<3>()?;
            let empty = r.read_f64_seq()?;
            let in_place = r.read_f64_seq_in_place()?;
            assert_eq!(in_place.len(), 1);
            Ok((
                f32s,
                f64s,
                array,
                empty,
                in_place.get(0).unwrap_or(f64::NAN),
            ))
        }
        fn one_by_one(r: &mut CdrReader<'_>) -> Read<Fields> {
            r.read_u8()?;
            let n = r.read_len(4)?;
            let f32s = (0..n)
                .map(|_| r.read_f32().map(f32::to_bits))
                .collect::<Read<_>>()?;
            let n = r.read_len(8)?;
            let f64s = (0..n).map(|_| r.read_f64()).collect::<Read<_>>()?;
            let array = [r.read_f64()?, r.read_f64()?, r.read_f64()?];
            let n = r.read_len(8)?;
            let empty = (0..n).map(|_| r.read_f64()).collect::<Read<_>>()?;
            let n = r.read_len(8)?;
            let last = (0..n).map(|_| r.read_f64()).collect::<Read<Vec<_>>>()?;
            Ok((f32s, f64s, array, empty, last[0]))
        }
        let whole = bulk(&mut CdrReader::new(&bytes).unwrap()).unwrap();
        assert_eq!(whole.0[2], 0x7fc0_1234);
        assert_eq!(whole.2, [7.0, 8.0, 9.0]);
        for cut in 4..=bytes.len() {
            let (mut a, mut b) = (
                CdrReader::new(&bytes[..cut]).unwrap(),
                CdrReader::new(&bytes[..cut]).unwrap(),
            );
            let read = bulk(&mut a);
            assert_eq!(read, one_by_one(&mut b), "cut {cut}");
            // (After an error the reader is dropped: where it stands then is no contract.)
            if read.is_ok() {
                assert_eq!(a.remaining(), b.remaining(), "cut {cut}");
            }
        }
    }

    #[test]
    fn strings_must_end_in_nul() {
        let mut bytes = ENCAPSULATION_CDR_LE.to_vec();
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend_from_slice(b"ab");
        assert_eq!(
            CdrReader::new(&bytes).unwrap().read_string(),
            Err(CdrError::BadString { offset: 4 })
        );
    }
}
