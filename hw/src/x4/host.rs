//! The host side of the X4 link, sans-IO: the start sequence, the health query, and the
//! scan stream turned into [`LidarScan`]s ([`crate::port::Device`]).
//!
//! On connect: DTR on (motor), `A5 65` (stop whatever was running), `A5 92` (health).
//! A health reply that is not "ok" is a warning; a missing one (many X4 units never
//! answer, or answer junk such as `ff ff ff ff`) is a warning after
//! [`X4Host::HEALTH_TIMEOUT_NS`], and the start goes on. Then `A5 60`; scan packets are
//! accepted even if the `A5 5A … 81` header got lost. Each packet is stamped with the
//! arrival of its last byte: the read's return time less the bytes after it at the baud
//! rate. A run of all-zero revolutions (a degraded X4) is reported when it starts and
//! when it ends. On stop: `A5 65`, DTR off.
//!
//! [`LidarScan`]: scantwin_core::sensor::LidarScan

use std::collections::VecDeque;

use scantwin_core::sensor::Message;

use super::{
    AssemblerConfig, AssemblerCounters, Command, Decoder, Frame, HealthStatus, RevolutionAssembler,
    SampleLayout, ScanConfig,
};
use crate::port::{Device, Event, Transmit};

/// Decode errors reported per connection before they are only counted.
const ERRORS_REPORTED: u64 = 5;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Idle,
    AwaitHealth,
    AwaitScanStart,
    Scanning,
}

/// Counters of the X4 host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct X4HostCounters {
    /// Connections (1 + reconnects).
    pub connections: u64,
    /// Revolutions converted to scans.
    pub revolutions: u64,
    /// Of them, all-zero ones.
    pub all_zero_revolutions: u64,
    /// Health queries left unanswered.
    pub health_missing: u64,
    /// Decode errors (bad checksum, junk, …).
    pub decode_errors: u64,
    /// The revolution assembler's counts over every connection: dropped revolutions
    /// (too long, too short) and backwards packets.
    pub assembly: AssemblerCounters,
}

/// The X4 host state machine.
#[derive(Debug)]
pub struct X4Host {
    scan: ScanConfig,
    assembler_config: AssemblerConfig,
    decoder: Decoder,
    assembler: RevolutionAssembler,
    state: State,
    deadline_ns: Option<i64>,
    transmit: VecDeque<Transmit>,
    events: VecDeque<Event>,
    zero_streak: u64,
    errors_this_connection: u64,
    counters: X4HostCounters,
}

impl X4Host {
    /// How long to wait for the health reply, ns.
    pub const HEALTH_TIMEOUT_NS: i64 = 500_000_000;
    /// How long to wait for the scan's reply header before taking packets anyway, ns.
    pub const SCAN_START_TIMEOUT_NS: i64 = 1_000_000_000;
    /// Silence that counts as an unplugged lidar, ns (it streams ~9 kB/s when scanning).
    pub const SILENCE_LIMIT_NS: i64 = 3_000_000_000;

