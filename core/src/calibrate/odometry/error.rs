//! Why an odometry calibration was refused, and what a set of tuples cannot determine.

use std::fmt;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One of the six estimated quantities, in the order of the covariance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// r_L, the left wheel's radius.
    LeftWheelRadius,
    /// r_R, the right wheel's radius.
    RightWheelRadius,
    /// b, the wheel separation (the axle).
    WheelSeparation,
    /// ℓx, the sensor's position ahead of the axle's centre.
    SensorX,
    /// ℓy, the sensor's position to the left.
    SensorY,
    /// ℓθ, the sensor's heading on the base.
    SensorTheta,
}

impl Parameter {
    /// All six, in the order of [`OdometryParameters::to_vector`](super::OdometryParameters::to_vector)
    /// and of the covariance.
    pub const ALL: [Parameter; 6] = [
        Parameter::LeftWheelRadius,
        Parameter::RightWheelRadius,
        Parameter::WheelSeparation,
        Parameter::SensorX,
        Parameter::SensorY,
        Parameter::SensorTheta,
    ];

    /// The key of the reference implementation's results (`l_diam`, `r_diam`, `axle`,
    /// `l_x`, `l_y`, `l_theta`).
    pub fn key(self) -> &'static str {
        match self {
            Parameter::LeftWheelRadius => "l_diam",
            Parameter::RightWheelRadius => "r_diam",
            Parameter::WheelSeparation => "axle",
            Parameter::SensorX => "l_x",
            Parameter::SensorY => "l_y",
            Parameter::SensorTheta => "l_theta",
        }
    }
}

impl fmt::Display for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Parameter::LeftWheelRadius => "the left wheel radius r_L (l_diam)",
            Parameter::RightWheelRadius => "the right wheel radius r_R (r_diam)",
            Parameter::WheelSeparation => "the wheel separation b (axle)",
            Parameter::SensorX => "the sensor's x (l_x)",
            Parameter::SensorY => "the sensor's y (l_y)",
            Parameter::SensorTheta => "the sensor's heading (l_theta)",
        })
    }
}

/// Why a set of tuples does not determine every parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Degeneracy {
    /// Fewer tuples than parameters.
    TooFewTuples {
        /// Tuples given.
        found: usize,
        /// The fewest accepted.
        needed: usize,
    },
    /// The wheels turned (almost) always in equal amounts: straight lines, no turns.
    StraightLinesOnly,
    /// The wheels turned (almost) always in opposite amounts: turns in place, no
    /// translation of the base.
    TurnsInPlaceOnly,
    /// The wheels turned (almost) always in one other ratio: arcs of one curvature.
    OneCurvature {
        /// The arcs' radius over the wheel separation as the wheels' rotations give it
        /// with the radii taken equal, `(a_R + a_L) / (2 (a_R − a_L))`.
        radius_over_separation: f64,
    },
    /// The information the tuples carry leaves a combination of parameters free.
    Weak {
        /// Smallest over largest eigenvalue of the normalised information matrix.
        reciprocal_condition: f64,
    },
}

/// The observability verdict of a refused set of tuples: which parameters it cannot
/// determine and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// The parameters the tuples do not determine.
    pub unobservable: Vec<Parameter>,
    /// Why.
    pub degeneracy: Degeneracy,
    /// Condition number of the rotation step's normal matrix (the reference refuses
    /// it above 75), when it was formed.
    pub rotation_condition: Option<f64>,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<String> = self.unobservable.iter().map(ToString::to_string).collect();
        write!(f, "the tuples do not determine {}: ", names.join(", "))?;
        let condition = self
            .rotation_condition
            .map(|c| {
                if c.is_finite() {
                    format!("; the rotation step's condition number is {c:.3e}")
                } else {
                    "; the rotation step's normal matrix is singular".to_owned()
                }
            })
            .unwrap_or_default();
        match self.degeneracy {
            Degeneracy::TooFewTuples { found, needed } => {
                write!(f, "{found} tuples, fewer than the {needed} parameters")
            }
            Degeneracy::StraightLinesOnly => write!(
                f,
                "straight lines only (the wheels turn equally in nearly every tuple{condition}): the wheel separation and the sensor's position show only in turns; add turns and arcs"
            ),
            Degeneracy::TurnsInPlaceOnly => write!(
                f,
                "turns in place only (the wheels turn oppositely in nearly every tuple{condition}): only (r_L + r_R)/b shows, no distance gives the scale; add straights and arcs"
            ),
            Degeneracy::OneCurvature {
                radius_over_separation,
            } => write!(
                f,
                "arcs of one curvature only (radius ≈ {radius_over_separation:.2} wheel separations in nearly every tuple{condition}): one wheel-speed ratio gives two of the three combinations of r_L, r_R and b; add straights, turns in place or arcs of another radius"
            ),
            Degeneracy::Weak {
                reciprocal_condition,
            } => write!(
                f,
                "their information matrix is singular along these parameters (reciprocal condition {reciprocal_condition:.1e})"
            ),
        }
    }
}

/// Why an odometry calibration gave no answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OdometryError {
    /// A tuple has a non-finite field or a non-positive interval.
    #[error("tuple {index}: a field is not finite or the interval T is not positive")]
    InvalidTuple {
        /// Its index in the input, from 0.
        index: usize,
    },
    /// A setting is out of its range.
    #[error("setting `{name}`: {what}")]
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// What is wrong.
        what: String,
    },
    /// The tuples do not determine every parameter.
    #[error("{0}")]
    Unobservable(Verdict),
    /// The constrained step found no axle b > 0.
    #[error(
        "the constrained step gives no positive wheel separation (b = {separation_m:.4e} m): the tuples' sensor motions do not fit a differential drive"
    )]
    NoSolution {
        /// The separation found, m.
        separation_m: f64,
    },
}
