//! The host side of the base-board link, sans-IO ([`crate::port::Device`]).
//!
//! - Polls the encoders with `e` every `poll_interval_ns` (the robot description's
//!   encoder rate, 50 Hz by default), at most two requests in flight; each reply becomes a
//!   [`WheelState`] stamped with its arrival less its wire time (the board reads its
//!   counters as it answers). Angles continue across reconnects and board resets.
//! - Wheel targets from the application ([`BaseHost::handle_input`], rad/s) go out as
//!   `m <l> <r>` at once when they change, and are repeated every
//!   [`BaseHost::RESEND_NS`], well inside the firmware's 2 s auto-stop.
//! - On stop: `m 0 0`.
//!
//! [`WheelState`]: scantwin_core::sensor::WheelState

use std::collections::VecDeque;

use scantwin_core::sensor::Message;

use super::{BaseConfig, Command, Reply, ReplyDecoder, WheelOdometer};
use crate::port::{Device, Event, Transmit};

/// Replies reported as odd per connection before they are only counted.
const ERRORS_REPORTED: u64 = 5;

/// Counters of the base host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BaseHostCounters {
    /// Connections (1 + reconnects).
    pub connections: u64,
    /// Encoder readings.
    pub readings: u64,
    /// `e` requests left unanswered.
    pub unanswered: u64,
    /// `m` commands sent.
    pub motor_commands: u64,
    /// Bad or unexpected replies.
    pub bad_replies: u64,
}

/// The base-board host state machine. Input: wheel rates (left, right) in rad/s.
#[derive(Debug)]
pub struct BaseHost {
    config: BaseConfig,
    poll_interval_ns: i64,
    decoder: ReplyDecoder,
    odometer: WheelOdometer,
    next_poll_ns: i64,
    /// Send times of the `e` requests in flight.
    in_flight: VecDeque<i64>,
    /// The current `m` target (counts per PID interval) and when it was last sent.
    target: Option<(Command, i64)>,
    connected: bool,
    transmit: VecDeque<Transmit>,
    events: VecDeque<Event>,
    errors_this_connection: u64,
    counters: BaseHostCounters,
}

impl BaseHost {
    /// How often an unchanged target is sent again, ns.
    pub const RESEND_NS: i64 = 500_000_000;
    /// An `e` unanswered this long is given up, ns.
    pub const REPLY_TIMEOUT_NS: i64 = 500_000_000;
    /// Silence that counts as an unplugged board, ns.
    pub const SILENCE_LIMIT_NS: i64 = 1_000_000_000;

