//! Collects scan packets into revolutions: from one ring-start packet (CT bit 0) to the
//! next, as the YDLidar SDK does. The ring-start packet opens the revolution it belongs
//! to; packets before the first ring start are dropped, since their revolution is
//! incomplete.

use super::{AngleCorrection, SampleLayout, ScanPacket};

/// How revolutions are assembled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblerConfig {
    /// The angle correction ([`AngleCorrection::Triangulation`] for the X4).
    pub correction: AngleCorrection,
    /// A revolution still open after this long (no ring start came) is dropped, as the
    /// SDK drops its data after 2 s without a zero packet.
    pub max_duration_ns: i64,
    /// A revolution with more samples than this is dropped (bounds memory).
    pub max_samples: usize,
    /// A revolution with fewer samples than this is dropped: its ring start came
    /// within the packets of a turn (a spurious ring-start flag), not at its end.
    pub min_samples: usize,
}

impl Default for AssemblerConfig {
    /// The X4: triangulation correction, 2 s, 32 to 16384 samples.
    fn default() -> Self {
        Self {
            correction: AngleCorrection::Triangulation,
            max_duration_ns: 2_000_000_000,
            max_samples: 16_384,
            min_samples: 32,
        }
    }
}

/// One sample of a revolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RevolutionSample {
    /// Corrected angle in the device's convention, degrees in [0°, 360°).
    pub angle_deg: f64,
    /// The same corrected angle, unwrapped: continuous from the revolution's start
    /// (the first sample lies within ±180° of 0°), so it may pass 360° at the end or be
    /// slightly negative at the start.
    pub unwrapped_deg: f64,
    /// The uncorrected angle as the packet's line gives it, unwrapped like
    /// `unwrapped_deg` (`unwrapped_deg` less the sample's correction): it grows with the
    /// head's turn, so it orders the samples in time.
    pub raw_unwrapped_deg: f64,
    /// Range, m (0 for no return).
    pub range_m: f64,
    /// Intensity (device units; 0 for the X4).
    pub intensity: u8,
    /// Interference flags (intensity layout only).
    pub flags: u8,
    /// When the packet holding this sample was received (its last byte), ns.
    pub received_ns: i64,
    /// Index of the sample in its packet.
    pub index_in_packet: u8,
    /// Samples in its packet.
    pub packet_len: u8,
}

/// One revolution: its samples in the order measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Revolution {
    /// The samples.
    pub samples: Vec<RevolutionSample>,
    /// Packets that made it.
    pub packets: usize,
    /// The packets' sample layout.
    pub layout: SampleLayout,
    /// Receive time of the first (ring-start) packet, ns.
    pub first_received_ns: i64,
    /// Receive time of the last packet, ns.
    pub last_received_ns: i64,
}

impl Revolution {
    /// Whether every sample has range 0: a degraded X4 emits such revolutions.
    pub fn is_all_zero(&self) -> bool {
        self.samples.iter().all(|s| s.range_m == 0.0)
    }
}

/// Counters of an assembler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AssemblerCounters {
    /// Revolutions completed.
    pub revolutions: u64,
    /// Of them, all-zero ones.
    pub all_zero_revolutions: u64,
    /// Packets dropped before the first ring start.
    pub packets_before_sync: u64,
    /// Open revolutions dropped for exceeding the duration or sample limit.
    pub revolutions_dropped: u64,
    /// Revolutions dropped for having fewer than the least samples (a ring start inside
    /// a turn).
    pub revolutions_short: u64,
    /// Packets whose angles go backwards (kept, their samples along the line as sent:
    /// a motor's spin-up).
    pub packets_backwards: u64,
}

