//! The prediction model: the state moved along the arc its wheels rolled.
//!
//! State `x = (X, Y, θ, ω, b, o)`: the planar pose of the paper's Eq. 5, the body yaw
//! rate ω over the last wheel interval, the gyro's z bias b, and the offset o of the
//! IMU's yaw zero from the world's x axis. The control is the pair of wheel distances
//! `u = (Δl, Δr)` over `Δt`:
//!
//! ```text
//! Δs = (Δl + Δr)/2,  Δθ = (Δr − Δl)/(2d)
//! X' = X + Δs·sinc(Δθ/2)·cos(θ + Δθ/2)     (exact arc, as odometry::integrate_arc)
//! Y' = Y + Δs·sinc(Δθ/2)·sin(θ + Δθ/2)
//! θ' = θ + Δθ
//! ω' = Δθ/Δt                                (the wheels' rate replaces the old one)
//! b' = b,  o' = o
//! ```
//!
//! `P' = F P Fᵀ + G Σᵤ Gᵀ + Q` with `F = ∂x'/∂x`, `G = ∂x'/∂u` and `Q` the random walks
//! of b and o.

use nalgebra::{Matrix6, Matrix6x2, Vector6};

use crate::frames::PlanarPose;
use crate::odometry::integrate_arc;

/// Index of X in the state.
pub(crate) const X: usize = 0;
/// Index of Y.
pub(crate) const Y: usize = 1;
/// Index of θ.
pub(crate) const THETA: usize = 2;
/// Index of ω.
pub(crate) const OMEGA: usize = 3;
/// Index of the gyro bias.
pub(crate) const BIAS: usize = 4;
/// Index of the IMU yaw offset.
pub(crate) const OFFSET: usize = 5;

/// The distances the two wheels rolled over an interval.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelIncrement {
    /// Left wheel distance, m.
    pub left_m: f64,
    /// Right wheel distance, m.
    pub right_m: f64,
    /// Length of the interval, s.
    pub dt_s: f64,
}

impl WheelIncrement {
    /// The first `fraction` of the increment (constant wheel speeds over the interval).
    pub fn scaled(&self, fraction: f64) -> Self {
        Self {
            left_m: self.left_m * fraction,
            right_m: self.right_m * fraction,
            dt_s: self.dt_s * fraction,
        }
    }

    /// The arc `(Δs, Δθ)` for a half track `d`, computed as
    /// [`crate::odometry::WheelOdometry::increment`] does.
    pub fn arc(&self, half_track_m: f64) -> (f64, f64) {
        (
            (self.left_m + self.right_m) / 2.0,
            (self.right_m - self.left_m) / (2.0 * half_track_m),
        )
    }
}

/// The predicted state `f(x, u)` for `x = (X, Y, θ, ω, b, o)` and wheel distances
/// `u = (Δl, Δr)` over `Δt`:
///
/// ```text
/// Δs = (Δl + Δr)/2,  Δθ = (Δr − Δl)/(2d)
/// X' = X + Δs·sinc(Δθ/2)·cos(θ + Δθ/2),  Y' = Y + Δs·sinc(Δθ/2)·sin(θ + Δθ/2)
/// θ' = θ + Δθ,  ω' = Δθ/Δt,  b' = b,  o' = o
/// ```
///
/// The pose part is bit-identical to
/// [`integrate_arc`] with `(Δs, Δθ, 1)`, so the filter without updates reproduces
/// [`crate::odometry::WheelOdometry`] exactly.
pub fn predict_mean(
    x: &Vector6<f64>,
    increment: &WheelIncrement,
    half_track_m: f64,
) -> Vector6<f64> {
    let (ds, dtheta) = increment.arc(half_track_m);
    let pose = integrate_arc(&PlanarPose::new(x[X], x[Y], x[THETA]), ds, dtheta, 1.0);
    let omega = if increment.dt_s > 0.0 {
        dtheta / increment.dt_s
    } else {
        x[OMEGA]
    };
    Vector6::new(pose.x_m, pose.y_m, pose.yaw_rad, omega, x[BIAS], x[OFFSET])
}

/// `sin(h)/h` and its derivative.
fn sinc_and_derivative(h: f64) -> (f64, f64) {
    if h.abs() < 1e-4 {
        (1.0 - h * h / 6.0, -h / 3.0)
    } else {
        let (sin, cos) = h.sin_cos();
        (sin / h, (h * cos - sin) / (h * h))
    }
}

