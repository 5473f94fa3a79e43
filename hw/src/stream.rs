//! The framing engine every codec shares: a bounded byte buffer, byte-by-byte resync,
//! junk reporting and counters. A codec only says how to recognise one frame at the head
//! of the buffer ([`FrameParser`]); [`FrameDecoder`] does the rest.
//!
//! Errors are items of the stream, never its end: a bad frame yields one `Err` item and
//! decoding goes on from the byte after the bad frame's first byte.

use std::fmt::Debug;

/// Contiguous junk is reported as one item per this many bytes at most, as the YDLidar
/// SDK clears its buffer once it holds 1 KiB that it cannot parse.
pub const JUNK_REPORT_BYTES: usize = 1024;

/// What a parser found at the head of the buffer.
#[derive(Debug, Clone, PartialEq)]
pub enum Parse<F, E> {
    /// A whole frame, `len` bytes long.
    Frame {
        /// The frame.
        frame: F,
        /// Its length on the wire, bytes.
        len: usize,
    },
    /// The head may start a frame, but more bytes are needed to tell.
    NeedMore,
    /// The first `n ≥ 1` bytes cannot start a frame. The engine may consume fewer and
    /// ask again (to cut junk items at [`JUNK_REPORT_BYTES`]), so a parser returning
    /// this must not change its state.
    Junk(usize),
    /// Drop the first `n ≥ 1` bytes without a junk item (the rest of a frame already
    /// reported, a blank line). Always consumed whole.
    Skip(usize),
    /// The head looked like a frame but is not a valid one; drop `skip ≥ 1` bytes and go on.
    Invalid {
        /// Why the frame is invalid.
        error: E,
        /// How many bytes to drop (1 to resync byte by byte).
        skip: usize,
    },
}

/// Recognises one frame at the head of a byte buffer: the part of a codec that knows
/// the wire format. Stateless parsers ignore `&mut self`.
pub trait FrameParser {
    /// The decoded frame.
    type Frame: Debug;
    /// The codec's error, also used for junk and overflow items.
    type Error: StreamError + Debug;
    /// Looks at the head of `buf` (never empty).
    fn parse(&mut self, buf: &[u8]) -> Parse<Self::Frame, Self::Error>;
}

/// What the engine needs from a codec's error type.
pub trait StreamError: Sized {
    /// `skipped` bytes of junk (no frame could start there).
    fn junk(skipped: usize) -> Self;
    /// `dropped` bytes lost because the buffer was full.
    fn overflow(dropped: usize) -> Self;
    /// Adds this error to the counters it belongs to.
    fn count(&self, counters: &mut DecodeCounters);
}

/// Counters of a decoder, readable at any time. Every byte pushed ends up in exactly one
/// of `frame_bytes`, `bytes_skipped`, `bytes_dropped` or the decoder's pending bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DecodeCounters {
    /// Frames decoded.
    pub frames_ok: u64,
    /// Bytes in decoded frames.
    pub frame_bytes: u64,
    /// Frames whose checksum (X4 XOR, HiPNUC CRC) did not match.
    pub bad_checksum: u64,
    /// Frames with an impossible length field (X4 LSN, reply length, HiPNUC LEN,
    /// over-long text line).
    pub bad_length: u64,
    /// X4 packets whose FSA or LSA check bit was 0.
    pub bad_check_bit: u64,
    /// Frames that framed and checked but whose content is invalid (truncated HiPNUC
    /// item, unparseable text line, unknown reply type).
    pub bad_content: u64,
    /// Items reporting junk (each at most [`JUNK_REPORT_BYTES`]).
    pub junk_items: u64,
    /// Bytes dropped while resyncing: junk and the heads of invalid frames.
    pub bytes_skipped: u64,
    /// Bytes lost to a full buffer.
    pub bytes_dropped: u64,
}

impl DecodeCounters {
    /// Invalid frames of every kind.
    pub fn errors(&self) -> u64 {
        self.bad_checksum + self.bad_length + self.bad_check_bit + self.bad_content
    }
}

