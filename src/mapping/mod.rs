//! Mapping a recording: the collator, the estimator and the per-beam assembly into a
//! cloud (`scantwin map`), with the refinement of the trajectory as a stage (on by default)
//! between the estimator and the assembly, and the errors against truth when the
//! recording carries it.
//!
//! [`map`] takes a [`MapRequest`] naming the input as a user gives it (a scantwin
//! recording or a ROS 2 bag, a calibration, truth from a simulation) and returns a
//! [`MapOutcome`]; [`map_recording`] maps a scantwin recording with explicit
//! [`MapSettings`].

mod refine;
mod stream;
mod summary;

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use scantwin_core::assemble::{CloudPoint, MapReport, Mapper, MapperConfig, VoxelGrid};
use scantwin_core::density::mean_nearest_neighbour_distance;
use scantwin_core::ekf::FusionMode;
use scantwin_core::frames::MountAngles;
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::Topic;
use scantwin_core::trajectory::StampedPose;
use scantwin_core::truth::mount_relative_to_base;
use serde::Serialize;

pub use self::refine::{AnchorSummary, PlaneFitOutcome, RefineSummary};
pub use self::stream::first_true_pose;
pub(crate) use self::stream::stream;
use self::stream::{EvenSample, emit};
use crate::bag::{BagOptions, BagReport};
use crate::calibration::{CalibrationFile, OdometryIntrinsics};
use crate::cloud_out::{CloudFormat, CloudWriter};
use crate::error::UsageError;
use crate::output::Staged;
use crate::truth_align::TruthAlignment;

/// Above this many points the density is computed on an even subsample.
const DENSITY_MAX_POINTS: usize = 4_000_000;

/// How the trajectory is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fusion {
    /// EKF of wheel odometry and IMU; it estimates the odometry scale (slip, tyre
    /// radius) from the turns.
    Ekf,
    /// The same EKF with the odometry scale held at 1: for encoders calibrated on this
    /// floor, or a noise-free simulation.
    EkfFixedScale,
    /// Wheel odometry alone.
    Odometry,
}

impl Fusion {
    /// Its name on the command line and in `MAP.json`: `ekf`, `ekf-fixed-scale`,
    /// `odometry`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ekf => "ekf",
            Self::EkfFixedScale => "ekf-fixed-scale",
            Self::Odometry => "odometry",
        }
    }
}

/// The fusion a map uses unless told otherwise: calibrated intrinsics make the wheels'
/// distance right, so the scale need not be learned online (in turns only, drifting on
/// straights) and the fixed-scale EKF is the default; without them, the EKF that
/// learns the scale.
pub fn default_fusion(odometry: Option<&OdometryIntrinsics>) -> Fusion {
    if odometry.is_some() {
        Fusion::EkfFixedScale
    } else {
        Fusion::Ekf
    }
}

/// How [`map_recording`] maps a scantwin recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapSettings {
    /// The mount angles (default: the recording's nominal mount).
    pub mount_angles: Option<MountAngles>,
    /// The chassis' resting roll and pitch the mount angles were calibrated with
    /// (`CAL.toml`'s `resting_roll_pitch_rad`), rad.
    pub resting_roll_pitch_rad: Option<[f64; 2]>,
    /// Calibrated wheel radii and separation, replacing the recording's nominal drive.
    pub odometry: Option<OdometryIntrinsics>,
    /// How the trajectory is estimated.
    pub fusion: Fusion,
    /// Voxel size of a downsampling of the cloud, m.
    pub voxel_m: Option<f64>,
    /// Refine the estimated trajectory (submap registration, pose graph, plane fit)
    /// before the cloud is assembled: the default (kept only when it leaves the cloud
    /// at least as consistent with its planes as the estimator's trajectory).
    pub refine: bool,
}

impl MapSettings {
    /// Settings with `calibration` (its angles, resting attitude and intrinsics) and the
    /// fusion its intrinsics call for ([`default_fusion`]).
    pub fn with_calibration(calibration: Option<&CalibrationFile>) -> Self {
        let odometry = calibration.and_then(|c| c.odometry);
        Self {
            mount_angles: calibration.map(CalibrationFile::angles),
            resting_roll_pitch_rad: calibration.and_then(|c| c.resting_roll_pitch_rad),
            odometry,
            fusion: default_fusion(odometry.as_ref()),
            voxel_m: None,
            refine: true,
        }
    }
}

impl Default for MapSettings {
    fn default() -> Self {
        Self::with_calibration(None)
    }
}

