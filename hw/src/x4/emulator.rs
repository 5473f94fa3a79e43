//! The device side of the X4, sans-IO: host commands in, the device's bytes out, driven
//! by core [`LidarScan`]s and the caller's `now`. The emulator on a pty and the tests
//! use it so that the real decode path ([`super::Decoder`], [`super::RevolutionAssembler`],
//! [`ScanConfig::to_lidar_scan`]) runs on simulated scans.
//!
//! # Encoding a scan ([`encode_scan`]), the inverse of the converter
//! Beam `i` of a scan has scan angle `θ_i` in L; the device angle is
//! `φ_i = s · (θ_i − zero_offset)` (the converter's `θ = zero_offset + s · φ`, `s = ±1`).
//! The X4 sends *uncorrected* angles and the host adds the triangulation correction
//! `c(d)` of each sample's range, so a sample must carry `u_i = φ_i − c(d_i)`, with
//! `d_i` the range *as quantised on the wire* (¼ mm), the value the host corrects with.
//! A packet carries its angles as a line, `FSA + k · (LSA − FSA)/(LSN − 1)` in 1/64°,
//! while `u_i` bends with the range: packets are cut greedily so that every sample of a
//! packet decodes within a tolerance of `u_i` (samples with no return only need to stay
//! within 0.4 of a bin of theirs). The tolerance starts at
//! [`EncodeConfig::angle_tolerance_deg`] (1/128°) and doubles, up to a quarter of a bin,
//! until the revolution fits the wire (95 % of `scan_time × baud / 10` bytes): range
//! noise makes `c(d)` jitter from sample to sample (0.012° per cm at 1 m), and cutting
//! at 1/128° would need ~3 samples a packet, twice what 128000 baud carries. Every
//! sample still lands in its own bin, so the decoded scan has the simulator's beam
//! angles exactly and its ranges within ¼ mm. The first beam of a scan goes alone in the
//! ring-start packet (CT bit 0 set, scan rate in 0.1 Hz in CT's upper bits), as the X4
//! sends it.
//!
//! A scan must turn the device's way (`s · angle_increment > 0`): the X4 measures in
//! increasing device angle, so a scan measured the other way round has no encoding.
//!
//! # Time
//! A packet can be sent once its last sample is measured: its *due* time is that beam's
//! stamp. [`X4Emulator`] lets the whole packet out one wire time later
//! (`wire_len · 10 / baud`), which is what the host's time model
//! ([`ScanConfig::sample_time_ns`]) undoes. Queueing behind the previous packet is not
//! modelled: the encoder keeps a revolution under 95 % of the wire's capacity, and at
//! that load a real UART's queue, carried over the ring start, would shift the start of
//! each revolution later than its end (measured: the fitted sample period 4 % short).

use std::collections::VecDeque;

use scantwin_core::sensor::LidarScan;

use super::reply::{DeviceInfo, Health, HealthStatus, ReplyHeader};
use super::{
    AngleCorrection, Command, CommandDecoder, Error, MAX_SAMPLES, RawSample, SampleLayout,
    ScanConfig, ScanPacket, angle_from_raw, angle_to_raw,
};

/// How scans are cut into packets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncodeConfig {
    /// The host's conversion (sense, zero offset, grid, baud).
    pub scan: ScanConfig,
    /// The correction the host applies ([`AngleCorrection::Triangulation`] for the X4).
    pub correction: AngleCorrection,
    /// Largest difference between a sample's decoded corrected angle and its beam
    /// angle that is tried first, degrees (1/128°: half the wire's step); doubled up to
    /// a quarter of a bin while the revolution does not fit the wire.
    pub angle_tolerance_deg: f64,
    /// Most samples a packet holds (the X4 sends 40; the protocol allows 80).
    pub max_packet_samples: u8,
}

impl Default for EncodeConfig {
    fn default() -> Self {
        Self {
            scan: ScanConfig::default(),
            correction: AngleCorrection::Triangulation,
            angle_tolerance_deg: 1.0 / 128.0,
            max_packet_samples: 40,
        }
    }
}

