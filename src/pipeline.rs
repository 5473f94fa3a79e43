//! One run of the pipeline on a simulated scene, scored against its truth:
//! simulate → (calibrate, on the scene's circle drive or on its room's calibration drive)
//! → map (the default map: EKF, then the refinement) → measure (room dimensions); or a
//! recorded drive (a scantwin recording or a ROS 2 bag) of a scene's room, mapped and
//! measured against the room's truth dimensions.
//!
//! `sweep` runs it once per grid point or recording; every step goes through the same
//! functions the subcommands use ([`simulate_into`], [`calibrate_recording`],
//! [`map_recording`], [`measure`], the bag reader of `map`), so a run equals `simulate`
//! (+ `simulate` of the calibration drive) + `calibrate` + `map` + `measure` with the
//! same settings.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use scantwin_core::frames::MountAngles;
use scantwin_core::frames::PlanarPose;
use scantwin_core::truth::TruthPlane;
use scantwin_scenes::robot::RobotSpec;
use scantwin_scenes::{PlanSegment, Scene, generated, generated_calibration, generated_seed};
use scantwin_sim::SimConfig;

use crate::bag::BagOptions;
use crate::calibration::{CalibrationFile, OdometryIntrinsics, calibrate_recording};
use crate::mapping::{MapSettings, default_fusion, first_true_pose, map_recording};
use crate::measure::{MeasureRequest, measure};
use crate::robot_file::with_robot;
use crate::simulate::simulate_into;

/// The σ an IMU switched off declares (as `SimConfig::without_noise` does): small but
/// not zero, so the filter's covariances stay invertible.
const EXACT_IMU_SIGMA: f64 = 1e-6;

/// What a run varies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// The generated room (`generated:N`) the run drives in; `None`: the sweep's scene.
    pub room: Option<u64>,
    /// Seed of every random draw.
    pub seed: u64,
    /// The injected (true) mount error.
    pub mount_error: MountAngles,
    /// Longitudinal wheel slip fraction.
    pub slip_fraction: f64,
    /// Factor on the lidar's range σ (1: the X4's 1 % of range; 0: exact ranges).
    pub lidar_noise_scale: f64,
    /// Factor on every IMU error (1: the HI219 figures; 0: an exact IMU).
    pub imu_noise_scale: f64,
    /// Simulated time, s (`None`: the scene's whole plan).
    pub duration_s: Option<f64>,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self {
            room: None,
            seed: 0,
            mount_error: MountAngles::default(),
            slip_fraction: 0.0,
            lidar_noise_scale: 1.0,
            imu_noise_scale: 1.0,
            duration_s: None,
        }
    }
}

impl RunSettings {
    /// The simulator configuration of these settings.
    ///
    /// The lidar factor scales `robot.lidar.range_sigma_fraction` (quantisation and
    /// dropout stay). The IMU factor scales the white σ of `robot.imu` — which the
    /// recording's robot description carries, so the EKF weighs the IMU by what it
    /// really is — and the biases of [`scantwin_sim::ImuNoise`]; 0 switches the IMU's
    /// errors off as `simulate --no-noise` does.
    ///
    /// The robot is `robot`'s (its `[truth]` mount plus these settings' mount error).
    pub fn sim_config(&self, robot: &RobotSpec) -> anyhow::Result<SimConfig> {
        let mut config = with_robot(
            SimConfig {
                seed: self.seed,
                slip_fraction: self.slip_fraction,
                duration_s: self.duration_s,
                ..SimConfig::default()
            },
            robot,
            self.mount_error,
        );
        anyhow::ensure!(
            self.lidar_noise_scale.is_finite() && self.lidar_noise_scale >= 0.0,
            "lidar_noise {}: expected a factor ≥ 0",
            self.lidar_noise_scale
        );
        anyhow::ensure!(
            self.imu_noise_scale.is_finite() && self.imu_noise_scale >= 0.0,
            "imu_noise {}: expected a factor ≥ 0",
            self.imu_noise_scale
        );
        config.robot.lidar.range_sigma_fraction *= self.lidar_noise_scale;
        let k = self.imu_noise_scale;
        let imu = &mut config.robot.imu;
        if k == 0.0 {
            config.imu.enabled = false;
            imu.roll_pitch_sigma_rad = EXACT_IMU_SIGMA;
            imu.yaw_sigma_rad = EXACT_IMU_SIGMA;
            imu.gyro_sigma_rps = EXACT_IMU_SIGMA;
        } else {
            imu.roll_pitch_sigma_rad *= k;
            imu.yaw_sigma_rad *= k;
            imu.gyro_sigma_rps *= k;
            imu.accel_sigma_mps2 *= k;
            config.imu.yaw_bias_walk_rad_per_sqrt_s *= k;
            config.imu.gyro_bias_sigma_rps *= k;
            config.imu.accel_bias_sigma_mps2 *= k;
        }
        config.validate()?;
        Ok(config)
    }
}

