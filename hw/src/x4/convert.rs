//! An X4 revolution → core [`LidarScan`] in the lidar-frame convention of `docs/model.md`.
//!
//! # Angles
//! The device measures its angle φ in its own sense (the X4: clockwise seen from above
//! its top) from its own zero. In the lidar frame L a beam has scan angle θ about L's
//! +x, from +y toward +z. [`ScanConfig`] says how the two relate:
//! `θ = zero_offset_rad + s · φ`, with `s = −1` when φ grows clockwise seen from L's +x
//! (an X4 whose top faces L's +x) and `s = +1` when it grows counter-clockwise.
//!
//! # Bins
//! `LaserScan` needs uniformly spaced beams, but corrected sample angles are not
//! uniform. Like the YDLidar ROS driver, the revolution is resampled onto a fixed grid
//! of `bins_per_rev` bins of device angle (bin k centred on `k · 360°/N`), keeping per
//! bin the sample nearest its centre, returns before non-returns. Bins run in
//! measuring order (angle_increment = `s · 2π/N`), so that beam times increase with
//! the index. The grid is indexed by the *unwrapped* corrected angle: a sample whose
//! correction moves it before 0° at the start of a revolution, or past 360° at its end,
//! gets a bin index below 0 or from N on, and the scan covers bins `k_first..=k_last`.
//! The scan can therefore span a little more than 360° (a direction seen at both ends of
//! the revolution appears twice, each time with its own correct time) instead of
//! putting a beam measured at the start into a bin whose time says the end.
//!
//! # Time
//! A sample's measuring time is estimated from its packet's receive time: the packet
//! can only be sent once its last sample is measured, so
//! `t = received − latency − wire_len · 10 / baud − (n − 1 − i) / sample_rate` for
//! sample i of n. `LaserScan` times are linear in the beam index, so a least-squares
//! line `t = a + b · k` is fitted over the kept samples: `stamp_ns` is its value at
//! `k_first`, `time_increment` its slope and `scan_time = N · slope`.

use std::f64::consts::TAU;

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
    /// Bins over 360° (720: 0.5°, the X4's resolution).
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

    /// The revolution as a `LidarScan` (see the module docs). Bins with no sample, and
    /// samples with no return, are `NaN`. An all-zero revolution
    /// ([`Revolution::is_all_zero`]) gives a scan of `NaN`s.
    pub fn to_lidar_scan(&self, rev: &Revolution) -> LidarScan {
        let n_bins = self.bins_per_rev.max(1) as f64;
        let bin_deg = 360.0 / n_bins;
        // One turn and a margin for the correction (under 8°): anything further out is
        // not one revolution (a lost ring start, or a corrupted stream).
        let k_range = -(n_bins / 4.0)..(n_bins * 1.25);
        // (bin, |offset from centre|, has return, sample index)
        let mut best: Vec<(i64, f64, bool, usize)> = Vec::with_capacity(rev.samples.len());
        for (i, s) in rev.samples.iter().enumerate() {
            let k = (s.unwrapped_deg / bin_deg).round();
            if !k_range.contains(&k) {
                continue;
            }
            let off = (s.unwrapped_deg - k * bin_deg).abs();
            best.push((k as i64, off, s.range_m > 0.0, i));
        }
        // Per bin: returns first, then nearest to the centre.
        best.sort_by(|a, b| a.0.cmp(&b.0).then(b.2.cmp(&a.2)).then(a.1.total_cmp(&b.1)));
        best.dedup_by_key(|e| e.0);
        let (Some(first), Some(last)) = (best.first(), best.last()) else {
            return LidarScan {
                stamp_ns: rev.first_received_ns,
                angle_increment_rad: (self.sense.sign() * TAU / n_bins) as f32,
                range_min_m: self.range_min_m,
                range_max_m: self.range_max_m,
                ..Default::default()
            };
        };
        let (k_first, k_last) = (first.0, last.0);
        let len = (k_last - k_first + 1) as usize;

        // Least-squares time line over the kept samples, t = a + b·(k − k_first), in ns
        // from the first packet's stamp (absolute stamps would lose f64 precision).
        let t0 = rev.first_received_ns;
        let wire = |s: &super::RevolutionSample| rev.layout.packet_len(usize::from(s.packet_len));
        let pts: Vec<(f64, f64)> = best
            .iter()
            .map(|&(k, _, _, i)| {
                let s = &rev.samples[i];
                let t =
                    self.sample_time_ns(s.received_ns, wire(s), s.index_in_packet, s.packet_len);
                ((k - k_first) as f64, t.saturating_sub(t0) as f64)
            })
            .collect();
        let (a, b) = fit_lower_line(&pts, 1e9 / self.sample_rate_hz);

        let mut ranges_m = vec![f32::NAN; len];
        let has_intensity = rev.layout != super::SampleLayout::Plain;
        let mut intensities = if has_intensity {
            vec![0.0; len]
        } else {
            Vec::new()
        };
        for &(k, _, has_return, i) in &best {
            let j = (k - k_first) as usize;
            let s = &rev.samples[i];
            if has_return {
                ranges_m[j] = s.range_m as f32;
            }
            if has_intensity {
                intensities[j] = f32::from(s.intensity);
            }
        }
        let increment = self.sense.sign() * TAU / n_bins;
        let angle_min = self.zero_offset_rad + k_first as f64 * increment;
        LidarScan {
            stamp_ns: t0.saturating_add(a.round() as i64),
            angle_min_rad: angle_min as f32,
            angle_max_rad: (angle_min + (len - 1) as f64 * increment) as f32,
            angle_increment_rad: increment as f32,
            time_increment_s: (b * 1e-9) as f32,
            scan_time_s: (b * 1e-9 * n_bins) as f32,
            range_min_m: self.range_min_m,
            range_max_m: self.range_max_m,
            ranges_m,
            intensities,
        }
    }
}

