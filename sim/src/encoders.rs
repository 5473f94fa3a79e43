//! The wheel encoders: shaft angles sampled at their own rate and quantised to counts.
//!
//! Each reading is the shaft angle at its stamp (linear between the two physics steps
//! around it), truncated to whole counts (`counts_per_rev` per turn, as a counter
//! does); the rate is the count difference over the sample interval, as a base board
//! reports it. The per-run scale errors (see `config::EncoderNoise`) are drawn here and
//! act in the shaft model (`slip.rs`).
//!
//! The shaft angle is the physical wheel's rotation times `r_eff / r` (and the slip and
//! scale factors): `r_eff` is each physics wheel's ground advance per radian, measured
//! in the run's calibration roll (`rolling.rs`), so with noise off `r ×` the encoder
//! angle is the distance the wheel truly rolled on the floor (within 5·10⁻⁵ on
//! straights), while wheel spin and the slip model still show.

use std::f64::consts::TAU;

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use scantwin_core::sensor::WheelState;

use crate::config::EncoderNoise;

/// Draws the per-run scale errors `[e_left, e_right]` = `c ∓ δ/2`.
pub(crate) fn draw_scale_errors(
    noise: &EncoderNoise,
    common_sigma: f64,
    rng: &mut ChaCha8Rng,
) -> [f64; 2] {
    // Draw both numbers whatever the switch, so the stream does not depend on it.
    let common = Normal::new(0.0, common_sigma.max(0.0)).map_or(0.0, |n| n.sample(rng));
    let delta =
        Normal::new(0.0, noise.differential_sigma_fraction.max(0.0)).map_or(0.0, |n| n.sample(rng));
    if noise.enabled {
        [common - delta / 2.0, common + delta / 2.0]
    } else {
        [0.0, 0.0]
    }
}

/// The encoders' sampler.
#[derive(Debug, Clone)]
pub(crate) struct Encoders {
    period_ns: i64,
    next_stamp_ns: i64,
    rad_per_count: f64,
    last: Option<WheelState>,
}

impl Encoders {
    /// Readings every `1/rate_hz` from t = 0.
    pub(crate) fn new(rate_hz: f64, counts_per_rev: u32) -> Self {
        Self {
            period_ns: (1e9 / rate_hz).round() as i64,
            next_stamp_ns: 0,
            rad_per_count: TAU / f64::from(counts_per_rev),
            last: None,
        }
    }

    /// The stamp of the next reading.
    pub(crate) fn next_stamp_ns(&self) -> i64 {
        self.next_stamp_ns
    }

    /// The reading at the next stamp from the shaft angles at that instant.
    pub(crate) fn read(&mut self, shaft_angles_rad: [f64; 2]) -> WheelState {
        let stamp_ns = self.next_stamp_ns;
        let quantise = |a: f64| (a / self.rad_per_count).floor() * self.rad_per_count;
        let (left, right) = (quantise(shaft_angles_rad[0]), quantise(shaft_angles_rad[1]));
        let (left_rate, right_rate) = match self.last {
            Some(last) => {
                let dt = (stamp_ns - last.stamp_ns) as f64 * 1e-9;
                (
                    (left - last.left_angle_rad) / dt,
                    (right - last.right_angle_rad) / dt,
                )
            }
            None => (0.0, 0.0),
        };
        let state = WheelState {
            stamp_ns,
            left_angle_rad: left,
            right_angle_rad: right,
            left_rate_rps: left_rate,
            right_rate_rps: right_rate,
        };
        self.last = Some(state);
        self.next_stamp_ns += self.period_ns;
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readings_are_whole_counts_and_rates_are_differences() {
        let mut enc = Encoders::new(50.0, 1600);
        let first = enc.read([0.0, 0.0]);
        assert_eq!(first.stamp_ns, 0);
        let count = TAU / 1600.0;
        let second = enc.read([10.5 * count, -2.5 * count]);
        assert_eq!(second.stamp_ns, 20_000_000);
        assert!((second.left_angle_rad - 10.0 * count).abs() < 1e-15);
        assert!((second.right_angle_rad + 3.0 * count).abs() < 1e-15);
        assert!((second.left_rate_rps - 10.0 * count / 0.02).abs() < 1e-9);
    }
}
