//! Calibrating a recording (`scantwin calibrate`): the lidar's mount angles from a
//! circle drive, with their σ, and the odometry's intrinsics (wheel radii, separation)
//! when the drive determines them; the calibration file they are kept in.
//!
//! [`calibrate_recording`] calibrates a scantwin recording into a [`Calibration`];
//! [`calibrate`] takes a [`CalibrateRequest`] naming the input as a user gives it (a
//! recording or a ROS 2 bag) and writes `CAL.toml`, and `CAL.json` and `CAL.rrd` when
//! asked.

mod file;
mod odometry;
mod posed;
mod summary;
mod surfaces;
mod tuples;

use std::path::{Path, PathBuf};

use anyhow::Context;
use scantwin_core::calibrate::{CalibrationReport, GyroOdometryInfo, PosedBeam, calibrate_mount};
use scantwin_core::frames::MountAngles;
use scantwin_core::truth::TruthPlane;

pub use self::file::{CalibrationFile, OdometryIntrinsics};
pub use self::odometry::OdometryReport;
pub use self::surfaces::{SurfaceFit, SurfacesBeforeAfter};
pub use self::tuples::{TuplesOutcome, calibrate_tuples};
use crate::bag::{BagOptions, BagReport};
use crate::output::write_file;
use crate::score::{TruthComparison, score_calibration};

/// How `CAL.toml`'s and `CAL.json`'s angles are meant.
pub const MOUNT_CONVENTION: &str = "alpha/beta/gamma: the lidar relative to the floor-levelled base (planar poses; the chassis' resting roll and pitch folded in); resting_roll_pitch_rad: that resting attitude, measured by the IMU over the drive; map with 3D poses removes it (mount relative to the base)";

/// Most points of each cloud in CAL.rrd.
const RRD_POINTS: usize = 500_000;

/// A calibration drive's mount and odometry, as [`calibrate_recording`] found them.
#[derive(Debug)]
pub struct Calibration {
    /// The mount angles, their σ, the solver's record and the trajectory correction.
    pub report: CalibrationReport,
    /// The robot description's lever arm, m.
    pub lever_arm_m: [f64; 3],
    /// The IMU's mean roll and pitch of the base over the drive, rad.
    pub resting_roll_pitch_rad: Option<[f64; 2]>,
    /// The gyro odometry's figures, when the beams were posed by it.
    pub gyro_odometry: Option<GyroOdometryInfo>,
    /// The odometry's intrinsics, or why the drive does not determine them.
    pub odometry: Result<OdometryReport, String>,
    /// The angles against the recording's truth, when it carries one.
    pub truth: Option<TruthComparison>,
    /// The beams posed with the trajectory the angles were solved with.
    beams: Vec<PosedBeam>,
    /// The scene's planes, when the recording carries truth.
    truth_planes: Vec<TruthPlane>,
}

/// Calibrates the mount (and the odometry) from the scantwin recording `recording`: the
/// gyro odometry (or the EKF) poses every valid beam at its own time, then
/// [`calibrate_mount`] fits the angles and a low-order correction of the trajectory,
/// whose distances the odometry's tuples are cut from.
pub fn calibrate_recording(recording: &Path) -> anyhow::Result<Calibration> {
    calibrate_named(recording, recording)
}

/// As [`calibrate_recording`], a refusal naming `name` (the bag a recording was
/// converted from).
fn calibrate_named(recording: &Path, name: &Path) -> anyhow::Result<Calibration> {
    let posed = posed::posed_beams(recording)?;
    let report = calibrate_mount(&posed.beams, posed.lever_arm_m, &posed.config)
        .with_context(|| format!("{}: calibration refused", name.display()))?;
    // The trajectory the angles were solved with: the gyro's heading, the distances the
    // room's planes fixed; the odometry's tuples are cut from it.
    let corrected = report
        .trajectory
        .as_ref()
        .and_then(|c| c.apply(&posed.beams));
    let odometry = odometry::calibrate_drive_odometry(&posed, corrected.as_deref());
    let truth = posed
        .truth
        .as_ref()
        .and_then(|truth| score_calibration(truth, &posed.truth_poses, &report));
    Ok(Calibration {
        lever_arm_m: posed.lever_arm_m,
        resting_roll_pitch_rad: posed.resting_roll_pitch_rad,
        gyro_odometry: posed.gyro_odometry,
        odometry,
        truth,
        truth_planes: posed.truth.map(|t| t.planes).unwrap_or_default(),
        beams: corrected.unwrap_or(posed.beams),
        report,
    })
}

impl Calibration {
    /// The mount angles.
    pub fn angles(&self) -> MountAngles {
        self.report.angles()
    }

    /// What `CAL.toml` keeps.
    pub fn file(&self) -> CalibrationFile {
        CalibrationFile {
            alpha_rad: self.report.alpha_rad,
            beta_rad: self.report.beta_rad,
            gamma_rad: self.report.gamma_rad,
            sigma_rad: Some(self.report.sigma_rad),
            resting_roll_pitch_rad: self.resting_roll_pitch_rad,
            odometry: self.odometry.as_ref().ok().map(OdometryReport::intrinsics),
        }
    }

