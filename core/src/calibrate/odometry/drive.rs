//! Tuples cut from a drive: the wheels' angles against a trajectory of the base that
//! does not come from the wheels.
//!
//! A robot whose only lidar scans vertically has no scan-matching egomotion. What
//! observes its motion apart from the wheels is the gyro (the heading, its bias
//! removed) and the mount calibration's trajectory solve against the room's planes
//! (`calibrate`'s drift correction: the positions re-integrated along the gyro's heading
//! at the distance scale the walls fix). That trajectory is the base's, so the "sensor"
//! of these tuples is the base itself and the calibration should find `ℓ = 0`.

use super::OdometryTuple;
use crate::frames::wrap_angle;
use crate::sensor::WheelState;
use crate::trajectory::Trajectory;

/// How a drive is cut into tuples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveTupleConfig {
    /// Each tuple spans the first wheel reading at least this long after its start, s.
    pub interval_s: f64,
    /// Intervals over which both wheels turned less than this are left out (the robot
    /// stood still: nothing to learn, and the noise estimate would count them), rad.
    pub min_wheel_rotation_rad: f64,
}

impl Default for DriveTupleConfig {
    /// One-second tuples; standing still below 0.05 rad of wheel (1.75 mm of a 35 mm
    /// wheel).
    fn default() -> Self {
        Self {
            interval_s: 1.0,
            min_wheel_rotation_rad: 0.05,
        }
    }
}

