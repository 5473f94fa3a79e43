//! The scene's plan segments expanded into legs with their planned start and end poses.
//!
//! Every leg starts where the previous one was *planned* to end, so the controller
//! steers toward absolute planned poses and tracking errors do not accumulate. Headings
//! are kept unwrapped (a full circle ends at θ + 2π) so progress along turns and arcs is
//! a plain difference.

use std::f64::consts::TAU;

use scantwin_scenes::{PlanSegment, StartPose};

use crate::config::ControllerConfig;

/// A planned pose: position and *unwrapped* heading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct PlanPose {
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
}

/// One primitive motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Leg {
    /// Straight along the start heading (negative distance: backwards).
    Line {
        start: PlanPose,
        distance_m: f64,
        speed_mps: f64,
    },
    /// Turn in place by a signed angle (positive: left).
    Rotate {
        start: PlanPose,
        angle_rad: f64,
        rate_rps: f64,
    },
    /// Along a circle of `radius_m`, sweeping a signed angle (positive: left).
    Arc {
        start: PlanPose,
        radius_m: f64,
        angle_rad: f64,
        speed_mps: f64,
    },
    /// Stand still.
    Hold { start: PlanPose, duration_s: f64 },
}

impl Leg {
    /// Where the leg is planned to end.
    pub(crate) fn end(&self) -> PlanPose {
        match *self {
            Leg::Line {
                start, distance_m, ..
            } => PlanPose {
                x_m: start.x_m + distance_m * start.yaw_rad.cos(),
                y_m: start.y_m + distance_m * start.yaw_rad.sin(),
                yaw_rad: start.yaw_rad,
            },
            Leg::Rotate {
                start, angle_rad, ..
            } => PlanPose {
                yaw_rad: start.yaw_rad + angle_rad,
                ..start
            },
            Leg::Arc {
                start,
                radius_m,
                angle_rad,
                ..
            } => {
                let (cx, cy) = arc_center(&start, radius_m, angle_rad);
                let (s, c) = angle_rad.sin_cos();
                let (dx, dy) = (start.x_m - cx, start.y_m - cy);
                PlanPose {
                    x_m: cx + c * dx - s * dy,
                    y_m: cy + s * dx + c * dy,
                    yaw_rad: start.yaw_rad + angle_rad,
                }
            }
            Leg::Hold { start, .. } => start,
        }
    }

    /// The time the leg takes at the controller's limits (trapezoidal profile), s.
    pub(crate) fn nominal_duration_s(&self, limits: &ControllerConfig) -> f64 {
        let trapezoid = |length: f64, speed: f64, accel: f64| {
            if length <= 0.0 || speed <= 0.0 {
                return 0.0;
            }
            if length * accel >= speed * speed {
                length / speed + speed / accel
            } else {
                2.0 * (length / accel).sqrt()
            }
        };
        match *self {
            Leg::Line {
                distance_m,
                speed_mps,
                ..
            } => trapezoid(distance_m.abs(), speed_mps, limits.max_accel_mps2),
            Leg::Rotate {
                angle_rad,
                rate_rps,
                ..
            } => trapezoid(angle_rad.abs(), rate_rps, limits.max_angular_accel_rps2),
            Leg::Arc {
                radius_m,
                angle_rad,
                speed_mps,
                ..
            } => trapezoid(radius_m * angle_rad.abs(), speed_mps, limits.max_accel_mps2),
            Leg::Hold { duration_s, .. } => duration_s,
        }
    }
}

/// The centre of an arc leaving `start` with a signed sweep (left of the heading for a
/// positive sweep).
pub(crate) fn arc_center(start: &PlanPose, radius_m: f64, angle_rad: f64) -> (f64, f64) {
    let side = if angle_rad >= 0.0 { 1.0 } else { -1.0 };
    let (s, c) = start.yaw_rad.sin_cos();
    (
        start.x_m - side * radius_m * s,
        start.y_m + side * radius_m * c,
    )
}

/// The start pose as a plan pose.
pub(crate) fn start_pose(start: &StartPose) -> PlanPose {
    PlanPose {
        x_m: start.x_m,
        y_m: start.y_m,
        yaw_rad: start.yaw_deg.to_radians(),
    }
}