    /// A host converting revolutions with `scan` and assembling with `assembler`.
    pub fn new(scan: ScanConfig, assembler: AssemblerConfig) -> Self {
        Self {
            scan,
            assembler_config: assembler,
            decoder: Decoder::new(SampleLayout::Plain),
            assembler: RevolutionAssembler::new(assembler),
            state: State::Idle,
            deadline_ns: None,
            transmit: VecDeque::new(),
            events: VecDeque::new(),
            zero_streak: 0,
            errors_this_connection: 0,
            counters: X4HostCounters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> X4HostCounters {
        X4HostCounters {
            assembly: self.counters.assembly.plus(self.assembler.counters()),
            ..self.counters
        }
    }

    fn send(&mut self, command: Command) {
        self.transmit
            .push_back(Transmit::Bytes(command.encode().to_vec()));
    }

    fn start_scan(&mut self, now_ns: i64) {
        self.send(Command::Scan);
        self.state = State::AwaitScanStart;
        self.deadline_ns = Some(now_ns + Self::SCAN_START_TIMEOUT_NS);
    }

    fn byte_ns(&self) -> f64 {
        1e10 / f64::from(self.scan.baud.max(1))
    }

    fn on_frame(&mut self, now_ns: i64, frame: Frame, stamp_ns: i64) {
        match frame {
            Frame::Health(health) => {
                if health.status != HealthStatus::Ok {
                    self.events.push_back(Event::Warning(format!(
                        "lidar health {:?}, error code {:#06x}",
                        health.status, health.error_code
                    )));
                }
                if self.state == State::AwaitHealth {
                    self.start_scan(now_ns);
                }
            }
            Frame::DeviceInfo(info) => self.events.push_back(Event::Info(format!(
                "lidar model {}, firmware {}.{}, hardware {}",
                info.model,
                info.firmware >> 8,
                info.firmware & 0xFF,
                info.hardware
            ))),
            Frame::ScanStarted(_) => {
                self.state = State::Scanning;
                self.deadline_ns = None;
            }
            Frame::Scan(packet) => {
                if self.state == State::AwaitScanStart {
                    self.state = State::Scanning;
                    self.deadline_ns = None;
                }
                if let Some(rev) = self.assembler.push(stamp_ns, &packet) {
                    self.counters.revolutions += 1;
                    if rev.is_all_zero() {
                        self.counters.all_zero_revolutions += 1;
                        if self.zero_streak == 0 {
                            self.events.push_back(Event::Warning(
                                "all-zero revolution: the lidar is degraded (no return in a whole turn)"
                                    .to_owned(),
                            ));
                        }
                        self.zero_streak += 1;
                    } else if self.zero_streak > 0 {
                        self.events.push_back(Event::Info(format!(
                            "lidar returns again after {} all-zero revolutions",
                            self.zero_streak
                        )));
                        self.zero_streak = 0;
                    }
                    let scan = self.scan.to_lidar_scan(&rev);
                    self.events.push_back(Event::Message(Message::Scan(scan)));
                }
            }
        }
    }
}

impl Device for X4Host {
    type Input = ();

    fn on_connect(&mut self, now_ns: i64) {
        self.counters.connections += 1;
        self.decoder.clear();
        // A revolution that straddles the loss is incomplete: start afresh.
        let old = std::mem::replace(
            &mut self.assembler,
            RevolutionAssembler::new(self.assembler_config),
        );
        self.counters.assembly = self.counters.assembly.plus(old.counters());
        self.errors_this_connection = 0;
        self.transmit.clear();
        self.transmit.push_back(Transmit::Dtr(true));
        self.send(Command::Stop);
        self.send(Command::Health);
        self.state = State::AwaitHealth;
        self.deadline_ns = Some(now_ns + Self::HEALTH_TIMEOUT_NS);
    }

    fn on_stop(&mut self, _now_ns: i64) {
        self.send(Command::Stop);
        self.transmit.push_back(Transmit::Dtr(false));
        self.state = State::Idle;
        self.deadline_ns = None;
    }

    fn handle_input(&mut self, _now_ns: i64, _input: ()) {}

    fn handle_bytes(&mut self, now_ns: i64, bytes: &[u8]) {
        self.decoder.push(bytes);
        let byte_ns = self.byte_ns();
        while let Some(item) = self.decoder.next() {
            let stamp_ns = now_ns - (self.decoder.pending_len() as f64 * byte_ns).round() as i64;
            match item {
                Ok(frame) => self.on_frame(now_ns, frame, stamp_ns),
                Err(e) => {
                    self.counters.decode_errors += 1;
                    self.errors_this_connection += 1;
                    if self.errors_this_connection <= ERRORS_REPORTED {
                        self.events
                            .push_back(Event::Warning(format!("lidar stream: {e}")));
                    }
                }
            }
        }
    }

    fn poll_transmit(&mut self) -> Option<Transmit> {
        self.transmit.pop_front()
    }

    fn poll_timeout(&self) -> Option<i64> {
        self.deadline_ns
    }

    fn handle_timeout(&mut self, now_ns: i64) {
        match self.state {
            State::AwaitHealth => {
                self.counters.health_missing += 1;
                self.events.push_back(Event::Warning(
                    "no health reply from the lidar (many X4 units never send one): starting the scan anyway"
                        .to_owned(),
                ));
                self.start_scan(now_ns);
            }
            State::AwaitScanStart => {
                self.events.push_back(Event::Warning(
                    "no scan reply header from the lidar: taking scan packets anyway".to_owned(),
                ));
                self.state = State::Scanning;
                self.deadline_ns = None;
            }
            State::Idle | State::Scanning => self.deadline_ns = None,
        }
    }

    fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    fn silence_limit_ns(&self) -> i64 {
        Self::SILENCE_LIMIT_NS
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::x4::{EmulatorConfig, EncodeConfig, X4Emulator};
    use scantwin_core::robot::LidarSpec;
    use scantwin_core::sensor::LidarScan;

    fn scan(stamp_ns: i64, range: f32) -> LidarScan {
        let n = 714;
        LidarScan {
            stamp_ns,
            angle_min_rad: -std::f32::consts::PI,
            angle_increment_rad: (std::f64::consts::TAU / n as f64) as f32,
            time_increment_s: 2e-4,
            scan_time_s: 0.1428,
            range_min_m: 0.12,
            range_max_m: 10.0,
            ranges_m: vec![range; n],
            ..Default::default()
        }
    }

    /// Host and emulator wired back to back, with `now` stepping in 1 ms.
    fn run(health: bool, degraded: bool) -> (X4Host, Vec<Event>) {
        let config = ScanConfig::for_lidar_spec(&LidarSpec::default());
        let mut host = X4Host::new(config, AssemblerConfig::default());
        let mut emu = X4Emulator::new(EmulatorConfig {
            encode: EncodeConfig {
                scan: config,
                ..Default::default()
            },
            health: health.then_some(crate::x4::Health {
                status: HealthStatus::Ok,
                error_code: 0,
            }),
            degraded,
            ..Default::default()
        });
        host.on_connect(0);
        let mut events = Vec::new();
        let mut next_scan = 0;
        for ms in 0..2000i64 {
            let now = ms * 1_000_000;
            while let Some(t) = host.poll_transmit() {
                match t {
                    Transmit::Bytes(b) => emu.handle_bytes(now, &b),
                    Transmit::Dtr(on) => emu.set_dtr(on),
                }
            }
            // The simulator hands over a scan once it is complete.
            if now >= next_scan + 142_800_000 {
                emu.push_scan(&scan(next_scan, 2.0)).unwrap();
                next_scan += 142_800_000;
            }
            let mut bytes = Vec::new();
            emu.poll_transmit(now, &mut bytes);
            host.handle_bytes(now, &bytes);
            if host.poll_timeout().is_some_and(|t| t <= now) {
                host.handle_timeout(now);
            }
            events.extend(std::iter::from_fn(|| host.poll_event()));
        }
        (host, events)
    }

    #[test]
    fn a_missing_health_reply_is_a_warning_and_the_scan_starts() {
        let (host, events) = run(false, false);
        assert_eq!(host.counters().health_missing, 1);
        assert!(
            events
                .iter()
                .any(|e| matches!(e, Event::Warning(w) if w.contains("health")))
        );
        let scans = events
            .iter()
            .filter(|e| matches!(e, Event::Message(Message::Scan(_))))
            .count();
        assert!(scans >= 5, "{scans} scans");
    }

    #[test]
    fn scans_come_through_and_all_zero_revolutions_are_reported_once() {
        let (host, events) = run(true, false);
        assert_eq!(host.counters().health_missing, 0);
        for e in &events {
            if let Event::Message(Message::Scan(s)) = e {
                assert_eq!(s.len(), 714);
                assert!(s.ranges_m.iter().all(|&r| (r - 2.0).abs() < 1e-6));
            }
        }
        let (host, events) = run(true, true);
        assert!(host.counters().all_zero_revolutions >= 5);
        let warnings = events
            .iter()
            .filter(|e| matches!(e, Event::Warning(w) if w.contains("all-zero")))
            .count();
        assert_eq!(warnings, 1);
    }
}
