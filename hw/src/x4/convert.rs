//! An X4 revolution → core [`LidarScan`] in the lidar-frame convention of `docs/model.md`.
//!
//! # Angles
//! The device measures its angle φ in its own sense (the X4: clockwise seen from above
//! its top) from its own zero. In the lidar frame L a beam has scan angle θ about L's
//! +x, from +y toward +z. [`ScanConfig`] says how the two relate:
//! `θ = zero_offset_rad + s · φ`, with `s = −1` when φ grows clockwise seen from L's +x
//! (an X4 whose top faces L's +x) and `s = +1` when it grows counter-clockwise.
//!
//! # Samples as measured
//! Every sample of the revolution becomes one sample of the scan, in the order measured,
//! at its own corrected angle ([`LidarScan::angles_rad`]): nothing is binned or
//! resampled, so no sample moves off the angle the wire and its range give it and none
//! is dropped for sharing a bin (the YDLidar ROS driver's 0.5° bins move them by up to
//! 0.25°). The angle is the *unwrapped* corrected one: a sample whose correction moves
//! it before 0° at the start of a revolution, or past 360° at its end, keeps its place
//! in time, so the scan can span a little more than 360° (two turns when a ring start was
//! missed: every sample is kept, its angle good modulo a turn).
//!
//! # Time
//! A sample's measuring time is estimated from its packet's receive time: the packet
//! can only be sent once its last sample is measured, so
//! `t = received − latency − wire_len · 10 / baud − (n − 1 − i) / sample_rate` for
//! sample i of n. The device samples on its own clock at the sample rate, so the samples'
//! times are a line of that slope in their place `k` on the clock (consecutive within a
//! packet; across packets, the gap in the uncorrected angle over the along-packet
//! spacing): `t = a + k / sample_rate`, its offset `a` the mean over the samples not
//! later than the line, refitted (delays only ever make a packet late). `stamp_ns` is `a`, each sample's offset `k /
//! sample_rate`, and `time_increment = 1 / sample_rate`. Fitting the slope as well
//! would let the arrival jitter of a loaded wire bend it (by 3 % through a pty).

use scantwin_core::sensor::LidarScan;

use super::Revolution;

/// The sense in which the device's angle grows, seen from L's +x axis looking back
/// toward the origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AngleSense {
    /// Clockwise: θ decreases as φ grows (an X4 with its top facing L's +x).
    Clockwise,
    /// Counter-clockwise: θ grows with φ (an X4 with its top facing L's −x).
    CounterClockwise,
}

impl AngleSense {
    /// `s` of `θ = zero_offset + s · φ`.
    pub fn sign(self) -> f64 {
        match self {
            AngleSense::Clockwise => -1.0,
            AngleSense::CounterClockwise => 1.0,
        }
    }
}

/// How a revolution becomes a `LidarScan`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanConfig {
    /// The sense of the device's angle in L.
    pub sense: AngleSense,
    /// The scan angle θ of the device's 0°, rad.
    pub zero_offset_rad: f64,
    /// Bins over 360° (720: 0.5°, the X4's resolution): the angular resolution the
    /// emulator's encoder may bend a sample's angle within (a quarter of a bin) when the
    /// wire cannot carry it on a packet's line. The converter does not bin.
    pub bins_per_rev: usize,
    /// Shortest valid range, m.
    pub range_min_m: f32,
    /// Longest valid range, m.
    pub range_max_m: f32,
    /// Samples per second.
    pub sample_rate_hz: f64,
    /// Serial baud rate (10 bits a byte on the wire).
    pub baud: u32,
    /// Further delay between a packet's last sample and its receive stamp, ns.
    pub latency_ns: i64,
}

impl Default for ScanConfig {
    /// The X4 with its top facing L's +x and its 0° along L's +y: clockwise, 720 bins,
    /// 0.12–10 m, 5 kHz, 128000 baud.
    fn default() -> Self {
        Self {
            sense: AngleSense::Clockwise,
            zero_offset_rad: 0.0,
            bins_per_rev: 720,
            range_min_m: 0.12,
            range_max_m: 10.0,
            sample_rate_hz: 5000.0,
            baud: 128_000,
            latency_ns: 0,
        }
    }
}

