//! The plan follower: what the robot's own computer does.
//!
//! It sees only its own sensors: every [`WheelState`] it publishes moves the pose it
//! believes in by the arc core's [`WheelOdometry`] computes (nominal wheel radius and
//! track), and that pose is steered along the planned legs. Whatever the sensors get
//! wrong therefore moves the *true* path away from the plan, as on the real robot.
//!
//! Heading ([`ControllerConfig::imu_heading`], default on): a robot of this kind holds
//! its heading with the IMU, since a left/right encoder scale difference of 0.15 %
//! alone curves a wheel-odometry straight by ≈ 1 m after 16 m. The wheels give the
//! distance of each arc, the IMU its turn: per IMU sample (the noisy reading the robot
//! publishes) the heading advances by the gyro rate and is pulled toward the yaw
//! reading by `α = Δt/(τ + Δt)` of the difference (a first-order complementary filter,
//! τ = [`ControllerConfig::imu_heading_time_constant_s`]: the yaw's white noise is
//! smoothed, the gyro's bias leaves only `b·τ`); at a wheel reading the latest heading
//! is carried to its stamp with the gyro rate. Its zero is the mean of `IMU heading −
//! odometry heading` over [`ControllerConfig::imu_align_s`] after the filter settled
//! (3τ, during which the heading is the odometry's). Wheel slip then no longer turns
//! the robot; only the IMU's yaw drift does. Off, or without IMU samples (e.g. `record
//! --drive` without feeding them), the heading is wheel odometry alone.
//!
//! Per control tick it computes a body velocity `(v, ω)`:
//! - straight: `v` from a trapezoid (cruise, then `v ≤ √(2·a·remaining)`), and
//!   `ω = k_θ·e_θ − k_y·v·e_y` (heading and cross-track error);
//! - turn in place: `ω` from the same trapezoid on the remaining angle;
//! - arc: `v` on the remaining arc length, `ω = v·κ + k_θ·e_θ − k_y·v·e_y` with the
//!   heading error to the tangent and the radial error as cross-track error;
//! - hold: zero.
//!
//! then limits the change of `v` and `ω` per tick (acceleration limits: no wheel hop).

use scantwin_core::frames::{PlanarPose, wrap_angle};
use scantwin_core::odometry::{DiffDrive, WheelOdometry, integrate_arc};
use scantwin_core::sensor::{ImuSample, WheelState};

use crate::config::ControllerConfig;
use crate::plan::{Leg, PlanPose, arc_center};

/// Follows the legs of a plan on odometry.
#[derive(Debug, Clone)]
pub(crate) struct Controller {
    config: ControllerConfig,
    legs: Vec<Leg>,
    leg: usize,
    /// Time spent in the current leg, s (for holds).
    leg_elapsed_s: f64,
    /// The wheel increments' arithmetic (nominal geometry).
    odometry: WheelOdometry,
    /// The pose the robot believes in.
    pose: PlanarPose,
    last_wheels: Option<WheelState>,
    /// The heading of wheel odometry alone, unwrapped.
    odometry_yaw_rad: f64,
    /// The IMU's yaw, for the heading.
    imu: ImuHeading,
    /// The believed heading, unwrapped.
    yaw_unwrapped_rad: f64,
    /// Polar angle of the robot about the current arc's centre, unwrapped.
    arc_phi_rad: Option<f64>,
    /// The last command `(v, ω)`.
    command: (f64, f64),
    last_stamp_ns: Option<i64>,
}

impl Controller {
    /// A controller at the start of the plan; odometry starts at the planned start.
    pub(crate) fn new(
        config: ControllerConfig,
        drive: DiffDrive,
        legs: Vec<Leg>,
        start: PlanPose,
    ) -> Self {
        let pose = PlanarPose::new(start.x_m, start.y_m, start.yaw_rad);
        Self {
            config,
            legs,
            leg: 0,
            leg_elapsed_s: 0.0,
            odometry: WheelOdometry::new(drive, pose),
            pose,
            last_wheels: None,
            odometry_yaw_rad: start.yaw_rad,
            imu: ImuHeading::new(&config),
            yaw_unwrapped_rad: start.yaw_rad,
            arc_phi_rad: None,
            command: (0.0, 0.0),
            last_stamp_ns: None,
        }
    }

