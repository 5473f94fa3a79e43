//! The HiPNUC decoder: bytes in, frames out; no I/O, no clock.
//!
//! As in HiPNUC's `hipnuc_dec.c`, bytes are scanned for `5A A5`; a LEN over
//! [`MAX_PAYLOAD`] or a CRC mismatch is one error item and scanning restarts at the
//! candidate's second byte. A frame whose CRC matches but whose items do not parse is
//! one error item and is skipped whole (the CRC says those bytes were one frame).

use super::frame::MAX_PAYLOAD;
use super::{Error, Frame, frame_crc};
use crate::stream::{FrameDecoder, FrameParser, Parse, next_sync};

/// The frame sync bytes.
pub const SYNC: [u8; 2] = [0x5A, 0xA5];
/// Bytes before the payload: sync, LEN, CRC.
pub const HEADER_LEN: usize = 6;
/// Room for unconsumed bytes: several of the largest frames (512 bytes).
pub const BUFFER_BYTES: usize = 8 * 1024;

/// Recognises HiPNUC frames ([`Decoder`]'s parser). Any device here sends the same
/// frames to any host, so there is one parser for both sides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Parser;

impl FrameParser for Parser {
    type Frame = Frame;
    type Error = Error;

    fn parse(&mut self, buf: &[u8]) -> Parse<Frame, Error> {
        match buf {
            [a, b, ..] if [*a, *b] == SYNC => {}
            [a] if *a == SYNC[0] => return Parse::NeedMore,
            _ => return Parse::Junk(next_sync(buf, 1, |b| b == SYNC[0])),
        }
        if buf.len() < 4 {
            return Parse::NeedMore;
        }
        let length = u16::from_le_bytes([buf[2], buf[3]]);
        if length == 0 || length > MAX_PAYLOAD {
            return Parse::Invalid {
                error: Error::BadLength {
                    length,
                    max: MAX_PAYLOAD,
                },
                skip: 1,
            };
        }
        let len = HEADER_LEN + usize::from(length);
        if buf.len() < len {
            return Parse::NeedMore;
        }
        let payload = &buf[HEADER_LEN..len];
        let computed = frame_crc(&[buf[0], buf[1], buf[2], buf[3]], payload);
        let in_frame = u16::from_le_bytes([buf[4], buf[5]]);
        if computed != in_frame {
            return Parse::Invalid {
                error: Error::BadCrc { in_frame, computed },
                skip: 1,
            };
        }
        match Frame::from_payload(payload) {
            Ok(frame) => Parse::Frame { frame, len },
            Err(error) => Parse::Invalid { error, skip: len },
        }
    }
}

/// The HiPNUC decoder: push the port's bytes, iterate frames.
///
/// ```
/// use scantwin_hw::hipnuc::{Decoder, Frame, Item};
/// let frame = Frame::new(vec![Item::Id(7)]).unwrap();
/// let mut d = Decoder::new();
/// d.push(&frame.to_bytes());
/// assert_eq!(d.next(), Some(Ok(frame)));
/// ```
pub type Decoder = FrameDecoder<Parser>;

impl FrameDecoder<Parser> {
    /// A decoder.
    pub fn new() -> Self {
        FrameDecoder::with_parser(Parser, BUFFER_BYTES)
    }
}

impl Default for FrameDecoder<Parser> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hipnuc::Item;

    #[test]
    fn bad_crc_is_an_item_and_the_next_frame_decodes() {
        let a = Frame::new(vec![Item::AccMg([1, 2, 3])]).unwrap();
        let mut bytes = a.to_bytes();
        bytes[7] ^= 1;
        a.encode(&mut bytes);
        let mut d = Decoder::new();
        d.push(&bytes);
        assert!(matches!(d.next(), Some(Err(Error::BadCrc { .. }))));
        assert_eq!(d.next(), Some(Err(Error::Junk { skipped: 12 })));
        assert_eq!(d.next(), Some(Ok(a)));
        let c = d.counters();
        assert_eq!((c.frames_ok, c.bad_checksum, c.bytes_skipped), (1, 1, 13));
    }

    #[test]
    fn a_long_length_is_refused_at_once() {
        let mut d = Decoder::new();
        d.push(&[0x5A, 0xA5, 0xFF, 0x01]);
        assert_eq!(
            d.next(),
            Some(Err(Error::BadLength {
                length: 511,
                max: 506
            }))
        );
        assert_eq!(d.counters().bad_length, 1);
    }

    #[test]
    fn a_truncated_item_skips_the_whole_frame() {
        // A payload of one byte: the 0xA0 tag with no values. CRC computed to match.
        let payload = [0xA0];
        let head = [0x5A, 0xA5, 1, 0];
        let mut bytes = head.to_vec();
        bytes.extend_from_slice(&frame_crc(&head, &payload).to_le_bytes());
        bytes.extend_from_slice(&payload);
        let mut d = Decoder::new();
        d.push(&bytes);
        assert!(matches!(d.next(), Some(Err(Error::TruncatedItem { .. }))));
        assert_eq!(d.next(), None);
        assert_eq!(d.counters().bad_content, 1);
        assert_eq!(d.pending_len(), 0);
    }
}
