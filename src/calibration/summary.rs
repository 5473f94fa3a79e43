//! The console summary of a calibration.

use std::fmt;

use super::{CalibrateOutcome, SurfaceFit};

/// Above this yaw σ, rad, `calibrate` suggests a wider circle.
const YAW_ADVICE_SIGMA_RAD: f64 = 0.5e-3;

impl fmt::Display for CalibrateOutcome {
    /// The console summary `scantwin calibrate` prints.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let calibration = &self.calibration;
        match &calibration.gyro_odometry {
            Some(info) => writeln!(
                f,
                "trajectory: gyro heading (bias {:+.3} mrad/s removed, up to {:.1} mrad from the \
             EKF's), wheel distance",
                info.bias_rps * 1e3,
                info.largest_heading_change_rad * 1e3
            )?,
            None => writeln!(f, "trajectory: the EKF's (no /imu)")?,
        }
        writeln!(f, "angle   estimate (rad)   σ (rad)")?;
        for (name, value, sigma) in [
            (
                "α",
                calibration.report.alpha_rad,
                calibration.report.sigma_rad[0],
            ),
            (
                "β",
                calibration.report.beta_rad,
                calibration.report.sigma_rad[1],
            ),
            (
                "γ",
                calibration.report.gamma_rad,
                calibration.report.sigma_rad[2],
            ),
        ] {
            writeln!(f, "{name}       {value:>+12.6}   {sigma:.1e}")?;
        }
        writeln!(
            f,
            "RMSE between the views {:.4} m → {:.4} m after {} iterations ({})",
            calibration.report.rmse_before_m,
            calibration.report.rmse_after_m,
            calibration.report.iterations,
            if calibration.report.converged {
                "converged"
            } else {
                "not converged"
            }
        )?;
        if calibration.report.sigma_rad[0] > YAW_ADVICE_SIGMA_RAD {
            writeln!(
                f,
                "note: yaw σ {:.2} mrad. Yaw shows only through how far the lidar travels along \
             a wall between its two views: a wider circle determines it better (the \
             `calibration-wide` scene drives r = 1.8 m for σ ≈ 0.4 mrad)",
                calibration.report.sigma_rad[0] * 1e3
            )?;
        }
        if self.surfaces.nominal.iter().any(|fit| fit.name.is_some()) {
            writeln!(
                f,
                "surface        normal off truth (mrad)   RMS about its plane (mm)"
            )?;
            writeln!(
                f,
                "               nominal → calibrated      nominal → calibrated"
            )?;
            for after in &self.surfaces.calibrated {
                let Some(name) = &after.name else { continue };
                let before = self
                    .surfaces
                    .nominal
                    .iter()
                    .find(|fit| fit.name.as_ref() == Some(name));
                let mrad = |fit: Option<&SurfaceFit>| {
                    fit.and_then(|fit| fit.normal_deviation_rad)
                        .map_or("–".to_owned(), |a| format!("{:.2}", a * 1e3))
                };
                let mm = |fit: Option<&SurfaceFit>| {
                    fit.map_or("–".to_owned(), |fit| format!("{:.1}", fit.rms_m * 1e3))
                };
                writeln!(
                    f,
                    "{name:<18} {:>7} → {:<7}       {:>6} → {:<6}",
                    mrad(before),
                    mrad(Some(after)),
                    mm(before),
                    mm(Some(after))
                )?;
            }
        }
        match &calibration.odometry {
            Ok(odometry) => write!(f, "{odometry}")?,
            Err(why) => writeln!(f, "odometry: not calibrated: {why}")?,
        }
        if let Some(truth) = &calibration.truth {
            writeln!(
                f,
                "against the recording's truth (injected mount with the chassis' resting roll \
             {:+.3} and pitch {:+.3} mrad):",
                truth.chassis_roll_pitch_rad[0] * 1e3,
                truth.chassis_roll_pitch_rad[1] * 1e3
            )?;
            for (k, name) in ["α", "β", "γ"].iter().enumerate() {
                writeln!(
                    f,
                    "{name}       true {:+.6}   error {:+.2} mrad ({:+.1} σ)",
                    truth.expected_rad[k],
                    truth.error_rad[k] * 1e3,
                    truth.error_sigmas[k]
                )?;
            }
        }
        Ok(())
    }
}