impl AssemblerCounters {
    /// The sum of two counters (an assembler's and its predecessors' on the same port).
    pub fn plus(self, other: Self) -> Self {
        Self {
            revolutions: self.revolutions + other.revolutions,
            all_zero_revolutions: self.all_zero_revolutions + other.all_zero_revolutions,
            packets_before_sync: self.packets_before_sync + other.packets_before_sync,
            revolutions_dropped: self.revolutions_dropped + other.revolutions_dropped,
            revolutions_short: self.revolutions_short + other.revolutions_short,
            packets_backwards: self.packets_backwards + other.packets_backwards,
        }
    }
}

/// Turns a stream of scan packets into revolutions.
#[derive(Debug, Clone)]
pub struct RevolutionAssembler {
    config: AssemblerConfig,
    current: Option<Revolution>,
    last_unwrapped_deg: f64,
    counters: AssemblerCounters,
}

impl RevolutionAssembler {
    /// An assembler.
    pub fn new(config: AssemblerConfig) -> Self {
        Self {
            config,
            current: None,
            last_unwrapped_deg: 0.0,
            counters: AssemblerCounters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> AssemblerCounters {
        self.counters
    }

    /// Adds a packet received at `received_ns` (its last byte); returns the revolution
    /// this packet closed, if it is a ring start.
    pub fn push(&mut self, received_ns: i64, packet: &ScanPacket) -> Option<Revolution> {
        if packet.goes_backwards() {
            self.counters.packets_backwards += 1;
        }
        let mut done = None;
        if packet.is_ring_start() {
            done = self.current.take();
            self.current = Some(Revolution {
                samples: Vec::with_capacity(1024),
                packets: 0,
                layout: packet.layout(),
                first_received_ns: received_ns,
                last_received_ns: received_ns,
            });
        }
        let Some(rev) = self.current.as_mut() else {
            self.counters.packets_before_sync += 1;
            return None;
        };
        let too_long =
            received_ns.saturating_sub(rev.first_received_ns) > self.config.max_duration_ns;
        if too_long || rev.samples.len() + packet.len() > self.config.max_samples {
            self.current = None;
            self.counters.revolutions_dropped += 1;
            return self.finish(done);
        }
        let start = rev.samples.is_empty();
        let n = packet.len();
        for i in 0..n {
            let range_mm = packet.range_mm(i);
            let angle_deg = packet.sample_angle_deg(i, self.config.correction);
            let unwrapped_deg = if start && i == 0 {
                wrap_180(angle_deg)
            } else {
                self.last_unwrapped_deg + wrap_180(angle_deg - self.last_unwrapped_deg)
            };
            self.last_unwrapped_deg = unwrapped_deg;
            rev.samples.push(RevolutionSample {
                angle_deg,
                unwrapped_deg,
                raw_unwrapped_deg: unwrapped_deg - self.config.correction.correction_deg(range_mm),
                range_m: range_mm / 1000.0,
                intensity: packet.samples()[i].intensity,
                flags: packet.flags(i),
                received_ns,
                index_in_packet: i as u8,
                packet_len: n as u8,
            });
        }
        rev.packets += 1;
        rev.last_received_ns = received_ns;
        self.finish(done)
    }

    fn finish(&mut self, done: Option<Revolution>) -> Option<Revolution> {
        if done
            .as_ref()
            .is_some_and(|rev| rev.samples.len() < self.config.min_samples)
        {
            self.counters.revolutions_short += 1;
            return None;
        }
        if let Some(rev) = &done {
            self.counters.revolutions += 1;
            if rev.is_all_zero() {
                self.counters.all_zero_revolutions += 1;
            }
        }
        done
    }
}

/// `a` wrapped into (−180°, 180°].
fn wrap_180(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::x4::{RawSample, angle_to_raw};

    fn packet(ct: u8, from_deg: f64, to_deg: f64, n: usize, range_mm: f64) -> ScanPacket {
        ScanPacket::new(
            ct,
            angle_to_raw(from_deg),
            angle_to_raw(to_deg),
            SampleLayout::Plain,
            vec![RawSample::plain_from_mm(range_mm); n],
        )
        .unwrap()
    }

    #[test]
    fn revolutions_run_from_ring_start_to_ring_start() {
        let mut a = RevolutionAssembler::new(AssemblerConfig {
            correction: AngleCorrection::None,
            min_samples: 1,
            ..Default::default()
        });
        assert!(a.push(0, &packet(0, 300.0, 310.0, 11, 1000.0)).is_none());
        assert!(a.push(1, &packet(1, 0.0, 0.0, 1, 1000.0)).is_none());
        assert!(a.push(2, &packet(0, 1.0, 180.0, 80, 1000.0)).is_none());
        assert!(a.push(3, &packet(0, 181.0, 359.0, 80, 0.0)).is_none());
        let rev = a.push(4, &packet(1, 359.5, 359.5, 1, 0.0)).unwrap();
        assert_eq!(rev.samples.len(), 161);
        assert_eq!(rev.packets, 3);
        assert_eq!((rev.first_received_ns, rev.last_received_ns), (1, 3));
        assert_eq!(rev.samples[100].received_ns, 3);
        assert_eq!(rev.samples.last().unwrap().unwrapped_deg, 359.0);
        assert!(!rev.is_all_zero());
        let c = a.counters();
        assert_eq!((c.revolutions, c.packets_before_sync), (1, 1));
        // The next revolution started at 359.5°, i.e. −0.5° unwrapped.
        let next = a.push(5, &packet(1, 0.0, 0.0, 1, 0.0)).unwrap();
        assert_eq!(next.samples[0].unwrapped_deg, -0.5);
        assert!(next.is_all_zero());
        assert_eq!(a.counters().all_zero_revolutions, 1);
    }

    #[test]
    fn backwards_packets_are_counted_and_short_revolutions_dropped() {
        let mut a = RevolutionAssembler::new(AssemblerConfig {
            correction: AngleCorrection::None,
            ..Default::default()
        });
        a.push(0, &packet(1, 0.0, 0.0, 1, 1000.0));
        a.push(1, &packet(0, 1.0, 100.0, 80, 1000.0));
        // 100° back to 99°: a head that barely moved, not 359° forward.
        assert!(a.push(2, &packet(0, 100.0, 99.0, 20, 1000.0)).is_none());
        a.push(3, &packet(0, 101.0, 230.0, 80, 1000.0));
        a.push(3, &packet(0, 231.0, 359.0, 80, 1000.0));
        let rev = a.push(4, &packet(1, 359.5, 359.5, 1, 1000.0)).unwrap();
        assert_eq!(rev.samples.len(), 261);
        let back = &rev.samples[81..101];
        assert!((back[0].unwrapped_deg - 100.0).abs() < 1e-9);
        assert!((back[19].unwrapped_deg - 99.0).abs() < 1e-9);
        // A ring start a few samples later: the revolution it closes is too short.
        a.push(5, &packet(0, 0.5, 5.0, 10, 1000.0));
        assert!(a.push(6, &packet(1, 5.5, 5.5, 1, 1000.0)).is_none());
        let c = a.counters();
        assert_eq!(
            (c.packets_backwards, c.revolutions_short, c.revolutions),
            (1, 1, 1)
        );
        let sum = c.plus(c);
        assert_eq!((sum.packets_backwards, sum.revolutions), (2, 2));
    }

    #[test]
    fn a_revolution_without_end_is_dropped_after_two_seconds() {
        let mut a = RevolutionAssembler::new(AssemblerConfig::default());
        a.push(0, &packet(1, 0.0, 0.0, 1, 500.0));
        a.push(2_000_000_001, &packet(0, 1.0, 2.0, 2, 500.0));
        assert_eq!(a.counters().revolutions_dropped, 1);
        assert!(
            a.push(3_000_000_000, &packet(1, 0.0, 0.0, 1, 500.0))
                .is_none()
        );
    }
}