    /// Whether every leg is done.
    pub(crate) fn is_done(&self) -> bool {
        self.leg >= self.legs.len()
    }

    /// The pose the robot believes in (wheel odometry, heading fused with the IMU's
    /// when [`ControllerConfig::imu_heading`] is on).
    pub(crate) fn odometry_pose(&self) -> PlanarPose {
        self.pose
    }

    /// Takes one of the robot's own IMU samples (used for the heading when
    /// [`ControllerConfig::imu_heading`] is on; give them in time order).
    pub(crate) fn update_imu(&mut self, imu: &ImuSample) {
        if self.config.imu_heading {
            self.imu.push(imu);
        }
    }

    /// Takes the robot's own encoder reading and returns the new command `(v, ω)`.
    pub(crate) fn update(&mut self, wheels: &WheelState) -> (f64, f64) {
        let before = self.pose.yaw_rad;
        if let Some(last) = self.last_wheels {
            let (ds, dtheta) = self.odometry.increment(&last, wheels);
            self.odometry_yaw_rad += dtheta;
            // With the IMU's heading, the arc turns by its change instead.
            let dtheta = match self.imu.heading_at(wheels.stamp_ns, self.odometry_yaw_rad) {
                Some(heading) => wrap_angle(heading - self.pose.yaw_rad),
                None => dtheta,
            };
            let pose = integrate_arc(&self.pose, ds, dtheta, 1.0);
            self.pose = pose;
        }
        self.last_wheels = Some(*wheels);
        let pose = self.pose;
        self.yaw_unwrapped_rad += wrap_angle(pose.yaw_rad - before);
        let dt_s = match self.last_stamp_ns {
            Some(last) => (wheels.stamp_ns - last) as f64 * 1e-9,
            None => 0.0,
        };
        self.last_stamp_ns = Some(wheels.stamp_ns);
        let target = self.target(&pose, dt_s);
        let limit = |now: f64, want: f64, rate: f64| {
            let step = rate * dt_s;
            now + (want - now).clamp(-step, step)
        };
        let (v, w) = self.command;
        self.command = (
            limit(v, target.0, self.config.max_accel_mps2),
            limit(w, target.1, self.config.max_angular_accel_rps2),
        );
        self.command
    }

    /// The unlimited command for this pose; advances through finished legs.
    fn target(&mut self, pose: &PlanarPose, dt_s: f64) -> (f64, f64) {
        self.leg_elapsed_s += dt_s;
        while let Some(leg) = self.legs.get(self.leg).copied() {
            if let Some(command) = self.follow(&leg, pose) {
                return command;
            }
            self.leg += 1;
            self.leg_elapsed_s = 0.0;
            self.arc_phi_rad = None;
        }
        (0.0, 0.0)
    }

