//! The motion plan as an ideal trajectory: constant-twist legs, exact poses.
//!
//! [`RobotPlan::trajectory`] expands the plan into legs of constant linear speed `v`
//! and turn rate `ω`: a straight is `(±speed, 0)`, a turn in place `(0, ±rate)`, an arc
//! `(speed, ±speed/radius)`, a circle one arc of `turns · 360°`, waypoints a turn toward
//! each point followed by a straight to it, a wait `(0, 0)`. Speed changes are
//! instantaneous: this is the *planned* motion the simulator's controller follows, not
//! the motion the robot achieves.

use scantwin_core::frames::{PlanarPose, wrap_angle};

use crate::plan::{PlanSegment, StartPose, TurnDirection};
use crate::scene::RobotPlan;

/// Below this a turn or a straight of a waypoint leg is skipped, rad or m.
const NEGLIGIBLE: f64 = 1e-9;

/// A commanded body velocity: forward speed and turn rate (positive: left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Forward speed, m/s (negative: backwards).
    pub v_mps: f64,
    /// Turn rate about z, rad/s (positive: counter-clockwise seen from above).
    pub omega_rad_s: f64,
}

/// One constant-twist piece of a [`Trajectory`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// Index of the plan segment it comes from (in `robot.plan`).
    pub segment: usize,
    /// When the leg starts, s after the start of the plan.
    pub start_s: f64,
    /// How long it lasts, s (> 0).
    pub duration_s: f64,
    /// The pose at its start (yaw unwrapped: continuous over the whole plan).
    pub start: PlanarPose,
    /// Its constant twist.
    pub twist: Twist,
}

impl Leg {
    /// The pose `elapsed_s` after the leg's start (exact integration of a constant
    /// twist; yaw unwrapped).
    pub fn pose_after(&self, elapsed_s: f64) -> PlanarPose {
        let Twist { v_mps, omega_rad_s } = self.twist;
        let theta0 = self.start.yaw_rad;
        let theta1 = theta0 + omega_rad_s * elapsed_s;
        let (dx, dy) = if omega_rad_s.abs() < 1e-12 {
            let d = v_mps * elapsed_s;
            (d * theta0.cos(), d * theta0.sin())
        } else {
            let r = v_mps / omega_rad_s;
            (
                r * (theta1.sin() - theta0.sin()),
                -r * (theta1.cos() - theta0.cos()),
            )
        };
        PlanarPose::new(self.start.x_m + dx, self.start.y_m + dy, theta1)
    }

    /// Distance driven by the centre of motion over the whole leg, m.
    pub fn length_m(&self) -> f64 {
        self.twist.v_mps.abs() * self.duration_s
    }
}

/// The planned motion: legs of constant twist, back to back from t = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    start: PlanarPose,
    legs: Vec<Leg>,
}

impl Trajectory {
    /// The legs, in order.
    pub fn legs(&self) -> &[Leg] {
        &self.legs
    }

    /// Total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.legs.last().map_or(0.0, |l| l.start_s + l.duration_s)
    }

    /// Total distance driven by the centre of motion, m (turns in place add nothing).
    pub fn length_m(&self) -> f64 {
        self.legs.iter().map(Leg::length_m).sum()
    }

    /// The leg running at `time_s`, if any (none before 0 or after the end).
    fn leg_at(&self, time_s: f64) -> Option<&Leg> {
        let index = self
            .legs
            .partition_point(|l| l.start_s + l.duration_s <= time_s);
        self.legs.get(index).filter(|l| time_s >= l.start_s)
    }

    /// The planned pose at `time_s` (the start before 0, the end after the end), yaw
    /// wrapped to (−π, π].
    pub fn pose_at(&self, time_s: f64) -> PlanarPose {
        let mut pose = if time_s <= 0.0 {
            self.start
        } else if let Some(leg) = self.leg_at(time_s) {
            leg.pose_after(time_s - leg.start_s)
        } else {
            self.end_pose_unwrapped()
        };
        pose.yaw_rad = wrap_angle(pose.yaw_rad);
        pose
    }

    /// The commanded twist at `time_s` (zero before the start and after the end).
    pub fn twist_at(&self, time_s: f64) -> Twist {
        self.leg_at(time_s).map_or_else(Twist::default, |l| l.twist)
    }

    /// The pose at the end of the plan, yaw wrapped to (−π, π].
    pub fn end_pose(&self) -> PlanarPose {
        let mut pose = self.end_pose_unwrapped();
        pose.yaw_rad = wrap_angle(pose.yaw_rad);
        pose
    }

    fn end_pose_unwrapped(&self) -> PlanarPose {
        self.legs
            .last()
            .map_or(self.start, |l| l.pose_after(l.duration_s))
    }
}