/// A run's scores against truth; `None` where a step does not apply or did not
/// produce the number (then [`RunMetrics::notes`] says why).
#[derive(Debug, Clone, PartialEq)]
pub struct RunMetrics {
    /// Calibrated minus true (α, β, γ), rad, the truth being the injected mount relative
    /// to the floor-levelled base (`calibrate`'s `truth`): runs with a calibration drive
    /// ([`CalibrationDrive`]).
    pub angle_error_rad: Option<[f64; 3]>,
    /// Measured minus true distance of each truth dimension (`L1`, …), m, in the
    /// truth's order.
    pub dimension_error_m: Vec<(String, Option<f64>)>,
    /// RMS planar position error of the trajectory the cloud was assembled with (the
    /// map's: refined when the refinement ran), m.
    pub trajectory_rms_m: Option<f64>,
    /// RMS planar position error of the EKF's trajectory, before any refinement, m.
    pub ekf_trajectory_rms_m: Option<f64>,
    /// Planar position error at the end of the map's trajectory, m.
    pub trajectory_final_m: Option<f64>,
    /// RMS distance of the cloud's points to their beams' true hits, m.
    pub cloud_rms_m: Option<f64>,
    /// `cloud_rms_m` over the same RMS of the cloud placed with the true trajectory (the
    /// lidar's own noise and the mount's error): 1 is the floor. Only when the map
    /// reports that cloud (the refinement's `cloud_error_true_trajectory`).
    pub cloud_noise_ratio: Option<f64>,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// Steps that were skipped or refused, one line each.
    pub notes: Vec<String>,
}

/// Whether a scene's plan drives a circle, so its recording can calibrate the mount.
pub fn drives_circle(scene: &Scene) -> bool {
    scene
        .robot
        .plan
        .iter()
        .any(|segment| matches!(segment, PlanSegment::Circle { .. }))
}

/// The drive a run's mount (and odometry) is calibrated on.
#[derive(Debug, Clone, PartialEq)]
pub enum CalibrationDrive {
    /// The scene's own plan drives a circle: its recording calibrates.
    Own,
    /// A drive of its own in the same room (a generated room's `generated-circle:N`),
    /// simulated whole with the run's seed, slip, noise, mount error and robot into the
    /// run's `calibration/` directory.
    Separate(Box<Scene>),
    /// The room has no calibration drive, and why (the run's note): mapped with the
    /// nominal mount.
    Unavailable(String),
    /// No calibration: mapped with the nominal mount.
    None,
}

/// A run's scene with the drive its mount is calibrated on.
#[derive(Debug, Clone, PartialEq)]
pub struct RunScene {
    /// What is simulated, mapped and measured.
    pub scene: Scene,
    /// What calibrates the mount the map uses.
    pub calibration: CalibrationDrive,
}

impl RunScene {
    /// `scene` with its calibration drive: its own circle when it drives one; for a
    /// generated room (`generated:N`, as generated: not an edited copy of it) without
    /// one, the room's calibration drive ([`generated_calibration`]); else none.
    pub fn new(scene: Scene) -> Self {
        let calibration = if drives_circle(&scene) {
            CalibrationDrive::Own
        } else {
            match generated_seed(&scene.name) {
                Some(Ok(seed)) if generated(seed).is_ok_and(|room| room == scene) => {
                    match generated_calibration(seed) {
                        Ok(drive) => CalibrationDrive::Separate(Box::new(drive)),
                        Err(why) => CalibrationDrive::Unavailable(why.to_string()),
                    }
                }
                _ => CalibrationDrive::None,
            }
        };
        Self { scene, calibration }
    }
}

