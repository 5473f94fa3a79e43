//! `scantwin map`: a recording through the collator, the estimator and the per-beam
//! assembly into a cloud, with a report (and errors against truth when present).

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use anyhow::{Context, bail};
use indicatif::ProgressBar;
use scantwin_core::assemble::{CloudPoint, MapReport, Mapper, MapperConfig, VoxelGrid};
use scantwin_core::density::mean_nearest_neighbour_distance;
use scantwin_core::ekf::FusionMode;
use scantwin_core::frames::{MountAngles, PlanarPose};
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::{Message, Topic};
use scantwin_core::trajectory::StampedPose;
use serde::{Deserialize, Serialize};

use crate::cli::{Fusion, MapArgs};
use crate::cloud_out::{CloudFormat, CloudWriter};
use crate::cmd::UsageError;
use crate::output::Staged;
use crate::progress;

/// Above this many points the density is computed on an even subsample.
const DENSITY_MAX_POINTS: usize = 4_000_000;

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
}

/// What `map` reports (`MAP.json`).
#[derive(Debug, Serialize)]
pub struct MapSummary {
    /// The recording.
    pub recording: String,
    /// `ekf` or `odometry`.
    pub fusion: &'static str,
    /// The mount angles used, rad.
    pub mount_rad: [f64; 3],
    /// Points written.
    pub points: u64,
    /// Voxel size of the downsampling, if any, m.
    pub voxel_m: Option<f64>,
    /// Paper Eq. 18: mean distance of a point to its nearest neighbour, m.
    pub density_m: Option<f64>,
    /// Points the density was computed on (all, or an even subsample).
    pub density_points: usize,
    /// Whether the recording ended before its footer (a killed writer).
    pub recording_truncated: bool,
    /// Warnings about what was done with incomplete data.
    pub warnings: Vec<String>,
    /// Counters and errors against truth.
    #[serde(flatten)]
    pub report: MapReport,
}

pub fn run(args: MapArgs) -> anyhow::Result<()> {
    let calibration = args
        .calibration
        .as_deref()
        .map(CalibrationFile::load)
        .transpose()?;
    // clap checked the extension already (cli::parse_cloud_path); map_recording checks
    // again for its other callers.
    CloudFormat::from_path(&args.out).map_err(|e| UsageError(format!("--out {e}")))?;
    if let Some(voxel) = args.voxel
        && !(voxel.is_finite() && voxel > 0.0)
    {
        bail!("--voxel {voxel}: expected a positive size in metres");
    }
    let (summary, estimated) = map_recording(
        &args.recording,
        calibration.map(|c| c.angles()),
        args.fusion,
        args.voxel,
        &args.out,
    )?;
    for warning in &summary.warnings {
        tracing::warn!("{warning}");
    }
    print_summary(&summary);
    if let Some(path) = &args.report {
        let staged = Staged::new(path.clone());
        std::fs::write(
            staged.staging(),
            serde_json::to_string_pretty(&summary)? + "\n",
        )
        .with_context(|| format!("{}: cannot write", path.display()))?;
        staged.commit()?;
    }
    if let Some(path) = &args.rrd {
        crate::viewer::write_map_rrd(path, &args.recording, &args.out, &estimated)?;
    }
    Ok(())
}

fn print_summary(summary: &MapSummary) {
    println!(
        "{} points ({} fusion), density d̄ = {}",
        summary.points,
        summary.fusion,
        summary
            .density_m
            .map_or("n/a".to_owned(), |d| format!("{d:.4} m"))
    );
    if let Some(t) = &summary.report.trajectory_error {
        println!(
            "trajectory vs truth: RMS {:.4} m, final drift {:.4} m, RMS yaw {:.3}°",
            t.rms_position_m,
            t.final_position_m,
            t.rms_yaw_rad.to_degrees()
        );
    }
    if let Some(c) = &summary.report.cloud_error {
        println!(
            "cloud vs true hits: RMS {:.4} m, p95 {:.4} m, max {:.4} m ({} points)",
            c.rms_m, c.p95_m, c.max_m, c.count
        );
    }
}