impl StartPose {
    /// The start as a level planar pose (yaw in radians).
    pub fn to_pose(&self) -> PlanarPose {
        PlanarPose::new(self.x_m, self.y_m, self.yaw_deg.to_radians())
    }
}

impl RobotPlan {
    /// The plan as a [`Trajectory`] of constant-twist legs.
    ///
    /// Expects a validated plan (speeds and rates > 0); segments that would last no
    /// time (zero distance or angle) give no leg.
    ///
    /// ```
    /// let scene = scantwin_scenes::builtin("calibration").unwrap().unwrap();
    /// let trajectory = scene.robot.trajectory();
    /// let circumference_m = 2.0 * std::f64::consts::PI * 0.83;
    /// assert!((trajectory.length_m() - circumference_m).abs() < 1e-9);
    /// ```
    pub fn trajectory(&self) -> Trajectory {
        let start = self.start.to_pose();
        let mut builder = Builder {
            pose: start,
            time_s: 0.0,
            legs: Vec::new(),
        };
        for (segment, step) in self.plan.iter().enumerate() {
            builder.push_segment(segment, step);
        }
        Trajectory {
            start,
            legs: builder.legs,
        }
    }
}

struct Builder {
    pose: PlanarPose,
    time_s: f64,
    legs: Vec<Leg>,
}