/// Runs the pipeline on `run_scene` with `settings` in `dir` (created; the caller
/// removes it). Simulation and mapping errors fail the run; a refused calibration or a
/// failed measurement leaves its metrics empty with a note.
///
/// `settings.duration_s` limits the mapped drive and a calibration on the scene's own
/// circle; a separate calibration drive is simulated whole (a part circle does not
/// calibrate). The map uses the calibrated mount when the calibration ran, the nominal
/// one otherwise, and the default map (the EKF, then the refinement); the room is
/// measured on that cloud.
pub fn run(
    run_scene: &RunScene,
    settings: &RunSettings,
    robot: &RobotSpec,
    dir: &Path,
) -> anyhow::Result<RunMetrics> {
    #[allow(clippy::disallowed_methods)] // the run reports its own wall time
    let started = Instant::now();
    let config = settings.sim_config(robot)?;
    let summary = simulate_into(&run_scene.scene, &config, dir)?;
    let recording = dir.join("recording.mcap");
    let mut notes = Vec::new();

    let calibration_recording = match &run_scene.calibration {
        CalibrationDrive::Own => Some(recording.clone()),
        CalibrationDrive::Separate(drive) => {
            let calibration_dir = dir.join("calibration");
            let whole = SimConfig {
                duration_s: None,
                ..config.clone()
            };
            simulate_into(drive, &whole, &calibration_dir)
                .with_context(|| format!("calibration drive `{}`", drive.name))?;
            Some(calibration_dir.join("recording.mcap"))
        }
        CalibrationDrive::Unavailable(why) => {
            notes.push(format!("calibration: {why}; mapped with the nominal mount"));
            None
        }
        CalibrationDrive::None => None,
    };
    let mut angle_error_rad = None;
    let mut calibrated = None;
    let mut resting = None;
    let mut odometry = None;
    if let Some(calibration_recording) = &calibration_recording {
        match calibrate_recording(calibration_recording) {
            Ok(calibration) => {
                let report = &calibration.report;
                resting = calibration.resting_roll_pitch_rad;
                odometry = calibration.odometry.as_ref().ok().map(|o| o.intrinsics());
                // Against the mount relative to the floor-levelled base (the chassis'
                // resting attitude included), as `calibrate` scores it.
                angle_error_rad = Some(match &calibration.truth {
                    Some(truth) => truth.error_rad,
                    None => {
                        let truth = config.mount_error;
                        [
                            report.alpha_rad - truth.alpha_rad,
                            report.beta_rad - truth.beta_rad,
                            report.gamma_rad - truth.gamma_rad,
                        ]
                    }
                });
                calibrated = Some(calibration.angles());
            }
            Err(err) => notes.push(format!("calibration: {err:#}")),
        }
    }

    let truth = (!summary.truth.dimensions.is_empty()).then(|| dir.join("truth.json"));
    let names: Vec<String> = summary
        .truth
        .dimensions
        .iter()
        .map(|d| d.name.clone())
        .collect();
    let mut metrics = map_and_measure(
        &recording,
        calibrated,
        resting,
        odometry,
        &names,
        truth.as_deref(),
        dir,
        notes,
    )?;
    metrics.angle_error_rad = angle_error_rad;
    metrics.wall_s = started.elapsed().as_secs_f64();
    Ok(metrics)
}

/// Scores the recorded drive `input` (a scantwin recording, or a ROS 2 bag read with
/// `bag`) of `scene`'s room in `dir` (created; the caller removes it): mapped as `map
/// --calibration` maps it (the nominal mount and the EKF without a calibration),
/// measured against the room's truth dimensions. Without truth poses in the recording the map starts at the
/// origin, so the room's planes are taken into the frame of the scene's start pose,
/// where the drive is taken to have started.
pub fn score_recording(
    input: &Path,
    bag: &BagOptions,
    calibration: Option<&CalibrationFile>,
    scene: &Scene,
    dir: &Path,
) -> anyhow::Result<RunMetrics> {
    #[allow(clippy::disallowed_methods)] // the run reports its own wall time
    let started = Instant::now();
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create directory", dir.display()))?;
    let input = crate::bag::open_input(input, bag, &dir.join("cloud.ply"))?;
    let recording = input.recording();
    let mut notes = input.bag().map(|b| b.notes()).unwrap_or_default();
    let start = match first_true_pose(recording)? {
        Some(_) => None,
        None => {
            let s = &scene.robot.start;
            Some(PlanarPose::new(s.x_m, s.y_m, s.yaw_deg.to_radians()))
        }
    };
    let truth = dir.join("truth.json");
    write_room_truth(scene, start.as_ref(), &truth)?;
    if calibration.is_none() {
        notes.push("mapped with the nominal mount (no --calibration)".to_owned());
    }
    let names: Vec<String> = scene
        .truth_dimensions()
        .into_iter()
        .map(|d| d.name)
        .collect();
    let mut metrics = map_and_measure(
        recording,
        calibration.map(CalibrationFile::angles),
        calibration.and_then(|c| c.resting_roll_pitch_rad),
        calibration.and_then(|c| c.odometry),
        &names,
        Some(&truth),
        dir,
        notes,
    )?;
    metrics.wall_s = started.elapsed().as_secs_f64();
    Ok(metrics)
}

