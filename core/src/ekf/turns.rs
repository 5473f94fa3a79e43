//! The odometry scale k from whole turns: the heading change the gyro integrates over
//! a turn against the encoders' rotation over the same interval.
//!
//! Why not per update. Each wheel reading's rotation `(Δr − Δl)/(2d)` carries the
//! encoders' quantisation (one count of either wheel: 0.7 mrad on the reference robot,
//! 0.8 mrad on a base with 0.10 m wheels 0.50 m apart), and on a straight that is all
//! it carries. Updating k from every gyro rate and yaw reading with the Jacobian
//! `∂ω'/∂k = Δθ_enc/Δt`, `∂θ'/∂k = Σ Δθ_enc` evaluated at that noisy rotation is a
//! regression with the error in the regressor (errors in variables): the innovation
//! `g − k Δθ_enc/Δt` and its Jacobian share the quantisation error, so every update
//! moves k by `−P_kk e²/S` on average (e the error), always toward zero, and k drifts
//! down along straights where nothing is to be learnt. Summed over an interval the
//! counts telescope: the encoders' rotation over a turn has the quantisation error of
//! its two ends only (variance `(q_l² + q_r²)/6/(2d)²`, q a count's distance),
//! whatever the turn's length, while the signal grows with the turn. Over a turn of at
//! least [`super::EkfConfig::turn_min_rad`] the error is below 10⁻⁵ of the signal in
//! the Jacobian (its bias `(σ/A)²` is then under 10⁻⁵ of k's correction).
//!
//! A turn is under way while the gyro's heading rate, less the estimated bias, exceeds
//! [`super::EkfConfig::turn_rate_rps`]; it is measured from the last IMU sample before
//! it to the first after it (or to a whole turn of 2π, when it goes on). The
//! observation, at its end:
//!
//! ```text
//! G = ∫ ψ̇_gyro dt  (trapezoid over the IMU samples),  A = Σ Δθ_enc (the heading's turn per unit k)
//! h(x) = k·A + b·T,  H: ∂h/∂k = A, ∂h/∂b = T (T the turn's duration)
//! R = σ_g² Σ Δt² + q_b² T³/3 + k² (f² Σ(|Δl| + |Δr|) + (q_l² + q_r²)/6) / (2d)²
//! ```
//!
//! (gyro white noise integrated; the bias' random walk `q_b` about its end value; the
//! wheels' distance noise and the two ends' quantisation), gated by χ². A gyro sample
//! missing or not finite inside the turn abandons it.

/// What one turn has accumulated so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sums {
    /// The encoders' heading turn per unit k, rad.
    encoder_rad: f64,
    /// Its variance from the wheels' distance noise (per k²), rad².
    encoder_variance: f64,
}

/// A finished turn, ready to update k and b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TurnObservation {
    /// The gyro's integrated heading change, rad.
    pub(crate) gyro_rad: f64,
    /// The encoders' heading turn per unit k, rad.
    pub(crate) encoder_rad: f64,
    /// The turn's duration, s.
    pub(crate) duration_s: f64,
    /// The gyro's integrated white noise, rad².
    pub(crate) gyro_variance: f64,
    /// The encoders' variance per k² (distance noise and quantisation), rad².
    pub(crate) encoder_variance: f64,
}

/// The figures of [`TurnTracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TurnFigures {
    /// A turn is under way above this heading rate, rad/s.
    pub(crate) rate_rps: f64,
    /// Smallest turn that observes k, rad.
    pub(crate) min_rad: f64,
    /// σ of one gyro sample, rad/s.
    pub(crate) gyro_sigma_rps: f64,
    /// Quantisation variance of the encoders' rotation over an interval, rad²
    /// (`(q_l² + q_r²)/6/(2d)²`).
    pub(crate) quantisation_variance: f64,
}

/// Accumulates turns between IMU samples; see the module's documentation.
#[derive(Debug, Clone)]
pub(crate) struct TurnTracker {
    figures: TurnFigures,
    /// Encoder sums since the last IMU sample.
    since_sample: Sums,
    /// The current turn's encoder sums, up to the last IMU sample.
    turn: Sums,
    /// The last IMU sample: stamp and heading rate less bias (`None` after a gap).
    last_sample: Option<(i64, f64)>,
    /// The current turn's gyro integral, its white-noise variance and its duration.
    gyro_rad: f64,
    gyro_variance: f64,
    duration_s: f64,
    turning: bool,
}

impl TurnTracker {
    pub(crate) fn new(figures: TurnFigures) -> Self {
        Self {
            figures,
            since_sample: Sums::default(),
            turn: Sums::default(),
            last_sample: None,
            gyro_rad: 0.0,
            gyro_variance: 0.0,
            duration_s: 0.0,
            turning: false,
        }
    }

