//! Longitudinal wheel slip and the wheel-shaft model behind the encoders.
//!
//! The encoder counts the motor shaft; the ground moves by what the tyre actually rolls.
//! For wheel `w` at time `t` with slip `s(t)` (the configured `slip_fraction` plus any
//! burst) and per-run scale error `e_w` (the true rolling radius is `r·(1 + e_w)`):
//!
//! ```text
//!   shaft angle increment  Δφ = Δψ · r_eff · (1 + s) / (r · (1 + e_w))
//!   ground advance         Δx = Δψ · r_eff            (ψ: the physical wheel's angle)
//!   ⇒ encoder distance r·Δφ = (1 + s)/(1 + e_w) · ground advance
//! ```
//!
//! `r_eff` is the physics wheel's rolling radius, the ground advance per radian of each
//! wheel measured once per run in a calibration roll (`rolling.rs`): the axle height
//! after settling was 0.1 % short of it (contact compliance, the friction point between
//! the surfaces, solver creep), which made the noise-free encoders under-read the ground
//! by 0.1 %. With `r_eff` folded in, `s = 0` and `e = 0` give encoder distance = ground
//! distance (measured: within 5·10⁻⁵ on straights at 0.05–0.3 m/s; turns in place,
//! where the solver lets a wheel rolling backwards creep ≈ 4·10⁻⁴ farther than one
//! rolling forwards, within ≈ 2·10⁻⁴ on the heading). The physical wheel's rotation is
//! still what drives the shaft, so whatever the wheel does besides rolling — spinning on
//! a low-friction zone, locking — reaches the encoders as it would on the robot. The
//! slip is defined so the *excess* is exactly `s`: a straight drive
//! with `s = 0.1` reads 10 % more on the encoders than the robot truly drove (not the
//! 11.1 % a `(1 − s)` ground factor would give). The motor drives the physical wheel at
//! `φ̇_cmd / gain` so the shaft turns at the commanded rate.
//!
//! Bursts: per wheel a Poisson process (rate `rate_hz`) starts bursts of `duration_s`
//! with an extra slip drawn uniformly in (0, `max_extra_slip`].

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp};

use crate::config::SlipEvents;

/// One wheel's bursts, generated lazily in time order.
#[derive(Debug, Clone)]
struct Bursts {
    /// The current or next burst: `(start_ns, end_ns, extra slip)`.
    next: Option<(i64, i64, f64)>,
}

/// The slip of both wheels over time.
#[derive(Debug, Clone)]
pub(crate) struct Slip {
    base: f64,
    events: SlipEvents,
    rng: ChaCha8Rng,
    wheels: [Bursts; 2],
}

impl Slip {
    /// Constant slip `base` plus bursts (when enabled) from `rng`.
    pub(crate) fn new(base: f64, events: SlipEvents, mut rng: ChaCha8Rng) -> Self {
        let active = events.enabled && events.rate_hz > 0.0 && events.max_extra_slip > 0.0;
        let mut wheels = [Bursts { next: None }, Bursts { next: None }];
        if active {
            for w in &mut wheels {
                w.next = Some(draw_burst(&events, &mut rng, 0));
            }
        }
        Self {
            base,
            events,
            rng,
            wheels,
        }
    }

    /// The slip fraction of each wheel at `stamp_ns` (call with nondecreasing stamps).
    pub(crate) fn at(&mut self, stamp_ns: i64) -> [f64; 2] {
        let mut slip = [self.base; 2];
        for (i, wheel) in self.wheels.iter_mut().enumerate() {
            while let Some((start, end, extra)) = wheel.next {
                if stamp_ns >= end {
                    wheel.next = Some(draw_burst(&self.events, &mut self.rng, end));
                    continue;
                }
                if stamp_ns >= start {
                    slip[i] += extra;
                }
                break;
            }
        }
        slip
    }
}

/// The next burst after `after_ns`.
fn draw_burst(events: &SlipEvents, rng: &mut ChaCha8Rng, after_ns: i64) -> (i64, i64, f64) {
    let wait_s = Exp::new(events.rate_hz).map_or(f64::INFINITY, |e| e.sample(rng));
    let extra = events.max_extra_slip * (1.0 - rng.random::<f64>());
    let start = after_ns.saturating_add((wait_s * 1e9).min(9e18) as i64);
    let end = start.saturating_add((events.duration_s.max(0.0) * 1e9) as i64);
    (start, end, extra)
}

/// Shaft turns per physical wheel turn: `r_eff · (1 + s) / (r · (1 + e))`.
pub(crate) fn shaft_gain(
    rolling_radius_m: f64,
    nominal_radius_m: f64,
    slip: f64,
    scale_error: f64,
) -> f64 {
    rolling_radius_m * (1.0 + slip) / (nominal_radius_m * (1.0 + scale_error))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, stream};

    #[test]
    fn excess_is_exactly_the_slip_fraction() {
        let gain = shaft_gain(0.035, 0.035, 0.1, 0.0);
        // One metre on the ground: ψ = 1/r_eff; encoder distance r·φ = r·ψ·gain.
        let encoder_m = 0.035 * (1.0 / 0.035) * gain;
        assert!((encoder_m - 1.1).abs() < 1e-12);
    }

    #[test]
    fn bursts_add_on_top_and_end() {
        let events = SlipEvents {
            enabled: true,
            rate_hz: 1.0,
            duration_s: 0.2,
            max_extra_slip: 0.3,
        };
        let mut slip = Slip::new(0.05, events, stream(7, Stream::SlipEvents));
        let mut in_burst = 0_usize;
        let n = 100_000;
        for k in 0..n {
            let s = slip.at(k * 1_000_000);
            assert!(s.iter().all(|&x| (0.05..=0.35).contains(&x)));
            in_burst += usize::from(s[0] > 0.05);
        }
        // Duty cycle of a burst process: rate·duration / (1 + rate·duration) ≈ 1/6.
        let duty = in_burst as f64 / n as f64;
        assert!((duty - 1.0 / 6.0).abs() < 0.05, "duty {duty}");
        let off = SlipEvents {
            enabled: false,
            ..events
        };
        let mut none = Slip::new(0.1, off, stream(7, Stream::SlipEvents));
        assert_eq!(none.at(5_000_000_000), [0.1, 0.1]);
    }
}
