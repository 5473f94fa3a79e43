//! Deskew against exact geometry: a synthetic push-broom scan of an axis-aligned box
//! room from a fast-turning robot (ray–plane intersections), then per-beam poses
//! against one pose per scan, and the whole streaming pipeline.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use scantwin_core::assemble::{
    Assembler, CloudErrorAccumulator, CloudPoint, Mapper, MapperConfig, PoseMode,
};
use scantwin_core::frames::{LidarMount, PlanarPose};
use scantwin_core::odometry::integrate_arc;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{ImuSample, LidarScan, Message, WheelState};
use scantwin_core::trajectory::{StampedPose, Trajectory};
use scantwin_core::truth::{BeamHits, TruthPose};

const MS: i64 = 1_000_000;
const ROOM_MIN: [f64; 3] = [-3.0, -2.5, 0.0];
const ROOM_MAX: [f64; 3] = [4.0, 3.0, 2.5];
/// Forward speed and a fast turn, rad/s.
const V_MPS: f64 = 0.2;
const OMEGA_RPS: f64 = 1.5;

fn true_pose(stamp_ns: i64) -> PlanarPose {
    integrate_arc(
        &PlanarPose::default(),
        V_MPS,
        OMEGA_RPS,
        stamp_ns as f64 * 1e-9,
    )
}

/// Where the ray from `origin` along `direction` leaves the room (from inside).
fn leave_room(origin: &Vector3<f64>, direction: &Vector3<f64>) -> f64 {
    let mut range = f64::INFINITY;
    for k in 0..3 {
        let bound = if direction[k] > 0.0 {
            ROOM_MAX[k]
        } else if direction[k] < 0.0 {
            ROOM_MIN[k]
        } else {
            continue;
        };
        range = range.min((bound - origin[k]) / direction[k]);
    }
    range
}

/// One X4 revolution (714 beams, 5 kHz) from the exact moving pose, and its true hits.
fn scan_of_room(stamp_ns: i64, mount: &LidarMount) -> (LidarScan, BeamHits) {
    let beams = 714;
    let mut scan = LidarScan {
        stamp_ns,
        angle_min_rad: -std::f32::consts::PI,
        angle_max_rad: std::f32::consts::PI,
        angle_increment_rad: std::f32::consts::TAU / beams as f32,
        time_increment_s: 2e-4,
        scan_time_s: 1.0 / 7.0,
        range_min_m: 0.12,
        range_max_m: 10.0,
        ranges_m: Vec::with_capacity(beams),
        intensities: Vec::new(),
        ..Default::default()
    };
    let mut hits = BeamHits {
        stamp_ns,
        hits_m: Vec::with_capacity(beams),
    };
    for i in 0..beams {
        let angle = f64::from(scan.angle_min_rad) + i as f64 * f64::from(scan.angle_increment_rad);
        let world_from_lidar =
            true_pose(scan.stamp_ns + (i as f64 * 2e-4_f32 as f64 * 1e9).round() as i64)
                .world_from_lidar(mount);
        let origin = world_from_lidar.translation.vector;
        let direction = world_from_lidar.rotation * Vector3::new(0.0, angle.cos(), angle.sin());
        let range = leave_room(&origin, &direction);
        scan.ranges_m.push(range as f32);
        let hit = origin + direction * f64::from(range as f32);
        hits.hits_m.push([hit.x, hit.y, hit.z]);
    }
    (scan, hits)
}

fn exact_trajectory(until_ns: i64) -> Trajectory {
    let mut trajectory = Trajectory::new();
    for k in 0..=until_ns / (10 * MS) + 1 {
        trajectory.push(StampedPose::exact(k * 10 * MS, true_pose(k * 10 * MS)));
    }
    trajectory
}

fn cloud_error_of(mode: PoseMode, mount: &LidarMount, scans: &[(LidarScan, BeamHits)]) -> f64 {
    let trajectory = exact_trajectory(1_000 * MS);
    let mut assembler = Assembler::new(*mount, mode);
    let mut error = CloudErrorAccumulator::new();
    for (index, (scan, hits)) in scans.iter().enumerate() {
        assembler.assemble_scan(index as u64, scan, &trajectory, &mut |p: CloudPoint| {
            error.add_with_hits(&p, hits)
        });
    }
    let Some(summary) = error.summary() else {
        panic!("no point scored");
    };
    assert_eq!(summary.count, 714 * scans.len() as u64);
    summary.rms_m
}

#[test]
fn per_beam_deskew_beats_one_pose_per_scan_on_a_fast_turn() {
    let mount = RobotDescription::default().lidar_mount;
    let scans: Vec<(LidarScan, BeamHits)> =
        (0..5).map(|k| scan_of_room(k * 143 * MS, &mount)).collect();
    let per_beam = cloud_error_of(PoseMode::PerBeam, &mount, &scans);
    let per_scan = cloud_error_of(PoseMode::PerScan, &mount, &scans);
    eprintln!("cloud RMS: per beam {per_beam:.6} m, one pose per scan {per_scan:.4} m");
    // Per-beam error is only the 10 ms pose interpolation and f32 ranges.
    assert!(per_beam < 1e-3, "{per_beam}");
    assert!(per_scan > 50.0 * per_beam, "{per_scan} vs {per_beam}");
}