/// A map as a user asks for it: the input as given (a scantwin recording or a ROS 2
/// bag), the cloud to write, and what to map it with.
#[derive(Debug, Clone)]
pub struct MapRequest {
    /// A scantwin recording, or a ROS 2 bag (a rosbag2 directory, an MCAP or `.db3`).
    pub input: PathBuf,
    /// The cloud: `.ply`, `.las` or `.laz` (written under a temporary name, renamed when
    /// complete).
    pub out: PathBuf,
    /// A calibration (`CAL.toml`): mount angles, resting attitude, odometry intrinsics.
    pub calibration: Option<CalibrationFile>,
    /// The fusion; `None` for [`default_fusion`] of the calibration.
    pub fusion: Option<Fusion>,
    /// Voxel size of a downsampling of the cloud, m.
    pub voxel_m: Option<f64>,
    /// Refine the trajectory before assembling the cloud (the default).
    pub refine: bool,
    /// How to read a ROS 2 bag.
    pub bag: BagOptions,
    /// The simulation (`emulate --truth-out`) whose truth a recording made through the
    /// emulated devices is scored against.
    pub truth_from: Option<PathBuf>,
    /// A rerun file of the cloud and the trajectory.
    pub rrd: Option<PathBuf>,
}

impl MapRequest {
    /// Maps `input` into `out` with the defaults: nominal mount, default fusion, the
    /// refinement.
    pub fn new(input: impl Into<PathBuf>, out: impl Into<PathBuf>) -> Self {
        Self {
            input: input.into(),
            out: out.into(),
            calibration: None,
            fusion: None,
            voxel_m: None,
            refine: true,
            bag: BagOptions::default(),
            truth_from: None,
            rrd: None,
        }
    }
}

/// What a map did: the report (`MAP.json`) and the estimated trajectory.
#[derive(Debug)]
pub struct MapOutcome {
    /// The report.
    pub summary: MapSummary,
    /// The trajectory the cloud was assembled with.
    pub trajectory: Vec<StampedPose>,
}

/// What `map` reports (`MAP.json`).
#[derive(Debug, Serialize)]
pub struct MapSummary {
    /// The recording.
    pub recording: String,
    /// `ekf`, `ekf-fixed-scale` or `odometry`.
    pub fusion: &'static str,
    /// Why that fusion: `--fusion`, `default`, or `default with the calibration's
    /// odometry intrinsics`.
    pub fusion_choice: &'static str,
    /// The calibrated odometry intrinsics used (`CAL.toml`'s `[odometry]`), if any;
    /// without, the recording's nominal drive.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub odometry: Option<OdometryIntrinsics>,
    /// The mount angles used, rad, as `mount_convention` says.
    pub mount_rad: [f64; 3],
    /// How the mount and the poses are meant.
    pub mount_convention: &'static str,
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
    /// What the refinement did (absent with `--no-refine`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refine: Option<RefineSummary>,
    /// How `--truth-from`'s truth was paired with the recording, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_alignment: Option<TruthAlignment>,
    /// How a ROS 2 bag was read, for a bag.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bag: Option<BagReport>,
}

/// Maps a request: reads a bag through its conversion (staged beside the cloud, removed
/// at the end), pairs the recording with `truth_from`'s truth when given, maps it with
/// [`map_recording`], and writes the rerun file when asked.
pub fn map(request: &MapRequest) -> anyhow::Result<MapOutcome> {
    CloudFormat::from_path(&request.out).map_err(|e| UsageError(format!("--out {e}")))?;
    if let Some(voxel) = request.voxel_m
        && !(voxel.is_finite() && voxel > 0.0)
    {
        bail!("--voxel {voxel}: expected a positive size in metres");
    }
    let input = crate::bag::open_input(&request.input, &request.bag, &request.out)?;
    if input.bag().is_some() && request.truth_from.is_some() {
        return Err(UsageError(
            "--truth-from scores scantwin recordings made through emulated devices, not ROS 2 bags"
                .to_owned(),
        )
        .into());
    }
    // With truth_from, the recording is mapped through a copy with the aligned truth
    // (crate::truth_align), removed at the end.
    let aligned = match &request.truth_from {
        Some(simulation) => {
            let mut name = request.out.file_name().unwrap_or_default().to_os_string();
            name.push(".truth.mcap");
            let staged = Staged::new(request.out.with_file_name(name));
            let alignment =
                crate::truth_align::write_aligned(&request.input, simulation, staged.staging())?;
            Some((staged, alignment))
        }
        None => None,
    };
    let recording = aligned
        .as_ref()
        .map_or(input.recording(), |(staged, _)| staged.staging());
    let mut settings = MapSettings::with_calibration(request.calibration.as_ref());
    settings.voxel_m = request.voxel_m;
    settings.refine = request.refine;
    // An explicit fusion wins over the default.
    let fusion_choice = match (request.fusion, settings.odometry) {
        (Some(fusion), _) => {
            settings.fusion = fusion;
            "--fusion"
        }
        (None, Some(_)) => "default with the calibration's odometry intrinsics",
        (None, None) => "default",
    };
    let mut outcome = map_recording(recording, &settings, &request.out)?;
    let summary = &mut outcome.summary;
    summary.fusion_choice = fusion_choice;
    if recording != request.input.as_path() {
        let staging = recording.display().to_string();
        let original = request.input.display().to_string();
        summary.recording.clone_from(&original);
        for warning in &mut summary.warnings {
            *warning = warning.replace(&staging, &original);
        }
    }
    if let Some((_, alignment)) = &aligned {
        summary.truth_alignment = Some(alignment.clone());
    }
    if let Some(bag) = input.bag() {
        for note in bag.notes() {
            summary
                .warnings
                .push(format!("{}: {note}", request.input.display()));
        }
        summary.bag = Some(bag.clone());
    }
    if let Some(path) = &request.rrd {
        crate::viewer::write_map_rrd(path, recording, &request.out, &outcome.trajectory)?;
    }
    Ok(outcome)
}