    /// The command on this leg, or `None` when it is done.
    fn follow(&mut self, leg: &Leg, pose: &PlanarPose) -> Option<(f64, f64)> {
        let c = self.config;
        // Speed allowed with `remaining` left to stop in, under `accel`.
        let profile = |remaining: f64, cruise: f64, accel: f64| {
            cruise.min((2.0 * 0.8 * accel * remaining.max(0.0)).sqrt())
        };
        match *leg {
            Leg::Line {
                start,
                distance_m,
                speed_mps,
            } => {
                let sign = distance_m.signum();
                let (s, co) = start.yaw_rad.sin_cos();
                let (dx, dy) = (pose.x_m - start.x_m, pose.y_m - start.y_m);
                let along = dx * co + dy * s;
                let lateral = co * dy - s * dx;
                let remaining = distance_m.abs() - sign * along;
                if remaining <= c.position_tolerance_m {
                    return None;
                }
                let v = sign * profile(remaining, speed_mps, c.max_accel_mps2);
                let heading_error = wrap_angle(start.yaw_rad - pose.yaw_rad);
                Some((
                    v,
                    c.heading_gain * heading_error - c.lateral_gain * v * lateral,
                ))
            }
            Leg::Rotate {
                start,
                angle_rad,
                rate_rps,
            } => {
                let sign = angle_rad.signum();
                let goal = start.yaw_rad + angle_rad;
                let remaining = sign * (goal - self.yaw_unwrapped_rad);
                if remaining <= c.heading_tolerance_rad {
                    return None;
                }
                Some((
                    0.0,
                    sign * profile(remaining, rate_rps, c.max_angular_accel_rps2),
                ))
            }
            Leg::Arc {
                start,
                radius_m,
                angle_rad,
                speed_mps,
            } => {
                let sign = angle_rad.signum();
                let (cx, cy) = arc_center(&start, radius_m, angle_rad);
                let phi0 = (start.y_m - cy).atan2(start.x_m - cx);
                let phi_now = (pose.y_m - cy).atan2(pose.x_m - cx);
                let phi = match self.arc_phi_rad {
                    Some(prev) => prev + wrap_angle(phi_now - prev),
                    None => phi0 + wrap_angle(phi_now - phi0),
                };
                self.arc_phi_rad = Some(phi);
                let remaining = radius_m * (angle_rad.abs() - sign * (phi - phi0));
                if remaining <= c.position_tolerance_m {
                    return None;
                }
                let v = profile(remaining, speed_mps, c.max_accel_mps2);
                let rho = (pose.x_m - cx).hypot(pose.y_m - cy);
                let lateral = sign * (radius_m - rho);
                let tangent = phi_now + sign * std::f64::consts::FRAC_PI_2;
                let heading_error = wrap_angle(tangent - pose.yaw_rad);
                Some((
                    v,
                    sign * v / radius_m + c.heading_gain * heading_error
                        - c.lateral_gain * v * lateral,
                ))
            }
            Leg::Hold { duration_s, .. } => (self.leg_elapsed_s < duration_s).then_some((0.0, 0.0)),
        }
    }
}

/// The IMU's heading: its yaw readings filtered with its gyro (first-order
/// complementary filter), carried to a stamp by the gyro, its zero aligned with the
/// odometry heading at the start.
#[derive(Debug, Clone, Copy)]
struct ImuHeading {
    time_constant_s: f64,
    align_s: f64,
    /// The latest sample: stamp, filtered heading (the IMU's own zero, unwrapped), rate.
    latest: Option<(i64, f64, f64)>,
    /// Stamp of the first sample.
    first_stamp_ns: i64,
    /// Sum and count of `heading − odometry heading` during the alignment.
    offset_sum_rad: f64,
    offset_count: u32,
    /// The latest `heading − odometry heading` (the zero before the alignment starts).
    offset_latest_rad: f64,
}

/// An IMU sample older than this at a wheel reading is not used, ns.
const IMU_MAX_AGE_NS: i64 = 100_000_000;

impl ImuHeading {
    fn new(config: &ControllerConfig) -> Self {
        Self {
            time_constant_s: config.imu_heading_time_constant_s,
            align_s: config.imu_align_s,
            latest: None,
            first_stamp_ns: 0,
            offset_sum_rad: 0.0,
            offset_count: 0,
            offset_latest_rad: 0.0,
        }
    }