/// Cuts `wheels` (in time order) into consecutive intervals of at least
/// `config.interval_s`, each from one wheel reading to a later one, and pairs each
/// interval's wheel rotations with the base's motion `trajectory` gives over it: the
/// translation in the base's frame at the interval's start, the rotation summed
/// reading by reading (so a turn in place of more than π stays whole). Intervals the
/// trajectory does not cover, and those the robot stood still over, are left out.
pub fn drive_tuples(
    wheels: &[WheelState],
    trajectory: &Trajectory,
    config: &DriveTupleConfig,
) -> Vec<OdometryTuple> {
    let mut tuples = Vec::new();
    if !(config.interval_s.is_finite() && config.interval_s > 0.0) {
        return tuples;
    }
    let interval_ns = (config.interval_s * 1e9).round() as i64;
    let mut cursor = trajectory.cursor();
    let mut start = 0;
    while start < wheels.len() {
        let first = &wheels[start];
        let Some(origin) = cursor.pose_at(first.stamp_ns) else {
            start += 1;
            continue;
        };
        let mut turned = 0.0;
        let mut previous = origin.yaw_rad;
        let mut end = None;
        for (k, reading) in wheels.iter().enumerate().skip(start + 1) {
            let Some(pose) = cursor.pose_at(reading.stamp_ns) else {
                break;
            };
            turned += wrap_angle(pose.yaw_rad - previous);
            previous = pose.yaw_rad;
            if reading.stamp_ns - first.stamp_ns >= interval_ns {
                end = Some((k, pose));
                break;
            }
        }
        let Some((k, pose)) = end else { break };
        let last = &wheels[k];
        let interval_s = (last.stamp_ns - first.stamp_ns) as f64 * 1e-9;
        let left_rad = last.left_angle_rad - first.left_angle_rad;
        let right_rad = last.right_angle_rad - first.right_angle_rad;
        if left_rad.abs().max(right_rad.abs()) >= config.min_wheel_rotation_rad {
            let (dx, dy) = (pose.x_m - origin.x_m, pose.y_m - origin.y_m);
            let (sin, cos) = origin.yaw_rad.sin_cos();
            tuples.push(OdometryTuple {
                interval_s,
                left_rate_rps: left_rad / interval_s,
                right_rate_rps: right_rad / interval_s,
                sensor_motion: [cos * dx + sin * dy, -sin * dx + cos * dy, turned],
            });
        }
        start = k;
    }
    tuples
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::odometry::OdometryParameters;
    use crate::frames::PlanarPose;
    use crate::odometry::integrate_arc;
    use crate::trajectory::StampedPose;

    /// A drive at 50 Hz of wheel readings: each phase `(seconds, left rad/s, right
    /// rad/s)`, the base moved exactly as `truth`'s wheels say, its trajectory sampled
    /// at every reading.
    fn drive(
        truth: &OdometryParameters,
        phases: &[(f64, f64, f64)],
    ) -> (Vec<WheelState>, Trajectory) {
        let dt = 0.02;
        let mut wheels = Vec::new();
        let mut trajectory = Trajectory::new();
        let mut pose = PlanarPose::new(1.0, 2.0, 3.0);
        let (mut left, mut right, mut stamp_ns) = (0.0, 0.0, 0_i64);
        let mut push = |stamp_ns: i64, left: f64, right: f64, pose: PlanarPose| {
            wheels.push(WheelState {
                stamp_ns,
                left_angle_rad: left,
                right_angle_rad: right,
                left_rate_rps: 0.0,
                right_rate_rps: 0.0,
            });
            trajectory.push(StampedPose::exact(stamp_ns, pose));
        };
        push(stamp_ns, left, right, pose);
        for &(seconds, wl, wr) in phases {
            for _ in 0..(seconds / dt).round() as usize {
                let (vl, vr) = (
                    wl * truth.wheel_radius_left_m,
                    wr * truth.wheel_radius_right_m,
                );
                let v = 0.5 * (vl + vr);
                let omega = (vr - vl) / truth.wheel_separation_m;
                pose = integrate_arc(&pose, v, omega, dt);
                left += wl * dt;
                right += wr * dt;
                stamp_ns += 20_000_000;
                push(stamp_ns, left, right, pose);
            }
        }
        (wheels, trajectory)
    }

    fn truth() -> OdometryParameters {
        OdometryParameters {
            wheel_radius_left_m: 0.034475,
            wheel_radius_right_m: 0.03528,
            wheel_separation_m: 0.204,
            sensor_x_m: 0.0,
            sensor_y_m: 0.0,
            sensor_theta_rad: 0.0,
        }
    }

    /// Every tuple of an exact drive is what the true intrinsics predict for its wheel
    /// rotations, a turn in place of more than π included.
    #[test]
    fn tuples_of_an_exact_drive_match_the_model() {
        let truth = truth();
        let (wheels, trajectory) = drive(
            &truth,
            &[
                (3.0, 5.0, 6.0),
                (2.0, 0.0, 0.0),
                (1.0, -11.0, 11.0),
                (2.0, 4.0, 4.0),
            ],
        );
        let config = DriveTupleConfig {
            interval_s: 1.0,
            ..DriveTupleConfig::default()
        };
        let tuples = drive_tuples(&wheels, &trajectory, &config);
        // 8 s of drive in 1 s tuples, the 2 s standing still left out.
        assert_eq!(tuples.len(), 6);
        let turn = tuples
            .iter()
            .map(|t| t.sensor_motion[2].abs())
            .fold(0.0, f64::max);
        assert!(turn > std::f64::consts::PI, "{turn}");
        for t in &tuples {
            assert!((t.interval_s - 1.0).abs() < 1e-9);
            let predicted = truth.sensor_motion(t);
            for k in 0..3 {
                assert!(
                    (predicted[k] - t.sensor_motion[k]).abs() < 1e-9,
                    "{t:?}: {predicted:?}"
                );
            }
        }
    }

    /// A trajectory covering only part of the drive gives tuples only there.
    #[test]
    fn intervals_outside_the_trajectory_are_left_out() {
        let (wheels, full) = drive(&truth(), &[(6.0, 5.0, 6.0)]);
        let mut part = Trajectory::new();
        for pose in full.poses().filter(|p| p.stamp_ns >= 2_000_000_000) {
            part.push(*pose);
        }
        let tuples = drive_tuples(&wheels, &part, &DriveTupleConfig::default());
        assert_eq!(tuples.len(), 4);
        let nothing = drive_tuples(&wheels, &Trajectory::new(), &DriveTupleConfig::default());
        assert!(nothing.is_empty());
    }
}
