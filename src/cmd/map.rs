//! `scantwin map`: a recording through the collator, the estimator and the per-beam
//! assembly into a cloud, with a report (and errors against truth when present).

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use anyhow::{Context, bail};
use indicatif::ProgressBar;
use scantwin_core::assemble::{CloudError, CloudPoint, MapReport, Mapper, MapperConfig, VoxelGrid};
use scantwin_core::density::mean_nearest_neighbour_distance;
use scantwin_core::ekf::FusionMode;
use scantwin_core::frames::{MountAngles, PlanarPose};
use scantwin_core::odometry::DiffDrive;
use scantwin_core::recording::RecordingReader;
use scantwin_core::refine::{
    CorrectedAnchor, PlaneFitConfig, PlaneFitReport, PlaneFitSkipped, Pose2, RefineConfig,
    RefineReport, fit_to_planes, move_points, refine_trajectory,
};
use scantwin_core::sensor::{Message, Topic};
use scantwin_core::trajectory::{StampedPoint, StampedPose, TrajectoryError, trajectory_error};
use scantwin_core::truth::{TruthPose, mount_relative_to_base};
use serde::{Deserialize, Serialize};

use crate::cli::{Fusion, MapArgs};
use crate::cloud_out::{CloudFormat, CloudWriter};
use crate::cmd::UsageError;
use crate::output::Staged;
use crate::progress;
use crate::truth_align::TruthAlignment;

/// Above this many points the density is computed on an even subsample.
const DENSITY_MAX_POINTS: usize = 4_000_000;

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
    /// this attitude folded in (`calibrate::MOUNT_CONVENTION`).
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
    /// What `--refine` did, when asked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refine: Option<RefineSummary>,
    /// How `--truth-from`'s truth was paired with the recording, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_alignment: Option<TruthAlignment>,
    /// How a ROS 2 bag was read, for a bag.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bag: Option<crate::bag::BagReport>,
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
    // A ROS 2 bag is mapped through its conversion into a scantwin recording (staged
    // beside the cloud, removed at the end); the robot description says what the bag
    // cannot.
    let input = crate::bag::open_input(&args.recording, &args.bag, &args.out)?;
    if input.bag().is_some() && args.truth_from.is_some() {
        return Err(UsageError(
            "--truth-from scores scantwin recordings made through emulated devices, not ROS 2 bags"
                .to_owned(),
        )
        .into());
    }
    // With --truth-from, the recording is mapped through a copy with the aligned truth
    // (crate::truth_align), removed at the end.
    let aligned = match &args.truth_from {
        Some(simulation) => {
            let mut name = args.out.file_name().unwrap_or_default().to_os_string();
            name.push(".truth.mcap");
            let staged = Staged::new(args.out.with_file_name(name));
            let alignment =
                crate::truth_align::write_aligned(&args.recording, simulation, staged.staging())?;
            Some((staged, alignment))
        }
        None => None,
    };
    let recording = aligned
        .as_ref()
        .map_or(input.recording(), |(staged, _)| staged.staging());
    // An explicit --fusion wins over the default.
    let odometry = calibration.and_then(|c| c.odometry);
    let (fusion, fusion_choice) = match (args.fusion, odometry) {
        (Some(fusion), _) => (fusion, "--fusion"),
        (None, Some(_)) => (
            default_fusion(odometry.as_ref()),
            "default with the calibration's odometry intrinsics",
        ),
        (None, None) => (default_fusion(None), "default"),
    };
    let (mut summary, estimated) = map_recording_with(
        recording,
        calibration.map(|c| c.angles()),
        calibration.and_then(|c| c.resting_roll_pitch_rad),
        odometry,
        fusion,
        args.voxel,
        &args.out,
        args.refine,
    )?;
    summary.fusion_choice = fusion_choice;
    if recording != args.recording.as_path() {
        let staging = recording.display().to_string();
        let original = args.recording.display().to_string();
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
                .push(format!("{}: {note}", args.recording.display()));
        }
        summary.bag = Some(bag.clone());
    }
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
        crate::viewer::write_map_rrd(path, recording, &args.out, &estimated)?;
    }
    Ok(())
}