/// Maps the scantwin recording `recording` into the cloud at `out`, in the format its
/// extension names (`.ply`, `.las`, `.laz`; written under a temporary name, renamed when
/// complete). With `settings.refine`, the refinement stage (`refine.rs`) corrects the
/// estimator's trajectory first and the cloud is assembled (and scored) with the
/// corrected one.
pub fn map_recording(
    recording: &Path,
    settings: &MapSettings,
    out: &Path,
) -> anyhow::Result<MapOutcome> {
    let format = CloudFormat::from_path(out).map_err(|e| UsageError(format!("--out {e}")))?;
    let reader = RecordingReader::open(recording)?;
    let mut robot = reader.robot_description().with_context(|| {
        format!(
            "{}: no robot description (metadata record `scantwin.robot`): record it with scantwin, or add the robot's geometry",
            recording.display()
        )
    })?;
    drop(reader);
    let start = first_true_pose(recording)?;
    // The calibrated wheel radii and separation replace the recording's nominal ones in
    // the odometry and the EKF.
    if let Some(odometry) = &settings.odometry {
        robot.drive = odometry.drive(&robot.drive);
    }
    let fusion = settings.fusion;
    // One configuration for the refinement and the assembly: the refined poses keep
    // the estimator's conventions (mount, attitude).
    let config = mapper_config(&robot, settings, start);
    let refined = if settings.refine {
        Some(refine::refine(recording, &robot, config)?)
    } else {
        None
    };
    // A declined refinement maps as `--no-refine` does.
    let mut mapper = match refined.as_ref().and_then(|r| r.poses.clone()) {
        Some(poses) => Mapper::with_poses(&robot, config, poses),
        None => Mapper::new(&robot, config),
    };

    let staged = Staged::new(out.to_owned());
    let mut cloud = CloudWriter::create(format, staged.staging())?;
    let mut voxels = settings.voxel_m.map(VoxelGrid::new);
    let mut positions = EvenSample::new(DENSITY_MAX_POINTS);
    let mut write_error: Option<anyhow::Error> = None;
    let mut sink = |point: CloudPoint| {
        if let Some(grid) = voxels.as_mut() {
            grid.add(&point);
        } else {
            emit(&mut cloud, &mut positions, &point, &mut write_error);
        }
    };
    let label = if refined.is_some() {
        "mapping (2/2)"
    } else {
        "mapping"
    };
    let counts = stream(recording, &mut mapper, &mut sink, label)?;
    let report = mapper.finish(&mut sink);
    if let Some(grid) = voxels.take() {
        for point in grid.points() {
            emit(&mut cloud, &mut positions, &point, &mut write_error);
        }
    }
    if let Some(err) = write_error {
        return Err(err);
    }
    if counts.scans == 0 {
        bail!(
            "{}: no {} messages: nothing to map",
            recording.display(),
            Topic::Scan.name()
        );
    }
    let warnings = warnings(recording, &counts, &report, fusion, config.ekf.imu_attitude);
    if cloud.is_empty() {
        bail!(
            "{}: no point could be placed ({} scans, {} poses): does the recording have {}?",
            recording.display(),
            counts.scans,
            report.ekf.poses,
            Topic::JointStates.name()
        );
    }
    let points = cloud.finish()?;
    staged.commit()?;

    let sample = positions.points;
    let density_m = mean_nearest_neighbour_distance(&sample);
    let refined_planar = refined
        .as_ref()
        .is_some_and(|r| r.planar && r.poses.is_some());
    let mount_convention = match fusion {
        _ if refined_planar => {
            "planar poses (refined on a level floor: Z, roll and pitch the start's); the mount relative to the base"
        }
        Fusion::Odometry => "planar poses; the mount relative to the floor-levelled base",
        Fusion::Ekf | Fusion::EkfFixedScale => {
            "3D poses (Z, roll and pitch from the IMU's attitude); the mount relative to the base"
        }
    };
    let refine = refined.map(|refined| refined.summary(&report));
    let summary = MapSummary {
        recording: recording.display().to_string(),
        fusion: fusion.name(),
        mount_rad: config.mount.angles.to_array(),
        mount_convention,
        fusion_choice: "default",
        odometry: settings.odometry,
        points,
        voxel_m: settings.voxel_m,
        density_m,
        density_points: sample.len(),
        recording_truncated: counts.truncated,
        warnings,
        report,
        refine,
        truth_alignment: None,
        bag: None,
    };
    Ok(MapOutcome {
        summary,
        trajectory: mapper.into_estimated_poses(),
    })
}

