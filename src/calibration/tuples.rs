//! The odometry's intrinsics from a tuple file (`scantwin calibrate-odometry`): wheel
//! radii, wheel separation and the sensor's planar pose (core's `calibrate::odometry`),
//! written with the reference implementation's result keys.

use std::fs;
use std::path::Path;

use anyhow::{Context, bail};
use scantwin_core::calibrate::odometry::{
    OdometryCalibration, OdometryConfig, Parameter, calibrate_odometry, read_tuples,
};
use serde::Serialize;

use crate::error::InputError;
use crate::output::Staged;

/// ODO.json: the reference's keys (`axle`, `l_diam`, `r_diam` in m, `l_x`, `l_y` m,
/// `l_theta` rad, `covariance` of the radii, the axle and the pose), then σ, the
/// tuples used and rejected and the noise the covariance assumes.
#[derive(Debug, Serialize)]
struct Report<'a> {
    tuples_file: &'a Path,
    axle: f64,
    l_diam: f64,
    r_diam: f64,
    l_x: f64,
    l_y: f64,
    l_theta: f64,
    /// In the order l_diam, r_diam, axle, l_x, l_y, l_theta, but of the wheel radii, as
    /// the reference writes it.
    covariance: [[f64; 6]; 6],
    covariance_order: [&'static str; 6],
    /// σ of each key in its own unit (a diameter's is twice its radius's).
    sigma: Sigma,
    correlation: [[f64; 6]; 6],
    tuples_read: usize,
    tuples_used: usize,
    tuples_rejected: usize,
    /// The lines of the rejected tuples.
    rejected_lines: Vec<usize>,
    covariance_tuples: usize,
    sensor_noise: SensorNoise,
    rotation_condition: f64,
    settings: OdometryConfig,
}

#[derive(Debug, Serialize)]
struct Sigma {
    l_diam: f64,
    r_diam: f64,
    axle: f64,
    l_x: f64,
    l_y: f64,
    l_theta: f64,
}

#[derive(Debug, Serialize)]
struct SensorNoise {
    x_m: f64,
    y_m: f64,
    theta_rad: f64,
}

/// What [`calibrate_tuples`] found: the calibration and the number of tuples read.
#[derive(Debug)]
pub struct TuplesOutcome {
    /// The calibration.
    pub calibration: OdometryCalibration,
    /// Tuples read from the file.
    pub read: usize,
}

/// Reads `tuples_path`, calibrates and writes `report_path` (staged, renamed when
/// complete).
pub fn calibrate_tuples(tuples_path: &Path, report_path: &Path) -> anyhow::Result<TuplesOutcome> {
    let (calibration, read) = calibrate_into(tuples_path, report_path)?;
    Ok(TuplesOutcome { calibration, read })
}

/// The calibration of `tuples_path`, `report_path` written, and the tuples read.
fn calibrate_into(
    tuples_path: &Path,
    report_path: &Path,
) -> anyhow::Result<(OdometryCalibration, usize)> {
    if let Some(dir) = report_path.parent()
        && !dir.as_os_str().is_empty()
        && !dir.is_dir()
    {
        bail!(
            "{}: directory {} does not exist",
            report_path.display(),
            dir.display()
        );
    }
    let text = fs::read_to_string(tuples_path)
        .with_context(|| format!("{}: cannot read", tuples_path.display()))?;
    let input = |e: &dyn std::fmt::Display| InputError(format!("{}: {e}", tuples_path.display()));
    let lined = read_tuples(&text).map_err(|e| input(&e))?;
    let tuples: Vec<_> = lined.iter().map(|l| l.tuple).collect();
    let config = OdometryConfig::default();
    let calibration = calibrate_odometry(&tuples, &config).map_err(|e| input(&e))?;

    let p = &calibration.parameters;
    let sigma = calibration.sigma();
    let report = Report {
        tuples_file: tuples_path,
        axle: p.wheel_separation_m,
        l_diam: 2.0 * p.wheel_radius_left_m,
        r_diam: 2.0 * p.wheel_radius_right_m,
        l_x: p.sensor_x_m,
        l_y: p.sensor_y_m,
        l_theta: p.sensor_theta_rad,
        covariance: calibration.covariance,
        covariance_order: ["r_L", "r_R", "axle", "l_x", "l_y", "l_theta"],
        sigma: Sigma {
            l_diam: 2.0 * sigma[0],
            r_diam: 2.0 * sigma[1],
            axle: sigma[2],
            l_x: sigma[3],
            l_y: sigma[4],
            l_theta: sigma[5],
        },
        correlation: calibration.correlation(),
        tuples_read: tuples.len(),
        tuples_used: calibration.used.len(),
        tuples_rejected: calibration.rejected.len(),
        rejected_lines: calibration
            .rejected
            .iter()
            .map(|&i| lined[i].line)
            .collect(),
        covariance_tuples: calibration.covariance_tuples,
        sensor_noise: SensorNoise {
            x_m: calibration.sensor_noise[0],
            y_m: calibration.sensor_noise[1],
            theta_rad: calibration.sensor_noise[2],
        },
        rotation_condition: calibration.rotation_condition,
        settings: config,
    };
    let staged = Staged::new(report_path.to_owned());
    let json = serde_json::to_string_pretty(&report)?;
    fs::write(staged.staging(), json + "\n")
        .with_context(|| format!("{}: cannot write", staged.staging().display()))?;
    staged.commit()?;
    Ok((calibration, tuples.len()))
}

impl std::fmt::Display for TuplesOutcome {
    /// The console summary `scantwin calibrate-odometry` prints.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (calibration, read) = (&self.calibration, self.read);
        writeln!(
            f,
            "{} tuples: {} used, {} rejected as outliers; rotation step condition number {:.1}",
            read,
            calibration.used.len(),
            calibration.rejected.len(),
            calibration.rotation_condition
        )?;
        let values = calibration.parameters.to_vector();
        let sigma = calibration.sigma();
        writeln!(f, "{:<28} {:>14} {:>12}", "parameter", "estimate", "σ")?;
        for (k, parameter) in Parameter::ALL.iter().enumerate() {
            let (label, unit) = match parameter {
                Parameter::LeftWheelRadius => ("r_L (l_diam / 2)", "m"),
                Parameter::RightWheelRadius => ("r_R (r_diam / 2)", "m"),
                Parameter::WheelSeparation => ("b (axle)", "m"),
                Parameter::SensorX => ("l_x", "m"),
                Parameter::SensorY => ("l_y", "m"),
                Parameter::SensorTheta => ("l_theta", "rad"),
            };
            writeln!(
                f,
                "{:<28} {:>14.7} {:>12.3e} {unit}",
                label, values[k], sigma[k]
            )?;
        }
        let [x, y, theta] = calibration.sensor_noise;
        writeln!(
            f,
            "sensor motion noise from the residuals: x {:.3} mm, y {:.3} mm, theta {:.4} mrad",
            1e3 * x,
            1e3 * y,
            1e3 * theta
        )?;
        Ok(())
    }
}
