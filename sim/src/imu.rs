//! The IMU (HiPNUC HI219 figures), mounted at the chassis with axes parallel to the base.
//!
//! At each sample instant (every `1/rate`, between two physics steps):
//! - orientation: the interpolated true orientation, its roll, pitch and yaw perturbed
//!   by white noise (σ from `robot.imu`) and yaw also by a bias random walk (the
//!   HI219 has no heading reference indoors);
//! - angular velocity: the chassis' (interpolated, in the body frame) + a per-run bias +
//!   white noise;
//! - linear acceleration: the specific force `Rᵀ(a − g)` (+9.81 on z at rest) with `a`
//!   the chassis' velocity change over the physics step, + a per-run bias + white noise.
//!
//! The orientation is world-referenced (yaw as in the scene, as if the HI219's heading
//! had been aligned at the start). Covariances are the nominal figures squared (what the
//! estimator should assume), also when the noise is switched off.

use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use scantwin_core::robot::ImuSpec;
use scantwin_core::sensor::ImuSample;

use crate::config::ImuNoise;

/// Gravity, m/s² (world, z up).
const GRAVITY_MPS2: f64 = 9.81;

/// The true motion the IMU sees at one physics step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ImuTruth {
    /// Step time, ns.
    pub(crate) stamp_ns: i64,
    /// World from body orientation.
    pub(crate) orientation: UnitQuaternion<f64>,
    /// Angular velocity, world frame, rad/s.
    pub(crate) angvel_rps: Vector3<f64>,
    /// Linear velocity, world frame, m/s.
    pub(crate) linvel_mps: Vector3<f64>,
}

/// The IMU's sampler and error state.
#[derive(Debug, Clone)]
pub(crate) struct Imu {
    spec: ImuSpec,
    noise: ImuNoise,
    period_ns: i64,
    next_stamp_ns: i64,
    rng: ChaCha8Rng,
    bias_rng: ChaCha8Rng,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    yaw_bias_rad: f64,
}

impl Imu {
    /// An IMU sampling from t = 0; per-run biases drawn from `bias_rng`.
    pub(crate) fn new(
        spec: ImuSpec,
        noise: ImuNoise,
        rng: ChaCha8Rng,
        mut bias_rng: ChaCha8Rng,
    ) -> Self {
        let mut draw3 = |sigma: f64| {
            let v = Vector3::from_fn(|_, _| bias_rng.sample::<f64, _>(StandardNormal));
            v * sigma
        };
        let gyro_bias = draw3(noise.gyro_bias_sigma_rps);
        let accel_bias = draw3(noise.accel_bias_sigma_mps2);
        Self {
            spec,
            noise,
            period_ns: (1e9 / spec.rate_hz).round() as i64,
            next_stamp_ns: 0,
            rng,
            bias_rng,
            gyro_bias,
            accel_bias,
            yaw_bias_rad: 0.0,
        }
    }

    /// Samples every instant in `[from.stamp, to.stamp)`.
    pub(crate) fn advance(&mut self, from: &ImuTruth, to: &ImuTruth, out: &mut Vec<ImuSample>) {
        let span = (to.stamp_ns - from.stamp_ns) as f64;
        if span <= 0.0 {
            return;
        }
        let accel_world = (to.linvel_mps - from.linvel_mps) / (span * 1e-9);
        while self.next_stamp_ns < to.stamp_ns {
            let stamp_ns = self.next_stamp_ns;
            let t = (stamp_ns - from.stamp_ns) as f64 / span;
            let orientation = from.orientation.slerp(&to.orientation, t);
            let angvel = from.angvel_rps.lerp(&to.angvel_rps, t);
            out.push(self.sample(stamp_ns, &orientation, &angvel, &accel_world));
            self.next_stamp_ns += self.period_ns;
        }
    }

    fn sample(
        &mut self,
        stamp_ns: i64,
        orientation: &UnitQuaternion<f64>,
        angvel_world: &Vector3<f64>,
        accel_world: &Vector3<f64>,
    ) -> ImuSample {
        let body_from_world = orientation.inverse();
        let mut gyro = body_from_world * angvel_world;
        let mut accel = body_from_world * (accel_world + Vector3::new(0.0, 0.0, GRAVITY_MPS2));
        let mut measured = *orientation;
        // Draw every number whatever the switch, so the stream does not depend on it.
        let mut white = [0.0_f64; 9];
        for w in &mut white {
            *w = self.rng.sample(StandardNormal);
        }
        let walk: f64 = self.bias_rng.sample(StandardNormal);
        if self.noise.enabled {
            let dt_s = self.period_ns as f64 * 1e-9;
            self.yaw_bias_rad += self.noise.yaw_bias_walk_rad_per_sqrt_s * dt_s.sqrt() * walk;
            let (roll, pitch, yaw) = orientation.euler_angles();
            measured = UnitQuaternion::from_euler_angles(
                roll + self.spec.roll_pitch_sigma_rad * white[0],
                pitch + self.spec.roll_pitch_sigma_rad * white[1],
                yaw + self.yaw_bias_rad + self.spec.yaw_sigma_rad * white[2],
            );
            gyro += self.gyro_bias
                + Vector3::new(white[3], white[4], white[5]) * self.spec.gyro_sigma_rps;
            accel += self.accel_bias
                + Vector3::new(white[6], white[7], white[8]) * self.spec.accel_sigma_mps2;
        }
        let rp = self.spec.roll_pitch_sigma_rad.powi(2);
        ImuSample {
            stamp_ns,
            orientation: measured,
            orientation_covariance: ImuSample::diagonal_covariance([
                rp,
                rp,
                self.spec.yaw_sigma_rad.powi(2),
            ]),
            angular_velocity_rps: gyro,
            angular_velocity_covariance: ImuSample::diagonal_covariance(
                [self.spec.gyro_sigma_rps.powi(2); 3],
            ),
            linear_acceleration_mps2: accel,
            linear_acceleration_covariance: ImuSample::diagonal_covariance(
                [self.spec.accel_sigma_mps2.powi(2); 3],
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, stream};

    #[test]
    fn at_rest_without_noise_reads_gravity_and_true_attitude() {
        let mut imu = Imu::new(
            ImuSpec::default(),
            ImuNoise {
                enabled: false,
                ..Default::default()
            },
            stream(1, Stream::Imu),
            stream(1, Stream::ImuBias),
        );
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0);
        let truth = |stamp_ns| ImuTruth {
            stamp_ns,
            orientation: q,
            angvel_rps: Vector3::zeros(),
            linvel_mps: Vector3::zeros(),
        };
        let mut out = Vec::new();
        imu.advance(&truth(0), &truth(25_000_000), &mut out);
        assert_eq!(out.len(), 3);
        assert_eq!(out[2].stamp_ns, 20_000_000);
        assert!((out[0].linear_acceleration_mps2 - Vector3::new(0.0, 0.0, 9.81)).norm() < 1e-12);
        assert!((out[0].roll_pitch_yaw_rad().2 - 1.0).abs() < 1e-12);
    }
}