/// The mapper's configuration for `robot` with `settings`, its map frame at `start`.
fn mapper_config(
    robot: &scantwin_core::robot::RobotDescription,
    settings: &MapSettings,
    start: Option<scantwin_core::frames::PlanarPose>,
) -> MapperConfig {
    let mut config = MapperConfig::from_robot(robot);
    // The poses carry the chassis' attitude: the mount relative to the base, without
    // the resting attitude a calibration from planar poses folded into it.
    let rest = settings.resting_roll_pitch_rad.unwrap_or_default();
    config.ekf.resting_roll_pitch_rad = rest;
    // The refinement corrects the planar part of the poses (X, Y, heading) and keeps
    // the estimator's height, roll and pitch, so it maps with 3D poses as the
    // estimator does; odometry alone has no attitude.
    let planar = settings.fusion == Fusion::Odometry;
    if let Some(angles) = settings.mount_angles {
        let angles = if planar {
            angles
        } else {
            mount_relative_to_base(angles, rest[0], rest[1])
        };
        config.mount = config.mount.with_angles(angles);
    }
    config.ekf.mode = match settings.fusion {
        Fusion::Ekf | Fusion::EkfFixedScale => FusionMode::Ekf,
        Fusion::Odometry => FusionMode::Odometry,
    };
    config.ekf.estimate_odometry_scale = settings.fusion == Fusion::Ekf;
    if let Some(start) = start {
        config.ekf.start_pose = start;
    }
    config
}

/// What was done with incomplete data: a truncated recording, no IMU, orientations
/// not finite or rejected by the gate.
fn warnings(
    recording: &Path,
    counts: &stream::StreamCounts,
    report: &MapReport,
    fusion: Fusion,
    attitude_asked: bool,
) -> Vec<String> {
    let mut warnings = Vec::new();
    if counts.truncated {
        warnings.push(format!(
            "{}: the recording ends before its footer (was its writer killed?): mapped every complete chunk",
            recording.display()
        ));
    }
    if counts.imus == 0 && fusion != Fusion::Odometry {
        warnings.push(format!(
            "{}: no {} messages: mapped with wheel odometry only",
            recording.display(),
            Topic::Imu.name()
        ));
    }
    let attitude = report.ekf.attitude;
    if counts.imus > 0 && fusion != Fusion::Odometry && attitude_asked && attitude.accepted == 0 {
        warnings.push(format!(
            "{}: no finite orientation in {} ({} readings not finite): planar poses (height, roll and pitch held at the start's)",
            recording.display(),
            Topic::Imu.name(),
            attitude.non_finite
        ));
    } else if attitude.non_finite > 0 {
        warnings.push(format!(
            "{}: {} of {} orientations not finite: the attitude was carried by the gyro over them",
            recording.display(),
            attitude.non_finite,
            attitude.accepted + attitude.gated + attitude.non_finite
        ));
    }
    if attitude.gated > 0 {
        warnings.push(format!(
            "{}: {} attitude jumps rejected by the gate ({} restarts after a lasting jump)",
            recording.display(),
            attitude.gated,
            report.ekf.attitude_resets
        ));
    }
    warnings
}