fn print_summary(summary: &MapSummary) {
    if let Some(a) = &summary.truth_alignment {
        println!(
            "truth from {}: {} of {} scans paired by content ({} ambiguous, {} off the clock), clock offset {:.4} s (±{:.1} ms)",
            a.truth_from,
            a.matched_scans,
            a.scans,
            a.ambiguous_scans,
            a.rejected_scans,
            a.clock_offset_ns as f64 * 1e-9,
            a.clock_offset_spread_ns as f64 * 1e-6
        );
    }
    if let Some(o) = &summary.odometry {
        println!(
            "odometry: calibrated r_L {:.6} m, r_R {:.6} m, b {:.6} m",
            o.wheel_radius_left_m, o.wheel_radius_right_m, o.wheel_separation_m
        );
    }
    println!(
        "{} points ({} fusion, {}), density d̄ = {}",
        summary.points,
        summary.fusion,
        summary.fusion_choice,
        summary
            .density_m
            .map_or("n/a".to_owned(), |d| format!("{d:.4} m"))
    );
    if let Some(t) = &summary.report.trajectory_error {
        println!(
            "trajectory vs truth: RMS {:.4} m, final drift {:.4} m, RMS yaw {:.3}°, height RMS {:.4} m (max {:.4} m)",
            t.rms_position_m,
            t.final_position_m,
            t.rms_yaw_rad.to_degrees(),
            t.rms_z_m,
            t.max_z_m
        );
    }
    if let Some(c) = &summary.report.cloud_error {
        println!(
            "cloud vs true hits: RMS {:.4} m, p95 {:.4} m, max {:.4} m ({} points)",
            c.rms_m, c.p95_m, c.max_m, c.count
        );
    }
    if let Some(r) = &summary.refine {
        println!(
            "refine: {} submaps, {} candidates: {} accepted, {} partial (degenerate), {} rejected; {}; corrections RMS {:.4} m, max {:.4} m; {:.2} s",
            r.report.submaps,
            r.report.candidates,
            r.report.accepted,
            r.report.accepted_partial,
            r.report.rejected,
            r.report.loop_note,
            r.report.correction_rms_m,
            r.report.correction_max_m,
            r.time_s
        );
        if let (Some(before), Some(after)) = (&r.trajectory_error_before, &r.trajectory_error_after)
        {
            println!(
                "refine: trajectory RMS {:.4} m before, {:.4} m smoothed, {:.4} m registered, {:.4} m after the plane fit",
                before.rms_position_m,
                r.trajectory_error_smoothed
                    .map_or(f64::NAN, |e| e.rms_position_m),
                r.trajectory_error_registered
                    .map_or(f64::NAN, |e| e.rms_position_m),
                after.rms_position_m
            );
        }
        match &r.plane_fit {
            PlaneFitOutcome::Fitted(f) => println!(
                "refine: plane fit: {} planes, {} beams, range RMS {:.4} m (first round) → {:.4} m (last round, narrower gate), corrections up to {:.4} m and {:.2} mrad ({} rounds{})",
                f.planes,
                f.assigned_beams,
                f.rms_before_m,
                f.rms_after_m,
                f.max_position_correction_m,
                f.max_heading_correction_rad * 1e3,
                f.rounds,
                if f.converged { "" } else { ", not converged" }
            ),
            PlaneFitOutcome::Skipped(why) => {
                println!("refine: plane fit skipped: {why:?}")
            }
        }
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
    map_recording_with(
        recording,
        mount_angles,
        None,
        None,
        fusion,
        voxel_m,
        out,
        false,
    )
}

/// What `--refine` did (`MAP.json`'s `refine` section).
#[derive(Debug, Serialize)]
pub struct RefineSummary {
    /// Wall time of the refinement: the first pass (EKF + smoothing), the submaps, the
    /// registrations and the solve; not the final assembly nor the truth scoring, s.
    pub time_s: f64,
    /// The estimator's trajectory against truth, before refinement.
    pub trajectory_error_before: Option<TrajectoryError>,
    /// The estimator's trajectory smoothed (Rauch–Tung–Striebel) against truth: the
    /// starting point of the pose graph.
    pub trajectory_error_smoothed: Option<TrajectoryError>,
    /// The smoothed trajectory corrected by the pose graph (before the plane fit)
    /// against truth.
    pub trajectory_error_registered: Option<TrajectoryError>,
    /// The refined trajectory (graph, then plane fit) against truth.
    pub trajectory_error_after: Option<TrajectoryError>,
    /// The last stage: the trajectory fitted to the room's large planes, or why not.
    pub plane_fit: PlaneFitOutcome,
    /// The cloud assembled with the estimator's trajectory against the true hits.
    pub cloud_error_before: Option<CloudError>,
    /// The refined cloud against the true hits.
    pub cloud_error_after: Option<CloudError>,
    /// The cloud placed with the true trajectory against the true hits: the lidar's own
    /// noise (and the mount's error), the floor any trajectory can reach.
    pub cloud_error_true_trajectory: Option<CloudError>,
    /// Submaps, constraints accepted and rejected, loops, corrections.
    #[serde(flatten)]
    pub report: RefineReport,
    /// Each anchor: stamp, estimated and corrected `world_from_anchor`, and with truth
    /// the planar position error before and after, m.
    pub anchors: Vec<AnchorSummary>,
}

/// What the plane fit of `--refine` did.
#[derive(Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneFitOutcome {
    /// The trajectory was fitted: rounds, planes, beams, residuals, corrections.
    Fitted(PlaneFitReport),
    /// The trajectory was left as the pose graph made it, and why.
    Skipped(PlaneFitSkipped),
}

