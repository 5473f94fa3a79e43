//! The device side of the base board, sans-IO: the `ros_arduino_bridge` firmware's
//! commands in, its replies out, driven by core [`WheelState`]s and the caller's `now`.
//!
//! - `e`: the encoder counts at `now`, from the simulated wheel angles (interpolated
//!   between the two readings around `now`, truncated to whole counts, as a counter
//!   reads them), less the counts at the last `r`.
//! - `m <l> <r>`: target speeds in counts per PID interval; [`BaseEmulator::wheel_command`]
//!   gives them as wheel rates in rad/s for the simulated robot. After
//!   [`super::AUTO_STOP_INTERVAL_MS`] without an `m` the targets drop to 0, as the
//!   firmware's auto-stop does.
//! - `o <l> <r>` (raw PWM): acknowledged; the twin has no motor model below the PID, so it
//!   stops the wheels (`o 0 0` is how hosts stop them).
//! - `r`, `u`: acknowledged (`u` changes nothing: the simulated PID is ideal).
//! - `b`: the baud rate.
//! - anything else: `Invalid Command`.

use std::collections::VecDeque;
use std::f64::consts::TAU;

use scantwin_core::sensor::WheelState;

use super::{AUTO_STOP_INTERVAL_MS, BaseConfig, Command, CommandDecoder, Reply};

/// How many readings the emulator keeps for interpolation.
const KEPT_READINGS: usize = 64;

/// The emulated base board.
#[derive(Debug)]
pub struct BaseEmulator {
    config: BaseConfig,
    commands: CommandDecoder,
    out: Vec<u8>,
    readings: VecDeque<WheelState>,
    /// Counts at the last `r`.
    zero_counts: (i64, i64),
    /// Target speeds, counts per PID interval, and when they were set.
    target: Option<(i32, i32, i64)>,
    commands_seen: u64,
}

impl BaseEmulator {
    /// A board with `config`'s counts per revolution, PID rate, signs and baud.
    pub fn new(config: BaseConfig) -> Self {
        Self {
            config,
            commands: CommandDecoder::new(),
            out: Vec::new(),
            readings: VecDeque::with_capacity(KEPT_READINGS),
            zero_counts: (0, 0),
            target: None,
            commands_seen: 0,
        }
    }

    /// Commands handled so far.
    pub fn commands_seen(&self) -> u64 {
        self.commands_seen
    }

    /// A simulated encoder reading (wheel angles in rad).
    pub fn push_wheels(&mut self, wheels: &WheelState) {
        if self.readings.len() == KEPT_READINGS {
            self.readings.pop_front();
        }
        self.readings.push_back(*wheels);
    }

    /// The counters' raw values at `now_ns` (before any reset).
    fn raw_counts(&self, now_ns: i64) -> (i64, i64) {
        let counts = |rad: f64, sign: f64| (sign * rad / TAU * self.config.counts_per_rev).floor();
        let after = self.readings.iter().position(|w| w.stamp_ns > now_ns);
        let angles = |w: &WheelState| (w.left_angle_rad, w.right_angle_rad);
        let (l, r) = match after {
            Some(i) if i > 0 => {
                let (a, b) = (self.readings[i - 1], self.readings[i]);
                let t = (now_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns).max(1) as f64;
                (
                    a.left_angle_rad + (b.left_angle_rad - a.left_angle_rad) * t,
                    a.right_angle_rad + (b.right_angle_rad - a.right_angle_rad) * t,
                )
            }
            // Every reading is later than `now`: the oldest; none is: the newest.
            Some(_) => self.readings.front().map_or((0.0, 0.0), angles),
            None => self.readings.back().map_or((0.0, 0.0), angles),
        };
        (
            counts(l, self.config.left_sign) as i64,
            counts(r, self.config.right_sign) as i64,
        )
    }

