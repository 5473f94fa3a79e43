//! The plan follower: what the robot's own computer does.
//!
//! It sees only its encoders: every [`WheelState`] it publishes goes through core's
//! [`WheelOdometry`] (nominal wheel radius and track), and the pose it believes in is
//! steered along the planned legs. Whatever the encoders get wrong (slip, scale error)
//! therefore moves the *true* path away from the plan, as on the real robot.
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
use scantwin_core::odometry::{DiffDrive, WheelOdometry};
use scantwin_core::sensor::WheelState;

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
    odometry: WheelOdometry,
    /// Odometry heading, unwrapped.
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

    /// The pose the robot believes in (odometry).
    pub(crate) fn odometry_pose(&self) -> PlanarPose {
        self.odometry.pose()
    }

    /// Takes the robot's own encoder reading and returns the new command `(v, ω)`.
    pub(crate) fn update(&mut self, wheels: &WheelState) -> (f64, f64) {
        let before = self.odometry.pose().yaw_rad;
        let pose = self.odometry.update(wheels);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::expand;
    use scantwin_scenes::PlanSegment;

    const DRIVE: DiffDrive = DiffDrive {
        wheel_radius_m: 0.035,
        half_track_m: 0.1,
    };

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