    /// The large planes of the drive's cloud with the nominal and the calibrated mount.
    pub fn surfaces(&self) -> anyhow::Result<SurfacesBeforeAfter> {
        surfaces::surfaces_before_after(
            &self.truth_planes,
            &self.beams,
            self.lever_arm_m,
            &self.report,
        )
    }

    /// An even subsample of the drive's cloud (at most `max_points`) with `angles`.
    pub fn cloud(&self, angles: MountAngles, max_points: usize) -> Vec<[f32; 3]> {
        let rotation = *angles.rotation().matrix();
        let lever = nalgebra::Vector3::from(self.lever_arm_m);
        let stride = self.beams.len().div_ceil(max_points).max(1);
        self.beams
            .iter()
            .step_by(stride)
            .map(|b| {
                let p = b.point_in_world(&rotation, &lever);
                [p.x as f32, p.y as f32, p.z as f32]
            })
            .collect()
    }
}

/// A calibration as a user asks for it: the input as given (a scantwin recording or a
/// ROS 2 bag) and the files to write.
#[derive(Debug, Clone)]
pub struct CalibrateRequest {
    /// The circle drive: a scantwin recording or a ROS 2 bag.
    pub input: PathBuf,
    /// How to read a ROS 2 bag.
    pub bag: BagOptions,
    /// `CAL.toml`.
    pub out: PathBuf,
    /// `CAL.json`: the full report.
    pub report: Option<PathBuf>,
    /// `CAL.rrd`: the drive's cloud with the nominal and the calibrated mount.
    pub rrd: Option<PathBuf>,
}

/// What [`calibrate`] found and wrote.
#[derive(Debug)]
pub struct CalibrateOutcome {
    /// The calibration.
    pub calibration: Calibration,
    /// The large planes before and after.
    pub surfaces: SurfacesBeforeAfter,
    /// How a ROS 2 bag was read, for a bag.
    pub bag: Option<BagReport>,
}

/// Calibrates a request's input and writes its files: `CAL.toml` always, `CAL.json`
/// and `CAL.rrd` when asked (each staged, renamed when complete). A bag is read through
/// its conversion, staged beside `CAL.toml` and removed at the end.
pub fn calibrate(request: &CalibrateRequest) -> anyhow::Result<CalibrateOutcome> {
    // Refuse an impossible rrd before the work, not after it.
    #[cfg(not(feature = "viewer"))]
    if let Some(path) = &request.rrd {
        crate::viewer::write_calibration_rrd(path, &[], &[])?;
    }
    let input = crate::bag::open_input(&request.input, &request.bag, &request.out)?;
    if let Some(bag) = input.bag() {
        for note in bag.notes() {
            tracing::warn!("{}: {note}", request.input.display());
        }
    }
    let calibration = calibrate_named(input.recording(), &request.input)?;
    let text = calibration
        .file()
        .to_toml(&request.input, calibration.lever_arm_m)?;
    write_file(&request.out, text)?;
    let surfaces = calibration.surfaces()?;
    let outcome = CalibrateOutcome {
        calibration,
        surfaces,
        bag: input.bag().cloned(),
    };
    if let Some(path) = &request.report {
        write_file(
            path,
            serde_json::to_string_pretty(&outcome.report_json()?)? + "\n",
        )?;
    }
    if let Some(path) = &request.rrd {
        let calibration = &outcome.calibration;
        crate::viewer::write_calibration_rrd(
            path,
            &calibration.cloud(MountAngles::default(), RRD_POINTS),
            &calibration.cloud(calibration.angles(), RRD_POINTS),
        )?;
    }
    Ok(outcome)
}

impl CalibrateOutcome {
    /// `CAL.json`: the solver's report, with the truth comparison, the surfaces, the gyro
    /// odometry, the resting attitude, the odometry (or why not) and the bag.
    pub fn report_json(&self) -> anyhow::Result<serde_json::Value> {
        let calibration = &self.calibration;
        let mut json = serde_json::to_value(&calibration.report)?;
        if let Some(object) = json.as_object_mut() {
            if let Some(truth) = &calibration.truth {
                object.insert("truth".into(), serde_json::to_value(truth)?);
            }
            object.insert("surfaces".into(), serde_json::to_value(&self.surfaces)?);
            object.insert(
                "gyro_odometry".into(),
                serde_json::to_value(calibration.gyro_odometry)?,
            );
            object.insert(
                "resting_roll_pitch_rad".into(),
                serde_json::to_value(calibration.resting_roll_pitch_rad)?,
            );
            object.insert("mount_convention".into(), MOUNT_CONVENTION.into());
            match &calibration.odometry {
                Ok(odometry) => {
                    object.insert("odometry".into(), serde_json::to_value(odometry)?);
                }
                Err(why) => {
                    object.insert("odometry".into(), serde_json::Value::Null);
                    object.insert("odometry_refused".into(), why.clone().into());
                }
            }
            if let Some(bag) = &self.bag {
                object.insert("bag".into(), serde_json::to_value(bag)?);
            }
        }
        Ok(json)
    }
}
