//! The X4's measurement process ([`LidarSampling::Device`]): the head, its samples and
//! the device's own zero samples and edges.
//!
//! - **The head.** Samples come on the device's clock at the sample rate; sample `n` is
//!   measured at `n / sample_rate`, at the head's angle of that instant. The head turns
//!   at a rate held through each revolution and drawn anew at each ring start:
//!   `2π · scan_rate · (1 + drift + σ_j · n)`, `σ_j` the revolution-to-revolution jitter
//!   and `drift` a random walk pulled back to 0 over [`DRIFT_TIME_S`] with stationary σ
//!   `rate_drift_fraction`. Within a revolution the head's (uncorrected) angles are
//!   therefore uniform, as the packets' FSA–LSA lines carry them.
//! - **The ring start.** A revolution ends when the head passes its 0° (scan angle −π,
//!   as the grid sampling starts); with probability `missed_ring_start_fraction` the
//!   ring start is missed and the revolution runs on through the next turn.
//! - **Triangulation.** A sample at head angle `u` measures the surface along the beam
//!   at `u + c(d)` ([`triangulation_correction_rad`]), `d` the range along it: found by
//!   casting at `u + c(d)` of the previous guess until the angle settles. The sample's
//!   recorded angle is `u + c(d̂)` with `d̂` the range as measured (noisy, quantised), the
//!   angle a host computes, so range noise bends the angle as on the device.
//! - **Zero samples.** Besides the surfaces' own (the range limits, dark and grazing
//!   surfaces: [`crate::lidar`]'s dropout), runs of zero samples start and continue as a
//!   two-state chain with mean run `zero_run_length` and stationary share
//!   `zero_fraction`; a sample whose true range jumps from the previous sample's by more
//!   than `edge_jump_fraction` straddles a depth edge and has no return, or (with
//!   `mixed_pixel_fraction`) a mixed range between the two surfaces. These are the
//!   device's dropouts: off with the lidar's dropout (`--no-noise`). A head angle at
//!   which no range agrees with its own correction (the beam bent onto a nearer surface
//!   points back at the farther one) lies on a depth edge too: no return.

use std::f64::consts::{PI, TAU};

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use scantwin_core::robot::LidarSpec;
use scantwin_core::sensor::triangulation_correction_rad;

/// The time over which the head rate's drift is pulled back to the set point, s.
pub(crate) const DRIFT_TIME_S: f64 = 10.0;

/// The head of a device-sampled lidar.
#[derive(Debug)]
pub(crate) struct Head {
    sample_rate_hz: f64,
    set_rate_rps: f64,
    jitter: f64,
    drift_sigma: f64,
    missed_ring_start: f64,
    /// The next sample's index on the device clock.
    sample: u64,
    /// The head's unwrapped uncorrected scan angle at the next sample, rad.
    angle_rad: f64,
    /// The angle at which the current revolution's ring start comes, rad.
    ring_rad: f64,
    /// The head's rate through the current revolution, rad/s.
    rate_rps: f64,
    /// The drift of the rate, a fraction of the set point.
    drift: f64,
    rng: ChaCha8Rng,
}

impl Head {
    /// The head at its ring start (scan angle −π) at t = 0.
    pub(crate) fn new(spec: &LidarSpec, mut rng: ChaCha8Rng) -> Self {
        let drift_sigma = spec.rate_drift_fraction;
        let n: f64 = rng.sample(StandardNormal);
        let mut head = Self {
            sample_rate_hz: spec.sample_rate_hz,
            set_rate_rps: TAU * spec.scan_rate_hz,
            jitter: spec.rate_jitter_fraction,
            drift_sigma,
            missed_ring_start: spec.missed_ring_start_fraction,
            sample: 0,
            angle_rad: -PI,
            ring_rad: PI,
            rate_rps: 0.0,
            drift: drift_sigma * n,
            rng,
        };
        head.draw_rate();
        head
    }

    /// The next sample's stamp, ns, and the head's uncorrected angle at it, rad.
    pub(crate) fn next(&self) -> (i64, f64) {
        let stamp_ns = (self.sample as f64 * 1e9 / self.sample_rate_hz).round() as i64;
        (stamp_ns, self.angle_rad)
    }

    /// Moves to the next sample; `true` when the revolution ended at a ring start (the
    /// next sample opens a new one).
    pub(crate) fn step(&mut self) -> bool {
        self.sample += 1;
        self.angle_rad += self.rate_rps / self.sample_rate_hz;
        if self.angle_rad < self.ring_rad {
            return false;
        }
        self.ring_rad += TAU;
        let missed = self.rng.random::<f64>() < self.missed_ring_start;
        self.draw_rate();
        !missed
    }

    /// The rate of the next revolution: the drift walked one revolution on, and the
    /// revolution's own jitter.
    fn draw_rate(&mut self) {
        let (n_drift, n_jitter): (f64, f64) = (
            self.rng.sample(StandardNormal),
            self.rng.sample(StandardNormal),
        );
        let revolution_s = TAU / self.set_rate_rps.max(1e-9);
        let keep = (-revolution_s / DRIFT_TIME_S).exp();
        self.drift = keep * self.drift + (1.0 - keep * keep).sqrt() * self.drift_sigma * n_drift;
        self.rate_rps = self.set_rate_rps * (1.0 + self.drift + self.jitter * n_jitter);
    }
}

/// The device's own zero samples and edges.
#[derive(Debug)]
pub(crate) struct DeviceReturns {
    /// Probability that a run of zeros starts at a sample outside one.
    start: f64,
    /// Probability that a run goes on to the next sample.
    stay: f64,
    edge_jump: f64,
    mixed_pixel: f64,
    in_run: bool,
    previous_distance_m: Option<f64>,
    rng: ChaCha8Rng,
}

