//! `scantwin calibrate`: the lidar's mount angles from a circle-drive recording.

use std::path::Path;

use anyhow::Context;
use scantwin_core::calibrate::{CalibrationConfig, CalibrationReport, PosedBeam, calibrate_mount};
use scantwin_core::ekf::{Ekf, EkfConfig};
use scantwin_core::frames::beam_point_in_lidar;
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::Message;
use scantwin_core::trajectory::Trajectory;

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
    if let Some(path) = &args.report {
        let staged = Staged::new(path.clone());
        std::fs::write(
            staged.staging(),
            serde_json::to_string_pretty(&report)? + "\n",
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
    Ok(())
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