impl ScanConfig {
    /// The geometry of core's `LidarScan` as the simulator makes it: the X4 turning
    /// counter-clockwise seen from L's +x (its top toward L's −x), its 0° along L's −y
    /// (θ = −π), on a grid of `round(sample_rate / scan_rate)` bins (714 for the X4 at
    /// 7 Hz), with `spec`'s range limits and sample rate. With this configuration a
    /// revolution decodes onto the simulator's beams one for one, and the emulator's
    /// encoding is exactly invertible (within the wire's quantisation).
    ///
    /// ```
    /// use scantwin_hw::x4::{AngleSense, ScanConfig};
    /// let c = ScanConfig::for_lidar_spec(&Default::default());
    /// assert_eq!((c.sense, c.bins_per_rev), (AngleSense::CounterClockwise, 714));
    /// ```
    pub fn for_lidar_spec(spec: &scantwin_core::robot::LidarSpec) -> Self {
        let bins = (spec.sample_rate_hz / spec.scan_rate_hz).round().max(1.0) as usize;
        Self {
            sense: AngleSense::CounterClockwise,
            zero_offset_rad: -std::f64::consts::PI,
            bins_per_rev: bins,
            range_min_m: spec.range_min_m as f32,
            range_max_m: spec.range_max_m as f32,
            sample_rate_hz: spec.sample_rate_hz,
            ..Self::default()
        }
    }

    /// Scan angle θ in L of a device angle φ, rad.
    pub fn scan_angle_rad(&self, device_angle_deg: f64) -> f64 {
        self.zero_offset_rad + self.sense.sign() * device_angle_deg.to_radians()
    }

    /// Device angle φ in [0°, 360°) of a scan angle θ in L (the inverse of
    /// [`ScanConfig::scan_angle_rad`]).
    ///
    /// ```
    /// use scantwin_hw::x4::ScanConfig;
    /// let c = ScanConfig::default();
    /// assert!((c.device_angle_deg(c.scan_angle_rad(30.0)) - 30.0).abs() < 1e-12);
    /// ```
    pub fn device_angle_deg(&self, scan_angle_rad: f64) -> f64 {
        (self.sense.sign() * (scan_angle_rad - self.zero_offset_rad))
            .to_degrees()
            .rem_euclid(360.0)
    }

    /// Estimated time a sample was measured, ns (see the module docs).
    pub fn sample_time_ns(
        &self,
        received_ns: i64,
        wire_len: usize,
        index_in_packet: u8,
        packet_len: u8,
    ) -> i64 {
        let wire_ns = wire_len as f64 * 10.0 / f64::from(self.baud.max(1)) * 1e9;
        let after = f64::from(packet_len.saturating_sub(1).saturating_sub(index_in_packet));
        let before_ns = wire_ns + after * 1e9 / self.sample_rate_hz;
        received_ns
            .saturating_sub(self.latency_ns)
            .saturating_sub(before_ns.round() as i64)
    }

    /// The revolution as a `LidarScan` of its samples at their own angles and times
    /// (see the module docs): samples with no return are `NaN`, and an all-zero
    /// revolution ([`Revolution::is_all_zero`]) gives a scan of `NaN`s.
    pub fn to_lidar_scan(&self, rev: &Revolution) -> LidarScan {
        // Every sample, however far the revolution turned: a missed ring start makes
        // one of two turns, each sample still at its own angle and time.
        let period_ns = 1e9 / self.sample_rate_hz;
        let x = sample_clock(&rev.samples);
        // The time line t = a + period · x, in ns from the first packet's stamp
        // (absolute stamps would lose f64 precision).
        let t0 = rev.first_received_ns;
        let wire = |s: &super::RevolutionSample| rev.layout.packet_len(usize::from(s.packet_len));
        let pts: Vec<(f64, f64)> = rev
            .samples
            .iter()
            .zip(&x)
            .map(|(s, &x)| {
                let t =
                    self.sample_time_ns(s.received_ns, wire(s), s.index_in_packet, s.packet_len);
                (x, t.saturating_sub(t0) as f64)
            })
            .collect();
        let a = lower_offset(&pts, period_ns);
        let samples = rev.samples.iter().zip(&x).map(|(s, &x)| {
            let range = if s.range_m > 0.0 {
                s.range_m as f32
            } else {
                f32::NAN
            };
            let angle = self.scan_angle_rad(s.unwrapped_deg) as f32;
            ((angle, range, (period_ns * x * 1e-9) as f32), s.intensity)
        });
        let (samples, intensities): (Vec<_>, Vec<u8>) = samples.unzip();
        let turn = x.last().copied().unwrap_or(0.0) + 1.0;
        let mut scan = LidarScan::from_samples(
            t0.saturating_add(a.round() as i64),
            samples,
            (period_ns * 1e-9) as f32,
            (period_ns * 1e-9 * turn) as f32,
            (self.range_min_m, self.range_max_m),
        );
        if rev.layout != super::SampleLayout::Plain {
            scan.intensities = intensities.into_iter().map(f32::from).collect();
        }
        scan
    }
}

