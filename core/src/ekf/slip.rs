//! Slip bursts told apart by the gyro.
//!
//! A wheel that slips spins farther than the ground moves it: its encoder over-reads
//! in the direction it rolls, never under-reads (a locked wheel dragged along would,
//! but a driven wheel on a floor does not lock). One wheel slipping alone also turns
//! the encoders' rotation `(Δr − Δl)/(2d)` away from the body's, which the gyro
//! measures to a few µrad over a wheel interval (the HI219's 0.1°/s per sample over
//! 10 ms), far finer than the encoders' count. The encoders' differential beyond the
//! gyro's turn is therefore the slipping wheel's excess, and the wheel is the one
//! whose rolling direction that excess points along; the distance it over-read is
//! taken off it before the prediction, so the burst moves neither the heading nor the
//! position. A symmetric wheel noise model cannot do this: with independent equal
//! noise on the two wheels the distance `(Δl + Δr)/2` is uncorrelated with the
//! rotation, and a burst's half excess goes straight into the distance.
//!
//! The excess is accumulated (the encoders' quantisation telescopes in the sum) with a
//! leak of [`SlipConfig::leak_s`] outside bursts, so what a calibrated drive leaves in the
//! differential settles below the band; only the excess beyond it is taken as slip.
//! The band is [`SlipConfig::deadband_m`] (four encoder counts: two counts'
//! quantisation at each end of the sum) widened by what the gyro bias estimate's
//! uncertainty and an uncalibrated robot's radius mismatch
//! ([`SlipConfig::radius_mismatch`]) can accumulate over the leak's time.
//! While the two wheels roll in opposite directions (a turn in place) either could be
//! the one, and nothing is taken off: the position hardly moves then, and the heading
//! follows the gyro anyway.

use serde::{Deserialize, Serialize};

use super::WheelIncrement;

/// Settings of the slip correction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlipConfig {
    /// Excess differential (encoder distance, m) still taken for noise: four counts of
    /// the encoders.
    pub deadband_m: f64,
    /// Time constant of the accumulated excess's leak, s.
    pub leak_s: f64,
    /// How far the two wheels' rolling radii may differ, as a fraction: an
    /// uncalibrated robot's wheels read a steady differential this large a part of
    /// their travel, which the band allows for over the leak's time (a burst's
    /// excess, a tenth to a third of the travel, is far above it).
    pub radius_mismatch: f64,
}

impl SlipConfig {
    /// The dead band of four counts of an encoder of `counts_per_rev` on a wheel of
    /// `wheel_radius_m`, a 0.2 s leak and a 2 % radius mismatch: at the reference
    /// robot's 0.2 m/s the band is 0.55 + 0.8 mm, while a burst's excess (tens of
    /// mm/s) crosses it within a few wheel intervals.
    pub fn for_encoders(wheel_radius_m: f64, counts_per_rev: u32) -> Self {
        Self {
            deadband_m: 4.0 * std::f64::consts::TAU * wheel_radius_m / f64::from(counts_per_rev),
            leak_s: 0.2,
            radius_mismatch: 0.02,
        }
    }
}

/// What the slip correction took off the wheels.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SlipStats {
    /// Wheel intervals with a wheel's distance corrected.
    pub corrected_intervals: u64,
    /// Encoder distance taken off the wheels in all, m.
    pub removed_m: f64,
    /// Intervals whose excess crossed the dead band while the wheels rolled in
    /// opposite directions (left as measured).
    pub ambiguous_intervals: u64,
}

/// The accumulated excess and the counters.
#[derive(Debug, Clone)]
pub(crate) struct SlipCorrection {
    config: SlipConfig,
    /// Differential excess not yet taken as slip, m (positive: the right wheel read
    /// more, relative to the left, than the gyro's turn).
    unexplained_m: f64,
    /// Whether the last interval crossed the dead band: while a burst lasts the
    /// accumulated excess sits at the band's edge and does not leak, so no part of the
    /// burst after its first interval stays in the distance.
    in_burst: bool,
    stats: SlipStats,
}

impl SlipCorrection {
    pub(crate) fn new(config: SlipConfig) -> Self {
        Self {
            config,
            unexplained_m: 0.0,
            in_burst: false,
            stats: SlipStats::default(),
        }
    }

    pub(crate) fn stats(&self) -> SlipStats {
        self.stats
    }

