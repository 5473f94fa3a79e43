//! Arbitrary bytes into the HiPNUC decoder, cut into reads by the first byte, and every
//! decoded frame through the ImuSample conversion. Invariants: no panic, every byte
//! accounted for, every frame re-encodes to bytes that decode to the same bytes again.

#![no_main]

use libfuzzer_sys::fuzz_target;
use scantwin_hw::hipnuc::{Decoder, ImuConfig};

fuzz_target!(|data: &[u8]| {
    let Some((&head, data)) = data.split_first() else {
        return;
    };
    let mut d = Decoder::new();
    for piece in data.chunks(usize::from(head) + 1) {
        d.push(piece);
        for item in d.by_ref() {
            let Ok(frame) = item else { continue };
            let bytes = frame.to_bytes();
            let mut again = Decoder::new();
            again.push(&bytes);
            let Some(Ok(back)) = again.next() else {
                panic!("a decoded frame did not decode again");
            };
            // Compared as bytes: NaN payloads are not equal to themselves.
            assert_eq!(back.to_bytes(), bytes);
            let _ = ImuConfig::default().to_imu_sample(0, &frame.reading());
            let _ = ImuConfig::right_forward_up().to_imu_sample(0, &frame.reading());
        }
    }
    let c = d.counters();
    assert_eq!(
        c.frame_bytes + c.bytes_skipped + c.bytes_dropped + d.pending_len() as u64,
        data.len() as u64
    );
});
