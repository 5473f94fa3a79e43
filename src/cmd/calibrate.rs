//! `scantwin calibrate`: the lidar's mount angles from a circle-drive recording.

use std::path::Path;

use anyhow::Context;
use scantwin_core::calibrate::odometry::{
    DriveTupleConfig, OdometryConfig, calibrate_odometry, drive_tuples,
};
use scantwin_core::calibrate::{
    CalibrationConfig, CalibrationReport, GyroOdometryInfo, GyroRate, PosedBeam, calibrate_mount,
    gyro_odometry,
};
use scantwin_core::ekf::{Ekf, EkfConfig, base_from_imu, base_roll_pitch};
use scantwin_core::frames::{PlanarPose, beam_point_in_lidar, wrap_angle};
use scantwin_core::odometry::DiffDrive;
use scantwin_core::planes::{
    ExtractionConfig, Plane, PointSet, RansacConfig, extract_planes, match_truth_planes,
};
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::{Message, WheelState};
use scantwin_core::trajectory::{StampedPose, Trajectory};
use scantwin_core::truth::{
    SimulationTruth, TruthPlane, TruthPose, mount_relative_to_floor, resting_attitude,
};

use crate::cli::CalibrateArgs;
use crate::cmd::map::{CalibrationFile, OdometryIntrinsics, first_true_pose};
use scantwin::output::Staged;

pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    // Refuse an impossible --rrd before the work, not after it.
    #[cfg(not(feature = "viewer"))]
    if let Some(path) = &args.rrd {
        scantwin::viewer::write_calibration_rrd(path, &[], &[])?;
    }
    // A ROS 2 bag is read through its conversion (staged beside CAL.toml, removed at
    // the end).
    let input = crate::bag::open_input(&args.recording, &args.bag, &args.out)?;
    if let Some(bag) = input.bag() {
        for note in bag.notes() {
            tracing::warn!("{}: {note}", args.recording.display());
        }
    }
    let posed = posed_beams(input.recording())?;
    let (beams, lever_arm_m) = (&posed.beams, posed.lever_arm_m);
    let report = calibrate_mount(beams, lever_arm_m, &posed.config)
        .with_context(|| format!("{}: calibration refused", args.recording.display()))?;
    // The trajectory the angles were solved with: the gyro's heading, the distances the
    // room's planes fixed; the odometry's tuples are cut from it.
    let corrected = report.trajectory.as_ref().and_then(|c| c.apply(beams));
    let odometry = calibrate_drive_odometry(&posed, corrected.as_deref());
    let file = CalibrationFile {
        alpha_rad: report.alpha_rad,
        beta_rad: report.beta_rad,
        gamma_rad: report.gamma_rad,
        sigma_rad: Some(report.sigma_rad),
        resting_roll_pitch_rad: posed.resting_roll_pitch_rad,
        odometry: odometry.as_ref().ok().map(OdometryReport::intrinsics),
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
    let truth = posed
        .truth
        .as_ref()
        .and_then(|truth| score_against_truth(truth, &posed.truth_poses, &report));
    // The surfaces and the clouds with the trajectory the angles were solved with.
    let beams = corrected.as_deref().unwrap_or(beams);
    let truth_planes = posed.truth.as_ref().map_or(&[][..], |t| &t.planes[..]);
    let surfaces = surfaces_before_after(truth_planes, beams, lever_arm_m, &report)?;
    if let Some(path) = &args.report {
        let mut json = serde_json::to_value(&report)?;
        if let Some(object) = json.as_object_mut() {
            if let Some(truth) = &truth {
                object.insert("truth".into(), serde_json::to_value(truth)?);
            }
            object.insert("surfaces".into(), serde_json::to_value(&surfaces)?);
            object.insert(
                "gyro_odometry".into(),
                serde_json::to_value(posed.gyro_odometry)?,
            );
            object.insert(
                "resting_roll_pitch_rad".into(),
                serde_json::to_value(posed.resting_roll_pitch_rad)?,
            );
            object.insert("mount_convention".into(), MOUNT_CONVENTION.into());
            match &odometry {
                Ok(odometry) => {
                    object.insert("odometry".into(), serde_json::to_value(odometry)?);
                }
                Err(why) => {
                    object.insert("odometry".into(), serde_json::Value::Null);
                    object.insert("odometry_refused".into(), why.clone().into());
                }
            }
            if let Some(bag) = input.bag() {
                object.insert("bag".into(), serde_json::to_value(bag)?);
            }
        }
        let staged = Staged::new(path.clone());
        std::fs::write(
            staged.staging(),
            serde_json::to_string_pretty(&json)? + "\n",
        )
        .with_context(|| format!("{}: cannot write", path.display()))?;
        staged.commit()?;
    }
    if let Some(path) = &args.rrd {
        let cloud = |angles: scantwin_core::frames::MountAngles| -> Vec<[f32; 3]> {
            let rotation = *angles.rotation().matrix();
            let lever = nalgebra::Vector3::from(lever_arm_m);
            let stride = beams.len().div_ceil(RRD_POINTS).max(1);
            beams
                .iter()
                .step_by(stride)
                .map(|b| {
                    let p = b.point_in_world(&rotation, &lever);
                    [p.x as f32, p.y as f32, p.z as f32]
                })
                .collect()
        };
        scantwin::viewer::write_calibration_rrd(
            path,
            &cloud(scantwin_core::frames::MountAngles::default()),
            &cloud(report.angles()),
        )?;
    }
    match &posed.gyro_odometry {
        Some(info) => println!(
            "trajectory: gyro heading (bias {:+.3} mrad/s removed, up to {:.1} mrad from the \
             EKF's), wheel distance",
            info.bias_rps * 1e3,
            info.largest_heading_change_rad * 1e3
        ),
        None => println!("trajectory: the EKF's (no /imu)"),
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
    if report.sigma_rad[0] > YAW_ADVICE_SIGMA_RAD {
        println!(
            "note: yaw σ {:.2} mrad. Yaw shows only through how far the lidar travels along \
             a wall between its two views: a wider circle determines it better (the \
             `calibration-wide` scene drives r = 1.8 m for σ ≈ 0.4 mrad)",
            report.sigma_rad[0] * 1e3
        );
    }
    if surfaces.nominal.iter().any(|f| f.name.is_some()) {
        println!("surface        normal off truth (mrad)   RMS about its plane (mm)");
        println!("               nominal → calibrated      nominal → calibrated");
        for after in &surfaces.calibrated {
            let Some(name) = &after.name else { continue };
            let before = surfaces
                .nominal
                .iter()
                .find(|f| f.name.as_ref() == Some(name));
            let mrad = |f: Option<&SurfaceFit>| {
                f.and_then(|f| f.normal_deviation_rad)
                    .map_or("–".to_owned(), |a| format!("{:.2}", a * 1e3))
            };
            let mm = |f: Option<&SurfaceFit>| {
                f.map_or("–".to_owned(), |f| format!("{:.1}", f.rms_m * 1e3))
            };
            println!(
                "{name:<18} {:>7} → {:<7}       {:>6} → {:<6}",
                mrad(before),
                mrad(Some(after)),
                mm(before),
                mm(Some(after))
            );
        }
    }
    match &odometry {
        Ok(odometry) => print_odometry(odometry),
        Err(why) => println!("odometry: not calibrated: {why}"),
    }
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

/// The odometry's intrinsics and their covariance (`CAL.json`'s `odometry`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct OdometryReport {
    /// r_L, m.
    pub wheel_radius_left_m: f64,
    /// r_R, m.
    pub wheel_radius_right_m: f64,
    /// b, m.
    pub wheel_separation_m: f64,
    /// σ of r_L, m.
    pub wheel_radius_left_sigma_m: f64,
    /// σ of r_R, m.
    pub wheel_radius_right_sigma_m: f64,
    /// σ of b, m.
    pub wheel_separation_sigma_m: f64,
    /// Correlation of (r_L, r_R, b).
    pub correlation: [[f64; 3]; 3],
    /// The recording's nominal drive: `wheel_radius_left_m`, `wheel_radius_right_m`,
    /// `wheel_separation_m`.
    pub nominal: [f64; 3],
    /// The tuples' sensor on the base `(x m, y m, θ rad)`: the tuples are the base's own
    /// motion, so 0 within its σ (a check of the trajectory they were cut from).
    pub sensor_pose: [f64; 3],
    /// σ of `sensor_pose`.
    pub sensor_pose_sigma: [f64; 3],
    /// Covariance of `(r_L, r_R, b, ℓx, ℓy, ℓθ)`, m and rad.
    pub covariance: [[f64; 6]; 6],
    /// σ of the tuples' disagreement with the estimate `(x m, y m, θ rad)`.
    pub tuple_noise: [f64; 3],
    /// The rotation step's condition number (refused above 75).
    pub rotation_condition: f64,
    /// Tuples cut from the drive, the interval of each, s.
    pub tuples: usize,
    pub tuple_interval_s: f64,
    /// Tuples of the final solve, and those rejected as outliers.
    pub tuples_used: usize,
    pub tuples_rejected: usize,
    /// The same calibration from the recording's true poses (scoring only: what the
    /// simulated motion itself says), `[r_L, r_R, b]`, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from_true_poses: Option<[f64; 3]>,
}

impl OdometryReport {
    /// What `CAL.toml` keeps.
    fn intrinsics(&self) -> OdometryIntrinsics {
        OdometryIntrinsics {
            wheel_radius_left_m: self.wheel_radius_left_m,
            wheel_radius_right_m: self.wheel_radius_right_m,
            wheel_separation_m: self.wheel_separation_m,
            sigma_m: Some([
                self.wheel_radius_left_sigma_m,
                self.wheel_radius_right_sigma_m,
                self.wheel_separation_sigma_m,
            ]),
            correlation: Some(self.correlation),
        }
    }
}

/// The odometry's intrinsics from the calibration drive (Censi et al. 2013): tuples of
/// the wheels' angles against `corrected`, the trajectory the mount was solved with
/// (the gyro's heading less its bias, the distances the room's planes fixed). `Err`
/// says why not: no gyro heading, no trajectory correction, or a drive that does not
/// determine every parameter (the solver's verdict).
fn calibrate_drive_odometry(
    posed: &PosedRecording,
    corrected: Option<&[PosedBeam]>,
) -> Result<OdometryReport, String> {
    if posed.gyro_odometry.is_none() {
        return Err("no /imu: the tuples' rotations need the gyro's heading".into());
    }
    let corrected = corrected.ok_or_else(|| {
        "the mount calibration solved no trajectory correction to take the distances from"
            .to_owned()
    })?;
    let mut beams: Vec<&PosedBeam> = corrected.iter().collect();
    beams.sort_by_key(|b| b.stamp_ns);
    let mut positions = Trajectory::new();
    for beam in beams {
        positions.push(StampedPose::exact(
            beam.stamp_ns,
            PlanarPose::from_isometry(&beam.world_from_base),
        ));
    }
    // The heading from the gyro (its bias removed), the position from the correction.
    // Over a turn in place, whose beams the mount solve left out, the gyro carries the
    // turn and the position is interpolated between the corrected poses around it (the
    // base stays put), or beyond the corrected span moves as the gyro odometry does
    // from the nearest corrected pose.
    let (Some(first), Some(last)) = (positions.poses().next(), positions.poses().last()) else {
        return Err("the corrected trajectory is empty".into());
    };
    let (first, last) = (*first, *last);
    let mut trajectory = Trajectory::new();
    let mut cursor = positions.cursor();
    for wheel in &posed.wheels {
        let Some(heading) = posed.trajectory.pose_at(wheel.stamp_ns) else {
            continue;
        };
        let position = match cursor.pose_at(wheel.stamp_ns) {
            Some(position) => position,
            None => {
                let anchor = if wheel.stamp_ns < first.stamp_ns {
                    first
                } else {
                    last
                };
                let Some(at_anchor) = posed.trajectory.pose_at(anchor.stamp_ns) else {
                    continue;
                };
                PlanarPose {
                    x_m: anchor.pose.x_m + heading.x_m - at_anchor.x_m,
                    y_m: anchor.pose.y_m + heading.y_m - at_anchor.y_m,
                    ..anchor.pose
                }
            }
        };
        trajectory.push(StampedPose::exact(
            wheel.stamp_ns,
            PlanarPose::new(position.x_m, position.y_m, heading.yaw_rad),
        ));
    }
    let settings = DriveTupleConfig::default();
    let tuples = drive_tuples(&posed.wheels, &trajectory, &settings);
    let calibration = calibrate_odometry(&tuples, &OdometryConfig::default())
        .map_err(|e| format!("{} tuples of {} s: {e}", tuples.len(), settings.interval_s))?;
    let from_true_poses = (!posed.truth_poses.is_empty())
        .then(|| {
            let mut truth = Trajectory::new();
            for pose in &posed.truth_poses {
                truth.push(StampedPose::exact(
                    pose.stamp_ns,
                    PlanarPose::from_isometry(&pose.world_from_base),
                ));
            }
            let tuples = drive_tuples(&posed.wheels, &truth, &settings);
            let p = calibrate_odometry(&tuples, &OdometryConfig::default())
                .ok()?
                .parameters;
            Some([
                p.wheel_radius_left_m,
                p.wheel_radius_right_m,
                p.wheel_separation_m,
            ])
        })
        .flatten();
    let p = calibration.parameters;
    let sigma = calibration.sigma();
    let correlation = calibration.correlation();
    let drive = &posed.drive;
    Ok(OdometryReport {
        wheel_radius_left_m: p.wheel_radius_left_m,
        wheel_radius_right_m: p.wheel_radius_right_m,
        wheel_separation_m: p.wheel_separation_m,
        wheel_radius_left_sigma_m: sigma[0],
        wheel_radius_right_sigma_m: sigma[1],
        wheel_separation_sigma_m: sigma[2],
        correlation: std::array::from_fn(|i| std::array::from_fn(|j| correlation[i][j])),
        nominal: [
            drive.left_radius_m(),
            drive.right_radius_m(),
            2.0 * drive.half_track_m,
        ],
        sensor_pose: [p.sensor_x_m, p.sensor_y_m, p.sensor_theta_rad],
        sensor_pose_sigma: [sigma[3], sigma[4], sigma[5]],
        covariance: calibration.covariance,
        tuple_noise: calibration.sensor_noise,
        rotation_condition: calibration.rotation_condition,
        tuples: tuples.len(),
        tuple_interval_s: settings.interval_s,
        tuples_used: calibration.used.len(),
        tuples_rejected: calibration.rejected.len(),
        from_true_poses,
    })
}

/// The odometry's table on the console.
fn print_odometry(odometry: &OdometryReport) {
    println!(
        "odometry: {} tuples of {} s ({} rejected), rotation condition {:.1}",
        odometry.tuples,
        odometry.tuple_interval_s,
        odometry.tuples_rejected,
        odometry.rotation_condition
    );
    let truth = odometry.from_true_poses;
    println!(
        "          nominal (m)   estimate (m)   σ (m)      off nominal{}",
        if truth.is_some() {
            "   from true poses (m)"
        } else {
            ""
        }
    );
    for (k, (name, value, sigma)) in [
        (
            "r_L",
            odometry.wheel_radius_left_m,
            odometry.wheel_radius_left_sigma_m,
        ),
        (
            "r_R",
            odometry.wheel_radius_right_m,
            odometry.wheel_radius_right_sigma_m,
        ),
        (
            "b",
            odometry.wheel_separation_m,
            odometry.wheel_separation_sigma_m,
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let nominal = odometry.nominal[k];
        println!(
            "{name:<9} {nominal:>10.6}    {value:>10.6}     {sigma:.1e}    {:+6.3} %{}",
            (value / nominal - 1.0) * 100.0,
            truth.map_or(String::new(), |t| format!("      {:>10.6}", t[k]))
        );
    }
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
    let mut poses = Vec::new();
    for message in reader {
        if let Message::TruthPose(pose) = message? {
            poses.push(pose);
        }
    }
    Ok(score_against_truth(&truth, &poses, report))
}

/// Scores `report` against a simulation's truth and its true poses (for the chassis'
/// resting attitude); `None` without poses.
fn score_against_truth(
    truth: &SimulationTruth,
    poses: &[TruthPose],
    report: &CalibrationReport,
) -> Option<TruthComparison> {
    let injected = truth.mount;
    let (roll, pitch) = resting_attitude(poses)?;
    let expected = mount_relative_to_floor(injected, roll, pitch).to_array();
    let estimate = report.angles().to_array();
    let error_rad: [f64; 3] = std::array::from_fn(|k| estimate[k] - expected[k]);
    Some(TruthComparison {
        injected_rad: injected.to_array(),
        chassis_roll_pitch_rad: [roll, pitch],
        expected_rad: expected,
        error_rad,
        error_sigmas: std::array::from_fn(|k| error_rad[k] / report.sigma_rad[k]),
    })
}

/// Calibrates the mount from `recording`: the EKF trajectory poses every valid beam at
/// its own time, then [`calibrate_mount`] fits the angles. Returns the report and the
/// lever arm used.
pub fn calibrate_recording(
    recording: &Path,
) -> anyhow::Result<(CalibrationReport, [f64; 3], Option<[f64; 2]>)> {
    let (report, lever, rest, _) = calibrate_recording_with_odometry(recording)?;
    Ok((report, lever, rest))
}

/// The mount's report, the lever arm, the resting roll and pitch, and the odometry
/// intrinsics of a calibration.
pub type CalibratedRecording = (
    CalibrationReport,
    [f64; 3],
    Option<[f64; 2]>,
    Option<OdometryIntrinsics>,
);

/// As [`calibrate_recording`], with the odometry intrinsics `CAL.toml` would hold
/// (`None` when the drive does not determine them).
pub fn calibrate_recording_with_odometry(recording: &Path) -> anyhow::Result<CalibratedRecording> {
    let posed = posed_beams(recording)?;
    let report = calibrate_mount(&posed.beams, posed.lever_arm_m, &posed.config)
        .with_context(|| format!("{}: calibration refused", recording.display()))?;
    let corrected = report
        .trajectory
        .as_ref()
        .and_then(|c| c.apply(&posed.beams));
    let odometry = calibrate_drive_odometry(&posed, corrected.as_deref())
        .ok()
        .map(|o| o.intrinsics());
    Ok((
        report,
        posed.lever_arm_m,
        posed.resting_roll_pitch_rad,
        odometry,
    ))
}

/// What one pass over a circle recording gives calibration.
struct PosedRecording {
    /// Every valid beam, posed at its own time.
    beams: Vec<PosedBeam>,
    /// The robot description's lever arm.
    lever_arm_m: [f64; 3],
    /// The calibration's settings, with the priors of the trajectory the beams were
    /// posed by.
    config: CalibrationConfig,
    /// The gyro odometry's figures, when the beams were posed by it.
    gyro_odometry: Option<GyroOdometryInfo>,
    /// The IMU's mean roll and pitch of the base over the drive: the chassis' resting
    /// attitude (a circle averages a floor's tilt out), rad.
    resting_roll_pitch_rad: Option<[f64; 2]>,
    /// The simulation's truth, if the recording carries it, and its true poses.
    truth: Option<SimulationTruth>,
    truth_poses: Vec<TruthPose>,
    /// Every wheel reading, in time order: the odometry calibration's wheel angles.
    wheels: Vec<WheelState>,
    /// The recording's nominal drive.
    drive: DiffDrive,
    /// The trajectory the beams were posed by (the gyro odometry's, with `/imu`).
    trajectory: Trajectory,
}

/// One pass over `recording`: the posed beams, and the truth to score them against.
/// The beams are posed by the gyro odometry (`calibrate::gyro_odometry`: the gyro's
/// heading, the wheels' distance) when the recording has `/imu`, by the EKF's trajectory
/// otherwise.
fn posed_beams(recording: &Path) -> anyhow::Result<PosedRecording> {
    let reader = RecordingReader::open(recording)?;
    let robot = reader.robot_description().with_context(|| {
        format!(
            "{}: no robot description (metadata record `scantwin.robot`)",
            recording.display()
        )
    })?;
    let truth = reader.truth();
    drop(reader);
    let mut truth_poses = Vec::new();
    let mut ekf_config = EkfConfig::from_robot(&robot);
    // The angles are solved relative to the floor-levelled base: planar poses, the
    // chassis' resting attitude folded into the mount (measured apart, below).
    ekf_config.imu_attitude = false;
    let base_from_imu = base_from_imu(&robot.imu);
    let mut resting = (0.0, 0.0, 0_u32);
    if let Some(start) = first_true_pose(recording)? {
        ekf_config.start_pose = start;
    }
    let mut ekf = Ekf::new(&robot, ekf_config);
    let mut trajectory = Trajectory::new();
    let mut scans = Vec::new();
    let mut gyro = Vec::new();
    let mut wheels = Vec::new();
    for message in RecordingReader::open(recording)? {
        match message? {
            Message::Scan(scan) => scans.push(scan),
            Message::TruthPose(pose) => truth_poses.push(pose),
            m @ (Message::Wheels(_) | Message::Imu(_)) => {
                match &m {
                    Message::Imu(imu) => {
                        gyro.push(GyroRate {
                            stamp_ns: imu.stamp_ns,
                            rate_rps: imu.angular_velocity_rps.z,
                        });
                        let (roll, pitch) = base_roll_pitch(&imu.orientation, &base_from_imu);
                        if roll.is_finite() && pitch.is_finite() {
                            resting = (resting.0 + roll, resting.1 + pitch, resting.2 + 1);
                        }
                    }
                    Message::Wheels(state) => wheels.push(*state),
                    _ => {}
                }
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
    let (config, gyro_odometry) = match gyro_odometry(&robot.drive, &wheels, &gyro, &trajectory) {
        Some((poses, info)) => {
            trajectory = Trajectory::new();
            for pose in poses {
                trajectory.push(pose);
            }
            (CalibrationConfig::for_gyro_odometry(&robot.imu), Some(info))
        }
        None => (CalibrationConfig::default(), None),
    };
    let beams: Vec<PosedBeam> = scans
        .iter()
        .flat_map(|scan| scan.valid_beams())
        .filter_map(|(_, angle_rad, range_m, stamp_ns)| {
            let pose = trajectory.pose_at(stamp_ns)?;
            // A turn in place (the odometry calibration's) shows the mount nothing a
            // circle does not, and turns the beams' timing into heading: left out.
            let window = MOUNT_TURN_WINDOW_NS;
            if let (Some(before), Some(after)) = (
                trajectory.pose_at(stamp_ns - window),
                trajectory.pose_at(stamp_ns + window),
            ) {
                let turned = wrap_angle(after.yaw_rad - before.yaw_rad).abs();
                let moved = (after.x_m - before.x_m).hypot(after.y_m - before.y_m);
                if turned > MOUNT_MIN_TURN_RAD && moved < MOUNT_MIN_RADIUS_M * turned {
                    return None;
                }
            }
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
    Ok(PosedRecording {
        beams,
        lever_arm_m: robot.lidar_mount.lever_arm_m,
        config,
        gyro_odometry,
        resting_roll_pitch_rad: (resting.2 > 0)
            .then(|| [resting.0, resting.1].map(|a| a / f64::from(resting.2))),
        truth,
        truth_poses,
        wheels,
        drive: robot.drive,
        trajectory,
    })
}

/// How `CAL.toml`'s and `CAL.json`'s angles are meant.
pub const MOUNT_CONVENTION: &str = "alpha/beta/gamma: the lidar relative to the floor-levelled base (planar poses; the chassis' resting roll and pitch folded in); resting_roll_pitch_rad: that resting attitude, measured by the IMU over the drive; map with 3D poses removes it (mount relative to the base)";

/// Beams posed while the base turns in place are left out of the mount solve: over
/// ±`MOUNT_TURN_WINDOW_NS` it turned more than `MOUNT_MIN_TURN_RAD` on an arc tighter
/// than `MOUNT_MIN_RADIUS_M` (the calibration circles' radii are 0.83 m and 1.8 m).
const MOUNT_TURN_WINDOW_NS: i64 = 100_000_000;
const MOUNT_MIN_TURN_RAD: f64 = 0.01;
const MOUNT_MIN_RADIUS_M: f64 = 0.3;

/// Above this yaw σ, rad, `calibrate` suggests a wider circle.
const YAW_ADVICE_SIGMA_RAD: f64 = 0.5e-3;

/// Most points of each cloud in CAL.rrd.
const RRD_POINTS: usize = 500_000;

/// Half-width of the deviation histograms, m, and their bin width.
const HISTOGRAM_HALF_WIDTH_M: f64 = 0.05;
const HISTOGRAM_BIN_M: f64 = 0.005;
/// Most points of the circle's cloud the surface check fits planes to.
const SURFACE_POINTS: usize = 200_000;

/// A large plane of the circle's cloud with one mount: how it lies against the scene's
/// plane of the same name (when the recording carries truth) and how its inliers
/// scatter about it (the paper's Fig. 9).
#[derive(Debug, Clone, serde::Serialize)]
pub struct SurfaceFit {
    /// The scene plane it is (`ceiling`, `wall_x_min`, …), if the recording has truth.
    pub name: Option<String>,
    /// Unit normal of the fitted plane.
    pub normal: [f64; 3],
    /// Angle between the fitted and the true normal, rad.
    pub normal_deviation_rad: Option<f64>,
    /// Inliers (within the RANSAC threshold).
    pub inliers: usize,
    /// RMS of the inliers' distances to the fitted plane, m.
    pub rms_m: f64,
    /// Counts of the signed inlier distances in bins of `bin_m` from `-half_width_m`.
    pub histogram: Vec<usize>,
}

/// RANSAC planes of the circle's cloud with the nominal and with the calibrated mount.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SurfacesBeforeAfter {
    /// Histogram bin width, m.
    pub bin_m: f64,
    /// The histograms span `[-half_width_m, half_width_m)`.
    pub half_width_m: f64,
    /// With the nominal mount.
    pub nominal: Vec<SurfaceFit>,
    /// With the calibrated mount.
    pub calibrated: Vec<SurfaceFit>,
}

/// The large planes of the circle's cloud before and after calibration (issue: the
/// before/after data of ceiling and walls).
fn surfaces_before_after(
    truth_planes: &[TruthPlane],
    beams: &[PosedBeam],
    lever_arm_m: [f64; 3],
    report: &CalibrationReport,
) -> anyhow::Result<SurfacesBeforeAfter> {
    let fits = |angles: scantwin_core::frames::MountAngles| -> anyhow::Result<Vec<SurfaceFit>> {
        let rotation = *angles.rotation().matrix();
        let lever = nalgebra::Vector3::from(lever_arm_m);
        let stride = beams.len().div_ceil(SURFACE_POINTS).max(1);
        let points: Vec<[f64; 3]> = beams
            .iter()
            .step_by(stride)
            .map(|b| {
                let p = b.point_in_world(&rotation, &lever);
                [p.x, p.y, p.z]
            })
            .collect();
        let set = PointSet::from_points(&points)?;
        let config = ExtractionConfig {
            ransac: RansacConfig {
                threshold_m: HISTOGRAM_HALF_WIDTH_M,
                ..RansacConfig::default()
            },
            min_inliers: (points.len() / 50).max(100),
            max_planes: 8,
        };
        let planes = extract_planes(&set, &config)?;
        let names = match_truth_planes(&planes, truth_planes, 0.2, 0.3);
        let bins = (2.0 * HISTOGRAM_HALF_WIDTH_M / HISTOGRAM_BIN_M).round() as usize;
        Ok(planes
            .iter()
            .zip(names)
            .map(|(fit, name)| {
                let truth = name.map(|t| &truth_planes[t]);
                let mut histogram = vec![0; bins];
                for &i in &fit.inliers {
                    let d = fit.plane.signed_distance_m(set.point_m(i));
                    let bin = ((d + HISTOGRAM_HALF_WIDTH_M) / HISTOGRAM_BIN_M).floor();
                    if (0.0..bins as f64).contains(&bin) {
                        histogram[bin as usize] += 1;
                    }
                }
                SurfaceFit {
                    name: truth.map(|t| t.name.clone()),
                    normal: fit.plane.normal,
                    normal_deviation_rad: truth.and_then(|t| {
                        let named = Plane::from_normal_and_point(t.normal, [0.0; 3])?;
                        let angle = fit.plane.angle_to_rad(&named);
                        Some(angle.min(std::f64::consts::PI - angle))
                    }),
                    inliers: fit.inliers.len(),
                    rms_m: fit.rms_m,
                    histogram,
                }
            })
            .collect())
    };
    Ok(SurfacesBeforeAfter {
        bin_m: HISTOGRAM_BIN_M,
        half_width_m: HISTOGRAM_HALF_WIDTH_M,
        nominal: fits(scantwin_core::frames::MountAngles::default())?,
        calibrated: fits(report.angles())?,
    })
}