/// Maps `recording` into the cloud at `out`, in the format its extension names (`.ply`,
/// `.las`, `.laz`; written under a temporary name, renamed when complete), and returns the
/// report and the estimated trajectory.
pub fn map_recording(
    recording: &Path,
    mount_angles: Option<MountAngles>,
    fusion: Fusion,
    voxel_m: Option<f64>,
    out: &Path,
) -> anyhow::Result<(MapSummary, Vec<StampedPose>)> {
    let format = CloudFormat::from_path(out).map_err(|e| UsageError(format!("--out {e}")))?;
    let reader = RecordingReader::open(recording)?;
    let robot = reader.robot_description().with_context(|| {
        format!(
            "{}: no robot description (metadata record `scantwin.robot`): record it with scantwin, or add the robot's geometry",
            recording.display()
        )
    })?;
    drop(reader);
    let start = first_true_pose(recording)?;

    let mut config = MapperConfig::from_robot(&robot);
    if let Some(angles) = mount_angles {
        config.mount = config.mount.with_angles(angles);
    }
    config.ekf.mode = match fusion {
        Fusion::Ekf => FusionMode::Ekf,
        Fusion::Odometry => FusionMode::Odometry,
    };
    if let Some(start) = start {
        config.ekf.start_pose = start;
    }
    let mut mapper = Mapper::new(&robot, config);

    let file_len = std::fs::metadata(recording).map(|m| m.len()).unwrap_or(0);
    let bar = progress::bytes_bar(file_len, "mapping");
    let file =
        File::open(recording).with_context(|| format!("{}: cannot open", recording.display()))?;
    let counting = CountingRead {
        inner: file,
        bar: bar.clone(),
    };
    let mut reader = RecordingReader::new(BufReader::with_capacity(1 << 16, counting), recording)?;

    let staged = Staged::new(out.to_owned());
    let mut cloud = CloudWriter::create(format, staged.staging())?;
    let mut voxels = voxel_m.map(VoxelGrid::new);
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut write_error: Option<anyhow::Error> = None;
    let mut scans = 0_u64;
    let mut imus = 0_u64;
    let mut sink = |point: CloudPoint| {
        if let Some(grid) = voxels.as_mut() {
            grid.add(&point);
        } else {
            emit(&mut cloud, &mut positions, &point, &mut write_error);
        }
    };
    for message in &mut reader {
        let message = message?;
        match &message {
            Message::Scan(_) => scans += 1,
            Message::Imu(_) => imus += 1,
            _ => {}
        }
        mapper.push(message, &mut sink);
    }
    let report = mapper.finish(&mut sink);
    bar.finish_and_clear();
    if let Some(grid) = voxels.take() {
        for point in grid.points() {
            emit(&mut cloud, &mut positions, &point, &mut write_error);
        }
    }
    if let Some(err) = write_error {
        return Err(err);
    }
    let truncated = reader.truncated();
    let mut warnings = Vec::new();
    if truncated {
        warnings.push(format!(
            "{}: the recording ends before its footer (was its writer killed?): mapped every complete chunk",
            recording.display()
        ));
    }
    if scans == 0 {
        bail!(
            "{}: no {} messages: nothing to map",
            recording.display(),
            Topic::Scan.name()
        );
    }
    if imus == 0 && fusion == Fusion::Ekf {
        warnings.push(format!(
            "{}: no {} messages: mapped with wheel odometry only",
            recording.display(),
            Topic::Imu.name()
        ));
    }
    if cloud.is_empty() {
        bail!(
            "{}: no point could be placed ({} scans, {} poses): does the recording have {}?",
            recording.display(),
            scans,
            report.ekf.poses,
            Topic::JointStates.name()
        );
    }
    let points = cloud.finish()?;
    staged.commit()?;

    let stride = positions.len().div_ceil(DENSITY_MAX_POINTS).max(1);
    let sample: Vec<[f64; 3]> = positions.iter().step_by(stride).copied().collect();
    let density_m = mean_nearest_neighbour_distance(&sample);
    let summary = MapSummary {
        recording: recording.display().to_string(),
        fusion: match fusion {
            Fusion::Ekf => "ekf",
            Fusion::Odometry => "odometry",
        },
        mount_rad: config.mount.angles.to_array(),
        points,
        voxel_m,
        density_m,
        density_points: sample.len(),
        recording_truncated: truncated,
        warnings,
        report,
    };
    Ok((summary, mapper.estimated_poses().to_vec()))
}

fn emit(
    cloud: &mut CloudWriter,
    positions: &mut Vec<[f64; 3]>,
    point: &CloudPoint,
    error: &mut Option<anyhow::Error>,
) {
    if error.is_some() {
        return;
    }
    let time_s = point.stamp_ns as f64 * 1e-9;
    let scan = u32::try_from(point.scan_index).unwrap_or(u32::MAX);
    if let Err(err) = cloud.push(point.position_m, time_s, scan) {
        *error = Some(err);
        return;
    }
    positions.push(point.position_m);
}

/// The first `/truth/pose` of a recording, as a planar pose: the map frame is anchored
/// there so clouds and trajectories compare with the scene's truth. Only the frame's
/// origin comes from it; the estimator never sees truth. `None` for real recordings,
/// whose map frame starts at the origin.
pub(crate) fn first_true_pose(recording: &Path) -> anyhow::Result<Option<PlanarPose>> {
    let reader = RecordingReader::open(recording)?;
    if reader.truth().is_none() {
        return Ok(None);
    }
    for message in reader {
        if let Ok(Message::TruthPose(truth)) = message {
            let t = truth.world_from_base;
            let (roll_rad, pitch_rad, yaw_rad) = t.rotation.euler_angles();
            let _ = (roll_rad, pitch_rad);
            return Ok(Some(PlanarPose::new(
                t.translation.x,
                t.translation.y,
                yaw_rad,
            )));
        }
    }
    Ok(None)
}

/// Counts the bytes read into the progress bar.
struct CountingRead {
    inner: File,
    bar: ProgressBar,
}

impl Read for CountingRead {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.bar.inc(n as u64);
        Ok(n)
    }
}