/// One anchor of the pose graph.
#[derive(Debug, Serialize)]
pub struct AnchorSummary {
    /// Stamp, ns.
    pub stamp_ns: i64,
    /// Before refinement.
    pub estimated: Pose2,
    /// After.
    pub corrected: Pose2,
    /// The true `world_from_base` at the stamp, when known.
    pub truth: Option<Pose2>,
    /// Position error against truth before, m.
    pub error_before_m: Option<f64>,
    /// Position error against truth after, m.
    pub error_after_m: Option<f64>,
}

/// As [`map_recording`]; with `refine`, a first pass assembles the cloud with the
/// estimator's trajectory, [`refine_trajectory`] corrects the trajectory from submap
/// registrations, and the second pass assembles (and scores) the cloud with the
/// corrected one.
pub fn map_recording_with(
    recording: &Path,
    mount_angles: Option<MountAngles>,
    resting_roll_pitch_rad: Option<[f64; 2]>,
    odometry: Option<OdometryIntrinsics>,
    fusion: Fusion,
    voxel_m: Option<f64>,
    out: &Path,
    refine: bool,
) -> anyhow::Result<(MapSummary, Vec<StampedPose>)> {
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
    if let Some(odometry) = &odometry {
        robot.drive = odometry.drive(&robot.drive);
    }

    let mut config = MapperConfig::from_robot(&robot);
    // The poses carry the chassis' attitude: the mount relative to the base, without
    // the resting attitude a calibration from planar poses folded into it.
    let rest = resting_roll_pitch_rad.unwrap_or_default();
    config.ekf.resting_roll_pitch_rad = rest;
    // The refinement registers and fits planar poses: it maps with planar poses.
    let refined_planar = refine;
    config.ekf.imu_attitude = !refine;
    if let Some(angles) = mount_angles {
        let angles = match fusion {
            _ if refine => angles,
            Fusion::Odometry => angles,
            Fusion::Ekf | Fusion::EkfFixedScale => mount_relative_to_base(angles, rest[0], rest[1]),
        };
        config.mount = config.mount.with_angles(angles);
    }
    config.ekf.mode = match fusion {
        Fusion::Ekf | Fusion::EkfFixedScale => FusionMode::Ekf,
        Fusion::Odometry => FusionMode::Odometry,
    };
    config.ekf.estimate_odometry_scale = fusion == Fusion::Ekf;
    if let Some(start) = start {
        config.ekf.start_pose = start;
    }

    let mut refined = None;
    let mut mapper = if refine {
        #[allow(clippy::disallowed_methods)] // the CLI reports the refinement's wall time
        let started = std::time::Instant::now();
        let mut first = Mapper::new(&robot, config);
        first.record_for_smoothing();
        let mut points: Vec<StampedPoint> = Vec::new();
        let mut collect = |point: CloudPoint| points.push(point.stamped());
        stream(recording, &mut first, &mut collect, "mapping (1/2)")?;
        let before = first.finish(&mut collect);
        let filtered = first.estimated_poses();
        let mut smoothed = first.smoothed_poses();
        smoothed.dedup_by_key(|p| p.stamp_ns);
        let base = if smoothed.is_empty() {
            filtered.to_vec()
        } else {
            smoothed
        };
        let points = move_points(points, filtered, &base);
        let outcome = refine_trajectory(&base, &points, &RefineConfig::default());
        let registered: Vec<StampedPose> = base
            .iter()
            .map(|p| StampedPose {
                pose: outcome.correction.apply(p.stamp_ns, &p.pose),
                ..*p
            })
            .collect();
        let points = move_points(points, &base, &registered);
        let plane_fit = fit_to_planes(
            &registered,
            &points,
            &config.mount,
            &PlaneFitConfig::default(),
        );
        drop(points);
        let truth = first.truth_poses();
        let smoothed_error = trajectory_error(&base, truth);
        let registered_error = trajectory_error(&registered, truth);
        let (corrected, plane_fit) = match plane_fit {
            Ok((poses, report)) => (poses, PlaneFitOutcome::Fitted(report)),
            Err(skipped) => (registered, PlaneFitOutcome::Skipped(skipped)),
        };
        let anchors = anchor_summaries(outcome.correction.anchors(), truth);
        let time_s = started.elapsed().as_secs_f64();
        // Scoring only (truth), not part of the refinement's time.
        let noise_floor = noise_floor(recording, &robot, config, &base, truth)?;
        refined = Some((
            before,
            (smoothed_error, registered_error),
            noise_floor,
            (outcome.report, plane_fit),
            anchors,
            time_s,
        ));
        Mapper::with_poses(&robot, config, corrected)
    } else {
        Mapper::new(&robot, config)
    };

    let staged = Staged::new(out.to_owned());
    let mut cloud = CloudWriter::create(format, staged.staging())?;
    let mut voxels = voxel_m.map(VoxelGrid::new);
    let mut positions = EvenSample::new(DENSITY_MAX_POINTS);
    let mut write_error: Option<anyhow::Error> = None;
    let mut sink = |point: CloudPoint| {
        if let Some(grid) = voxels.as_mut() {
            grid.add(&point);
        } else {
            emit(&mut cloud, &mut positions, &point, &mut write_error);
        }
    };
    let label = if refine { "mapping (2/2)" } else { "mapping" };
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
    let truncated = counts.truncated;
    let mut warnings = Vec::new();
    if truncated {
        warnings.push(format!(
            "{}: the recording ends before its footer (was its writer killed?): mapped every complete chunk",
            recording.display()
        ));
    }
    if counts.scans == 0 {
        bail!(
            "{}: no {} messages: nothing to map",
            recording.display(),
            Topic::Scan.name()
        );
    }
    if counts.imus == 0 && fusion != Fusion::Odometry {
        warnings.push(format!(
            "{}: no {} messages: mapped with wheel odometry only",
            recording.display(),
            Topic::Imu.name()
        ));
    }
    let attitude = report.ekf.attitude;
    if counts.imus > 0 && fusion != Fusion::Odometry && attitude.accepted == 0 {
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
    let refine = refined.map(
        |(
            before,
            (smoothed, registered),
            noise_floor,
            (refine_report, plane_fit),
            anchors,
            time_s,
        )| RefineSummary {
            time_s,
            cloud_error_true_trajectory: noise_floor,
            trajectory_error_before: before.trajectory_error,
            trajectory_error_smoothed: smoothed,
            trajectory_error_registered: registered,
            plane_fit,
            trajectory_error_after: report.trajectory_error,
            cloud_error_before: before.cloud_error,
            cloud_error_after: report.cloud_error,
            report: refine_report,
            anchors,
        },
    );
    let summary = MapSummary {
        recording: recording.display().to_string(),
        fusion: match fusion {
            Fusion::Ekf => "ekf",
            Fusion::EkfFixedScale => "ekf-fixed-scale",
            Fusion::Odometry => "odometry",
        },
        mount_rad: config.mount.angles.to_array(),
        mount_convention: match fusion {
            _ if refined_planar => {
                "planar poses (--refine); the mount relative to the floor-levelled base"
            }
            Fusion::Odometry => "planar poses; the mount relative to the floor-levelled base",
            Fusion::Ekf | Fusion::EkfFixedScale => {
                "3D poses (Z, roll and pitch from the IMU's attitude); the mount relative to the base"
            }
        },
        fusion_choice: "default",
        odometry,
        points,
        voxel_m,
        density_m,
        density_points: sample.len(),
        recording_truncated: truncated,
        warnings,
        report,
        refine,
        truth_alignment: None,
        bag: None,
    };
    Ok((summary, mapper.into_estimated_poses()))
}

/// The cloud error with the true trajectory (interpolated at the estimator's stamps):
/// one more pass, no output; `None` without truth.
fn noise_floor(
    recording: &Path,
    robot: &scantwin_core::robot::RobotDescription,
    config: MapperConfig,
    stamps: &[StampedPose],
    truth: &[TruthPose],
) -> anyhow::Result<Option<CloudError>> {
    if truth.is_empty() {
        return Ok(None);
    }
    let true_poses: Vec<StampedPose> = stamps
        .iter()
        .filter_map(|p| {
            // The true (X, Y, θ) with the estimate's height and attitude: the part of
            // the error the refinement can correct.
            let t = true_pose_at(truth, p.stamp_ns)?;
            Some(StampedPose {
                pose: PlanarPose {
                    x_m: t.x_m,
                    y_m: t.y_m,
                    yaw_rad: t.yaw_rad,
                    ..p.pose
                },
                ..*p
            })
        })
        .collect();
    let mut mapper = Mapper::with_poses(robot, config, true_poses);
    let mut ignore = |_: CloudPoint| {};
    stream(recording, &mut mapper, &mut ignore, "noise floor")?;
    Ok(mapper.finish(&mut ignore).cloud_error)
}

/// The anchors with their errors against the true pose at their stamps.
fn anchor_summaries(anchors: &[CorrectedAnchor], truth: &[TruthPose]) -> Vec<AnchorSummary> {
    anchors
        .iter()
        .map(|a| {
            let true_pose = true_pose_at(truth, a.stamp_ns).map(|t| Pose2::from_planar(&t));
            let error = |p: &Pose2| true_pose.map(|t| (p.x_m - t.x_m).hypot(p.y_m - t.y_m));
            AnchorSummary {
                truth: true_pose,
                stamp_ns: a.stamp_ns,
                estimated: a.estimated,
                corrected: a.corrected,
                error_before_m: error(&a.estimated),
                error_after_m: error(&a.corrected),
            }
        })
        .collect()
}

/// The true pose at `stamp_ns`, interpolated; `None` outside the truth.
fn true_pose_at(truth: &[TruthPose], stamp_ns: i64) -> Option<PlanarPose> {
    let after = truth.partition_point(|t| t.stamp_ns <= stamp_ns);
    let a = truth.get(after.checked_sub(1)?)?;
    let pose = match truth.get(after) {
        Some(b) if b.stamp_ns > a.stamp_ns => a.interpolate(
            b,
            (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64,
        ),
        _ => a.world_from_base,
    };
    Some(PlanarPose::from_isometry(&pose))
}

/// What one pass over a recording saw.
struct StreamCounts {
    scans: u64,
    imus: u64,
    truncated: bool,
}

/// Pushes every message of `recording` through `mapper` (points to `sink`), with a
/// progress bar; the caller finishes the mapper.
fn stream(
    recording: &Path,
    mapper: &mut Mapper,
    sink: &mut impl FnMut(CloudPoint),
    label: &'static str,
) -> anyhow::Result<StreamCounts> {
    let file_len = std::fs::metadata(recording).map(|m| m.len()).unwrap_or(0);
    let bar = progress::bytes_bar(file_len, label);
    let file =
        File::open(recording).with_context(|| format!("{}: cannot open", recording.display()))?;
    let counting = CountingRead {
        inner: file,
        bar: bar.clone(),
    };
    let mut reader = RecordingReader::new(BufReader::with_capacity(1 << 16, counting), recording)?;
    let (mut scans, mut imus) = (0_u64, 0_u64);
    for message in &mut reader {
        let message = message?;
        match &message {
            Message::Scan(_) => scans += 1,
            Message::Imu(_) => imus += 1,
            _ => {}
        }
        mapper.push(message, sink);
    }
    bar.finish_and_clear();
    Ok(StreamCounts {
        scans,
        imus,
        truncated: reader.truncated(),
    })
}

/// An even subsample of a stream of unknown length, at most `capacity` points: every
/// `stride`-th point is kept, and when the buffer would overflow every other kept point
/// is dropped and the stride doubles. Up to `capacity` points it holds them all; memory
/// stays bounded however long the recording (an hour is 18 M points).
struct EvenSample {
    capacity: usize,
    stride: usize,
    seen: usize,
    /// The next multiple of `stride` to keep (no division per point).
    next_kept: usize,
    points: Vec<[f64; 3]>,
}

impl EvenSample {
    fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            stride: 1,
            seen: 0,
            next_kept: 0,
            // Reserved, not touched: pages become resident as points arrive, and the
            // buffer is never reallocated (copied) on its way to `capacity`.
            points: Vec::with_capacity(capacity.max(1)),
        }
    }

    fn push(&mut self, point: [f64; 3]) {
        if self.seen == self.next_kept {
            if self.points.len() == self.capacity {
                let mut index = 0;
                self.points.retain(|_| {
                    index += 1;
                    index % 2 == 1
                });
                self.stride *= 2;
                if !self.seen.is_multiple_of(self.stride) {
                    self.next_kept += self.stride / 2;
                }
            }
            if self.seen == self.next_kept {
                self.points.push(point);
                self.next_kept += self.stride;
            }
        }
        self.seen += 1;
    }
}

