//! [`PlaneError`]: why planes could not be fitted or a room not measured.

use thiserror::Error;

/// Why plane fitting or measuring refused to give an answer. No variant is ever papered
/// over with a made-up plane; the messages do not name the file (the caller knows it).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlaneError {
    /// The cloud has no points.
    #[error("the cloud has no points")]
    Empty,
    /// Some coordinates are NaN or infinite.
    #[error(
        "{count} point(s) have non-finite coordinates; the first is point {first_index} at ({}, {}, {})",
        first_point[0], first_point[1], first_point[2]
    )]
    NonFinite {
        /// How many points have a NaN or infinite coordinate.
        count: usize,
        /// The index (in input order) of the first of them.
        first_index: usize,
        /// Its coordinates, m.
        first_point: [f64; 3],
    },
    /// Fewer points than the step needs.
    #[error("too few points for {step}: {found} (need at least {needed})")]
    TooFewPoints {
        /// The step, e.g. `RANSAC`.
        step: &'static str,
        /// Points available.
        found: usize,
        /// The minimum.
        needed: usize,
    },
    /// No plane has enough inliers.
    #[error(
        "no plane found: the best of {iterations} RANSAC hypotheses has {best_inliers} inliers within {threshold_m} m among {points} points (need {min_inliers})"
    )]
    NoPlane {
        /// Points searched.
        points: usize,
        /// Inliers of the best hypothesis.
        best_inliers: usize,
        /// Inliers a plane needs.
        min_inliers: usize,
        /// Hypotheses tried.
        iterations: usize,
        /// The inlier threshold, m.
        threshold_m: f64,
    },
    /// A setting is out of its range.
    #[error("setting `{name}` = {value}: expected {expected}")]
    InvalidSetting {
        /// The setting, e.g. `threshold_m`.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
}

/// `Ok` when `value` is finite and positive, else [`PlaneError::InvalidSetting`].
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<(), PlaneError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PlaneError::InvalidSetting {
            name,
            value,
            expected: "a finite number > 0",
        })
    }
}
