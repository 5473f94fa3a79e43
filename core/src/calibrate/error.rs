//! Why a calibration was refused.

use thiserror::Error;

/// Why a calibration could not give an answer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CalibrationError {
    /// One half of the scan has (almost) no valid beams.
    #[error(
        "too few beams: {left} in the left half of the scan, {right} in the right (need {needed} each)"
    )]
    TooFewBeams {
        /// Valid beams pointing left.
        left: usize,
        /// Valid beams pointing right.
        right: usize,
        /// The minimum per half.
        needed: usize,
    },
    /// The two views share too little surface.
    #[error(
        "too few correspondences between the two views: {found} (need {needed}); the drive must see the same surfaces from both sides of the scan plane, e.g. a full circle"
    )]
    TooFewCorrespondences {
        /// Correspondences found.
        found: usize,
        /// The minimum.
        needed: usize,
    },
    /// The drive barely turned, so no surface was seen from both sides of the scan
    /// plane: no angle is determined.
    #[error(
        "the drive does not determine alpha (yaw), beta (pitch) or gamma (roll): it turned by only {turned_deg:.0}°, so each surface is seen from one side of the scan plane only and the two views share no surface; drive a full circle"
    )]
    Unturned {
        /// How far the heading turned over the drive, degrees.
        turned_deg: f64,
    },
    /// The drive does not determine an angle.
    #[error(
        "the drive does not determine {angle}: its σ would be {sigma_rad:.3e} rad (limit {limit_rad:.1e}); normal-matrix condition number {condition:.2e}. A straight drive sees each surface from one side of the scan plane only; drive a full circle"
    )]
    Unobservable {
        /// The angle, e.g. `alpha (yaw)`.
        angle: &'static str,
        /// Its σ along the weakest direction, rad.
        sigma_rad: f64,
        /// The refusal limit, rad.
        limit_rad: f64,
        /// Condition number of the normal matrix.
        condition: f64,
    },
}
