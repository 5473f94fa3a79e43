//! The base-board decoders: bytes in, lines out, each line parsed; no I/O, no clock.
//!
//! [`ReplyDecoder`] is the host side (lines end in LF; a CR before it is dropped);
//! [`CommandDecoder`] is the device side, for the emulator (lines end in CR, as the
//! firmware reads them; LFs around them are dropped). A line that does not parse is one
//! error item; a line longer than [`MAX_LINE`] is one error item and the rest of it is
//! dropped up to its terminator. Blank lines are skipped.

use std::fmt::Debug;

use super::{Command, Error, Reply};
use crate::stream::{FrameDecoder, FrameParser, Parse};

/// The longest line, terminator excluded. The firmware keeps each argument in 16
/// bytes; the longest valid line, `u` with four 11-character integers, is 49 bytes.
pub const MAX_LINE: usize = 64;
/// Room for unconsumed bytes.
pub const BUFFER_BYTES: usize = 4096;
/// The byte that ends a command.
pub const COMMAND_END: u8 = b'\r';
/// The byte that ends a reply (after a CR).
pub const REPLY_END: u8 = b'\n';

/// Splits lines at `end` and parses each with `parse`.
#[derive(Debug, Clone, Copy)]
pub struct LineParser<T> {
    end: u8,
    discarding: bool,
    parse: fn(&[u8]) -> Result<T, Error>,
}

impl<T> LineParser<T> {
    /// A parser of lines ended by `end`.
    pub fn new(end: u8, parse: fn(&[u8]) -> Result<T, Error>) -> Self {
        Self {
            end,
            discarding: false,
            parse,
        }
    }
}

impl<T: Debug> FrameParser for LineParser<T> {
    type Frame = T;
    type Error = Error;

    fn parse(&mut self, buf: &[u8]) -> Parse<T, Error> {
        let window = &buf[..buf.len().min(MAX_LINE + 1)];
        match window.iter().position(|&b| b == self.end) {
            Some(i) if self.discarding => {
                self.discarding = false;
                Parse::Skip(i + 1)
            }
            Some(i) => {
                let line = buf[..i].trim_ascii();
                if line.is_empty() {
                    return Parse::Skip(i + 1);
                }
                match (self.parse)(line) {
                    Ok(frame) => Parse::Frame { frame, len: i + 1 },
                    Err(error) => Parse::Invalid { error, skip: i + 1 },
                }
            }
            None if self.discarding => Parse::Skip(window.len()),
            None if buf.len() > MAX_LINE => {
                self.discarding = true;
                Parse::Invalid {
                    error: Error::LineTooLong { max: MAX_LINE },
                    skip: window.len(),
                }
            }
            None => Parse::NeedMore,
        }
    }
}

/// The host-side decoder: the board's reply lines.
///
/// ```
/// use scantwin_hw::base::{Reply, ReplyDecoder};
/// let mut d = ReplyDecoder::new();
/// d.push(b"OK\r\n-12 40");
/// assert_eq!(d.next(), Some(Ok(Reply::Ok)));
/// assert_eq!(d.next(), None); // the second line is not complete yet
/// d.push(b"\r\n");
/// assert_eq!(d.next(), Some(Ok(Reply::Encoders { left: -12, right: 40 })));
/// ```
pub type ReplyDecoder = FrameDecoder<LineParser<Reply>>;

/// The device-side decoder: the host's command lines, for the emulator.
pub type CommandDecoder = FrameDecoder<LineParser<Command>>;

impl FrameDecoder<LineParser<Reply>> {
    /// A reply decoder.
    pub fn new() -> Self {
        FrameDecoder::with_parser(LineParser::new(REPLY_END, Reply::parse_line), BUFFER_BYTES)
    }
}

impl Default for FrameDecoder<LineParser<Reply>> {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder<LineParser<Command>> {
    /// A command decoder.
    pub fn new() -> Self {
        FrameDecoder::with_parser(
            LineParser::new(COMMAND_END, Command::parse_line),
            BUFFER_BYTES,
        )
    }
}

impl Default for FrameDecoder<LineParser<Command>> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_line_is_one_error_and_its_tail_is_dropped() {
        let mut d = ReplyDecoder::new();
        let mut bytes = vec![b'7'; 100];
        bytes.extend_from_slice(b" 1\r\nOK\r\n");
        d.push(&bytes);
        assert_eq!(d.next(), Some(Err(Error::LineTooLong { max: 64 })));
        assert_eq!(d.next(), Some(Ok(Reply::Ok)));
        assert_eq!(d.next(), None);
        let c = d.counters();
        assert_eq!((c.frames_ok, c.bad_length, c.bytes_skipped), (1, 1, 104));
    }

    #[test]
    fn garbage_lines_are_items_and_decoding_continues() {
        let mut d = ReplyDecoder::new();
        d.push(b"\x00\xffOK\r\n\r\n57600\r\n");
        assert!(matches!(d.next(), Some(Err(Error::BadReply { .. }))));
        assert_eq!(d.next(), Some(Ok(Reply::Number(57600))));
        assert_eq!(d.counters().bad_content, 1);
    }

    #[test]
    fn commands_end_at_cr_and_lf_is_ignored() {
        let mut d = CommandDecoder::new();
        d.push(b"e\r\nm 10 -10\r\n\rr\r");
        assert_eq!(d.next(), Some(Ok(Command::ReadEncoders)));
        assert_eq!(
            d.next(),
            Some(Ok(Command::MotorSpeeds {
                left: 10,
                right: -10
            }))
        );
        assert_eq!(d.next(), Some(Ok(Command::ResetEncoders)));
        assert_eq!(d.next(), None);
    }
}
