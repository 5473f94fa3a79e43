//! Odometry intrinsics calibrated with the sensor's planar pose (Censi, Franchi,
//! Marchionni, Oriolo, "Simultaneous calibration of odometry and sensor parameters for
//! mobile robots", IEEE T-RO 29(2), 2013).
//!
//! Input: tuples of an interval T, the wheels' mean angular velocities φ_L, φ_R over it
//! and the sensor's own motion over it (from any egomotion: a scan matcher, visual
//! odometry, a trajectory solved against known surfaces). Output: the wheel radii r_L,
//! r_R, the wheel separation b and the sensor's pose ℓ = (ℓx, ℓy, ℓθ) on the base, in
//! closed form, with their 6×6 covariance.
//!
//! The method has two steps ([`calibrate_odometry`]): the sensor turns as the base
//! does, so the rotations alone give `J21 = −r_L/b` and `J22 = r_R/b` by linear least
//! squares, refused when its normal matrix's condition number exceeds 75; then each
//! tuple's translation is linear in `(b, ℓx, ℓy, cos ℓθ, sin ℓθ)`, and the quadratic
//! cost under the constraint `cos² + sin² = 1` is minimised exactly through a 2×2
//! eigenproblem. Outliers are dropped as the reference implementation does: four
//! rounds, each dropping the 1 % of tuples with the largest translation and the 1 %
//! with the largest rotation disagreement.
//!
//! A drive without a scan matcher gives its tuples through [`drive_tuples`]: the wheels'
//! angles against a trajectory of the base from other sensors (the gyro's heading and
//! the mount calibration's positions solved against the room's planes).
//!
//! What a drive determines ([`check_observability`], [`Verdict`]): straight lines alone
//! leave b and the sensor's position free (they show only in turns); turns in place
//! alone give only `(r_L + r_R)/b`, no scale; arcs of any one curvature give two of the
//! three combinations of r_L, r_R, b. Two different wheel-speed ratios — straights and
//! turns in place, or circles of two radii — determine all six.

mod drive;
mod error;
mod model;
mod solve;
mod tuple;

pub use drive::{DriveTupleConfig, drive_tuples};
pub use error::{Degeneracy, OdometryError, Parameter, Verdict};
pub use model::OdometryParameters;
pub use solve::{
    MIN_TUPLES, OdometryCalibration, OdometryConfig, calibrate_odometry, check_observability,
};
pub use tuple::{LinedTuple, OdometryTuple, TupleReadError, read_tuples};
