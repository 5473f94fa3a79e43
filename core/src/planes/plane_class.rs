//! [`PlaneClass`]: horizontal, vertical or neither, by the angle of the normal to z.

use serde::{Deserialize, Serialize};

use super::Plane;

/// Orientation class of a plane in the world frame (z up).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneClass {
    /// Floor, ceiling, worktops: the normal within the tolerance of ±z.
    Horizontal,
    /// Walls, fronts: the normal within the tolerance of the x–y plane.
    Vertical,
    /// Neither (ramps, sloped ceilings).
    Oblique,
}

impl PlaneClass {
    /// The class of `plane` with the angular `tolerance_rad`: with `φ` the angle between
    /// the normal and +z folded into `[0, π/2]`, horizontal when `φ ≤ tolerance`,
    /// vertical when `φ ≥ π/2 − tolerance`, else oblique.
    ///
    /// ```
    /// use scantwin_core::planes::{Plane, PlaneClass};
    /// let tilted = Plane::from_normal_and_point([0.05, 0.0, -1.0], [0.0; 3]).unwrap();
    /// assert_eq!(PlaneClass::of(&tilted, 0.1), PlaneClass::Horizontal);
    /// let ramp = Plane::from_normal_and_point([0.0, 1.0, 1.0], [0.0; 3]).unwrap();
    /// assert_eq!(PlaneClass::of(&ramp, 0.1), PlaneClass::Oblique);
    /// ```
    pub fn of(plane: &Plane, tolerance_rad: f64) -> Self {
        let [x, y, z] = plane.normal;
        let phi = (x * x + y * y).sqrt().atan2(z.abs());
        if phi <= tolerance_rad {
            Self::Horizontal
        } else if phi >= std::f64::consts::FRAC_PI_2 - tolerance_rad {
            Self::Vertical
        } else {
            Self::Oblique
        }
    }
}
