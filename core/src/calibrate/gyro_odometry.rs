//! Dead reckoning for a calibration drive: the heading from the gyro alone, the distance
//! from the wheels alone.
//!
//! Over a calibration circle the filtered trajectory is a poor reference. On a constant
//! turn rate the filter cannot tell the gyro's bias from the wheels' scale, so its bias
//! estimate swings and its heading wanders by several mrad within seconds; its distance
//! scale moves as it learns the slip. Both errors look like a mount error to the
//! calibration. Each sensor alone has a simpler error over a minute:
//!
//! - the gyro's integral, less one constant bias, is off by a ramp `c t` (the bias the
//!   constant missed) plus the rate noise's random walk, `σ_ω / √rate` per √s (0.17
//!   mrad/√s for the HI219's 0.1°/s at 100 Hz);
//! - the wheels' distance at the nominal radius is off by the slip, a scale nearly
//!   constant on one floor.
//!
//! The calibration solves `c` and the scale with the mount, under priors from these
//! figures ([`super::CalibrationConfig::for_gyro_odometry`]). The bias removed first is
//! the slope of the gyro's turn against the filtered heading's, which the filter's yaw
//! readings tie to the world over the whole drive.

use nalgebra::Vector2;

use crate::frames::wrap_angle;
use crate::odometry::{DiffDrive, WheelOdometry};
use crate::sensor::WheelState;
use crate::trajectory::{StampedPose, Trajectory};

/// One gyro reading of the turn rate about the vertical.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroRate {
    /// Time, ns.
    pub stamp_ns: i64,
    /// Rate about z, rad/s.
    pub rate_rps: f64,
}

/// What [`gyro_odometry`] did.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GyroOdometryInfo {
    /// The constant bias removed from the gyro, rad/s.
    pub bias_rps: f64,
    /// Largest |gyro heading − filtered heading| over the drive, rad.
    pub largest_heading_change_rad: f64,
}

/// The gyro's running integral, sampled anywhere in time.
struct GyroIntegral<'a> {
    readings: &'a [GyroRate],
    /// `∫ω` up to each reading (trapezoids).
    integral: Vec<f64>,
}

impl<'a> GyroIntegral<'a> {
    fn new(readings: &'a [GyroRate]) -> Self {
        let mut integral = Vec::with_capacity(readings.len());
        let mut sum = 0.0;
        integral.push(sum);
        for w in readings.windows(2) {
            let dt = (w[1].stamp_ns - w[0].stamp_ns) as f64 * 1e-9;
            sum += 0.5 * (w[0].rate_rps + w[1].rate_rps) * dt;
            integral.push(sum);
        }
        Self { readings, integral }
    }