/// Expands the plan into legs, each starting at the planned end of the one before.
pub(crate) fn expand(start: PlanPose, segments: &[PlanSegment]) -> Vec<Leg> {
    let mut legs = Vec::new();
    let mut at = start;
    let push = |legs: &mut Vec<Leg>, leg: Leg, at: &mut PlanPose| {
        *at = leg.end();
        legs.push(leg);
    };
    for segment in segments {
        match segment {
            PlanSegment::Straight {
                distance_m,
                speed_mps,
            } => push(
                &mut legs,
                Leg::Line {
                    start: at,
                    distance_m: *distance_m,
                    speed_mps: *speed_mps,
                },
                &mut at,
            ),
            PlanSegment::Turn {
                angle_deg,
                rate_dps,
            } => push(
                &mut legs,
                Leg::Rotate {
                    start: at,
                    angle_rad: angle_deg.to_radians(),
                    rate_rps: rate_dps.to_radians(),
                },
                &mut at,
            ),
            PlanSegment::Arc {
                radius_m,
                angle_deg,
                speed_mps,
            } => push(
                &mut legs,
                Leg::Arc {
                    start: at,
                    radius_m: *radius_m,
                    angle_rad: angle_deg.to_radians(),
                    speed_mps: *speed_mps,
                },
                &mut at,
            ),
            PlanSegment::Circle {
                radius_m,
                speed_mps,
                turns,
                direction,
            } => {
                let side = match direction {
                    scantwin_scenes::TurnDirection::Left => 1.0,
                    scantwin_scenes::TurnDirection::Right => -1.0,
                };
                push(
                    &mut legs,
                    Leg::Arc {
                        start: at,
                        radius_m: *radius_m,
                        angle_rad: side * TAU * turns,
                        speed_mps: *speed_mps,
                    },
                    &mut at,
                );
            }
            PlanSegment::Waypoints {
                points_m,
                speed_mps,
                rate_dps,
            } => {
                for p in points_m {
                    let (dx, dy) = (p[0] - at.x_m, p[1] - at.y_m);
                    let distance = dx.hypot(dy);
                    if distance < 1e-9 {
                        continue;
                    }
                    let heading = dy.atan2(dx);
                    let turn = scantwin_core::frames::wrap_angle(heading - at.yaw_rad);
                    if turn.abs() > 1e-9 {
                        push(
                            &mut legs,
                            Leg::Rotate {
                                start: at,
                                angle_rad: turn,
                                rate_rps: rate_dps.to_radians(),
                            },
                            &mut at,
                        );
                    }
                    push(
                        &mut legs,
                        Leg::Line {
                            start: at,
                            distance_m: distance,
                            speed_mps: *speed_mps,
                        },
                        &mut at,
                    );
                }
            }
            PlanSegment::Wait { duration_s } => push(
                &mut legs,
                Leg::Hold {
                    start: at,
                    duration_s: *duration_s,
                },
                &mut at,
            ),
        }
    }
    legs
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn legs_chain_planned_ends() {
        let segments = vec![
            PlanSegment::Straight {
                distance_m: 2.0,
                speed_mps: 0.2,
            },
            PlanSegment::Turn {
                angle_deg: 90.0,
                rate_dps: 30.0,
            },
            PlanSegment::Arc {
                radius_m: 1.0,
                angle_deg: 90.0,
                speed_mps: 0.2,
            },
        ];
        let legs = expand(PlanPose::default(), &segments);
        assert_eq!(legs.len(), 3);
        let end = legs[2].end();
        // After 2 m along +x and a left quarter turn, the robot faces +y; a left arc of
        // radius 1 through 90° ends 1 m left (−x) and 1 m ahead (+y), facing −x.
        assert!((end.x_m - 1.0).abs() < 1e-12, "{end:?}");
        assert!((end.y_m - 1.0).abs() < 1e-12, "{end:?}");
        assert!((end.yaw_rad - PI).abs() < 1e-12);
    }

    #[test]
    fn full_circle_returns_with_heading_unwrapped() {
        let legs = expand(
            PlanPose::default(),
            &[PlanSegment::Circle {
                radius_m: 0.83,
                speed_mps: 0.2,
                turns: 1.0,
                direction: scantwin_scenes::TurnDirection::Right,
            }],
        );
        let end = legs[0].end();
        assert!(end.x_m.abs() < 1e-12 && end.y_m.abs() < 1e-12);
        assert!((end.yaw_rad + TAU).abs() < 1e-12);
    }

    #[test]
    fn waypoints_turn_then_drive() {
        let legs = expand(
            PlanPose::default(),
            &[PlanSegment::Waypoints {
                points_m: vec![[1.0, 0.0], [1.0, 1.0]],
                speed_mps: 0.2,
                rate_dps: 30.0,
            }],
        );
        assert_eq!(legs.len(), 3);
        let end = legs[2].end();
        assert!((end.x_m - 1.0).abs() < 1e-12 && (end.y_m - 1.0).abs() < 1e-12);
        assert!((end.yaw_rad - FRAC_PI_2).abs() < 1e-12);
    }
}
