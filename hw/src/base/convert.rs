//! Encoder counts → core [`WheelState`], and wheel rates → `m` targets.
//!
//! # Assumptions (the board's firmware is `ros_arduino_bridge`)
//! - `PID_RATE` 30 Hz: `m` targets are counts per 1/30 s.
//! - Counts per wheel revolution from the robot description (core's `EncoderSpec`,
//!   1600 by default); positive counts drive the robot forward on both wheels (set
//!   `left_sign`/`right_sign` to −1 for a wheel wired the other way).
//! - 57600 baud (the original firmware; many forks use 115200).
//! - Counters are 32-bit (`long` on the AVR and the STM32) and may wrap; a step between
//!   two readings is taken modulo 2³², so it must stay under 2³¹ counts.
//! - The board stops the motors when no `m` arrives for `AUTO_STOP_INTERVAL` (2 s): the
//!   driver must repeat its target.

use std::f64::consts::TAU;

use scantwin_core::robot::EncoderSpec;
use scantwin_core::sensor::WheelState;

/// The firmware's default PID rate, Hz.
pub const PID_RATE_HZ: f64 = 30.0;
/// The original firmware's baud rate.
pub const DEFAULT_BAUD: u32 = 57_600;
/// The firmware's auto-stop interval, ms.
pub const AUTO_STOP_INTERVAL_MS: u64 = 2000;

/// The base board's figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseConfig {
    /// Encoder counts per wheel revolution.
    pub counts_per_rev: f64,
    /// PID loop rate of the firmware, Hz.
    pub pid_rate_hz: f64,
    /// +1, or −1 if the left encoder counts down when the robot drives forward.
    pub left_sign: f64,
    /// +1, or −1 if the right encoder counts down when the robot drives forward.
    pub right_sign: f64,
    /// Serial baud rate.
    pub baud: u32,
}

impl Default for BaseConfig {
    /// Core's default encoder (1600 counts/rev), 30 Hz, both signs +1, 57600 baud.
    fn default() -> Self {
        Self::from_spec(&EncoderSpec::default())
    }
}

impl BaseConfig {
    /// The default with the counts per revolution of `spec`.
    pub fn from_spec(spec: &EncoderSpec) -> Self {
        Self {
            counts_per_rev: f64::from(spec.counts_per_rev),
            pid_rate_hz: PID_RATE_HZ,
            left_sign: 1.0,
            right_sign: 1.0,
            baud: DEFAULT_BAUD,
        }
    }

    /// The `m` target for a wheel rate in rad/s: counts per PID interval, rounded.
    ///
    /// ```
    /// use scantwin_hw::base::BaseConfig;
    /// // One revolution a second: 1600 counts/s, 53.3 counts per 1/30 s.
    /// assert_eq!(BaseConfig::default().counts_per_interval(std::f64::consts::TAU), 53);
    /// ```
    pub fn counts_per_interval(&self, rate_rps: f64) -> i32 {
        let counts = rate_rps / TAU * self.counts_per_rev / self.pid_rate_hz;
        counts
            .round()
            .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }

    /// The `m` command for left and right wheel rates in rad/s.
    pub fn motor_speeds(&self, left_rps: f64, right_rps: f64) -> super::Command {
        super::Command::MotorSpeeds {
            left: self.counts_per_interval(left_rps * self.left_sign),
            right: self.counts_per_interval(right_rps * self.right_sign),
        }
    }
}

/// Turns successive encoder readings into wheel angles and rates.
///
/// Angles accumulate from the first reading (which is angle 0) and survive counter
/// resets ([`WheelOdometer::counters_reset`]) and 32-bit wrap-around. The rate is the
/// change since the previous reading over the time between them (0 on the first).
#[derive(Debug, Clone)]
pub struct WheelOdometer {
    config: BaseConfig,
    last: Option<(i64, i64, i64)>,
    left_counts: i64,
    right_counts: i64,
}

impl WheelOdometer {
    /// An odometer.
    pub fn new(config: BaseConfig) -> Self {
        Self {
            config,
            last: None,
            left_counts: 0,
            right_counts: 0,
        }
    }

    /// Tells the odometer the board's counters were reset to 0 (after an `r` command
    /// was acknowledged), so the next reading counts from 0.
    pub fn counters_reset(&mut self) {
        if let Some((stamp, _, _)) = self.last {
            self.last = Some((stamp, 0, 0));
        }
    }

    /// Forgets the last reading but keeps the angles: the next reading continues from
    /// here whatever the counters say (after a reconnect, the board may have restarted).
    pub fn resync(&mut self) {
        self.last = None;
    }

    /// Adds a reading of the counters at `stamp_ns`.
    pub fn update(&mut self, stamp_ns: i64, left: i64, right: i64) -> WheelState {
        let step = |now: i64, before: i64| i64::from(now.wrapping_sub(before) as i32);
        let (dl, dr, dt_s) = match self.last {
            Some((t, l, r)) => (step(left, l), step(right, r), (stamp_ns - t) as f64 * 1e-9),
            None => (0, 0, 0.0),
        };
        self.last = Some((stamp_ns, left, right));
        self.left_counts += dl;
        self.right_counts += dr;
        let rad = TAU / self.config.counts_per_rev;
        let rate = |d: i64, sign: f64| {
            if dt_s > 0.0 {
                sign * d as f64 * rad / dt_s
            } else {
                0.0
            }
        };
        WheelState {
            stamp_ns,
            left_angle_rad: self.config.left_sign * self.left_counts as f64 * rad,
            right_angle_rad: self.config.right_sign * self.right_counts as f64 * rad,
            left_rate_rps: rate(dl, self.config.left_sign),
            right_rate_rps: rate(dr, self.config.right_sign),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_become_angles_and_rates() {
        let mut o = WheelOdometer::new(BaseConfig::default());
        let first = o.update(1_000_000_000, 500, -20);
        assert_eq!((first.left_angle_rad, first.left_rate_rps), (0.0, 0.0));
        let s = o.update(1_100_000_000, 660, -20);
        // 160 counts = 0.1 rev = 0.2π rad, in 0.1 s: 2π rad/s.
        assert!((s.left_angle_rad - 0.2 * std::f64::consts::PI).abs() < 1e-12);
        assert!((s.left_rate_rps - TAU).abs() < 1e-9);
        assert_eq!(s.right_rate_rps, 0.0);
    }

    #[test]
    fn resets_and_wrap_around_keep_the_angle() {
        let cfg = BaseConfig {
            right_sign: -1.0,
            ..Default::default()
        };
        let mut o = WheelOdometer::new(cfg);
        o.update(0, 1000, i64::from(i32::MAX) - 10);
        // The right counter wraps: +16 counts, sign −1.
        let s = o.update(10_000_000, 1000, i64::from(i32::MIN) + 5);
        assert!((s.right_angle_rad + 16.0 * TAU / 1600.0).abs() < 1e-12);
        o.counters_reset();
        let s = o.update(20_000_000, 1600, 0);
        assert!((s.left_angle_rad - TAU).abs() < 1e-12);
        assert!((s.left_rate_rps - TAU / 0.01).abs() < 1e-6);
    }
}
