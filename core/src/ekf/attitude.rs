//! The base's roll and pitch from the IMU: its fused orientation, carried between
//! samples by its gyro, gated.
//!
//! The world is gravity-levelled (z up), so roll and pitch are the base's attitude
//! against gravity, whatever the floor does: on a ramp, on a floor out of level and on
//! a chassis that rests a little nose-up on its caster alike. They turn the wheels'
//! distance into height (`Z' = Z − Δs·sin(pitch)`, the base's x axis being
//! `(cos θ cos pitch, sin θ cos pitch, −sin pitch)` under Rz(θ)·Ry(pitch)·Rx(roll)) and
//! place every beam with the full pose.
//!
//! Per axis (roll φ, pitch ϑ) a two-state Kalman filter over (angle, gyro bias):
//! the angle moves by the body rates through the Euler kinematics,
//! `φ̇ = p + tan ϑ (q sin φ + r cos φ)`, `ϑ̇ = q cos φ − r sin φ`, less the axis' bias
//! (the gyro's x bias for roll, its y bias for pitch); the angle's process noise is the
//! gyro's white noise integrated over the step, the bias walks. Each orientation
//! reading (its roll and pitch, σ from the IMU's noise figures) updates its axis; a
//! reading whose two innovations together exceed the χ² gate is rejected and counted (an attitude jump: a shaken
//! IMU, a bad frame). After [`RESET_AFTER`] rejections in a row the readings are taken
//! to be right and the filter restarts from them (counted too).

use nalgebra::UnitQuaternion;

use crate::robot::ImuSpec;

use super::SensorCounts;

/// Rejections in a row after which the filter restarts from the reading (0.5 s at the
/// HI219's 100 Hz): a lasting offset is the IMU's new truth, not a glitch.
pub const RESET_AFTER: u32 = 50;

/// `base_from_imu`: the IMU's mounting rotation on the base. The reference robot's IMU
/// sits with its axes parallel to the base's (identity); a robot description that
/// carries the IMU's mount angles feeds them here.
pub fn base_from_imu(_imu: &ImuSpec) -> UnitQuaternion<f64> {
    UnitQuaternion::identity()
}

/// Roll and pitch of the base from the IMU's orientation (`world_from_imu`) and its
/// mount (`base_from_imu`): the angles of `world_from_imu · imu_from_base`.
pub fn base_roll_pitch(
    world_from_imu: &UnitQuaternion<f64>,
    base_from_imu: &UnitQuaternion<f64>,
) -> (f64, f64) {
    let (roll, pitch, _) = (world_from_imu * base_from_imu.inverse()).euler_angles();
    (roll, pitch)
}

/// The noise figures of [`AttitudeFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeNoise {
    /// σ of one roll or pitch reading, rad.
    pub reading_sigma_rad: f64,
    /// σ of one gyro rate reading, rad/s.
    pub gyro_sigma_rps: f64,
    /// Random walk of the angle beyond the gyro's noise, rad/√s: what the gyro's
    /// samples miss of a jolt (a wheel meeting a ramp's edge turns the chassis within
    /// a physics step, between two samples).
    pub angle_walk_rad_per_sqrt_s: f64,
    /// Prior σ of the gyro's x and y biases, rad/s.
    pub bias_sigma_rps: f64,
    /// Random walk of the biases, rad/s per √s.
    pub bias_walk_rps_per_sqrt_s: f64,
    /// χ² gate of a reading's roll and pitch together (two degrees of freedom).
    pub gate_chi2: f64,
}

/// One axis: angle and bias with their covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    angle_rad: f64,
    bias_rps: f64,
    /// Covariance `[[P_aa, P_ab], [P_ab, P_bb]]`.
    p: [f64; 3],
}

impl Axis {
    fn start(angle_rad: f64, noise: &AttitudeNoise) -> Self {
        Self {
            angle_rad,
            bias_rps: 0.0,
            p: [
                noise.reading_sigma_rad.powi(2),
                0.0,
                noise.bias_sigma_rps.powi(2),
            ],
        }
    }

    /// `angle += (rate − bias)·dt`.
    fn predict(&mut self, rate_rps: f64, dt_s: f64, noise: &AttitudeNoise) {
        self.angle_rad += (rate_rps - self.bias_rps) * dt_s;
        let [aa, ab, bb] = self.p;
        // F = [[1, −dt], [0, 1]].
        self.p = [
            aa - 2.0 * dt_s * ab
                + dt_s * dt_s * bb
                + (noise.gyro_sigma_rps * dt_s).powi(2)
                + noise.angle_walk_rad_per_sqrt_s.powi(2) * dt_s,
            ab - dt_s * bb,
            bb + noise.bias_walk_rps_per_sqrt_s.powi(2) * dt_s,
        ];
    }