/// A sans-IO decoder: push bytes as they arrive, then drain items with [`Iterator::next`]
/// until it returns `None`.
///
/// The buffer is bounded: if pushed bytes would exceed the capacity, the oldest
/// unconsumed bytes are dropped and an overflow error item is queued. A caller that
/// drains after every read shorter than the capacity never sees one.
///
/// For time stamps: after an item is returned, [`FrameDecoder::pending_len`] is the
/// number of pushed bytes after it, so a frame's last byte arrived about
/// `pending_len × byte time` before the end of the last push.
#[derive(Debug)]
pub struct FrameDecoder<P: FrameParser> {
    parser: P,
    buf: Vec<u8>,
    start: usize,
    capacity: usize,
    junk_run: usize,
    overflow: usize,
    held: Option<Result<P::Frame, P::Error>>,
    counters: DecodeCounters,
}

impl<P: FrameParser> FrameDecoder<P> {
    /// A decoder with `parser` and room for `capacity` unconsumed bytes (at least one
    /// frame's worth: the codecs' constructors choose it).
    pub fn with_parser(parser: P, capacity: usize) -> Self {
        Self {
            parser,
            buf: Vec::with_capacity(capacity.min(1 << 16)),
            start: 0,
            capacity: capacity.max(1),
            junk_run: 0,
            overflow: 0,
            held: None,
            counters: DecodeCounters::default(),
        }
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        // Compact first so the buffer never grows past capacity + one push.
        if self.start > 0 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        let total = self.buf.len() + bytes.len();
        if total > self.capacity {
            let excess = total - self.capacity;
            let from_old = excess.min(self.buf.len());
            self.buf.drain(..from_old);
            let from_new = excess - from_old;
            self.buf.extend_from_slice(&bytes[from_new..]);
            self.overflow += excess;
            self.counters.bytes_dropped += excess as u64;
            // A frame that straddled the drop is broken; so is any junk run.
            self.junk_run = 0;
        } else {
            self.buf.extend_from_slice(bytes);
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> DecodeCounters {
        self.counters
    }

    /// Bytes pushed but not yet consumed by a frame, junk or error.
    pub fn pending_len(&self) -> usize {
        self.buf.len() - self.start
    }

    /// The parser (for its configuration).
    pub fn parser(&self) -> &P {
        &self.parser
    }

    /// Drops every pending byte (e.g. after the port was reopened). Counters stay.
    pub fn clear(&mut self) {
        let n = self.pending_len();
        self.counters.bytes_skipped += n as u64;
        self.buf.clear();
        self.start = 0;
        self.junk_run = 0;
    }

    fn consume(&mut self, n: usize) {
        self.start += n;
        debug_assert!(self.start <= self.buf.len());
    }

    fn junk_item(&mut self) -> P::Error {
        let e = P::Error::junk(self.junk_run);
        self.junk_run = 0;
        self.counters.junk_items += 1;
        e
    }
}

impl<P: FrameParser> Iterator for FrameDecoder<P> {
    type Item = Result<P::Frame, P::Error>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.overflow > 0 {
            let e = P::Error::overflow(self.overflow);
            self.overflow = 0;
            return Some(Err(e));
        }
        if let Some(item) = self.held.take() {
            return Some(item);
        }
        loop {
            let head = &self.buf[self.start..];
            if head.is_empty() {
                return None;
            }
            let item = match self.parser.parse(head) {
                Parse::NeedMore => return None,
                Parse::Junk(n) => {
                    let room = JUNK_REPORT_BYTES - self.junk_run;
                    let n = n.clamp(1, head.len()).min(room);
                    self.consume(n);
                    self.junk_run += n;
                    self.counters.bytes_skipped += n as u64;
                    if self.junk_run >= JUNK_REPORT_BYTES {
                        return Some(Err(self.junk_item()));
                    }
                    continue;
                }
                Parse::Skip(n) => {
                    let n = n.clamp(1, head.len());
                    self.consume(n);
                    self.counters.bytes_skipped += n as u64;
                    continue;
                }
                Parse::Frame { frame, len } => {
                    self.consume(len);
                    self.counters.frames_ok += 1;
                    self.counters.frame_bytes += len as u64;
                    Ok(frame)
                }
                Parse::Invalid { error, skip } => {
                    let skip = skip.clamp(1, head.len());
                    self.consume(skip);
                    self.counters.bytes_skipped += skip as u64;
                    error.count(&mut self.counters);
                    Err(error)
                }
            };
            // Junk comes out before the item that ended it.
            if self.junk_run > 0 {
                self.held = Some(item);
                return Some(Err(self.junk_item()));
            }
            return Some(item);
        }
    }
}

/// Index of the first byte at or after `from` for which `is_sync` holds, or `buf.len()`.
pub(crate) fn next_sync(buf: &[u8], from: usize, is_sync: impl Fn(u8) -> bool) -> usize {
    buf.iter()
        .skip(from)
        .position(|&b| is_sync(b))
        .map_or(buf.len(), |i| i + from)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A toy format: `#` then one payload byte, which must be a digit.
    #[derive(Debug)]
    struct Toy;

    #[derive(Debug, PartialEq)]
    enum ToyError {
        Junk(usize),
        Overflow(usize),
        NotDigit,
    }

    impl StreamError for ToyError {
        fn junk(n: usize) -> Self {
            ToyError::Junk(n)
        }
        fn overflow(n: usize) -> Self {
            ToyError::Overflow(n)
        }
        fn count(&self, c: &mut DecodeCounters) {
            if *self == ToyError::NotDigit {
                c.bad_content += 1;
            }
        }
    }

    impl FrameParser for Toy {
        type Frame = u8;
        type Error = ToyError;
        fn parse(&mut self, buf: &[u8]) -> Parse<u8, ToyError> {
            if buf[0] != b'#' {
                return Parse::Junk(next_sync(buf, 1, |b| b == b'#'));
            }
            match buf.get(1) {
                None => Parse::NeedMore,
                Some(d) if d.is_ascii_digit() => Parse::Frame {
                    frame: *d - b'0',
                    len: 2,
                },
                Some(_) => Parse::Invalid {
                    error: ToyError::NotDigit,
                    skip: 1,
                },
            }
        }
    }

    fn drain(d: &mut FrameDecoder<Toy>) -> Vec<Result<u8, ToyError>> {
        d.by_ref().collect()
    }

    #[test]
    fn junk_is_reported_before_the_frame_that_ends_it() {
        let mut d = FrameDecoder::with_parser(Toy, 4096);
        d.push(b"xyz#1#");
        assert_eq!(drain(&mut d), vec![Err(ToyError::Junk(3)), Ok(1)]);
        assert_eq!(d.pending_len(), 1);
        d.push(b"2");
        assert_eq!(drain(&mut d), vec![Ok(2)]);
        let c = d.counters();
        assert_eq!((c.frames_ok, c.frame_bytes, c.bytes_skipped), (2, 4, 3));
    }

    #[test]
    fn an_invalid_frame_is_an_item_and_decoding_goes_on() {
        let mut d = FrameDecoder::with_parser(Toy, 4096);
        d.push(b"#a#3");
        // '#' dropped as the invalid head, then 'a' is junk, then the frame.
        assert_eq!(
            drain(&mut d),
            vec![Err(ToyError::NotDigit), Err(ToyError::Junk(1)), Ok(3)]
        );
        assert_eq!(d.counters().bad_content, 1);
    }

    #[test]
    fn junk_is_capped_at_one_kib_per_item() {
        let mut d = FrameDecoder::with_parser(Toy, 8192);
        d.push(&[b'x'; 2500]);
        d.push(b"#7");
        assert_eq!(
            drain(&mut d),
            vec![
                Err(ToyError::Junk(1024)),
                Err(ToyError::Junk(1024)),
                Err(ToyError::Junk(452)),
                Ok(7)
            ]
        );
        assert_eq!(d.counters().junk_items, 3);
        assert_eq!(d.counters().bytes_skipped, 2500);
    }

    #[test]
    fn overflow_drops_the_oldest_bytes_and_says_so() {
        let mut d = FrameDecoder::with_parser(Toy, 4);
        d.push(b"#1#2#3");
        assert_eq!(d.pending_len(), 4);
        assert_eq!(
            drain(&mut d),
            vec![Err(ToyError::Overflow(2)), Ok(2), Ok(3)]
        );
        assert_eq!(d.counters().bytes_dropped, 2);
    }
}