    /// `increment` with the slipping wheel's excess taken off, given the gyro's turn
    /// over the same interval (bias removed, rad), the track `2d` and the odometry
    /// scale `k` (the encoders' rotation is `k·(Δr − Δl)/(2d)`).
    /// The band the accumulated excess must leave is the dead band widened by what a
    /// sound drive can put there over the leak's time: three σ of the gyro bias
    /// estimate (`bias_sigma_rps`, the turn was corrected with its mean; an error of it
    /// turns the differential by `δb · 2d` per second, so early in a drive, while the
    /// filter is still learning the bias, only bursts well above it are taken) and the
    /// wheels' radius mismatch times their travel.
    pub(crate) fn correct(
        &mut self,
        increment: &WheelIncrement,
        gyro_turn_rad: f64,
        bias_sigma_rps: f64,
        track_m: f64,
        scale: f64,
    ) -> WheelIncrement {
        let excess = (increment.right_m - increment.left_m) - track_m * gyro_turn_rad / scale;
        let leak = if self.in_burst {
            1.0
        } else {
            (-increment.dt_s / self.config.leak_s).exp()
        };
        let travel_rate = 0.5 * (increment.left_m.abs() + increment.right_m.abs())
            / increment.dt_s.max(f64::MIN_POSITIVE);
        let band = self.config.deadband_m
            + (3.0 * bias_sigma_rps * track_m + self.config.radius_mismatch * travel_rate)
                * self.config.leak_s;
        self.unexplained_m = self.unexplained_m * leak + excess;
        let over = self.unexplained_m.abs() - band;
        self.in_burst = over.is_finite() && over > 0.0;
        if !self.in_burst {
            return *increment;
        }
        let sign = self.unexplained_m.signum();
        self.unexplained_m = sign * band;
        // A positive excess: the right wheel rolled forward too far, or the left
        // backward; a negative one the other way round.
        let right = sign * increment.right_m > 0.0;
        let left = sign * increment.left_m < 0.0;
        let mut corrected = *increment;
        match (left, right) {
            (false, true) => {
                let taken = over.min(increment.right_m.abs());
                corrected.right_m -= sign * taken;
                self.stats.removed_m += taken;
            }
            (true, false) => {
                let taken = over.min(increment.left_m.abs());
                corrected.left_m += sign * taken;
                self.stats.removed_m += taken;
            }
            (true, true) => {
                self.stats.ambiguous_intervals += 1;
                return corrected;
            }
            (false, false) => return corrected,
        }
        self.stats.corrected_intervals += 1;
        corrected
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACK_M: f64 = 0.2;

    /// The reference robot's encoders, without the radius mismatch's widening (so the
    /// band is the dead band).
    fn config() -> SlipConfig {
        SlipConfig {
            radius_mismatch: 0.0,
            ..SlipConfig::for_encoders(0.035, 1600)
        }
    }

    fn step(left_m: f64, right_m: f64) -> WheelIncrement {
        WheelIncrement {
            left_m,
            right_m,
            dt_s: 0.02,
        }
    }

    #[test]
    fn a_burst_on_one_wheel_is_taken_off_that_wheel() {
        let mut slip = SlipCorrection::new(config());
        // Straight at 0.2 m/s (4 mm a 20 ms interval); the right wheel slips by 30 %
        // for 0.3 s (15 intervals): 18 mm of excess in all.
        let mut distance = 0.0;
        for i in 0..50 {
            let right = if (10..25).contains(&i) { 0.0052 } else { 0.004 };
            let out = slip.correct(&step(0.004, right), 0.0, 0.0, TRACK_M, 1.0);
            assert_eq!(out.left_m, 0.004, "the left wheel did not slip");
            distance += 0.5 * (out.left_m + out.right_m);
        }
        // The true distance is 50 × 4 mm; the dead band is left in the differential,
        // so half of it stays in the distance.
        let residual = distance - 0.2;
        assert!(
            residual > 0.0 && residual <= 0.5 * config().deadband_m + 1e-12,
            "distance left over {residual}"
        );
        assert_eq!(slip.stats().corrected_intervals, 15);
    }

    #[test]
    fn a_true_turn_and_quantised_counts_are_left_alone() {
        let mut slip = SlipCorrection::new(config());
        let count = std::f64::consts::TAU * 0.035 / 1600.0;
        // An arc: the right wheel 10 % faster, the gyro turning as the wheels do;
        // each interval's distances rounded to whole counts of a running total.
        let (mut left_total, mut right_total) = (0.0_f64, 0.0_f64);
        let (mut left_read, mut right_read) = (0.0, 0.0);
        for _ in 0..500 {
            left_total += 0.004;
            right_total += 0.0044;
            let (l, r) = (
                (left_total / count).floor() * count,
                (right_total / count).floor() * count,
            );
            let turn = (0.0044 - 0.004) / TRACK_M;
            let out = slip.correct(
                &step(l - left_read, r - right_read),
                turn,
                0.0,
                TRACK_M,
                1.0,
            );
            assert_eq!((out.left_m, out.right_m), (l - left_read, r - right_read));
            (left_read, right_read) = (l, r);
        }
        assert_eq!(slip.stats(), SlipStats::default());
    }

    #[test]
    fn an_uncalibrated_radius_mismatch_is_not_slip() {
        let mut slip = SlipCorrection::new(SlipConfig::for_encoders(0.035, 1600));
        // A straight whose left wheel reads 1.5 % more than the right for 10 s.
        for _ in 0..500 {
            let out = slip.correct(&step(0.00406, 0.004), 0.0, 0.0, TRACK_M, 1.0);
            assert_eq!((out.left_m, out.right_m), (0.00406, 0.004));
        }
        assert_eq!(slip.stats(), SlipStats::default());
    }

    #[test]
    fn a_turn_in_place_is_ambiguous() {
        let mut slip = SlipCorrection::new(config());
        // Turning left in place; the right wheel (forward) and the left (backward)
        // could each be the one that over-read.
        let out = slip.correct(
            &step(-0.004, 0.006),
            0.04 / TRACK_M * 0.2,
            0.0,
            TRACK_M,
            1.0,
        );
        assert_eq!((out.left_m, out.right_m), (-0.004, 0.006));
        assert_eq!(slip.stats().ambiguous_intervals, 1);
    }

    #[test]
    fn reversing_with_the_left_wheel_slipping() {
        let mut slip = SlipCorrection::new(config());
        // Backwards at 4 mm an interval; the left wheel reads 2 mm extra backwards,
        // which turns the encoders' differential positive.
        let out = slip.correct(&step(-0.006, -0.004), 0.0, 0.0, TRACK_M, 1.0);
        assert_eq!(out.right_m, -0.004);
        let expected = -0.006 + (0.002 - config().deadband_m);
        assert!((out.left_m - expected).abs() < 1e-15, "{out:?}");
    }
}