fn emit(
    cloud: &mut CloudWriter,
    positions: &mut EvenSample,
    point: &CloudPoint,
    error: &mut Option<anyhow::Error>,
) {
    if error.is_some() {
        return;
    }
    if let Err(err) = cloud.push_point(point) {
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
            // Position, height and heading; roll and pitch are the IMU's to give.
            let start = PlanarPose::from_isometry(&truth.world_from_base);
            return Ok(Some(PlanarPose {
                roll_rad: 0.0,
                pitch_rad: 0.0,
                ..start
            }));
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

#[cfg(test)]
mod tests {
    use super::EvenSample;

    /// The sample is every `stride`-th point of the stream, the same as a stride
    /// subsample of the whole, and never more than its capacity.
    #[test]
    fn even_sample_is_a_stride_subsample_within_capacity() {
        for (count, capacity) in [(10, 16), (16, 16), (17, 16), (1000, 16), (12345, 100)] {
            let mut sample = EvenSample::new(capacity);
            for i in 0..count {
                sample.push([i as f64, 0.0, 0.0]);
            }
            assert!(sample.points.len() <= capacity, "{count}/{capacity}");
            let stride = sample.stride;
            let expected: Vec<f64> = (0..count).step_by(stride).map(|i| i as f64).collect();
            let got: Vec<f64> = sample.points.iter().map(|p| p[0]).collect();
            assert_eq!(got, expected, "{count}/{capacity}");
            if count <= capacity {
                assert_eq!(stride, 1);
            }
        }
    }
}
