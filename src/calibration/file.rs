//! The calibration file, `CAL.toml`: the mount angles `scantwin calibrate` found, the
//! chassis' resting attitude and, when the drive determined them, the odometry's
//! intrinsics. `map --calibration`, `sweep --calibration` and the library's
//! [`crate::mapping::MapSettings`] read it.

use std::path::Path;

use anyhow::{Context, bail};
use scantwin_core::frames::MountAngles;
use scantwin_core::odometry::DiffDrive;
use serde::{Deserialize, Serialize};

/// A calibration file (`CAL.toml`), as `scantwin calibrate` writes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Yaw α, rad.
    pub alpha_rad: f64,
    /// Pitch β, rad.
    pub beta_rad: f64,
    /// Roll γ, rad.
    pub gamma_rad: f64,
    /// σ of (α, β, γ), rad.
    #[serde(default)]
    pub sigma_rad: Option<[f64; 3]>,
    /// The chassis' resting roll and pitch measured by the IMU over the calibration
    /// drive, rad: the angles above are relative to the base levelled to the floor,
    /// this attitude folded in ([`super::MOUNT_CONVENTION`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resting_roll_pitch_rad: Option<[f64; 2]>,
    /// The odometry's intrinsics calibrated with the mount (`[odometry]`), when the
    /// drive determined them; without it `map` uses the recording's nominal drive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry: Option<OdometryIntrinsics>,
}

/// `CAL.toml`'s `[odometry]`: the wheel radii and the wheel separation as the
/// calibration drive measured them (the encoders' angles against the gyro's heading and
/// the distances the room's walls fix).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometryIntrinsics {
    /// r_L, m.
    pub wheel_radius_left_m: f64,
    /// r_R, m.
    pub wheel_radius_right_m: f64,
    /// b, the distance between the wheels' contacts, m.
    pub wheel_separation_m: f64,
    /// σ of (r_L, r_R, b), m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<[f64; 3]>,
    /// Correlation of (r_L, r_R, b).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation: Option<[[f64; 3]; 3]>,
}

impl OdometryIntrinsics {
    /// `nominal` (the recording's drive) with these radii and this separation: the
    /// radii as multipliers of its `wheel_radius_m`, the half track `b / 2`.
    pub fn drive(&self, nominal: &DiffDrive) -> DiffDrive {
        DiffDrive {
            wheel_radius_m: nominal.wheel_radius_m,
            half_track_m: 0.5 * self.wheel_separation_m,
            left_radius_multiplier: self.wheel_radius_left_m / nominal.wheel_radius_m,
            right_radius_multiplier: self.wheel_radius_right_m / nominal.wheel_radius_m,
        }
    }

    /// The checks of a robot description's drive: radii 5 mm – 0.5 m, a separation above
    /// them and at most 4 m, σ finite and not negative.
    fn check(&self, path: &Path) -> anyhow::Result<()> {
        for (key, value) in [
            ("wheel_radius_left_m", self.wheel_radius_left_m),
            ("wheel_radius_right_m", self.wheel_radius_right_m),
        ] {
            if !(value.is_finite() && (0.005..=0.5).contains(&value)) {
                bail!(
                    "{}: `odometry.{key}` = {value}: expected a wheel radius of 0.005 to 0.5 m",
                    path.display()
                );
            }
        }
        let b = self.wheel_separation_m;
        let largest = self.wheel_radius_left_m.max(self.wheel_radius_right_m);
        if !(b.is_finite() && b > largest && b <= 4.0) {
            bail!(
                "{}: `odometry.wheel_separation_m` = {b}: expected more than the wheel radius and at most 4 m",
                path.display()
            );
        }
        if let Some(sigma) = self.sigma_m
            && sigma.iter().any(|s| !(s.is_finite() && *s >= 0.0))
        {
            bail!(
                "{}: `odometry.sigma_m` = {sigma:?}: expected finite σ ≥ 0 (m)",
                path.display()
            );
        }
        if let Some(correlation) = self.correlation
            && correlation
                .iter()
                .flatten()
                .any(|c| !(c.is_finite() && c.abs() <= 1.0 + 1e-9))
        {
            bail!(
                "{}: `odometry.correlation`: expected finite correlations within ±1",
                path.display()
            );
        }
        Ok(())
    }
}

impl CalibrationFile {
    /// Reads and checks a calibration file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let file: Self = toml::from_str(&text).map_err(|e| {
            anyhow::anyhow!("{}: {}", path.display(), e.message().replace('\n', " "))
        })?;
        for (key, value) in [
            ("alpha_rad", file.alpha_rad),
            ("beta_rad", file.beta_rad),
            ("gamma_rad", file.gamma_rad),
        ] {
            if !value.is_finite() || value.abs() > 0.5 {
                bail!(
                    "{}: `{key}` = {value}: expected a finite angle within ±0.5 rad",
                    path.display()
                );
            }
        }
        if let Some(rest) = file.resting_roll_pitch_rad
            && rest.iter().any(|a| !a.is_finite() || a.abs() > 0.5)
        {
            bail!(
                "{}: `resting_roll_pitch_rad` = {rest:?}: expected finite angles within ±0.5 rad",
                path.display()
            );
        }
        if let Some(odometry) = &file.odometry {
            odometry.check(path)?;
        }
        Ok(file)
    }

    /// The mount angles.
    pub fn angles(&self) -> MountAngles {
        MountAngles {
            alpha_rad: self.alpha_rad,
            beta_rad: self.beta_rad,
            gamma_rad: self.gamma_rad,
        }
    }

    /// The file's text: a comment naming the recording and the lever arm, then the keys.
    pub fn to_toml(&self, recording: &Path, lever_arm_m: [f64; 3]) -> anyhow::Result<String> {
        Ok(format!(
            "# scantwin calibration of {} (lever arm {:?} m, from the recording)\n{}",
            recording.display(),
            lever_arm_m,
            toml::to_string(self)?
        ))
    }
}
