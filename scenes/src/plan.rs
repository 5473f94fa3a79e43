//! The robot's start pose and motion plan.

use serde::{Deserialize, Serialize};

/// Where the robot starts, on the floor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    /// X, m.
    pub x_m: f64,
    /// Y, m.
    pub y_m: f64,
    /// Heading, degrees (counter-clockwise from +x).
    pub yaw_deg: f64,
}

/// One segment of the motion plan. Angles follow the right-hand rule about z: positive
/// turns and arcs go left (counter-clockwise seen from above).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlanSegment {
    /// Drive straight ahead (negative distance: backwards).
    Straight {
        /// Distance, m (≠ 0).
        distance_m: f64,
        /// Speed, m/s (> 0).
        speed_mps: f64,
    },
    /// Turn in place.
    Turn {
        /// Angle, degrees (≠ 0; positive: left).
        angle_deg: f64,
        /// Turn rate, degrees/s (> 0).
        rate_dps: f64,
    },
    /// Drive along an arc of a circle.
    Arc {
        /// Radius, m (> 0).
        radius_m: f64,
        /// Angle swept, degrees (≠ 0; positive: left).
        angle_deg: f64,
        /// Speed along the arc, m/s (> 0).
        speed_mps: f64,
    },
    /// Drive `turns` full circles (default 1) at constant speed, starting tangent to
    /// the current heading, toward `direction`: `"left"` (default, counter-clockwise
    /// seen from above) or `"right"`.
    Circle {
        /// Radius, m (> 0).
        radius_m: f64,
        /// Speed, m/s (> 0).
        speed_mps: f64,
        /// Number of full circles (> 0; default 1; fractions allowed).
        #[serde(default = "one")]
        turns: f64,
        /// Turn direction.
        #[serde(default)]
        direction: TurnDirection,
    },
    /// Drive through waypoints: turn in place toward each (the short way), then
    /// straight to it.
    Waypoints {
        /// The points, m (x, y; at least one).
        points_m: Vec<[f64; 2]>,
        /// Speed on the straights, m/s (> 0).
        speed_mps: f64,
        /// Turn rate in place, degrees/s (> 0; default 30).
        #[serde(default = "default_rate_dps")]
        rate_dps: f64,
    },
    /// Stand still.
    Wait {
        /// Duration, s (> 0).
        duration_s: f64,
    },
}

/// Which way a circle goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnDirection {
    /// Counter-clockwise seen from above.
    #[default]
    Left,
    /// Clockwise seen from above.
    Right,
}

fn one() -> f64 {
    1.0
}

fn default_rate_dps() -> f64 {
    30.0
}

impl PlanSegment {
    /// The segment's `kind` as written in TOML (`straight`, `turn`, …).
    pub fn kind(&self) -> &'static str {
        match self {
            PlanSegment::Straight { .. } => "straight",
            PlanSegment::Turn { .. } => "turn",
            PlanSegment::Arc { .. } => "arc",
            PlanSegment::Circle { .. } => "circle",
            PlanSegment::Waypoints { .. } => "waypoints",
            PlanSegment::Wait { .. } => "wait",
        }
    }
}
