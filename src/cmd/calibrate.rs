//! `scantwin calibrate`: the lidar's mount angles from a circle-drive recording.

use std::path::Path;

use anyhow::Context;
use scantwin_core::calibrate::{CalibrationConfig, CalibrationReport, PosedBeam, calibrate_mount};
use scantwin_core::ekf::{Ekf, EkfConfig};
use scantwin_core::frames::beam_point_in_lidar;
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::Message;
use scantwin_core::trajectory::Trajectory;
use scantwin_core::truth::{mount_relative_to_floor, resting_attitude};

use crate::cli::CalibrateArgs;
use crate::cmd::map::{CalibrationFile, first_true_pose};
use crate::output::Staged;

pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    let (report, lever_arm_m) = calibrate_recording(&args.recording)?;
    let file = CalibrationFile {
        alpha_rad: report.alpha_rad,
        beta_rad: report.beta_rad,
        gamma_rad: report.gamma_rad,
        sigma_rad: Some(report.sigma_rad),
    };
    let staged = Staged::new(args.out.clone());
    let text = format!(
        "# scantwin calibration of {} (lever arm {:?} m, from the recording)\n{}",
        args.recording.display(),
        lever_arm_m,
        toml::to_string(&file)?
    );
    std::fs::write(staged.staging(), text)
        .with_context(|| format!("{}: cannot write", args.out.display()))?;
    staged.commit()?;
    let truth = compare_with_truth(&args.recording, &report)?;
    if let Some(path) = &args.report {
        let mut json = serde_json::to_value(&report)?;
        if let (Some(truth), Some(object)) = (&truth, json.as_object_mut()) {
            object.insert("truth".into(), serde_json::to_value(truth)?);
        }
        let staged = Staged::new(path.clone());
        std::fs::write(
            staged.staging(),
            serde_json::to_string_pretty(&json)? + "\n",
        )
        .with_context(|| format!("{}: cannot write", path.display()))?;
        staged.commit()?;
    }
    if args.rrd.is_some() {
        tracing::warn!("--rrd is not written by calibrate yet");
    }
    println!("angle   estimate (rad)   σ (rad)");
    for (name, value, sigma) in [
        ("α", report.alpha_rad, report.sigma_rad[0]),
        ("β", report.beta_rad, report.sigma_rad[1]),
        ("γ", report.gamma_rad, report.sigma_rad[2]),
    ] {
        println!("{name}       {value:>+12.6}   {sigma:.1e}");
    }
    println!(
        "RMSE between the views {:.4} m → {:.4} m after {} iterations ({})",
        report.rmse_before_m,
        report.rmse_after_m,
        report.iterations,
        if report.converged {
            "converged"
        } else {
            "not converged"
        }
    );
    if let Some(truth) = &truth {
        println!(
            "against the recording's truth (injected mount with the chassis' resting roll \
             {:+.3} and pitch {:+.3} mrad):",
            truth.chassis_roll_pitch_rad[0] * 1e3,
            truth.chassis_roll_pitch_rad[1] * 1e3
        );
        for (k, name) in ["α", "β", "γ"].iter().enumerate() {
            println!(
                "{name}       true {:+.6}   error {:+.2} mrad ({:+.1} σ)",
                truth.expected_rad[k],
                truth.error_rad[k] * 1e3,
                truth.error_sigmas[k]
            );
        }
    }
    Ok(())
}

/// The estimate against a simulated recording's truth.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TruthComparison {
    /// The injected mount (α, β, γ), rad.
    pub injected_rad: [f64; 3],
    /// The chassis' mean roll and pitch over the drive, rad.
    pub chassis_roll_pitch_rad: [f64; 2],
    /// What a calibration from planar poses should find: the injected mount relative to
    /// the floor-levelled base (`truth::mount_relative_to_floor`), rad.
    pub expected_rad: [f64; 3],
    /// Estimate − expected, rad.
    pub error_rad: [f64; 3],
    /// The errors in reported σ.
    pub error_sigmas: [f64; 3],
}

/// Scores `report` against the recording's truth, when it carries one.
pub fn compare_with_truth(
    recording: &Path,
    report: &CalibrationReport,
) -> anyhow::Result<Option<TruthComparison>> {
    let reader = RecordingReader::open(recording)?;
    let Some(truth) = reader.truth() else {
        return Ok(None);
    };
    let injected = truth.mount;
    let mut poses = Vec::new();
    for message in reader {
        if let Message::TruthPose(pose) = message? {
            poses.push(pose);
        }
    }
    let Some((roll, pitch)) = resting_attitude(&poses) else {
        return Ok(None);
    };
    let expected = mount_relative_to_floor(injected, roll, pitch).to_array();
    let estimate = report.angles().to_array();
    let error_rad: [f64; 3] = std::array::from_fn(|k| estimate[k] - expected[k]);
    Ok(Some(TruthComparison {
        injected_rad: injected.to_array(),
        chassis_roll_pitch_rad: [roll, pitch],
        expected_rad: expected,
        error_rad,
        error_sigmas: std::array::from_fn(|k| error_rad[k] / report.sigma_rad[k]),
    }))
}

/// Calibrates the mount from `recording`: the EKF trajectory poses every valid beam at
/// its own time, then [`calibrate_mount`] fits the angles. Returns the report and the
/// lever arm used.
pub fn calibrate_recording(recording: &Path) -> anyhow::Result<(CalibrationReport, [f64; 3])> {
    let reader = RecordingReader::open(recording)?;
    let robot = reader.robot_description().with_context(|| {
        format!(
            "{}: no robot description (metadata record `scantwin.robot`)",
            recording.display()
        )
    })?;
    drop(reader);
    let mut ekf_config = EkfConfig::from_robot(&robot);
    if let Some(start) = first_true_pose(recording)? {
        ekf_config.start_pose = start;
    }
    let mut ekf = Ekf::new(&robot, ekf_config);
    let mut trajectory = Trajectory::new();
    let mut scans = Vec::new();
    for message in RecordingReader::open(recording)? {
        match message? {
            Message::Scan(scan) => scans.push(scan),
            m @ (Message::Wheels(_) | Message::Imu(_)) => {
                ekf.push(&m);
                for pose in ekf.poses() {
                    trajectory.push(pose);
                }
            }
            _ => {}
        }
    }
    ekf.finish();
    for pose in ekf.poses() {
        trajectory.push(pose);
    }
    let beams: Vec<PosedBeam> = scans
        .iter()
        .flat_map(|scan| scan.valid_beams())
        .filter_map(|(_, angle_rad, range_m, stamp_ns)| {
            let pose = trajectory.pose_at(stamp_ns)?;
            Some(PosedBeam {
                world_from_base: pose.world_from_base(),
                point_in_lidar: beam_point_in_lidar(range_m, angle_rad),
                stamp_ns,
            })
        })
        .collect();
    anyhow::ensure!(
        !beams.is_empty(),
        "{}: no beam could be posed ({} scans): does the recording have /scan and /joint_states?",
        recording.display(),
        scans.len()
    );
    let lever_arm_m = robot.lidar_mount.lever_arm_m;
    let report = calibrate_mount(&beams, lever_arm_m, &CalibrationConfig::default())
        .with_context(|| format!("{}: calibration refused", recording.display()))?;
    Ok((report, lever_arm_m))
}
