//! A HiPNUC reading → core [`ImuSample`] in SI units.
//!
//! # Frames
//! The device reports its orientation as a quaternion `world_from_imu`, world being its
//! navigation frame (east-north-up, z up; yaw from the magnetometer, or from power-on
//! in 6-axis mode), and its rates and accelerations in the axes printed on the module.
//! `ImuSample` is expressed in axes parallel to the base frame (x forward, y left,
//! z up): [`ImuConfig::base_from_imu`] is the rotation from the module's printed axes
//! to those, so `ω_out = base_from_imu · ω_imu`, likewise the acceleration, and
//! `orientation = world_from_imu · base_from_imu⁻¹`. The default is the identity (the
//! module mounted with its printed x forward and z up);
//! [`ImuConfig::right_forward_up`] is HiPNUC's own body convention (printed y forward,
//! x right), `Rz(−90°)`.
//!
//! # Units
//! g → m/s² with [`ImuConfig::gravity_mps2`] (the standard 9.80665; the device's own
//! constant is not published), deg/s → rad/s, degrees → a quaternion. At rest the
//! acceleration is +1 g on z, as core expects (the reaction to gravity).
//!
//! # Euler angles
//! Used only when the frame has no quaternion (legacy frames with 0xD0 but no 0xD1).
//! The current firmware's convention, checked against HiPNUC's example frame, is
//! `R = Rz(yaw)·Rx(pitch)·Ry(roll)` (pitch about the module's x, roll about its y: its
//! right-forward-up axes). The Hi229 manual's older example frame fits
//! `R = Rz(yaw)·Ry(pitch)·Rx(roll)` instead; that is the default for legacy items
//! ([`ImuConfig::legacy_euler`]), an inference from that one frame.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use scantwin_core::robot::ImuSpec;
use scantwin_core::sensor::ImuSample;

use super::{Error, EulerDeg, EulerSource, Reading};

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// Which Euler convention turns (roll, pitch, yaw) into an orientation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EulerConvention {
    /// `R = Rz(yaw)·Rx(pitch)·Ry(roll)`: the current firmware (right-forward-up body).
    YawPitchXRollY,
    /// `R = Rz(yaw)·Ry(pitch)·Rx(roll)`: the older manual's example.
    YawPitchYRollX,
}

impl EulerConvention {
    /// The rotation `world_from_imu` for these angles.
    pub fn rotation(self, e: &EulerDeg) -> UnitQuaternion<f64> {
        let (r, p, y) = (
            e.roll_deg.to_radians(),
            e.pitch_deg.to_radians(),
            e.yaw_deg.to_radians(),
        );
        let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), y);
        let rx = |a| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a);
        let ry = |a| UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a);
        match self {
            EulerConvention::YawPitchXRollY => rz * rx(p) * ry(r),
            EulerConvention::YawPitchYRollX => rz * ry(p) * rx(r),
        }
    }
}

/// How readings become `ImuSample`s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuConfig {
    /// Rotation from the module's printed axes to base-parallel axes.
    pub base_from_imu: UnitQuaternion<f64>,
    /// m/s² per g.
    pub gravity_mps2: f64,
    /// Convention of the 0xD0 item's angles.
    pub legacy_euler: EulerConvention,
    /// Variances of roll, pitch, yaw, rad².
    pub orientation_variance_rad2: [f64; 3],
    /// Variances of the angular rate about x, y, z, (rad/s)².
    pub angular_velocity_variance: [f64; 3],
    /// Variances of the acceleration along x, y, z, (m/s²)².
    pub linear_acceleration_variance: [f64; 3],
}

impl Default for ImuConfig {
    /// Identity mount, standard gravity, the older Euler convention for legacy items,
    /// and the noise figures of core's default `ImuSpec` (the HI219).
    fn default() -> Self {
        Self::from_spec(&ImuSpec::default())
    }
}

impl ImuConfig {
    /// The default with the noise figures of `spec`.
    pub fn from_spec(spec: &ImuSpec) -> Self {
        let rp = spec.roll_pitch_sigma_rad.powi(2);
        Self {
            base_from_imu: UnitQuaternion::identity(),
            gravity_mps2: STANDARD_GRAVITY_MPS2,
            legacy_euler: EulerConvention::YawPitchYRollX,
            orientation_variance_rad2: [rp, rp, spec.yaw_sigma_rad.powi(2)],
            angular_velocity_variance: [spec.gyro_sigma_rps.powi(2); 3],
            linear_acceleration_variance: [spec.accel_sigma_mps2.powi(2); 3],
        }
    }