/// A packet and the time it may be sent (its last sample's stamp), ns.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TimedPacket {
    /// The stamp of the packet's last sample, ns.
    pub due_ns: i64,
    /// The packet.
    pub packet: ScanPacket,
}

/// The wire word of a range in m: ¼ mm, 0 for no return (`NaN`, out of limits).
fn distance_word(scan: &LidarScan, i: usize) -> RawSample {
    if scan.is_valid(i) {
        RawSample::plain_from_mm(f64::from(scan.ranges_m[i]) * 1000.0)
    } else {
        RawSample::default()
    }
}

/// `a − b` wrapped into (−180°, 180°].
fn diff_deg(a: f64, b: f64) -> f64 {
    let w = (a - b).rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

/// Cuts `scan` into X4 packets (see the module docs). Through the host's assembler and
/// `config.scan` they decode to the scan itself: every sample in its own bin (within
/// 1/128° of its beam where the wire allows, a quarter bin at most), ranges within ¼ mm.
///
/// ```
/// use scantwin_core::sensor::LidarScan;
/// use scantwin_hw::x4::{EncodeConfig, ScanConfig, encode_scan};
/// let config = EncodeConfig { scan: ScanConfig::for_lidar_spec(&Default::default()), ..Default::default() };
/// let n = config.scan.bins_per_rev;
/// let increment = (std::f64::consts::TAU / n as f64) as f32;
/// let scan = LidarScan {
///     angle_min_rad: -std::f32::consts::PI,
///     angle_increment_rad: increment,
///     time_increment_s: 2e-4,
///     range_min_m: 0.12,
///     range_max_m: 10.0,
///     ranges_m: vec![2.0; n],
///     ..Default::default()
/// };
/// let packets = encode_scan(&scan, &config)?;
/// assert!(packets[0].packet.is_ring_start());
/// assert_eq!(packets.iter().map(|p| p.packet.len()).sum::<usize>(), n);
/// # Ok::<(), scantwin_hw::x4::Error>(())
/// ```
pub fn encode_scan(scan: &LidarScan, config: &EncodeConfig) -> Result<Vec<TimedPacket>, Error> {
    let n = scan.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    if config.scan.sense.sign() * f64::from(scan.angle_increment_rad) <= 0.0 && n > 1 {
        return Err(Error::Unencodable {
            reason: "the scan turns against the device's angle sense",
        });
    }
    let bin_deg = 360.0 / config.scan.bins_per_rev.max(1) as f64;
    let budget = f64::from(scan.scan_time_s) * f64::from(config.scan.baud) / 10.0 * 0.95;
    let mut tolerance = config.angle_tolerance_deg;
    loop {
        let packets = cut(scan, config, tolerance)?;
        let bytes: usize = packets.iter().map(|p| p.packet.wire_len()).sum();
        if bytes as f64 <= budget || 2.0 * tolerance > 0.25 * bin_deg {
            return Ok(packets);
        }
        tolerance *= 2.0;
    }
}

/// The packets of `scan` with every return within `tolerance_deg` of its beam.
fn cut(
    scan: &LidarScan,
    config: &EncodeConfig,
    tolerance_deg: f64,
) -> Result<Vec<TimedPacket>, Error> {
    let n = scan.len();
    let s = config.scan.sense.sign();
    let bin_deg = 360.0 / config.scan.bins_per_rev.max(1) as f64;
    let raws: Vec<RawSample> = (0..n).map(|i| distance_word(scan, i)).collect();
    // Device angle φ_i (unwrapped, increasing) and the uncorrected angle u_i to send.
    let phi0 = config.scan.device_angle_deg(scan.beam_angle_rad(0));
    let wanted: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let phi = phi0 + (s * (scan.beam_angle_rad(i) - scan.beam_angle_rad(0))).to_degrees();
            let d_mm = f64::from(raws[i].distance) / 4.0;
            let tolerance = if raws[i].distance == 0 {
                0.4 * bin_deg
            } else {
                tolerance_deg
            };
            (phi - config.correction.correction_deg(d_mm), tolerance)
        })
        .collect();
    let rate_ct = if scan.scan_time_s > 0.0 {
        ((10.0 / f64::from(scan.scan_time_s)).round() as u8).min(127)
    } else {
        0
    };
    let fits = |from: usize, to: usize| -> bool {
        let fsa = angle_to_raw(wanted[from].0);
        let lsa = angle_to_raw(wanted[to].0);
        let first = angle_from_raw(fsa);
        let mut span = angle_from_raw(lsa) - first;
        if span < 0.0 {
            span += 360.0;
        }
        let len = to - from;
        // A packet's line only goes forward (a host drops one that goes back): where the
        // corrections of a depth edge turn the uncorrected angles back, a packet ends.
        if len > 0 && span > 180.0 {
            return false;
        }
        (from..=to).all(|k| {
            let at = if len == 0 {
                first
            } else {
                first + span * (k - from) as f64 / len as f64
            };
            diff_deg(at, wanted[k].0).abs() <= wanted[k].1
        })
    };
    let mut out = Vec::new();
    let mut from = 0;
    while from < n {
        // The ring-start packet holds the first beam alone, as on the device.
        let mut to = from;
        if from > 0 {
            let most = config.max_packet_samples.clamp(1, MAX_SAMPLES);
            let max_to = (from + usize::from(most) - 1).min(n - 1);
            while to < max_to && fits(from, to + 1) {
                to += 1;
            }
        }
        let ct = if from == 0 { 1 | (rate_ct << 1) } else { 0 };
        let packet = ScanPacket::new(
            ct,
            angle_to_raw(wanted[from].0),
            angle_to_raw(wanted[to].0),
            SampleLayout::Plain,
            raws[from..=to].to_vec(),
        )?;
        out.push(TimedPacket {
            due_ns: scan.beam_stamp_ns(to),
            packet,
        });
        from = to + 1;
    }
    Ok(out)
}