    /// `∫ω` up to `stamp_ns`, the rate linear between readings and held beyond them.
    fn at(&self, stamp_ns: i64) -> f64 {
        let g = self.readings;
        let i = g.partition_point(|r| r.stamp_ns <= stamp_ns);
        if i == 0 {
            return -(g[0].stamp_ns - stamp_ns) as f64 * 1e-9 * g[0].rate_rps;
        }
        let (a, sum) = (g[i - 1], self.integral[i - 1]);
        let dt = (stamp_ns - a.stamp_ns) as f64 * 1e-9;
        let Some(b) = g.get(i) else {
            return sum + dt * a.rate_rps;
        };
        let f = (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
        let rate = a.rate_rps + f * (b.rate_rps - a.rate_rps);
        sum + 0.5 * (a.rate_rps + rate) * dt
    }
}

/// One pose per wheel reading (both in time order): the heading
/// `θ̂(t₀) + ∫ω − b̂ (t − t₀)`, the wheels' distance along it at the nominal radius, from
/// the filtered pose at the first reading; roll and pitch are the filtered
/// trajectory's. `b̂` is the least-squares slope of `∫ω − Δθ̂` against the filtered
/// heading `θ̂`. `None` with fewer than two gyro or wheel readings, or no filtered pose
/// at the first wheel reading.
pub fn gyro_odometry(
    drive: &DiffDrive,
    wheels: &[WheelState],
    gyro: &[GyroRate],
    filtered: &Trajectory,
) -> Option<(Vec<StampedPose>, GyroOdometryInfo)> {
    if wheels.len() < 2 || gyro.len() < 2 {
        return None;
    }
    let integral = GyroIntegral::new(gyro);
    let t0 = wheels[0].stamp_ns;
    let first = filtered.pose_at(t0)?;
    let g0 = integral.at(t0);
    let seconds = |stamp_ns: i64| (stamp_ns - t0) as f64 * 1e-9;
    // The bias: the gyro's turn against the filtered heading's, unwrapped.
    let (mut tt, mut te) = (0.0, 0.0);
    let (mut turned, mut previous) = (0.0, first.yaw_rad);
    for pose in filtered.poses().filter(|p| p.stamp_ns >= t0) {
        turned += wrap_angle(pose.pose.yaw_rad - previous);
        previous = pose.pose.yaw_rad;
        let t = seconds(pose.stamp_ns);
        tt += t * t;
        te += t * (integral.at(pose.stamp_ns) - g0 - turned);
    }
    let bias_rps = if tt > 0.0 { te / tt } else { 0.0 };
    let heading_at =
        |stamp_ns: i64| first.yaw_rad + integral.at(stamp_ns) - g0 - bias_rps * seconds(stamp_ns);

    let odometry = WheelOdometry::new(*drive, first);
    let mut largest_heading_change_rad: f64 = 0.0;
    let mut poses = Vec::with_capacity(wheels.len());
    poses.push(StampedPose::exact(t0, first));
    let mut position = Vector2::new(first.x_m, first.y_m);
    let mut heading = first.yaw_rad;
    for w in wheels.windows(2) {
        let (distance, _) = odometry.increment(&w[0], &w[1]);
        let next = heading_at(w[1].stamp_ns);
        let along = 0.5 * (heading + next);
        position += distance * Vector2::new(along.cos(), along.sin());
        heading = next;
        let mut pose = filtered.pose_at(w[1].stamp_ns).unwrap_or(first);
        largest_heading_change_rad =
            largest_heading_change_rad.max(wrap_angle(heading - pose.yaw_rad).abs());
        pose.x_m = position.x;
        pose.y_m = position.y;
        pose.yaw_rad = wrap_angle(heading);
        poses.push(StampedPose::exact(w[1].stamp_ns, pose));
    }
    Some((
        poses,
        GyroOdometryInfo {
            bias_rps,
            largest_heading_change_rad,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::PlanarPose;

    const DRIVE: DiffDrive = DiffDrive::new(0.035, 0.1);

    /// A left circle of radius `r` at `v`: the true pose at `t`.
    fn truth(r: f64, v: f64, t: f64) -> PlanarPose {
        let phi = v * t / r;
        PlanarPose::new(r * phi.sin(), r * (1.0 - phi.cos()), phi)
    }

    fn ns(t: f64) -> i64 {
        (t * 1e9).round() as i64
    }

    /// Wheels slipping by `slip` (the encoders over-read), a gyro with a constant bias,
    /// and a filtered heading that wanders by ±5 mrad about the truth: the heading comes
    /// back within the bias left by the filter's slope (none here: the wander has no
    /// trend), and the path is the true one scaled by the slip.
    #[test]
    fn the_gyro_heading_and_wheel_distance_replace_the_filtered_ones() {
        let (r, v, seconds, slip, bias) = (0.83, 0.2, 26.0, 0.05, 8e-4);
        let omega = v / r;
        let wheels: Vec<WheelState> = (0..=(seconds * 50.0) as usize)
            .map(|i| {
                let t = i as f64 / 50.0;
                let (left, right) = DRIVE.wheel_speeds(v, omega);
                let scale = (1.0 + slip) * t / DRIVE.wheel_radius_m;
                WheelState {
                    stamp_ns: ns(t),
                    left_angle_rad: left * scale,
                    right_angle_rad: right * scale,
                    left_rate_rps: 0.0,
                    right_rate_rps: 0.0,
                }
            })
            .collect();
        let gyro: Vec<GyroRate> = (0..=(seconds * 100.0) as usize)
            .map(|i| GyroRate {
                stamp_ns: ns(i as f64 / 100.0),
                rate_rps: omega + bias,
            })
            .collect();
        let mut filtered = Trajectory::new();
        for i in 0..=(seconds * 20.0) as usize {
            let t = i as f64 / 20.0;
            let mut pose = truth(r, v, t);
            pose.yaw_rad += 5e-3 * (2.0 * t).sin();
            filtered.push(StampedPose::exact(ns(t), pose));
        }
        let (poses, info) = gyro_odometry(&DRIVE, &wheels, &gyro, &filtered).unwrap();
        assert_eq!(poses.len(), wheels.len());
        // The wander's slope against t over the drive is < 0.1 mrad/s.
        assert!((info.bias_rps - bias).abs() < 1e-4, "{info:?}");
        assert!(info.largest_heading_change_rad > 4e-3, "{info:?}");
        let slope_error = (info.bias_rps - bias).abs();
        for p in &poses {
            let t = p.stamp_ns as f64 * 1e-9;
            let want = truth(r, v, t);
            let heading_error = wrap_angle(p.pose.yaw_rad - want.yaw_rad).abs();
            assert!(
                heading_error <= slope_error * t + 1e-9,
                "{t}: {heading_error}"
            );
            // The distance scaled by the slip: on the circle about the same centre,
            // radius and arc both (1 + slip) times the truth's, to what the heading's
            // error moves the path sideways.
            let scaled = truth(r * (1.0 + slip), v * (1.0 + slip), t);
            let off = (p.pose.x_m - scaled.x_m).hypot(p.pose.y_m - scaled.y_m);
            let bound = (1.0 + slip) * v * slope_error * t * t / 2.0 + 1e-6;
            assert!(off < bound, "{t}: {off} m");
        }
    }

    #[test]
    fn too_few_readings_give_none() {
        let filtered = Trajectory::new();
        assert!(gyro_odometry(&DRIVE, &[], &[], &filtered).is_none());
    }
}
