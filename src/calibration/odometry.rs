//! The odometry's intrinsics from the calibration drive: the wheels' angles against the
//! trajectory the mount was solved with.

use std::fmt;

use scantwin_core::calibrate::PosedBeam;
use scantwin_core::calibrate::odometry::{
    DriveTupleConfig, OdometryConfig, calibrate_odometry, drive_tuples,
};
use scantwin_core::frames::PlanarPose;
use scantwin_core::trajectory::{StampedPose, Trajectory};

use super::OdometryIntrinsics;
use super::posed::PosedRecording;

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
    pub fn intrinsics(&self) -> OdometryIntrinsics {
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
pub(super) fn calibrate_drive_odometry(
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

impl fmt::Display for OdometryReport {
    /// The odometry's table on the console.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let odometry = self;
        writeln!(
            f,
            "odometry: {} tuples of {} s ({} rejected), rotation condition {:.1}",
            odometry.tuples,
            odometry.tuple_interval_s,
            odometry.tuples_rejected,
            odometry.rotation_condition
        )?;
        let truth = odometry.from_true_poses;
        writeln!(
            f,
            "          nominal (m)   estimate (m)   σ (m)      off nominal{}",
            if truth.is_some() {
                "   from true poses (m)"
            } else {
                ""
            }
        )?;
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
            writeln!(
                f,
                "{name:<9} {nominal:>10.6}    {value:>10.6}     {sigma:.1e}    {:+6.3} %{}",
                (value / nominal - 1.0) * 100.0,
                truth.map_or(String::new(), |t| format!("      {:>10.6}", t[k]))
            )?;
        }
        Ok(())
    }
}