/// `scene`'s room planes and dimensions as `measure --truth` reads them, the planes in
/// the frame whose pose in the scene is `frame` (the scene's own frame for `None`).
fn write_room_truth(scene: &Scene, frame: Option<&PlanarPose>, path: &Path) -> anyhow::Result<()> {
    let planes: Vec<TruthPlane> = scene
        .truth_planes()
        .into_iter()
        .map(|plane| match frame {
            None => plane,
            // n·p = d in the scene; p = R·q + t for q in the frame: (Rᵀn)·q = d − n·t.
            Some(pose) => {
                let (sin, cos) = pose.yaw_rad.sin_cos();
                let [nx, ny, nz] = plane.normal;
                TruthPlane {
                    normal: [cos * nx + sin * ny, -sin * nx + cos * ny, nz],
                    offset_m: plane.offset_m - (nx * pose.x_m + ny * pose.y_m),
                    ..plane
                }
            }
        })
        .collect();
    let text = serde_json::to_string_pretty(&serde_json::json!({
        "planes": planes,
        "dimensions": scene.truth_dimensions(),
    }))?;
    std::fs::write(path, text + "\n").with_context(|| format!("{}: cannot write", path.display()))
}

/// Maps `recording` (as `map --calibration` with the refinement: the mount `angles` with
/// the resting attitude measured, and the calibrated `odometry` intrinsics with the
/// fixed-scale EKF when there are some) into `dir/cloud.ply` and measures the room against `truth` (the
/// dimensions `names`, in the truth's order); `notes` gathers what was skipped. The
/// angle errors and the wall time are the caller's.
#[allow(clippy::too_many_arguments)] // the inputs of `map --calibration` and `measure`
fn map_and_measure(
    recording: &Path,
    angles: Option<MountAngles>,
    resting: Option<[f64; 2]>,
    odometry: Option<OdometryIntrinsics>,
    names: &[String],
    truth: Option<&Path>,
    dir: &Path,
    mut notes: Vec<String>,
) -> anyhow::Result<RunMetrics> {
    let cloud = dir.join("cloud.ply");
    let settings = MapSettings {
        mount_angles: angles,
        resting_roll_pitch_rad: resting,
        odometry,
        fusion: default_fusion(odometry.as_ref()),
        voxel_m: None,
        refine: true,
    };
    let map_summary = map_recording(recording, &settings, &cloud)?.summary;
    let trajectory = map_summary.report.trajectory_error.as_ref();
    let refine = map_summary.refine.as_ref();
    // The EKF's own error: the refinement's `before` when it ran, else the map's.
    let ekf_trajectory = match refine {
        Some(r) => r.trajectory_error_before.as_ref(),
        None => trajectory,
    };
    let cloud_rms_m = map_summary.report.cloud_error.as_ref().map(|c| c.rms_m);
    let noise_rms_m = refine
        .and_then(|r| r.cloud_error_true_trajectory.as_ref())
        .map(|c| c.rms_m);
    let cloud_noise_ratio = match (cloud_rms_m, noise_rms_m) {
        (Some(cloud), Some(noise)) if noise > 0.0 => Some(cloud / noise),
        _ => None,
    };

    let mut dimension_error_m: Vec<(String, Option<f64>)> =
        names.iter().map(|name| (name.clone(), None)).collect();
    if let Some(truth) = truth.filter(|_| !names.is_empty()) {
        let request = MeasureRequest {
            cloud: cloud.clone(),
            truth: Some(truth.to_owned()),
            report: dir.join("measure.json"),
        };
        match measure(&request) {
            Ok(outcome) => {
                let measurement = outcome.measurement;
                for (name, error) in &mut dimension_error_m {
                    *error = measurement
                        .dimensions
                        .iter()
                        .find(|d| &d.name == name)
                        .and_then(|d| d.error_m);
                }
                if !measurement.missing_dimensions.is_empty() {
                    notes.push(format!(
                        "not measured: {}",
                        measurement.missing_dimensions.join(" ")
                    ));
                }
            }
            Err(err) => notes.push(format!("measure: {err:#}")),
        }
    }

    // The run's directory is temporary: notes name its files by their own names.
    let prefix = format!("{}/", dir.display());
    let notes = notes.iter().map(|n| n.replace(&prefix, "")).collect();
    Ok(RunMetrics {
        angle_error_rad: None,
        dimension_error_m,
        trajectory_rms_m: trajectory.map(|t| t.rms_position_m),
        ekf_trajectory_rms_m: ekf_trajectory.map(|t| t.rms_position_m),
        trajectory_final_m: trajectory.map(|t| t.final_position_m),
        cloud_rms_m,
        cloud_noise_ratio,
        wall_s: 0.0,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_factors_scale_the_simulated_and_declared_errors() {
        let nominal = RunSettings::default()
            .sim_config(&RobotSpec::default())
            .unwrap();
        assert_eq!(
            nominal,
            SimConfig::default(),
            "factor 1 is the default sensors"
        );
        let doubled = RunSettings {
            lidar_noise_scale: 2.0,
            imu_noise_scale: 2.0,
            ..RunSettings::default()
        }
        .sim_config(&RobotSpec::default())
        .unwrap();
        let (n, d) = (&nominal.robot, &doubled.robot);
        assert_eq!(
            d.lidar.range_sigma_fraction,
            2.0 * n.lidar.range_sigma_fraction
        );
        assert_eq!(d.imu.yaw_sigma_rad, 2.0 * n.imu.yaw_sigma_rad);
        assert_eq!(d.imu.gyro_sigma_rps, 2.0 * n.imu.gyro_sigma_rps);
        assert_eq!(
            doubled.imu.gyro_bias_sigma_rps,
            2.0 * nominal.imu.gyro_bias_sigma_rps
        );
        let exact = RunSettings {
            imu_noise_scale: 0.0,
            ..RunSettings::default()
        }
        .sim_config(&RobotSpec::default())
        .unwrap();
        assert!(!exact.imu.enabled);
        assert!(
            exact.robot.imu.yaw_sigma_rad > 0.0,
            "covariances stay invertible"
        );
        let negative = RunSettings {
            lidar_noise_scale: -1.0,
            ..RunSettings::default()
        };
        assert!(negative.sim_config(&RobotSpec::default()).is_err());
    }

    #[test]
    fn only_a_circle_drive_calibrates() {
        let circle = Scene::resolve("calibration").unwrap();
        let lab = Scene::resolve("lab").unwrap();
        assert!(drives_circle(&circle));
        assert!(!drives_circle(&lab));
        assert_eq!(RunScene::new(circle).calibration, CalibrationDrive::Own);
        assert_eq!(RunScene::new(lab).calibration, CalibrationDrive::None);
    }

    #[test]
    fn a_generated_room_calibrates_on_its_own_calibration_drive() {
        let room = Scene::resolve("generated:2").unwrap();
        let expected = generated_calibration(2).unwrap();
        assert!(drives_circle(&expected));
        assert_eq!(
            RunScene::new(room.clone()).calibration,
            CalibrationDrive::Separate(Box::new(expected))
        );
        // A room too cramped for a calibration circle says so.
        match RunScene::new(generated(94).unwrap()).calibration {
            CalibrationDrive::Unavailable(why) => {
                assert!(why.contains("no calibration drive"), "{why}");
            }
            other => panic!("room 94: {other:?}"),
        }
        // An edited copy of the room is not the room its calibration drive drives in.
        let mut edited = room;
        edited.description.push_str(", edited");
        assert_eq!(RunScene::new(edited).calibration, CalibrationDrive::None);
    }
}