    /// The default with the module in HiPNUC's body convention: printed y forward,
    /// x right, z up (`base_from_imu = Rz(−90°)`).
    pub fn right_forward_up() -> Self {
        Self {
            base_from_imu: UnitQuaternion::from_axis_angle(
                &Vector3::z_axis(),
                -std::f64::consts::FRAC_PI_2,
            ),
            ..Self::default()
        }
    }

    /// `world_from_imu` of a reading: its quaternion when it has a unit one, else its
    /// Euler angles.
    pub fn orientation(&self, reading: &Reading) -> Option<UnitQuaternion<f64>> {
        if let Some([w, x, y, z]) = reading.quat_wxyz {
            let q = nalgebra::Quaternion::new(w, x, y, z);
            let n = q.norm();
            if n.is_finite() && (n - 1.0).abs() < 0.05 {
                return Some(UnitQuaternion::from_quaternion(q));
            }
        }
        let e = reading.euler?;
        if ![e.roll_deg, e.pitch_deg, e.yaw_deg]
            .iter()
            .all(|a| a.is_finite())
        {
            return None;
        }
        let convention = match e.source {
            EulerSource::LegacyItem => self.legacy_euler,
            EulerSource::Imusol => EulerConvention::YawPitchXRollY,
        };
        Some(convention.rotation(&e))
    }

    /// The reading as an `ImuSample` stamped `stamp_ns` (the receive time the caller
    /// assigns). Needs acceleration, angular rate and an orientation.
    pub fn to_imu_sample(&self, stamp_ns: i64, reading: &Reading) -> Result<ImuSample, Error> {
        let acc = reading.acc_g.ok_or(Error::Missing {
            what: "acceleration",
        })?;
        let gyr = reading.gyr_dps.ok_or(Error::Missing {
            what: "angular rate",
        })?;
        let world_from_imu = self.orientation(reading).ok_or(Error::Missing {
            what: "orientation",
        })?;
        let r: Rotation3<f64> = self.base_from_imu.to_rotation_matrix();
        let acc = r * Vector3::from(acc) * self.gravity_mps2;
        let gyr = r * Vector3::from(gyr).map(f64::to_radians);
        Ok(ImuSample {
            stamp_ns,
            orientation: world_from_imu * self.base_from_imu.inverse(),
            orientation_covariance: ImuSample::diagonal_covariance(self.orientation_variance_rad2),
            angular_velocity_rps: gyr,
            angular_velocity_covariance: ImuSample::diagonal_covariance(
                self.angular_velocity_variance,
            ),
            linear_acceleration_mps2: acc,
            linear_acceleration_covariance: ImuSample::diagonal_covariance(
                self.linear_acceleration_variance,
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level_reading() -> Reading {
        Reading {
            acc_g: Some([0.0, 0.0, 1.0]),
            gyr_dps: Some([0.0, 0.0, 90.0]),
            quat_wxyz: Some([1.0, 0.0, 0.0, 0.0]),
            ..Default::default()
        }
    }

    #[test]
    fn units_become_si() {
        let s = ImuConfig::default()
            .to_imu_sample(5, &level_reading())
            .unwrap();
        assert_eq!(s.stamp_ns, 5);
        assert_eq!(s.linear_acceleration_mps2, Vector3::new(0.0, 0.0, 9.80665));
        assert!((s.angular_velocity_rps.z - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(s.orientation, UnitQuaternion::identity());
    }

    #[test]
    fn a_right_forward_up_module_is_turned_into_base_axes() {
        // Moving forward (module +y) with a forward acceleration of 0.1 g.
        let r = Reading {
            acc_g: Some([0.0, 0.1, 1.0]),
            ..level_reading()
        };
        let s = ImuConfig::right_forward_up().to_imu_sample(0, &r).unwrap();
        let a = s.linear_acceleration_mps2;
        assert!((a.x - 0.980665).abs() < 1e-12 && a.y.abs() < 1e-12, "{a}");
        // Module yaw 0 (its y toward north) is a base yaw of +90° in east-north-up.
        let (_, _, yaw) = s.roll_pitch_yaw_rad();
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn what_is_missing_is_named() {
        let r = Reading {
            quat_wxyz: None,
            ..level_reading()
        };
        assert_eq!(
            ImuConfig::default().to_imu_sample(0, &r),
            Err(Error::Missing {
                what: "orientation"
            })
        );
    }
}
