//! One pass over a calibration drive: every valid beam posed at its own time by the gyro
//! odometry (or the EKF without `/imu`), the chassis' resting attitude, the wheels, and
//! the truth to score against.

use std::path::Path;

use anyhow::Context;
use scantwin_core::calibrate::{
    CalibrationConfig, GyroOdometryInfo, GyroRate, PosedBeam, gyro_odometry,
};
use scantwin_core::ekf::{Ekf, EkfConfig, base_from_imu, base_roll_pitch};
use scantwin_core::frames::{beam_point_in_lidar, wrap_angle};
use scantwin_core::odometry::DiffDrive;
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::{Message, WheelState};
use scantwin_core::trajectory::Trajectory;
use scantwin_core::truth::{SimulationTruth, TruthPose};

use crate::mapping::first_true_pose;

/// Beams posed while the base turns in place are left out of the mount solve: over
/// ±`MOUNT_TURN_WINDOW_NS` it turned more than `MOUNT_MIN_TURN_RAD` on an arc tighter
/// than `MOUNT_MIN_RADIUS_M` (the calibration circles' radii are 0.83 m and 1.8 m).
const MOUNT_TURN_WINDOW_NS: i64 = 100_000_000;
const MOUNT_MIN_TURN_RAD: f64 = 0.01;
const MOUNT_MIN_RADIUS_M: f64 = 0.3;

/// What one pass over a circle recording gives calibration.
pub(super) struct PosedRecording {
    /// Every valid beam, posed at its own time.
    pub(super) beams: Vec<PosedBeam>,
    /// The robot description's lever arm.
    pub(super) lever_arm_m: [f64; 3],
    /// The calibration's settings, with the priors of the trajectory the beams were
    /// posed by.
    pub(super) config: CalibrationConfig,
    /// The gyro odometry's figures, when the beams were posed by it.
    pub(super) gyro_odometry: Option<GyroOdometryInfo>,
    /// The IMU's mean roll and pitch of the base over the drive: the chassis' resting
    /// attitude (a circle averages a floor's tilt out), rad.
    pub(super) resting_roll_pitch_rad: Option<[f64; 2]>,
    /// The simulation's truth, if the recording carries it, and its true poses.
    pub(super) truth: Option<SimulationTruth>,
    pub(super) truth_poses: Vec<TruthPose>,
    /// Every wheel reading, in time order: the odometry calibration's wheel angles.
    pub(super) wheels: Vec<WheelState>,
    /// The recording's nominal drive.
    pub(super) drive: DiffDrive,
    /// The trajectory the beams were posed by (the gyro odometry's, with `/imu`).
    pub(super) trajectory: Trajectory,
}

/// One pass over `recording`: the posed beams, and the truth to score them against.
/// The beams are posed by the gyro odometry (`calibrate::gyro_odometry`: the gyro's
/// heading, the wheels' distance) when the recording has `/imu`, by the EKF's trajectory
/// otherwise.
pub(super) fn posed_beams(recording: &Path) -> anyhow::Result<PosedRecording> {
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