impl Builder {
    fn push(&mut self, segment: usize, duration_s: f64, v_mps: f64, omega_rad_s: f64) {
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return;
        }
        let leg = Leg {
            segment,
            start_s: self.time_s,
            duration_s,
            start: self.pose,
            twist: Twist { v_mps, omega_rad_s },
        };
        self.pose = leg.pose_after(duration_s);
        self.time_s += duration_s;
        self.legs.push(leg);
    }

    fn push_segment(&mut self, segment: usize, step: &PlanSegment) {
        match *step {
            PlanSegment::Straight {
                distance_m,
                speed_mps,
            } => self.push(
                segment,
                distance_m.abs() / speed_mps,
                speed_mps.copysign(distance_m),
                0.0,
            ),
            PlanSegment::Turn {
                angle_deg,
                rate_dps,
            } => self.push(
                segment,
                angle_deg.abs() / rate_dps,
                0.0,
                rate_dps.to_radians().copysign(angle_deg),
            ),
            PlanSegment::Arc {
                radius_m,
                angle_deg,
                speed_mps,
            } => self.push(
                segment,
                radius_m * angle_deg.to_radians().abs() / speed_mps,
                speed_mps,
                (speed_mps / radius_m).copysign(angle_deg),
            ),
            PlanSegment::Circle {
                radius_m,
                speed_mps,
                turns,
                direction,
            } => {
                let sign = match direction {
                    TurnDirection::Left => 1.0,
                    TurnDirection::Right => -1.0,
                };
                self.push(
                    segment,
                    radius_m * std::f64::consts::TAU * turns / speed_mps,
                    speed_mps,
                    sign * speed_mps / radius_m,
                );
            }
            PlanSegment::Waypoints {
                ref points_m,
                speed_mps,
                rate_dps,
            } => {
                for point in points_m {
                    let (dx, dy) = (point[0] - self.pose.x_m, point[1] - self.pose.y_m);
                    let distance_m = dx.hypot(dy);
                    if distance_m < NEGLIGIBLE {
                        continue;
                    }
                    let turn_rad = wrap_angle(dy.atan2(dx) - self.pose.yaw_rad);
                    if turn_rad.abs() > NEGLIGIBLE {
                        let rate_rad_s = rate_dps.to_radians();
                        self.push(
                            segment,
                            turn_rad.abs() / rate_rad_s,
                            0.0,
                            rate_rad_s.copysign(turn_rad),
                        );
                    }
                    self.push(segment, distance_m / speed_mps, speed_mps, 0.0);
                }
            }
            PlanSegment::Wait { duration_s } => self.push(segment, duration_s, 0.0, 0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn plan(start: StartPose, plan: Vec<PlanSegment>) -> RobotPlan {
        RobotPlan {
            start,
            plan,
            description: None,
        }
    }

    const ORIGIN: StartPose = StartPose {
        x_m: 0.0,
        y_m: 0.0,
        yaw_deg: 0.0,
    };

    #[test]
    fn straight_then_left_turn_then_straight() {
        let t = plan(
            ORIGIN,
            vec![
                PlanSegment::Straight {
                    distance_m: 2.0,
                    speed_mps: 0.5,
                },
                PlanSegment::Turn {
                    angle_deg: 90.0,
                    rate_dps: 45.0,
                },
                PlanSegment::Straight {
                    distance_m: 1.0,
                    speed_mps: 0.5,
                },
            ],
        )
        .trajectory();
        assert_eq!(t.legs().len(), 3);
        assert!((t.duration_s() - 8.0).abs() < 1e-12);
        assert!((t.length_m() - 3.0).abs() < 1e-12);
        let end = t.end_pose();
        assert!((end.x_m - 2.0).abs() < 1e-12 && (end.y_m - 1.0).abs() < 1e-12);
        assert!((end.yaw_rad - FRAC_PI_2).abs() < 1e-12);
        let mid_turn = t.pose_at(5.0);
        assert!((mid_turn.yaw_rad - PI / 4.0).abs() < 1e-12);
        assert_eq!(t.twist_at(1.0).v_mps, 0.5);
        assert!((t.twist_at(5.0).omega_rad_s - 45f64.to_radians()).abs() < 1e-12);
        assert_eq!(t.twist_at(100.0), Twist::default());
    }

    #[test]
    fn a_left_arc_of_a_quarter_circle_ends_up_and_left() {
        let t = plan(
            ORIGIN,
            vec![PlanSegment::Arc {
                radius_m: 1.0,
                angle_deg: 90.0,
                speed_mps: 0.25,
            }],
        )
        .trajectory();
        let end = t.end_pose();
        assert!((end.x_m - 1.0).abs() < 1e-12 && (end.y_m - 1.0).abs() < 1e-12);
        assert!((t.duration_s() - FRAC_PI_2 / 0.25).abs() < 1e-12);
    }

    #[test]
    fn a_right_circle_returns_to_the_start_through_negative_y() {
        let t = plan(
            ORIGIN,
            vec![PlanSegment::Circle {
                radius_m: 0.83,
                speed_mps: 0.2,
                turns: 1.0,
                direction: TurnDirection::Right,
            }],
        )
        .trajectory();
        let half = t.pose_at(t.duration_s() / 2.0);
        assert!(half.x_m.abs() < 1e-9 && (half.y_m + 1.66).abs() < 1e-9);
        let end = t.end_pose();
        assert!(end.x_m.abs() < 1e-9 && end.y_m.abs() < 1e-9 && end.yaw_rad.abs() < 1e-9);
    }

    #[test]
    fn waypoints_turn_the_short_way_and_skip_repeated_points() {
        let t = plan(
            ORIGIN,
            vec![PlanSegment::Waypoints {
                points_m: vec![[1.0, 0.0], [1.0, 0.0], [1.0, -1.0]],
                speed_mps: 0.5,
                rate_dps: 90.0,
            }],
        )
        .trajectory();
        // straight 1 m, turn −90°, straight 1 m
        assert_eq!(t.legs().len(), 3);
        assert!(t.legs()[1].twist.omega_rad_s < 0.0);
        let end = t.end_pose();
        assert!((end.x_m - 1.0).abs() < 1e-12 && (end.y_m + 1.0).abs() < 1e-12);
        assert!((t.duration_s() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn backwards_straight_and_wait() {
        let t = plan(
            ORIGIN,
            vec![
                PlanSegment::Straight {
                    distance_m: -1.0,
                    speed_mps: 0.5,
                },
                PlanSegment::Wait { duration_s: 3.0 },
            ],
        )
        .trajectory();
        assert!((t.end_pose().x_m + 1.0).abs() < 1e-12);
        assert!((t.length_m() - 1.0).abs() < 1e-12);
        assert!((t.duration_s() - 5.0).abs() < 1e-12);
        assert_eq!(t.twist_at(3.0), Twist::default());
        assert_eq!(t.pose_at(-1.0), ORIGIN.to_pose());
    }
}