/// The jump between two packets' uncorrected angles, in along-packet spacings, beyond
/// which samples were lost between them: above the correction's span (10.3°, 17 spacings
/// of 0.6°), below a full packet of 40.
const LOST_PACKET_SPACINGS: f64 = 24.0;

/// Each sample's place on the device's sample clock, in sample periods from the first:
/// one period to the next sample, unless the uncorrected angle jumps by more than
/// [`LOST_PACKET_SPACINGS`] along-packet spacings between two packets: then a packet was
/// lost, and its samples' periods are left out rather than the next ones pulled early.
/// (A smaller jump is not a lost packet: an encoder that bends a packet's line to the
/// corrections of its ranges, as the emulator must for a scan on a grid, moves the
/// uncorrected angles by up to the correction's span, 10.3° over the X4's ranges.)
fn sample_clock(samples: &[super::RevolutionSample]) -> Vec<f64> {
    let mut steps: Vec<f64> = samples
        .windows(2)
        .filter(|w| w[1].index_in_packet == w[0].index_in_packet + 1)
        .map(|w| w[1].raw_unwrapped_deg - w[0].raw_unwrapped_deg)
        .filter(|d| *d > 0.0)
        .collect();
    let spacing = if steps.is_empty() {
        None
    } else {
        let mid = steps.len() / 2;
        Some(*steps.select_nth_unstable_by(mid, f64::total_cmp).1)
    };
    let mut x = Vec::with_capacity(samples.len());
    let mut at = 0.0;
    for (i, s) in samples.iter().enumerate() {
        if i > 0 {
            let previous = &samples[i - 1];
            let same_packet = s.index_in_packet == previous.index_in_packet + 1;
            let jump = match spacing {
                Some(spacing) if !same_packet => {
                    (s.raw_unwrapped_deg - previous.raw_unwrapped_deg) / spacing
                }
                _ => 1.0,
            };
            at += if jump > LOST_PACKET_SPACINGS {
                jump.round()
            } else {
                1.0
            };
        }
        x.push(at);
    }
    x
}