    /// A host for a board with `config`, polling every `poll_interval_ns`.
    pub fn new(config: BaseConfig, poll_interval_ns: i64) -> Self {
        Self {
            config,
            poll_interval_ns: poll_interval_ns.max(1_000_000),
            decoder: ReplyDecoder::new(),
            odometer: WheelOdometer::new(config),
            next_poll_ns: 0,
            in_flight: VecDeque::new(),
            target: None,
            connected: false,
            transmit: VecDeque::new(),
            events: VecDeque::new(),
            errors_this_connection: 0,
            counters: BaseHostCounters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> BaseHostCounters {
        self.counters
    }

    fn send(&mut self, command: Command) {
        let mut bytes = Vec::new();
        command.encode(&mut bytes);
        self.transmit.push_back(Transmit::Bytes(bytes));
    }

    fn send_target(&mut self, now_ns: i64) {
        if let Some((command, _)) = self.target {
            self.send(command);
            self.counters.motor_commands += 1;
            self.target = Some((command, now_ns));
        }
    }

    fn odd(&mut self, text: String) {
        self.counters.bad_replies += 1;
        self.errors_this_connection += 1;
        if self.errors_this_connection <= ERRORS_REPORTED {
            self.events.push_back(Event::Warning(text));
        }
    }
}

impl Device for BaseHost {
    type Input = (f64, f64);

    fn on_connect(&mut self, now_ns: i64) {
        self.counters.connections += 1;
        self.connected = true;
        self.decoder.clear();
        self.odometer.resync();
        self.in_flight.clear();
        self.transmit.clear();
        self.errors_this_connection = 0;
        self.next_poll_ns = now_ns;
        self.send_target(now_ns);
    }

    fn on_stop(&mut self, now_ns: i64) {
        self.target = Some((Command::MotorSpeeds { left: 0, right: 0 }, now_ns));
        self.send_target(now_ns);
        self.target = None;
        self.connected = false;
    }

    fn handle_input(&mut self, now_ns: i64, (left_rps, right_rps): (f64, f64)) {
        let command = self.config.motor_speeds(left_rps, right_rps);
        let changed = self.target.is_none_or(|(c, _)| c != command);
        self.target = Some((command, self.target.map_or(now_ns, |(_, t)| t)));
        if changed && self.connected {
            self.send_target(now_ns);
        }
    }

    fn handle_bytes(&mut self, now_ns: i64, bytes: &[u8]) {
        self.decoder.push(bytes);
        let byte_ns = 1e10 / f64::from(self.config.baud.max(1));
        while let Some(item) = self.decoder.next() {
            match item {
                Ok(Reply::Encoders { left, right }) => {
                    self.in_flight.pop_front();
                    let line = format!("{left} {right}\r\n").len();
                    let after = self.decoder.pending_len() + line;
                    let stamp_ns = now_ns - (after as f64 * byte_ns).round() as i64;
                    let wheels = self.odometer.update(stamp_ns, left, right);
                    self.counters.readings += 1;
                    self.events
                        .push_back(Event::Message(Message::Wheels(wheels)));
                }
                Ok(Reply::Ok) => {}
                Ok(reply) => self.odd(format!("base board: unexpected reply {reply:?}")),
                Err(e) => self.odd(format!("base board: {e}")),
            }
        }
    }

    fn poll_transmit(&mut self) -> Option<Transmit> {
        self.transmit.pop_front()
    }

    fn poll_timeout(&self) -> Option<i64> {
        if !self.connected {
            return None;
        }
        let resend = self.target.map(|(_, t)| t + Self::RESEND_NS);
        Some(resend.map_or(self.next_poll_ns, |r| r.min(self.next_poll_ns)))
    }

    fn handle_timeout(&mut self, now_ns: i64) {
        while self
            .in_flight
            .front()
            .is_some_and(|&t| now_ns - t > Self::REPLY_TIMEOUT_NS)
        {
            self.in_flight.pop_front();
            self.counters.unanswered += 1;
        }
        if now_ns >= self.next_poll_ns {
            if self.in_flight.len() < 2 {
                self.send(Command::ReadEncoders);
                self.in_flight.push_back(now_ns);
            }
            self.next_poll_ns += self.poll_interval_ns;
            if self.next_poll_ns <= now_ns {
                self.next_poll_ns = now_ns + self.poll_interval_ns;
            }
        }
        if self
            .target
            .is_some_and(|(_, t)| now_ns - t >= Self::RESEND_NS)
        {
            self.send_target(now_ns);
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
    use crate::base::BaseEmulator;
    use scantwin_core::sensor::WheelState;
    use std::f64::consts::TAU;

    #[test]
    fn polls_encoders_drives_and_resends_targets() {
        let config = BaseConfig::default();
        let mut host = BaseHost::new(config, 20_000_000);
        let mut board = BaseEmulator::new(config);
        host.on_connect(0);
        host.handle_input(0, (TAU, TAU));
        let mut wheels = Vec::new();
        let mut commanded = (0.0, 0.0);
        for ms in 0..3000i64 {
            let now = ms * 1_000_000;
            // The board's wheels turn at what it was told.
            let angle = TAU * now as f64 * 1e-9;
            board.push_wheels(&WheelState {
                stamp_ns: now,
                left_angle_rad: angle,
                right_angle_rad: angle,
                ..Default::default()
            });
            if host.poll_timeout().is_some_and(|t| t <= now) {
                host.handle_timeout(now);
            }
            while let Some(Transmit::Bytes(b)) = host.poll_transmit() {
                board.handle_bytes(now, &b);
            }
            let mut out = Vec::new();
            board.poll_transmit(&mut out);
            host.handle_bytes(now, &out);
            commanded = board.wheel_command(now);
            while let Some(e) = host.poll_event() {
                if let Event::Message(Message::Wheels(w)) = e {
                    wheels.push(w);
                }
            }
        }
        // 50 Hz for 3 s; the target survives the 2 s auto-stop since it is resent.
        assert!((148..=151).contains(&wheels.len()), "{}", wheels.len());
        assert!((commanded.0 - 53.0 * 30.0 / 1600.0 * TAU).abs() < 1e-9);
        assert!(host.counters().motor_commands >= 6);
        let last = wheels.last().unwrap();
        assert!((last.left_angle_rad - TAU * 2.98).abs() < 0.05, "{last:?}");
        assert!((last.left_rate_rps - TAU).abs() < 0.5, "{last:?}");
    }
}
