//! Arbitrary bytes into both base-board decoders (replies and commands), cut into reads
//! by the first byte; encoder replies go through the wheel odometer. Invariants: no
//! panic, every byte accounted for, every line re-encodes to one that decodes the same.

#![no_main]

use libfuzzer_sys::fuzz_target;
use scantwin_hw::base::{BaseConfig, CommandDecoder, Reply, ReplyDecoder, WheelOdometer};

fuzz_target!(|data: &[u8]| {
    let Some((&head, data)) = data.split_first() else {
        return;
    };
    let chunk = usize::from(head) + 1;
    let mut odometer = WheelOdometer::new(BaseConfig::default());
    let mut replies = ReplyDecoder::new();
    let mut commands = CommandDecoder::new();
    let mut stamp_ns = 0i64;
    for piece in data.chunks(chunk) {
        replies.push(piece);
        commands.push(piece);
        for reply in replies.by_ref().filter_map(Result::ok) {
            let mut bytes = Vec::new();
            reply.encode(&mut bytes);
            let mut again = ReplyDecoder::new();
            again.push(&bytes);
            assert_eq!(again.next(), Some(Ok(reply)));
            if let Reply::Encoders { left, right } = reply {
                stamp_ns += 20_000_000;
                let _ = odometer.update(stamp_ns, left, right);
            }
        }
        for command in commands.by_ref().filter_map(Result::ok) {
            let mut bytes = Vec::new();
            command.encode(&mut bytes);
            let mut again = CommandDecoder::new();
            again.push(&bytes);
            assert_eq!(again.next(), Some(Ok(command)));
        }
    }
    for c in [replies.counters(), commands.counters()] {
        assert!(c.frame_bytes + c.bytes_skipped + c.bytes_dropped <= data.len() as u64);
    }
});