    /// The innovation's `ν²/S` for a reading.
    fn mahalanobis(&self, reading_rad: f64, noise: &AttitudeNoise) -> f64 {
        let nu = reading_rad - self.angle_rad;
        nu * nu / (self.p[0] + noise.reading_sigma_rad.powi(2))
    }

    fn update(&mut self, reading_rad: f64, noise: &AttitudeNoise) {
        let r = noise.reading_sigma_rad.powi(2);
        let [aa, ab, bb] = self.p;
        let s = aa + r;
        let (ka, kb) = (aa / s, ab / s);
        let nu = reading_rad - self.angle_rad;
        self.angle_rad += ka * nu;
        self.bias_rps += kb * nu;
        // Joseph form of (I − K H) P (I − K H)ᵀ + K R Kᵀ with H = [1, 0].
        self.p = [
            (1.0 - ka).powi(2) * aa + ka * ka * r,
            (1.0 - ka) * (ab - kb * aa) + ka * kb * r,
            bb - 2.0 * kb * ab + kb * kb * aa + kb * kb * r,
        ];
    }
}

/// The base's roll and pitch over time; see the module's documentation.
#[derive(Debug, Clone)]
pub struct AttitudeFilter {
    noise: AttitudeNoise,
    base_from_imu: UnitQuaternion<f64>,
    /// Roll and pitch axes, from the first finite reading on.
    axes: Option<[Axis; 2]>,
    last_stamp_ns: Option<i64>,
    /// The last finite body rates (p, q, r), rad/s.
    rates_rps: [f64; 3],
    rejected_in_a_row: u32,
    counts: SensorCounts,
    resets: u64,
}

impl AttitudeFilter {
    /// A filter with `noise`, the IMU mounted at `base_from_imu`.
    pub fn new(noise: AttitudeNoise, base_from_imu: UnitQuaternion<f64>) -> Self {
        Self {
            noise,
            base_from_imu,
            axes: None,
            last_stamp_ns: None,
            rates_rps: [0.0; 3],
            rejected_in_a_row: 0,
            counts: SensorCounts::default(),
            resets: 0,
        }
    }

    /// Takes one IMU sample (in time order): its body rates carry the attitude from the
    /// previous sample, its orientation (if finite) updates it.
    pub fn push(
        &mut self,
        stamp_ns: i64,
        world_from_imu: &UnitQuaternion<f64>,
        gyro_rps: [f64; 3],
    ) {
        if let (Some(axes), Some(last)) = (self.axes.as_mut(), self.last_stamp_ns) {
            let dt_s = (stamp_ns - last) as f64 * 1e-9;
            if dt_s > 0.0 {
                let [p, q, r] = self.rates_rps;
                let (roll, pitch) = (axes[0].angle_rad, axes[1].angle_rad);
                let (sin_roll, cos_roll) = roll.sin_cos();
                let roll_rate = p + pitch.tan() * (q * sin_roll + r * cos_roll);
                let pitch_rate = q * cos_roll - r * sin_roll;
                axes[0].predict(roll_rate, dt_s, &self.noise);
                axes[1].predict(pitch_rate, dt_s, &self.noise);
            }
        }
        self.last_stamp_ns = Some(stamp_ns);
        if gyro_rps.iter().all(|g| g.is_finite()) {
            // Body rates of the IMU, in the base's axes.
            let rates = self.base_from_imu * nalgebra::Vector3::from(gyro_rps);
            self.rates_rps = rates.into();
        }
        let finite = world_from_imu.coords.iter().all(|c| c.is_finite());
        let (roll, pitch) = base_roll_pitch(world_from_imu, &self.base_from_imu);
        if !(finite && roll.is_finite() && pitch.is_finite()) {
            self.counts.non_finite += 1;
            return;
        }
        let Some(axes) = self.axes.as_mut() else {
            self.axes = Some([
                Axis::start(roll, &self.noise),
                Axis::start(pitch, &self.noise),
            ]);
            self.counts.accepted += 1;
            return;
        };
        let gate = self.noise.gate_chi2;
        let jump =
            axes[0].mahalanobis(roll, &self.noise) + axes[1].mahalanobis(pitch, &self.noise) > gate;
        if jump {
            self.counts.gated += 1;
            self.rejected_in_a_row += 1;
            if self.rejected_in_a_row >= RESET_AFTER {
                let biases = [axes[0].bias_rps, axes[1].bias_rps];
                *axes = [
                    Axis::start(roll, &self.noise),
                    Axis::start(pitch, &self.noise),
                ];
                axes[0].bias_rps = biases[0];
                axes[1].bias_rps = biases[1];
                self.rejected_in_a_row = 0;
                self.resets += 1;
            }
            return;
        }
        self.rejected_in_a_row = 0;
        axes[0].update(roll, &self.noise);
        axes[1].update(pitch, &self.noise);
        self.counts.accepted += 1;
    }