/// The scan angle, rad, each sample of `packets` decodes to on a host: its packet's line
/// at the sample, plus the correction of its range as the wire carries it, through
/// `config.scan`'s sense and zero offset (wrapped to one turn: compare angles modulo
/// 2π). A host that keeps every sample as measured records exactly these angles.
pub fn wire_scan_angles_rad(packets: &[TimedPacket], config: &EncodeConfig) -> Vec<f64> {
    packets
        .iter()
        .flat_map(|p| {
            (0..p.packet.len()).map(|i| {
                let device_deg = p.packet.sample_angle_deg(i, config.correction);
                config.scan.scan_angle_rad(device_deg)
            })
        })
        .collect()
}

/// What the emulated X4 is and how it behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmulatorConfig {
    /// How scans become packets (and the baud rate for the wire time).
    pub encode: EncodeConfig,
    /// The device-info reply.
    pub info: DeviceInfo,
    /// The health reply; `None`: no reply, as many X4 units do.
    pub health: Option<Health>,
    /// Send all-zero revolutions, as a degraded X4 does.
    pub degraded: bool,
}

impl Default for EmulatorConfig {
    fn default() -> Self {
        Self {
            encode: EncodeConfig::default(),
            info: DeviceInfo {
                model: 6,
                firmware: 0x0105,
                hardware: 1,
                serial: [0; 16],
            },
            health: Some(Health {
                status: HealthStatus::Ok,
                error_code: 0,
            }),
            degraded: false,
        }
    }
}

/// Counters of an emulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EmulatorCounters {
    /// Commands received.
    pub commands: u64,
    /// Scans encoded.
    pub scans_sent: u64,
    /// Scans dropped (not scanning, motor off, or started before the scan command).
    pub scans_dropped: u64,
    /// Packets sent.
    pub packets_sent: u64,
    /// Bytes sent.
    pub bytes_sent: u64,
}

/// The emulated X4: feed it the host's bytes ([`X4Emulator::handle_bytes`]) and the
/// simulated scans ([`X4Emulator::push_scan`]), and send what
/// [`X4Emulator::poll_transmit`] gives at the times [`X4Emulator::poll_timeout`] asks.
#[derive(Debug)]
pub struct X4Emulator {
    config: EmulatorConfig,
    commands: CommandDecoder,
    /// Since when the host asked for scans (`None`: idle).
    scanning_since_ns: Option<i64>,
    motor_on: bool,
    /// Replies to send now.
    replies: Vec<u8>,
    /// Packets waiting for their wire end time.
    queue: VecDeque<(i64, ScanPacket)>,
    counters: EmulatorCounters,
}

