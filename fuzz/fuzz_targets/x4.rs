//! Arbitrary bytes into the X4 decoders (both layouts, and the command decoder), cut
//! into reads by the first byte, and every decoded packet through the revolution
//! assembler and the LidarScan conversion. Invariants: no panic, every byte accounted
//! for, every decoded frame re-encodes to bytes that decode to the same frame.

#![no_main]

use libfuzzer_sys::fuzz_target;
use scantwin_hw::stream::{FrameDecoder, FrameParser};
use scantwin_hw::x4::{
    AssemblerConfig, CommandDecoder, Decoder, Frame, RevolutionAssembler, SampleLayout, ScanConfig,
};

fn drain<P: FrameParser>(d: &mut FrameDecoder<P>, data: &[u8], chunk: usize) -> Vec<P::Frame> {
    let mut frames = Vec::new();
    for piece in data.chunks(chunk) {
        d.push(piece);
        frames.extend(d.by_ref().filter_map(Result::ok));
    }
    let c = d.counters();
    assert_eq!(
        c.frame_bytes + c.bytes_skipped + c.bytes_dropped + d.pending_len() as u64,
        data.len() as u64
    );
    frames
}

fuzz_target!(|data: &[u8]| {
    let Some((&head, data)) = data.split_first() else {
        return;
    };
    let chunk = usize::from(head) + 1;
    for layout in [SampleLayout::Plain, SampleLayout::Intensity8] {
        let frames = drain(&mut Decoder::new(layout), data, chunk);
        let mut assembler = RevolutionAssembler::new(AssemblerConfig::default());
        for (i, frame) in frames.iter().enumerate() {
            let mut bytes = Vec::new();
            frame.encode(&mut bytes);
            let mut again = Decoder::new(layout);
            again.push(&bytes);
            assert_eq!(again.next(), Some(Ok(frame.clone())));
            if let Frame::Scan(packet) = frame
                && let Some(rev) = assembler.push(i as i64 * 1_000_000, packet)
            {
                let scan = ScanConfig::default().to_lidar_scan(&rev);
                assert!(scan.len() <= 2 * 720);
            }
        }
    }
    for command in drain(&mut CommandDecoder::new(), data, chunk) {
        let mut again = CommandDecoder::new();
        again.push(&command.encode());
        assert_eq!(again.next(), Some(Ok(command)));
    }
});