/// The offset of a revolution's time line `t = a + period · x` of known slope: the mean
/// residual, refitted (up to three times) on the samples not later than the line, as
/// long as at least half remain. Delivery delays (a loaded host, a USB adapter's latency
/// timer, a full wire) only ever make a packet late, so the earlier arrivals carry the
/// timing; on exact times the first mean is kept.
fn lower_offset(pts: &[(f64, f64)], period_ns: f64) -> f64 {
    /// Residuals within this are on the line (ns).
    const ON_LINE_NS: f64 = 1_000.0;
    let residuals: Vec<f64> = pts.iter().map(|&(x, t)| t - period_ns * x).collect();
    let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len().max(1) as f64;
    let mut a = mean(&residuals);
    for _ in 0..3 {
        let early: Vec<f64> = residuals
            .iter()
            .copied()
            .filter(|&r| r - a <= ON_LINE_NS)
            .collect();
        if early.len() == residuals.len() || 2 * early.len() < residuals.len() {
            break;
        }
        a = mean(&early);
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::x4::{AngleCorrection, AssemblerConfig, RawSample, RevolutionAssembler};
    use crate::x4::{SampleLayout, ScanPacket, angle_to_raw};

    /// A revolution at `rate_hz` of ideal packets: 5 kHz samples, 0.5° apart.
    fn revolution(range_mm: impl Fn(f64) -> f64, correction: AngleCorrection) -> Revolution {
        let mut asm = RevolutionAssembler::new(AssemblerConfig {
            correction,
            ..Default::default()
        });
        let period_ns = 200_000i64;
        let mut packets = vec![(0.0, 1)];
        let mut a = 0.5;
        while a < 360.0 {
            let n = 80.min(((360.0 - a) / 0.5) as usize);
            packets.push((a, n));
            a += n as f64 * 0.5;
        }
        packets.push((0.0, 1));
        let mut sample = 0i64;
        let mut out = None;
        for (ring, (from, n)) in packets.into_iter().enumerate() {
            let to = from + (n - 1) as f64 * 0.5;
            let samples = (0..n)
                .map(|i| RawSample::plain_from_mm(range_mm(from + i as f64 * 0.5)))
                .collect();
            let ct = u8::from(ring == 0 || from == 0.0 && n == 1);
            let p = ScanPacket::new(
                ct,
                angle_to_raw(from),
                angle_to_raw(to),
                SampleLayout::Plain,
                samples,
            )
            .unwrap();
            sample += n as i64;
            let wire_ns = (p.wire_len() as f64 * 10.0 / 128_000.0 * 1e9) as i64;
            let received = (sample - 1) * period_ns + wire_ns;
            if let Some(r) = asm.push(received, &p) {
                out = Some(r);
            }
        }
        out.unwrap()
    }

    #[test]
    fn an_uncorrected_revolution_fills_every_bin_at_its_own_time() {
        let rev = revolution(|_| 2000.0, AngleCorrection::None);
        assert_eq!(rev.samples.len(), 720);
        let cfg = ScanConfig::default();
        let scan = cfg.to_lidar_scan(&rev);
        assert_eq!(scan.len(), 720);
        assert!(scan.ranges_m.iter().all(|&r| r == 2.0));
        assert_eq!(scan.angle_min_rad, 0.0);
        assert!((f64::from(scan.angle_increment_rad) + 0.5f64.to_radians()).abs() < 1e-7);
        // Sample k was measured at k · 200 µs.
        assert!((scan.stamp_ns).abs() < 2, "{}", scan.stamp_ns);
        assert!((f64::from(scan.time_increment_s) - 2e-4).abs() < 1e-9);
        assert!((f64::from(scan.scan_time_s) - 0.144).abs() < 1e-6);
        // Beam times go through the f32 time_increment of LaserScan: within 10 ns.
        assert!((scan.beam_stamp_ns(719) - 143_800_000).abs() < 10);
    }

    #[test]
    fn every_sample_keeps_its_corrected_angle_and_the_scan_spans_the_seam() {
        // Near on one side, far on the other: corrections from about −7.3° to +2°.
        let range = |deg: f64| if deg < 180.0 { 3000.0 } else { 140.0 };
        let rev = revolution(range, AngleCorrection::Triangulation);
        let cfg = ScanConfig::default();
        let scan = cfg.to_lidar_scan(&rev);
        assert_eq!(scan.len(), rev.samples.len());
        assert!(scan.has_sample_angles());
        for (i, s) in rev.samples.iter().enumerate() {
            let measured = cfg.scan_angle_rad(s.unwrapped_deg);
            assert!(
                (scan.beam_angle_rad(i) - measured).abs() < 1e-6,
                "sample {i}"
            );
            // Sample k was measured at k · 200 µs, whatever its correction.
            let t = scan.beam_stamp_ns(i) - scan.stamp_ns;
            assert!((t - i as i64 * 200_000).abs() < 20, "sample {i}: {t}");
        }
        // The first sample, corrected to ≈ −7.3°, is before the device's 0°.
        let c = crate::x4::triangulation_correction_deg(3000.0);
        assert!(c < -7.0);
        assert!((f64::from(scan.angle_min_rad) - cfg.scan_angle_rad(c)).abs() < 1e-6);
        assert!(scan.stamp_ns.abs() < 2, "{}", scan.stamp_ns);
        assert_eq!(scan.valid_beams().count(), 720);
    }

    #[test]
    fn a_lost_packet_leaves_a_gap_in_time_not_a_shift() {
        let exact =
            ScanConfig::default().to_lidar_scan(&revolution(|_| 2000.0, AngleCorrection::None));
        let mut rev = revolution(|_| 2000.0, AngleCorrection::None);
        // The second 80-sample packet (samples 81..161) never arrived.
        rev.samples.drain(81..161);
        let scan = ScanConfig::default().to_lidar_scan(&rev);
        assert_eq!(scan.len(), 640);
        for (i, k) in (0..81).chain(161..720).enumerate() {
            assert!(
                (scan.beam_stamp_ns(i) - exact.beam_stamp_ns(k)).abs() < 20,
                "{k}"
            );
            assert_eq!(scan.beam_angle_rad(i), exact.beam_angle_rad(k));
        }
    }

    #[test]
    fn stamps_on_the_unix_epoch_keep_their_precision() {
        let mut rev = revolution(|_| 2000.0, AngleCorrection::None);
        let near = ScanConfig::default().to_lidar_scan(&rev);
        let epoch = 1_765_000_000_000_000_000i64;
        rev.first_received_ns += epoch;
        rev.last_received_ns += epoch;
        rev.samples.iter_mut().for_each(|s| s.received_ns += epoch);
        let far = ScanConfig::default().to_lidar_scan(&rev);
        assert_eq!(far.stamp_ns - epoch, near.stamp_ns);
        assert_eq!(far.time_increment_s, near.time_increment_s);
    }

    #[test]
    fn late_packets_do_not_bend_the_time_line() {
        let exact =
            ScanConfig::default().to_lidar_scan(&revolution(|_| 2000.0, AngleCorrection::None));
        let mut rev = revolution(|_| 2000.0, AngleCorrection::None);
        // A third of the packets arrive 3 ms late (a busy host), late in the turn.
        for s in rev
            .samples
            .iter_mut()
            .filter(|s| s.angle_deg > 200.0 && s.angle_deg < 320.0)
        {
            s.received_ns += 3_000_000;
        }
        let scan = ScanConfig::default().to_lidar_scan(&rev);
        assert!(
            (scan.stamp_ns - exact.stamp_ns).abs() < 2,
            "{}",
            scan.stamp_ns
        );
        assert!((scan.time_increment_s / exact.time_increment_s - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_revolution_past_one_turn_keeps_every_sample() {
        // A missed ring start: the second half of the samples one turn further on.
        let mut rev = revolution(|_| 2000.0, AngleCorrection::None);
        for s in &mut rev.samples[360..] {
            s.unwrapped_deg += 360.0;
            s.raw_unwrapped_deg += 360.0;
        }
        let scan = ScanConfig::default().to_lidar_scan(&rev);
        assert_eq!(scan.len(), 720);
        assert!(scan.ranges_m.iter().all(|&r| r == 2.0));
        let turned = scan.beam_angle_rad(700) - scan.beam_angle_rad(0);
        assert!((turned.abs() - (700.0 * 0.5 + 360.0_f64).to_radians()).abs() < 1e-5);
    }

    #[test]
    fn a_scan_counter_clockwise_with_an_offset() {
        let rev = revolution(|_| 1000.0, AngleCorrection::None);
        let cfg = ScanConfig {
            sense: AngleSense::CounterClockwise,
            zero_offset_rad: 1.0,
            ..Default::default()
        };
        let scan = cfg.to_lidar_scan(&rev);
        assert_eq!(scan.angle_min_rad, 1.0);
        assert!((scan.beam_angle_rad(180) - (1.0 + std::f64::consts::FRAC_PI_2)).abs() < 1e-5);
    }

    #[test]
    fn no_returns_are_nan_and_an_all_zero_revolution_is_flagged() {
        let rev = revolution(|_| 0.0, AngleCorrection::Triangulation);
        assert!(rev.is_all_zero());
        let scan = ScanConfig::default().to_lidar_scan(&rev);
        assert!(scan.ranges_m.iter().all(|r| r.is_nan()));
        assert_eq!(scan.valid_beams().count(), 0);
    }
}