impl X4Emulator {
    /// An idle emulator with its motor on (a pty has no DTR line to switch it).
    pub fn new(config: EmulatorConfig) -> Self {
        Self {
            config,
            commands: CommandDecoder::new(),
            scanning_since_ns: None,
            motor_on: true,
            replies: Vec::new(),
            queue: VecDeque::new(),
            counters: EmulatorCounters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> EmulatorCounters {
        self.counters
    }

    /// Whether the host has started the scan.
    pub fn is_scanning(&self) -> bool {
        self.scanning_since_ns.is_some()
    }

    /// Switches degraded mode (all-zero revolutions) on or off.
    pub fn set_degraded(&mut self, degraded: bool) {
        self.config.degraded = degraded;
    }

    /// The DTR line: the X4's motor follows it; with the motor off no scan comes.
    pub fn set_dtr(&mut self, on: bool) {
        self.motor_on = on;
        if !on {
            self.queue.clear();
        }
    }

    /// Bytes from the host, received at `now_ns`.
    pub fn handle_bytes(&mut self, now_ns: i64, bytes: &[u8]) {
        self.commands.push(bytes);
        let commands: Vec<Command> = self.commands.by_ref().filter_map(Result::ok).collect();
        for command in commands {
            self.counters.commands += 1;
            match command {
                Command::Scan | Command::ForceScan => {
                    ReplyHeader::SCAN.encode(&mut self.replies);
                    self.scanning_since_ns = Some(now_ns);
                }
                Command::Stop | Command::ForceStop | Command::Reset => {
                    self.scanning_since_ns = None;
                    self.queue.clear();
                }
                Command::DeviceInfo => self.config.info.encode(&mut self.replies),
                Command::Health => {
                    if let Some(health) = self.config.health {
                        health.encode(&mut self.replies);
                    }
                }
                Command::Other(_) => {}
            }
        }
    }

    /// A simulated revolution. It is sent only if the host started the scan before its
    /// first beam and the motor is on; its packets leave at their due times.
    pub fn push_scan(&mut self, scan: &LidarScan) -> Result<(), Error> {
        let live = self.motor_on
            && self
                .scanning_since_ns
                .is_some_and(|since| since <= scan.stamp_ns);
        if !live {
            self.counters.scans_dropped += 1;
            return Ok(());
        }
        let packets = if self.config.degraded {
            let zero = LidarScan {
                ranges_m: vec![f32::NAN; scan.len()],
                ..scan.clone()
            };
            encode_scan(&zero, &self.config.encode)?
        } else {
            encode_scan(scan, &self.config.encode)?
        };
        let byte_ns = 1e10 / f64::from(self.config.encode.scan.baud.max(1));
        for p in packets {
            let end = p.due_ns + (p.packet.wire_len() as f64 * byte_ns).round() as i64;
            self.queue.push_back((end, p.packet));
        }
        self.counters.scans_sent += 1;
        Ok(())
    }

    /// Appends to `out` every byte due by `now_ns`.
    pub fn poll_transmit(&mut self, now_ns: i64, out: &mut Vec<u8>) {
        let before = out.len();
        out.append(&mut self.replies);
        while let Some((end, _)) = self.queue.front()
            && *end <= now_ns
        {
            if let Some((_, packet)) = self.queue.pop_front() {
                packet.encode(out);
                self.counters.packets_sent += 1;
            }
        }
        self.counters.bytes_sent += (out.len() - before) as u64;
    }

    /// When bytes are due next (now if replies wait).
    pub fn poll_timeout(&self) -> Option<i64> {
        if !self.replies.is_empty() {
            return Some(i64::MIN);
        }
        self.queue.front().map(|(end, _)| *end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::x4::{AssemblerConfig, Decoder, Frame, RevolutionAssembler};
    use scantwin_core::robot::LidarSpec;

    /// A scan as the simulator makes it: `n` beams from −π, counter-clockwise.
    fn sim_like_scan(stamp_ns: i64, range: impl Fn(usize) -> f32) -> LidarScan {
        let spec = LidarSpec::default();
        let n = (spec.sample_rate_hz / spec.scan_rate_hz).round() as usize;
        let increment = (std::f64::consts::TAU / n as f64) as f32;
        LidarScan {
            stamp_ns,
            angle_min_rad: -std::f32::consts::PI,
            angle_max_rad: (-std::f64::consts::PI + (n - 1) as f64 * f64::from(increment)) as f32,
            angle_increment_rad: increment,
            time_increment_s: (1.0 / spec.sample_rate_hz) as f32,
            scan_time_s: (n as f64 / spec.sample_rate_hz) as f32,
            range_min_m: 0.12,
            range_max_m: 10.0,
            ranges_m: (0..n).map(range).collect(),
            intensities: Vec::new(),
            ..Default::default()
        }
    }

    /// Encodes scans back to back and decodes them as the host does.
    fn round_trip(scans: &[LidarScan], config: &EncodeConfig) -> Vec<LidarScan> {
        let mut decoder = Decoder::new(SampleLayout::Plain);
        let mut assembler = RevolutionAssembler::new(AssemblerConfig::default());
        let mut out = Vec::new();
        let mut all = Vec::new();
        for scan in scans {
            all.extend(encode_scan(scan, config).unwrap());
        }
        // A last ring start closes the last revolution.
        let closing = sim_like_scan(scans.last().unwrap().end_stamp_ns() + 1, |_| 1.0);
        all.push(encode_scan(&closing, config).unwrap().remove(0));
        let byte_ns = 1e10 / f64::from(config.scan.baud);
        for p in all {
            // Received when the wire is done with it.
            let received = p.due_ns + (p.packet.wire_len() as f64 * byte_ns).round() as i64;
            decoder.push(&p.packet.to_bytes());
            while let Some(Ok(Frame::Scan(packet))) = decoder.next() {
                if let Some(rev) = assembler.push(received, &packet) {
                    out.push(config.scan.to_lidar_scan(&rev));
                }
            }
        }
        out
    }

    fn wall(i: usize) -> f32 {
        // A room-like profile: smooth walls, a jump, dropouts.
        match i {
            100..=110 => f32::NAN,
            300..=340 => 0.6,
            _ => 2.0 + (i as f32 * 0.01).sin(),
        }
    }

    #[test]
    fn decode_of_encode_is_the_scan_within_quantisation() {
        let config = EncodeConfig {
            scan: ScanConfig::for_lidar_spec(&LidarSpec::default()),
            ..Default::default()
        };
        let scans = [sim_like_scan(0, wall), sim_like_scan(142_800_000, |_| 3.5)];
        let decoded = round_trip(&scans, &config);
        assert_eq!(decoded.len(), 2);
        for (a, b) in scans.iter().zip(&decoded) {
            assert_eq!(a.len(), b.len());
            for i in 0..a.len() {
                let (ra, rb) = (a.ranges_m[i], b.ranges_m[i]);
                assert!(
                    ra.is_nan() && rb.is_nan() || (ra - rb).abs() <= 0.000_126,
                    "beam {i}: {ra} vs {rb}"
                );
                // Each sample at the angle the wire gives it: its beam's, within the
                // encoder's 1/128° and the wire's 1/64° step.
                let angle_error = (a.beam_angle_rad(i) - b.beam_angle_rad(i)).to_degrees();
                assert!(
                    !a.is_valid(i) || angle_error.abs() <= 1.0 / 64.0,
                    "beam {i}: {angle_error}°"
                );
                assert!(
                    (a.beam_stamp_ns(i) - b.beam_stamp_ns(i)).abs() < 1_000,
                    "beam {i}: {} vs {}",
                    a.beam_stamp_ns(i),
                    b.beam_stamp_ns(i)
                );
            }
            // Beam times: within 1 µs of the simulated ones (the fit over the packets).
            assert!(
                (a.stamp_ns - b.stamp_ns).abs() < 1_000,
                "{} {}",
                a.stamp_ns,
                b.stamp_ns
            );
            let period = f64::from(b.time_increment_s) / f64::from(a.time_increment_s);
            assert!((period - 1.0).abs() < 1e-4, "{period}");
        }
    }

    #[test]
    fn every_sample_decodes_within_a_64th_of_a_degree() {
        let config = EncodeConfig {
            scan: ScanConfig::for_lidar_spec(&LidarSpec::default()),
            ..Default::default()
        };
        let scan = sim_like_scan(0, wall);
        let mut worst: f64 = 0.0;
        let mut k = 0;
        for p in encode_scan(&scan, &config).unwrap() {
            for i in 0..p.packet.len() {
                let got = p.packet.sample_angle_deg(i, AngleCorrection::Triangulation);
                let want = (scan.beam_angle_rad(k).to_degrees() + 180.0).rem_euclid(360.0);
                if scan.is_valid(k) {
                    worst = worst.max(diff_deg(got, want).abs());
                }
                k += 1;
            }
        }
        assert_eq!(k, scan.len());
        assert!(worst <= 1.0 / 64.0, "{worst}");
    }

    #[test]
    fn packets_fit_the_x4_baud_rate_even_with_range_noise() {
        let config = EncodeConfig {
            scan: ScanConfig::for_lidar_spec(&LidarSpec::default()),
            ..Default::default()
        };
        // 1 % range noise from a fixed LCG: the correction jitters sample to sample.
        let mut state = 12345u64;
        let mut noise = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5
        };
        let noisy: Vec<f32> = (0..714)
            .map(|i| wall(i) * (1.0 + 0.035 * noise()))
            .collect();
        let bin_deg = 360.0 / 714.0;
        for scan in [sim_like_scan(0, wall), sim_like_scan(0, |i| noisy[i])] {
            let packets = encode_scan(&scan, &config).unwrap();
            let bytes: usize = packets.iter().map(|p| p.packet.wire_len()).sum();
            // 7 revolutions a second must fit 12800 bytes a second.
            assert!(
                bytes * 7 < 12_800,
                "{bytes} bytes in {} packets",
                packets.len()
            );
            let mut k = 0;
            for p in &packets {
                for i in 0..p.packet.len() {
                    let got = p.packet.sample_angle_deg(i, AngleCorrection::Triangulation);
                    let want = (scan.beam_angle_rad(k).to_degrees() + 180.0).rem_euclid(360.0);
                    assert!(diff_deg(got, want).abs() <= 0.4 * bin_deg, "beam {k}");
                    k += 1;
                }
            }
        }
    }

    #[test]
    fn a_scan_against_the_sense_is_refused() {
        let config = EncodeConfig::default(); // clockwise
        let err = encode_scan(&sim_like_scan(0, |_| 1.0), &config).unwrap_err();
        assert!(matches!(err, Error::Unencodable { .. }));
    }

    #[test]
    fn the_emulator_answers_and_streams_only_after_the_scan_command() {
        let mut emu = X4Emulator::new(EmulatorConfig {
            encode: EncodeConfig {
                scan: ScanConfig::for_lidar_spec(&LidarSpec::default()),
                ..Default::default()
            },
            health: None,
            ..Default::default()
        });
        emu.push_scan(&sim_like_scan(0, |_| 1.0)).unwrap();
        emu.handle_bytes(10, &[0xA5, 0x92, 0xA5, 0x90]);
        let mut out = Vec::new();
        emu.poll_transmit(10, &mut out);
        assert_eq!(out.len(), 27, "device info only: no health reply");
        emu.handle_bytes(1_000, &Command::Scan.encode());
        emu.push_scan(&sim_like_scan(2_000, |_| 1.0)).unwrap();
        out.clear();
        emu.poll_transmit(1_000, &mut out);
        assert_eq!(out, [0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81]);
        let first_due = emu.poll_timeout().unwrap();
        assert!(first_due > 2_000);
        emu.poll_transmit(i64::MAX, &mut out);
        assert_eq!(emu.counters().scans_sent, 1);
        assert_eq!(emu.counters().scans_dropped, 1);
        assert!(emu.poll_timeout().is_none());
    }
}