/// The time line of a revolution: a least-squares line, refitted (up to three times) on
/// the points not later than it, as long as at least half remain. Delivery delays (a
/// loaded host, a USB adapter's latency timer) only ever make a packet late, so the
/// earliest arrivals carry the timing; on exact times the first fit is kept.
fn fit_lower_line(pts: &[(f64, f64)], default_slope: f64) -> (f64, f64) {
    /// Residuals within this are on the line (ns).
    const ON_LINE_NS: f64 = 1_000.0;
    let (mut a, mut b) = fit_line(pts, default_slope);
    for _ in 0..3 {
        let early: Vec<(f64, f64)> = pts
            .iter()
            .copied()
            .filter(|&(x, y)| y - (a + b * x) <= ON_LINE_NS)
            .collect();
        if early.len() == pts.len() || 2 * early.len() < pts.len() {
            break;
        }
        (a, b) = fit_line(&early, default_slope);
    }
    (a, b)
}

/// Least-squares line through `pts` (x, y): `(intercept, slope)`; with fewer than two
/// distinct x the slope is `default_slope`.
fn fit_line(pts: &[(f64, f64)], default_slope: f64) -> (f64, f64) {
    let n = pts.len() as f64;
    if pts.is_empty() {
        return (0.0, default_slope);
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { default_slope };
    (my - slope * mx, slope)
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
    fn corrected_angles_land_in_their_bins_and_the_scan_spans_the_seam() {
        // Far everywhere: every sample moves by about −7.3°.
        let rev = revolution(|_| 3000.0, AngleCorrection::Triangulation);
        let c = crate::x4::triangulation_correction_deg(3000.0);
        let scan = ScanConfig::default().to_lidar_scan(&rev);
        let k_first = (c / 0.5).round() as i64;
        assert_eq!(k_first, -15);
        let angle_min = -(k_first as f64 * 0.5).to_radians();
        assert!((f64::from(scan.angle_min_rad) - angle_min).abs() < 1e-6);
        assert_eq!(scan.len(), 720);
        // The first beam (≈ −7.5°) was measured first, at t ≈ 0.
        assert!(scan.stamp_ns.abs() < 250_000, "{}", scan.stamp_ns);
        // Each beam's angle is within half a bin of a corrected sample angle.
        let valid = scan.valid_beams().count();
        assert_eq!(valid, 720);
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
    fn samples_beyond_one_turn_are_dropped() {
        let mut rev = revolution(|_| 2000.0, AngleCorrection::None);
        rev.samples[700].unwrapped_deg += 3600.0;
        let scan = ScanConfig::default().to_lidar_scan(&rev);
        assert_eq!(scan.len(), 720);
        assert!(scan.ranges_m[700].is_nan());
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