    /// Bytes from the host, received at `now_ns`; replies are queued at once.
    pub fn handle_bytes(&mut self, now_ns: i64, bytes: &[u8]) {
        self.commands.push(bytes);
        while let Some(item) = self.commands.next() {
            let reply = match item {
                Err(_) => Reply::InvalidCommand,
                Ok(command) => {
                    self.commands_seen += 1;
                    match command {
                        Command::ReadEncoders => {
                            let (l, r) = self.raw_counts(now_ns);
                            // 32-bit counters, as on the board.
                            let wrap = |c: i64| i64::from(c as i32);
                            Reply::Encoders {
                                left: wrap(l - self.zero_counts.0),
                                right: wrap(r - self.zero_counts.1),
                            }
                        }
                        Command::ResetEncoders => {
                            self.zero_counts = self.raw_counts(now_ns);
                            self.target = None;
                            Reply::Ok
                        }
                        Command::MotorSpeeds { left, right } => {
                            self.target =
                                (left != 0 || right != 0).then_some((left, right, now_ns));
                            Reply::Ok
                        }
                        Command::RawPwm { .. } => {
                            self.target = None;
                            Reply::Ok
                        }
                        Command::UpdatePid { .. } => Reply::Ok,
                        Command::GetBaud => Reply::Number(i64::from(self.config.baud)),
                    }
                }
            };
            reply.encode(&mut self.out);
        }
    }

    /// The wheel rates the board drives at `now_ns`, rad/s (left, right): the last `m`
    /// targets, or 0 once the auto-stop interval has passed without one.
    pub fn wheel_command(&self, now_ns: i64) -> (f64, f64) {
        let Some((left, right, since)) = self.target else {
            return (0.0, 0.0);
        };
        if now_ns.saturating_sub(since) > AUTO_STOP_INTERVAL_MS as i64 * 1_000_000 {
            return (0.0, 0.0);
        }
        let rps = |counts: i32, sign: f64| {
            sign * f64::from(counts) * self.config.pid_rate_hz / self.config.counts_per_rev * TAU
        };
        (
            rps(left, self.config.left_sign),
            rps(right, self.config.right_sign),
        )
    }

    /// Appends the queued replies to `out`.
    pub fn poll_transmit(&mut self, out: &mut Vec<u8>) {
        out.append(&mut self.out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::ReplyDecoder;

    fn wheels(stamp_ns: i64, left_rad: f64, right_rad: f64) -> WheelState {
        WheelState {
            stamp_ns,
            left_angle_rad: left_rad,
            right_angle_rad: right_rad,
            ..Default::default()
        }
    }

    fn ask(emu: &mut BaseEmulator, now_ns: i64, line: &[u8]) -> Vec<Reply> {
        emu.handle_bytes(now_ns, line);
        let mut bytes = Vec::new();
        emu.poll_transmit(&mut bytes);
        let mut d = ReplyDecoder::new();
        d.push(&bytes);
        d.map(|r| r.unwrap()).collect()
    }

    #[test]
    fn encoders_are_interpolated_counts_and_reset_to_zero() {
        let mut emu = BaseEmulator::new(BaseConfig::default());
        emu.push_wheels(&wheels(0, 0.0, 0.0));
        emu.push_wheels(&wheels(20_000_000, TAU, -TAU));
        assert_eq!(
            ask(&mut emu, 10_000_000, b"e\r"),
            [Reply::Encoders {
                left: 800,
                right: -800
            }]
        );
        assert_eq!(ask(&mut emu, 20_000_000, b"r\r"), [Reply::Ok]);
        emu.push_wheels(&wheels(40_000_000, 2.0 * TAU, -2.0 * TAU));
        assert_eq!(
            ask(&mut emu, 40_000_000, b"e\rb\rx\r"),
            [
                Reply::Encoders {
                    left: 1600,
                    right: -1600
                },
                Reply::Number(57_600),
                Reply::InvalidCommand
            ]
        );
    }

    #[test]
    fn speed_targets_become_wheel_rates_and_stop_after_two_seconds() {
        let mut emu = BaseEmulator::new(BaseConfig::default());
        assert_eq!(ask(&mut emu, 0, b"m 53 -53\r"), [Reply::Ok]);
        let (l, r) = emu.wheel_command(1_000_000_000);
        // 53 counts per 1/30 s = 1590 counts/s ≈ 0.994 rev/s.
        assert!((l - 53.0 * 30.0 / 1600.0 * TAU).abs() < 1e-12 && r == -l);
        assert_eq!(emu.wheel_command(2_000_000_001), (0.0, 0.0));
        ask(&mut emu, 2_100_000_000, b"m 10 10\r");
        ask(&mut emu, 2_200_000_000, b"m 0 0\r");
        assert_eq!(emu.wheel_command(2_200_000_000), (0.0, 0.0));
    }
}