    fn push(&mut self, imu: &ImuSample) {
        let yaw = imu.roll_pitch_yaw_rad().2;
        let rate = imu.angular_velocity_rps.z;
        if !(yaw.is_finite() && rate.is_finite()) {
            return;
        }
        let heading = match self.latest {
            Some((stamp, _, _)) if imu.stamp_ns <= stamp => return,
            Some((stamp, heading, last_rate)) => {
                let dt_s = (imu.stamp_ns - stamp) as f64 * 1e-9;
                let predicted = heading + 0.5 * (rate + last_rate) * dt_s;
                let alpha = dt_s / (self.time_constant_s + dt_s);
                predicted + alpha * wrap_angle(yaw - predicted)
            }
            None => {
                self.first_stamp_ns = imu.stamp_ns;
                yaw
            }
        };
        self.latest = Some((imu.stamp_ns, heading, rate));
    }

    /// The IMU's heading at `stamp_ns` in the odometry's frame, given the odometry
    /// heading then. For the first three time constants it is the odometry heading
    /// (the filter is still converging); the zero is then the mean difference over the
    /// next `align_s`.
    fn heading_at(&mut self, stamp_ns: i64, odometry_yaw_rad: f64) -> Option<f64> {
        let (stamp, heading, rate) = self.latest?;
        let age_ns = stamp_ns - stamp;
        if !(0..=IMU_MAX_AGE_NS).contains(&age_ns) {
            return None;
        }
        let heading_now = heading + rate * age_ns as f64 * 1e-9;
        let since_first_s = (stamp_ns - self.first_stamp_ns) as f64 * 1e-9;
        let settle_s = 3.0 * self.time_constant_s;
        if since_first_s <= settle_s + self.align_s {
            self.offset_latest_rad = heading_now - odometry_yaw_rad;
            if since_first_s > settle_s {
                self.offset_sum_rad += self.offset_latest_rad;
                self.offset_count += 1;
            }
        }
        let offset = match self.offset_count {
            0 => self.offset_latest_rad,
            n => self.offset_sum_rad / f64::from(n),
        };
        Some(heading_now - offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::expand;
    use scantwin_scenes::PlanSegment;

    const DRIVE: DiffDrive = DiffDrive::new(0.035, 0.1);

    /// An ideal robot: wheels do exactly what the controller asks.
    fn drive_ideally(segments: &[PlanSegment]) -> (Controller, PlanPose, f64) {
        let legs = expand(PlanPose::default(), segments);
        let end = legs.last().map(Leg::end).unwrap_or_default();
        let mut controller = Controller::new(
            ControllerConfig::default(),
            DRIVE,
            legs,
            PlanPose::default(),
        );
        let (mut left, mut right) = (0.0, 0.0);
        let dt = 0.02;
        let mut t = 0.0;
        for i in 0..200_000_i64 {
            let (v, w) = controller.update(&WheelState {
                stamp_ns: i * 20_000_000,
                left_angle_rad: left,
                right_angle_rad: right,
                ..Default::default()
            });
            if controller.is_done() {
                break;
            }
            let (l, r) = DRIVE.wheel_rates(v, w);
            left += l * dt;
            right += r * dt;
            t += dt;
        }
        (controller, end, t)
    }

    #[test]
    fn ideal_robot_closes_every_kind_of_leg() {
        let (controller, end, t) = drive_ideally(&[
            PlanSegment::Straight {
                distance_m: 1.0,
                speed_mps: 0.2,
            },
            PlanSegment::Turn {
                angle_deg: 180.0,
                rate_dps: 30.0,
            },
            PlanSegment::Arc {
                radius_m: 0.83,
                angle_deg: -270.0,
                speed_mps: 0.2,
            },
            PlanSegment::Straight {
                distance_m: -0.5,
                speed_mps: 0.1,
            },
            PlanSegment::Wait { duration_s: 1.0 },
        ]);
        assert!(controller.is_done(), "not done after {t} s");
        let pose = controller.odometry_pose();
        let gap = (pose.x_m - end.x_m).hypot(pose.y_m - end.y_m);
        assert!(gap < 0.005, "end {pose:?} vs planned {end:?}");
        assert!(wrap_angle(pose.yaw_rad - end.yaw_rad).abs() < 0.01);
    }
}