/// The Jacobians `F = ∂f/∂x` (6×6) and `G = ∂f/∂(Δl, Δr)` (6×2) at `(x, u)`.
pub fn prediction_jacobians(
    x: &Vector6<f64>,
    increment: &WheelIncrement,
    half_track_m: f64,
) -> (Matrix6<f64>, Matrix6x2<f64>) {
    let (ds, dtheta) = increment.arc(half_track_m);
    let half = 0.5 * dtheta;
    let (sinc, dsinc) = sinc_and_derivative(half);
    let chord = ds * sinc;
    let (sin_h, cos_h) = (x[THETA] + half).sin_cos();

    let mut f = Matrix6::identity();
    f[(X, THETA)] = -chord * sin_h;
    f[(Y, THETA)] = chord * cos_h;
    if increment.dt_s > 0.0 {
        f[(OMEGA, OMEGA)] = 0.0;
    }

    // ∂(X', Y', θ', ω')/∂(Δs, Δθ).
    let dchord_ddtheta = ds * dsinc * 0.5;
    let dx = [sinc * cos_h, dchord_ddtheta * cos_h - chord * sin_h * 0.5];
    let dy = [sinc * sin_h, dchord_ddtheta * sin_h + chord * cos_h * 0.5];
    let domega = if increment.dt_s > 0.0 {
        1.0 / increment.dt_s
    } else {
        0.0
    };
    // ∂(Δs, Δθ)/∂(Δl, Δr).
    let ds_du = [0.5, 0.5];
    let dtheta_du = [-0.5 / half_track_m, 0.5 / half_track_m];
    let mut g = Matrix6x2::zeros();
    for j in 0..2 {
        g[(X, j)] = dx[0] * ds_du[j] + dx[1] * dtheta_du[j];
        g[(Y, j)] = dy[0] * ds_du[j] + dy[1] * dtheta_du[j];
        g[(THETA, j)] = dtheta_du[j];
        g[(OMEGA, j)] = domega * dtheta_du[j];
    }
    (f, g)
}

#[cfg(test)]
mod tests {
    use super::*;

    const D: f64 = 0.1;

    /// Central differences of `predict_mean` (wrapping θ differences).
    fn numeric(x: &Vector6<f64>, u: &WheelIncrement) -> (Matrix6<f64>, Matrix6x2<f64>) {
        let h = 1e-6;
        let diff = |a: Vector6<f64>, b: Vector6<f64>| {
            let mut d = a - b;
            d[THETA] = crate::frames::wrap_angle(d[THETA]);
            d / (2.0 * h)
        };
        let mut f = Matrix6::zeros();
        for i in 0..6 {
            let mut e = Vector6::zeros();
            e[i] = h;
            f.set_column(
                i,
                &diff(predict_mean(&(x + e), u, D), predict_mean(&(x - e), u, D)),
            );
        }
        let mut g = Matrix6x2::zeros();
        for j in 0..2 {
            let shift = |s: f64| {
                let mut v = *u;
                if j == 0 {
                    v.left_m += s;
                } else {
                    v.right_m += s;
                }
                predict_mean(x, &v, D)
            };
            g.set_column(j, &diff(shift(h), shift(-h)));
        }
        (f, g)
    }

    #[test]
    fn jacobians_match_central_differences() {
        let x = Vector6::new(1.0, -2.0, 2.5, 0.3, 0.01, -0.7);
        for u in [
            WheelIncrement {
                left_m: 0.004,
                right_m: 0.006,
                dt_s: 0.02,
            },
            WheelIncrement {
                left_m: 0.05,
                right_m: 0.05,
                dt_s: 0.1,
            },
            WheelIncrement {
                left_m: -0.03,
                right_m: 0.03,
                dt_s: 0.05,
            },
            WheelIncrement {
                left_m: 0.2,
                right_m: -0.1,
                dt_s: 0.5,
            },
        ] {
            let (f, g) = prediction_jacobians(&x, &u, D);
            let (fn_, gn) = numeric(&x, &u);
            assert!((f - fn_).abs().max() < 1e-8, "F {u:?}\n{f}\n{fn_}");
            assert!((g - gn).abs().max() < 1e-6, "G {u:?}\n{g}\n{gn}");
        }
    }

    #[test]
    fn the_mean_is_the_odometry_arc() {
        let x = Vector6::new(0.5, 0.25, -1.0, 0.0, 0.0, 0.0);
        let u = WheelIncrement {
            left_m: 0.01,
            right_m: 0.02,
            dt_s: 0.02,
        };
        let p = predict_mean(&x, &u, D);
        let (ds, dtheta) = u.arc(D);
        let expected = integrate_arc(&PlanarPose::new(0.5, 0.25, -1.0), ds, dtheta, 1.0);
        assert_eq!(
            (p[X], p[Y], p[THETA]),
            (expected.x_m, expected.y_m, expected.yaw_rad)
        );
        assert_eq!(p[OMEGA], dtheta / 0.02);
    }
}