/// What the device makes of a sample's return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Return {
    /// The range as measured.
    Measured,
    /// No return.
    Zero,
    /// A mixed pixel: this range between the two surfaces, m.
    Mixed(f64),
}

impl DeviceReturns {
    pub(crate) fn new(spec: &LidarSpec, rng: ChaCha8Rng) -> Self {
        // A two-state chain: leaving a run with 1 − stay = 1 / run length, entering one
        // with `start`, so that the stationary share of zeros is `zero_fraction`.
        let stay = 1.0 - 1.0 / spec.zero_run_length.max(1.0);
        let f = spec.zero_fraction.clamp(0.0, 0.999);
        let start = (f * (1.0 - stay) / (1.0 - f)).min(1.0);
        Self {
            start,
            stay,
            edge_jump: spec.edge_jump_fraction,
            mixed_pixel: spec.mixed_pixel_fraction,
            in_run: false,
            previous_distance_m: None,
            rng,
        }
    }

    /// The previous sample's true range, m (the guess a cast starts from).
    pub(crate) fn previous_distance_m(&self) -> Option<f64> {
        self.previous_distance_m
    }

    /// The device's verdict on a sample whose beam met a surface at `distance_m` (or
    /// nothing). Three numbers are drawn per sample whatever happens, so the stream stays
    /// aligned.
    pub(crate) fn judge(&mut self, distance_m: Option<f64>) -> Return {
        let (u_run, u_edge, w): (f64, f64, f64) =
            (self.rng.random(), self.rng.random(), self.rng.random());
        self.in_run = u_run < if self.in_run { self.stay } else { self.start };
        let previous = std::mem::replace(&mut self.previous_distance_m, distance_m);
        let Some(d) = distance_m else {
            return Return::Zero;
        };
        if let Some(p) = previous
            && (d - p).abs() > self.edge_jump * d.min(p)
        {
            return if u_edge < self.mixed_pixel {
                Return::Mixed(p + w * (d - p))
            } else {
                Return::Zero
            };
        }
        if self.in_run {
            Return::Zero
        } else {
            Return::Measured
        }
    }
}

/// The scan angle a sample at head angle `head_rad` measuring `range_m` has, rad.
pub(crate) fn corrected_angle_rad(head_rad: f64, range_m: f64) -> f64 {
    head_rad + triangulation_correction_rad(range_m * 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn zero_runs_have_their_share_and_length() {
        let spec = LidarSpec {
            zero_fraction: 0.12,
            zero_run_length: 2.5,
            edge_jump_fraction: 1e9,
            ..LidarSpec::default()
        };
        let mut returns = DeviceReturns::new(&spec, ChaCha8Rng::seed_from_u64(3));
        let zeros: Vec<bool> = (0..400_000)
            .map(|_| returns.judge(Some(2.0)) == Return::Zero)
            .collect();
        let share = zeros.iter().filter(|&&z| z).count() as f64 / zeros.len() as f64;
        let runs = zeros.windows(2).filter(|w| !w[0] && w[1]).count();
        let mean_run = zeros.iter().filter(|&&z| z).count() as f64 / runs as f64;
        // Binomial σ of the share over ~50 k runs: ~0.002; of the mean run: ~0.01.
        assert!((share - 0.12).abs() < 0.006, "{share}");
        assert!((mean_run - 2.5).abs() < 0.05, "{mean_run}");
    }

    #[test]
    fn an_edge_is_a_zero_or_a_mixed_pixel_between_the_surfaces() {
        let spec = LidarSpec {
            zero_fraction: 0.0,
            mixed_pixel_fraction: 0.5,
            ..LidarSpec::default()
        };
        let mut returns = DeviceReturns::new(&spec, ChaCha8Rng::seed_from_u64(5));
        let (mut zero, mut mixed) = (0, 0);
        for k in 0..2000 {
            let (near, far) = (1.0, 3.0);
            let d = if k % 2 == 0 { near } else { far };
            match returns.judge(Some(d)) {
                Return::Zero => zero += 1,
                Return::Mixed(r) => {
                    assert!(r > near && r < far);
                    mixed += 1;
                }
                Return::Measured => assert_eq!(k, 0, "only the first sample has no edge"),
            }
        }
        assert_eq!(zero + mixed, 1999);
        assert!((mixed as f64 / 1999.0 - 0.5).abs() < 0.05, "{mixed}");
        // A step under the threshold is no edge.
        assert_eq!(returns.judge(Some(3.1)), Return::Measured);
    }

    #[test]
    fn the_head_turns_at_its_rate_and_rings_once_a_turn() {
        let spec = LidarSpec {
            scan_rate_hz: 8.36,
            rate_jitter_fraction: 0.0,
            rate_drift_fraction: 0.0,
            ..LidarSpec::default()
        };
        let mut head = Head::new(&spec, ChaCha8Rng::seed_from_u64(1));
        let mut ends = Vec::new();
        for _ in 0..10_000 {
            if head.step() {
                ends.push(head.sample);
            }
        }
        let per_rev = spec.sample_rate_hz / spec.scan_rate_hz;
        assert!(ends.len() >= 16);
        for w in ends.windows(2) {
            let n = (w[1] - w[0]) as f64;
            assert!((n - per_rev).abs() <= 1.0, "{n} vs {per_rev}");
        }
        let (stamp, _) = head.next();
        assert_eq!(stamp, (10_000.0 * 1e9 / spec.sample_rate_hz) as i64);
    }
}