/// The messages a driver would publish for the same drive: wheels at 50 Hz, IMU at
/// 100 Hz, each scan published when its last beam is in (so it arrives out of stamp
/// order), truth alongside.
fn recording(mount: &LidarMount, robot: &RobotDescription, duration_ns: i64) -> Vec<Message> {
    let (r, d) = (robot.drive.wheel_radius_m, robot.drive.half_track_m);
    let mut timed: Vec<(i64, Message)> = Vec::new();
    let mut t = 0;
    while t <= duration_ns {
        let s = t as f64 * 1e-9;
        let pose = true_pose(t);
        if t % (20 * MS) == 0 {
            timed.push((
                t,
                Message::Wheels(WheelState {
                    stamp_ns: t,
                    left_angle_rad: (V_MPS - OMEGA_RPS * d) * s / r,
                    right_angle_rad: (V_MPS + OMEGA_RPS * d) * s / r,
                    left_rate_rps: 0.0,
                    right_rate_rps: 0.0,
                }),
            ));
            timed.push((
                t,
                Message::TruthPose(TruthPose {
                    stamp_ns: t,
                    world_from_base: Isometry3::new(
                        Vector3::new(pose.x_m, pose.y_m, 0.0),
                        Vector3::z() * pose.yaw_rad,
                    ),
                }),
            ));
        }
        if t % (10 * MS) == 5 * MS {
            timed.push((
                t,
                Message::Imu(Box::new(ImuSample {
                    stamp_ns: t,
                    orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, pose.yaw_rad + 0.7),
                    orientation_covariance: [0.0; 9],
                    angular_velocity_rps: Vector3::new(0.0, 0.0, OMEGA_RPS),
                    angular_velocity_covariance: [0.0; 9],
                    linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
                    linear_acceleration_covariance: [0.0; 9],
                })),
            ));
        }
        if t % (143 * MS) == 30 * MS && t + 143 * MS < duration_ns {
            let (scan, hits) = scan_of_room(t, mount);
            let published_ns = scan.end_stamp_ns();
            timed.push((published_ns, Message::Scan(scan)));
            timed.push((published_ns, Message::TruthHits(hits)));
        }
        t += MS;
    }
    timed.sort_by_key(|(published_ns, _)| *published_ns);
    timed.into_iter().map(|(_, m)| m).collect()
}

#[test]
fn the_mapper_streams_a_recording_to_points_in_order_with_its_report() {
    let robot = RobotDescription::default();
    let mount = robot.lidar_mount;
    let messages = recording(&mount, &robot, 2_000 * MS);
    let scans = messages
        .iter()
        .filter(|m| matches!(m, Message::Scan(_)))
        .count() as u64;
    for mode in [PoseMode::PerBeam, PoseMode::PerScan] {
        let config = MapperConfig {
            pose_mode: mode,
            ..MapperConfig::from_robot(&robot)
        };
        let mut mapper = Mapper::new(&robot, config);
        let mut points = Vec::new();
        let mut most_poses_held = 0;
        for m in messages.iter().cloned() {
            mapper.push(m, &mut |p| points.push(p));
            most_poses_held = most_poses_held.max(mapper.trajectory().len());
        }
        let report = mapper.finish(&mut |p| points.push(p));
        eprintln!("{mode:?}: {report:#?}");
        assert_eq!(report.collator.dropped_late.total(), 0);
        assert_eq!(report.assembler.scans, scans);
        assert_eq!(report.assembler.beams_without_pose, 0);
        assert_eq!(points.len() as u64, scans * 714);
        assert_eq!(report.ekf.yaw.gated + report.ekf.gyro.gated, 0);
        // Bounded: the trajectory window covers about one scan, not the drive.
        assert!(most_poses_held < 60, "{most_poses_held}");
        // Points come out scan by scan, beam by beam.
        assert!(
            points
                .windows(2)
                .all(|w| (w[0].scan_index, w[0].beam_index) < (w[1].scan_index, w[1].beam_index))
        );
        let trajectory = report.trajectory_error.unwrap();
        // Exact sensors: what is left is the chord of the 20 ms truth interpolation.
        assert!(trajectory.rms_position_m < 1e-4, "{trajectory:?}");
        let cloud = report.cloud_error.unwrap();
        assert_eq!(cloud.count, scans * 714);
        match mode {
            PoseMode::PerBeam => assert!(cloud.rms_m < 1e-3, "{cloud:?}"),
            PoseMode::PerScan => assert!(cloud.rms_m > 0.05, "{cloud:?}"),
        }
    }
}