    /// One prediction's encoder rotation per unit k, rad, and its distance-noise
    /// variance per k², rad².
    pub(crate) fn add_encoders(&mut self, turn_rad: f64, variance: f64) {
        self.since_sample.encoder_rad += turn_rad;
        self.since_sample.encoder_variance += variance;
    }

    /// Starts the next turn at the last sample: nothing accumulated.
    fn restart(&mut self) {
        self.turn = Sums::default();
        self.gyro_rad = 0.0;
        self.gyro_variance = 0.0;
        self.duration_s = 0.0;
        self.turning = false;
    }

    /// An IMU sample whose gyro gave no usable heading rate (missing or not
    /// finite): the turn under way is abandoned.
    pub(crate) fn gap(&mut self) {
        self.since_sample = Sums::default();
        self.last_sample = None;
        self.restart();
    }

    /// An IMU sample at `stamp_ns` (the filter's state is at this stamp) with the
    /// heading rate less the estimated bias, rad/s; returns a finished turn.
    pub(crate) fn sample(&mut self, stamp_ns: i64, rate_rps: f64) -> Option<TurnObservation> {
        let since = std::mem::take(&mut self.since_sample);
        let Some((last_ns, last_rate)) = self.last_sample.replace((stamp_ns, rate_rps)) else {
            self.restart();
            return None;
        };
        let dt_s = (stamp_ns - last_ns) as f64 * 1e-9;
        self.turn.encoder_rad += since.encoder_rad;
        self.turn.encoder_variance += since.encoder_variance;
        self.gyro_rad += 0.5 * (last_rate + rate_rps) * dt_s;
        self.gyro_variance += (self.figures.gyro_sigma_rps * dt_s).powi(2);
        self.duration_s += dt_s;
        let turning = rate_rps.abs() > self.figures.rate_rps;
        self.turning |= turning;
        let whole_turn = self.turn.encoder_rad.abs() >= std::f64::consts::TAU;
        if turning && !whole_turn {
            return None;
        }
        // The turn has ended (or made a whole turn), or none is under way.
        let observation = (self.turning && self.turn.encoder_rad.abs() >= self.figures.min_rad)
            .then_some(TurnObservation {
                gyro_rad: self.gyro_rad,
                encoder_rad: self.turn.encoder_rad,
                duration_s: self.duration_s,
                gyro_variance: self.gyro_variance,
                encoder_variance: self.turn.encoder_variance + self.figures.quantisation_variance,
            });
        self.restart();
        self.turning = turning;
        observation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tracker() -> TurnTracker {
        TurnTracker::new(TurnFigures {
            rate_rps: 0.0175,
            min_rad: 0.5,
            gyro_sigma_rps: 1e-3,
            quantisation_variance: 1e-7,
        })
    }

    /// A straight, a 90° turn at 0.5 rad/s and a straight, sampled at 100 Hz, the
    /// encoders reading 10 % more turn: one observation, spanning the turn and one sample either
    /// side, with the encoders' and the gyro's turn.
    #[test]
    fn a_turn_between_straights_is_one_observation() {
        let mut t = tracker();
        let rate_at = |k: i64| if (100..414).contains(&k) { 0.5 } else { 0.0 };
        let mut found = Vec::new();
        for k in 0..600_i64 {
            if k > 0 {
                t.add_encoders(1.1 * 0.01 * (rate_at(k - 1) + rate_at(k)) / 2.0, 1e-6);
            }
            if let Some(o) = t.sample(k * 10_000_000, rate_at(k)) {
                found.push(o);
            }
        }
        assert_eq!(found.len(), 1, "{found:?}");
        let o = found[0];
        assert!((o.gyro_rad - 1.57).abs() < 1e-9, "{o:?}");
        assert!((o.encoder_rad - 1.1 * 1.57).abs() < 1e-9, "{o:?}");
        assert!((o.duration_s - 3.15).abs() < 1e-9, "{o:?}");
    }

    /// A gap inside a turn abandons it; a turn smaller than the minimum observes nothing.
    #[test]
    fn gaps_and_small_turns_observe_nothing() {
        let mut t = tracker();
        let mut found = 0;
        for k in 0..400_i64 {
            let rate = if (50..150).contains(&k) || (200..230).contains(&k) {
                0.5
            } else {
                0.0
            };
            t.add_encoders(0.01 * rate, 0.0);
            if k == 100 {
                t.gap();
                continue;
            }
            found += usize::from(t.sample(k * 10_000_000, rate).is_some());
        }
        // 50..100 abandoned, 101..150 is 0.25 rad, 200..230 0.15 rad.
        assert_eq!(found, 0);
    }
}