    /// The base's roll and pitch now, rad; `None` before the first finite orientation.
    pub fn roll_pitch_rad(&self) -> Option<(f64, f64)> {
        self.axes
            .map(|[roll, pitch]| (roll.angle_rad, pitch.angle_rad))
    }

    /// The readings accepted, gated (attitude jumps) and not finite.
    pub fn counts(&self) -> SensorCounts {
        self.counts
    }

    /// Restarts after [`RESET_AFTER`] rejections in a row.
    pub fn resets(&self) -> u64 {
        self.resets
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::tests::gaussian;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn noise() -> AttitudeNoise {
        let imu = ImuSpec::default();
        AttitudeNoise {
            reading_sigma_rad: imu.roll_pitch_sigma_rad,
            gyro_sigma_rps: imu.gyro_sigma_rps,
            angle_walk_rad_per_sqrt_s: 1e-3,
            bias_sigma_rps: 1.0_f64.to_radians(),
            bias_walk_rps_per_sqrt_s: 0.01_f64.to_radians(),
            gate_chi2: 27.63,
        }
    }

    /// A pitch ramp from 0 to −43 mrad over 1 s (the foot of a 2.45° ramp at 0.2 m/s),
    /// readings with the HI219's 5.2 mrad noise, a gyro with a y bias of 0.05°/s: the
    /// filtered pitch stays within 3 σ of the per-step error it claims, well under the
    /// readings' own noise, and a 0.1 rad jump in one reading is gated and counted.
    #[test]
    fn follows_a_pitch_change_smooths_the_readings_and_gates_a_jump() {
        let n = noise();
        let mut filter = AttitudeFilter::new(n, UnitQuaternion::identity());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut gauss = || gaussian(&mut rng);
        let bias = 0.05_f64.to_radians();
        let pitch_at = |t: f64| -0.043 * ((t - 5.0).clamp(0.0, 1.0));
        let (mut sum_sq, mut count) = (0.0, 0);
        for k in 0..1500_i64 {
            let t = k as f64 * 0.01;
            let pitch = pitch_at(t);
            let rate = if (5.0..6.0).contains(&t) { -0.043 } else { 0.0 };
            let mut reading = pitch + n.reading_sigma_rad * gauss();
            if k == 1200 {
                reading += 0.1;
            }
            let q = UnitQuaternion::from_euler_angles(n.reading_sigma_rad * gauss(), reading, 0.3);
            let gyro = [0.0, rate + bias + n.gyro_sigma_rps * gauss(), 0.0];
            filter.push(k * 10_000_000, &q, gyro);
            if t > 3.0 {
                let (_, estimate) = filter.roll_pitch_rad().unwrap();
                sum_sq += (estimate - pitch).powi(2);
                count += 1;
            }
        }
        let rms = (sum_sq / f64::from(count)).sqrt();
        assert!(rms < n.reading_sigma_rad / 3.0, "pitch RMS {rms} rad");
        assert_eq!(filter.counts().gated, 1);
        assert_eq!(filter.resets(), 0);
    }

    #[test]
    fn a_lasting_offset_restarts_the_filter_and_nan_is_counted() {
        let n = noise();
        let mut filter = AttitudeFilter::new(n, UnitQuaternion::identity());
        for k in 0..200_i64 {
            let pitch = if k < 100 { 0.0 } else { 0.2 };
            let q = UnitQuaternion::from_euler_angles(0.0, pitch, 0.0);
            filter.push(k * 10_000_000, &q, [0.0; 3]);
        }
        assert_eq!(filter.resets(), 1);
        assert_eq!(filter.counts().gated, u64::from(RESET_AFTER));
        let (_, pitch) = filter.roll_pitch_rad().unwrap();
        assert!((pitch - 0.2).abs() < 1e-3, "{pitch}");
        let nan = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
        filter.push(2_000_000_000, &nan, [0.0; 3]);
        assert_eq!(filter.counts().non_finite, 1);
    }
}
