//! The prediction model: the state moved along the arc its wheels rolled.
//!
//! State `x = (X, Y, θ, ω, b, o, k)`: the planar pose of the paper's Eq. 5, the body
//! yaw rate ω over the last wheel interval, the gyro's z bias b, the offset o of the
//! IMU's yaw zero from the world's x axis, and the odometry scale k (ground distance =
//! k × encoder distance, both wheels). The control is the pair of encoder distances
//! `u = (Δl, Δr)` over `Δt`:
//!
//! ```text
//! Δs = k·(Δl + Δr)/2,  Δθ = k·(Δr − Δl)/(2d)
//! X' = X + Δs·sinc(Δθ/2)·cos(θ + Δθ/2)     (exact arc, as odometry::integrate_arc)
//! Y' = Y + Δs·sinc(Δθ/2)·sin(θ + Δθ/2)
//! θ' = θ + Δθ
//! ω' = Δθ/Δt                                (the wheels' rate replaces the old one)
//! b' = b,  o' = o,  k' = k
//! ```
//!
//! `P' = F P Fᵀ + G Σᵤ Gᵀ + Q` with `F = ∂x'/∂x`, `G = ∂x'/∂u` and `Q` the random walks
//! of b, o and k.
//!
//! Why k: slip and tyre radius make the encoders misread distance by a few per cent,
//! in straights and turns alike, and no sensor sees distance directly. A turn does: the
//! wheels' differential rotation `(Δr − Δl)/(2d)` against the IMU's yaw change (and ω
//! against the gyro) measures k (summed over whole turns, `turns.rs`, the encoders'
//! quantisation does not bias it as it does per reading), and the cross-covariance
//! `P_{X,k}`, `P_{Y,k}` built up along the straight before the turn carries the
//! correction back into the position.
//! With [`crate::ekf::EkfConfig::odometry_scale_from_turns`] the filter therefore
//! propagates P with [`StateJacobian::without_turn_scale`].

use nalgebra::{SMatrix, SVector};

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
/// Index of the odometry scale.
pub(crate) const SCALE: usize = 6;

/// Length of the state `(X, Y, θ, ω, b, o, k)`.
pub const STATE_DIM: usize = 7;
/// A state vector `(X, Y, θ, ω, b, o, k)`: m, m, rad, rad/s, rad/s, rad, 1.
pub type StateVector = SVector<f64, STATE_DIM>;
/// A state covariance (or the Jacobian `F` as a dense matrix).
pub type StateMatrix = SMatrix<f64, STATE_DIM, STATE_DIM>;
/// The Jacobian `G` of the state by the wheel distances `(Δl, Δr)`.
pub type ControlJacobian = SMatrix<f64, STATE_DIM, 2>;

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

    /// The increment whose arc has `distance_factor` times the distance and
    /// `turn_factor` times the turn of this one's (on a tilted base: the horizontal
    /// part of the distance, `cos ϑ`, and the heading's turn for the body's,
    /// `1 / (cos φ cos ϑ)`), over the same interval.
    pub fn tilted(&self, distance_factor: f64, turn_factor: f64) -> Self {
        let mean = 0.5 * (self.left_m + self.right_m) * distance_factor;
        let half_difference = 0.5 * (self.right_m - self.left_m) * turn_factor;
        Self {
            left_m: mean - half_difference,
            right_m: mean + half_difference,
            dt_s: self.dt_s,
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

/// The predicted state `f(x, u)` for `x = (X, Y, θ, ω, b, o, k)` and encoder distances
/// `u = (Δl, Δr)` over `Δt`:
///
/// ```text
/// Δs = k·(Δl + Δr)/2,  Δθ = k·(Δr − Δl)/(2d)
/// X' = X + Δs·sinc(Δθ/2)·cos(θ + Δθ/2),  Y' = Y + Δs·sinc(Δθ/2)·sin(θ + Δθ/2)
/// θ' = θ + Δθ,  ω' = Δθ/Δt,  b' = b,  o' = o,  k' = k
/// ```
///
/// With `k = 1` the pose part is bit-identical to [`integrate_arc`] with `(Δs, Δθ, 1)`,
/// so the filter without updates reproduces [`crate::odometry::WheelOdometry`] exactly.
pub fn predict_mean(x: &StateVector, increment: &WheelIncrement, half_track_m: f64) -> StateVector {
    let (ds_encoder, dtheta_encoder) = increment.arc(half_track_m);
    let (ds, dtheta) = (x[SCALE] * ds_encoder, x[SCALE] * dtheta_encoder);
    let pose = integrate_arc(&PlanarPose::new(x[X], x[Y], x[THETA]), ds, dtheta, 1.0);
    let omega = if increment.dt_s > 0.0 {
        dtheta / increment.dt_s
    } else {
        x[OMEGA]
    };
    let mut out = *x;
    out[X] = pose.x_m;
    out[Y] = pose.y_m;
    out[THETA] = pose.yaw_rad;
    out[OMEGA] = omega;
    out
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

/// `F = ∂f/∂x` as the model makes it: the identity but for the entries held here,
/// whatever `x` and `u`. X' and Y' move with θ (the chord turns with the heading), X',
/// Y', θ' and ω' all scale with k, and ω' forgets ω when the interval has a length;
/// nothing else in [`predict_mean`] depends on the state. The covariance prediction
/// works over these entries only (`filter.rs`); [`StateJacobian::to_matrix`] gives F.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateJacobian {
    /// `∂ω'/∂ω`: 0 when `Δt > 0` (the wheels' rate replaces ω), else 1; the other
    /// diagonal entries are 1.
    pub omega_omega: f64,
    /// The off-diagonal entries at [`StateJacobian::OFF_DIAGONAL`], in its order.
    pub off_diagonal: [f64; 6],
}

impl StateJacobian {
    /// `(row, column)` of the off-diagonal entries that may be non-zero, by row then
    /// column: `∂X'/∂θ, ∂X'/∂k, ∂Y'/∂θ, ∂Y'/∂k, ∂θ'/∂k, ∂ω'/∂k`.
    pub const OFF_DIAGONAL: [(usize, usize); 6] = [
        (X, THETA),
        (X, SCALE),
        (Y, THETA),
        (Y, SCALE),
        (THETA, SCALE),
        (OMEGA, SCALE),
    ];

    /// The diagonal of F.
    pub fn diagonal(&self) -> [f64; STATE_DIM] {
        let mut diagonal = [1.0; STATE_DIM];
        diagonal[OMEGA] = self.omega_omega;
        diagonal
    }

    /// The off-diagonal entries as `((row, column), value)`, by row then column.
    pub fn off_diagonal_entries(&self) -> impl Iterator<Item = ((usize, usize), f64)> + '_ {
        Self::OFF_DIAGONAL
            .into_iter()
            .zip(self.off_diagonal.iter().copied())
    }

    /// The same Jacobian without the heading's and the rate's dependence on k
    /// (`∂θ'/∂k = ∂ω'/∂k = 0`): the filter observes k from whole turns instead of from
    /// every yaw and gyro reading, whose Jacobian would be evaluated at the encoders'
    /// quantised rotation (`turns.rs`). The position keeps `∂X'/∂k`, `∂Y'/∂k`, so the
    /// correction of k still carries into the distance driven with it.
    pub fn without_turn_scale(mut self) -> Self {
        for (entry, (row, column)) in self.off_diagonal.iter_mut().zip(Self::OFF_DIAGONAL) {
            if column == SCALE && (row == THETA || row == OMEGA) {
                *entry = 0.0;
            }
        }
        self
    }

    /// F as a dense matrix.
    pub fn to_matrix(&self) -> StateMatrix {
        let mut f = StateMatrix::from_diagonal(&StateVector::from(self.diagonal()));
        for ((row, column), value) in self.off_diagonal_entries() {
            f[(row, column)] = value;
        }
        f
    }
}

/// The Jacobians `F = ∂f/∂x` (7×7, as its few non-identity entries) and
/// `G = ∂f/∂(Δl, Δr)` (7×2) at `(x, u)`.
pub fn prediction_jacobians(
    x: &StateVector,
    increment: &WheelIncrement,
    half_track_m: f64,
) -> (StateJacobian, ControlJacobian) {
    let k = x[SCALE];
    let (ds_encoder, dtheta_encoder) = increment.arc(half_track_m);
    let (ds, dtheta) = (k * ds_encoder, k * dtheta_encoder);
    let half = 0.5 * dtheta;
    let (sinc, dsinc) = sinc_and_derivative(half);
    let chord = ds * sinc;
    let (sin_h, cos_h) = (x[THETA] + half).sin_cos();

    // ∂(X', Y')/∂(Δs, Δθ), at the scaled arc.
    let dchord_ddtheta = ds * dsinc * 0.5;
    let dx = [sinc * cos_h, dchord_ddtheta * cos_h - chord * sin_h * 0.5];
    let dy = [sinc * sin_h, dchord_ddtheta * sin_h + chord * cos_h * 0.5];
    let domega = if increment.dt_s > 0.0 {
        1.0 / increment.dt_s
    } else {
        0.0
    };

    // In the order of StateJacobian::OFF_DIAGONAL; ∂/∂k through
    // (Δs, Δθ) = k·(Δs_enc, Δθ_enc).
    let f = StateJacobian {
        omega_omega: if increment.dt_s > 0.0 { 0.0 } else { 1.0 },
        off_diagonal: [
            -chord * sin_h,
            dx[0] * ds_encoder + dx[1] * dtheta_encoder,
            chord * cos_h,
            dy[0] * ds_encoder + dy[1] * dtheta_encoder,
            dtheta_encoder,
            domega * dtheta_encoder,
        ],
    };

    // ∂(Δs, Δθ)/∂(Δl, Δr).
    let ds_du = [0.5 * k, 0.5 * k];
    let dtheta_du = [-0.5 * k / half_track_m, 0.5 * k / half_track_m];
    let mut g = ControlJacobian::zeros();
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
    fn numeric(x: &StateVector, u: &WheelIncrement) -> (StateMatrix, ControlJacobian) {
        let h = 1e-6;
        let diff = |a: StateVector, b: StateVector| {
            let mut d = a - b;
            d[THETA] = crate::frames::wrap_angle(d[THETA]);
            d / (2.0 * h)
        };
        let mut f = StateMatrix::zeros();
        for i in 0..STATE_DIM {
            let mut e = StateVector::zeros();
            e[i] = h;
            f.set_column(
                i,
                &diff(predict_mean(&(x + e), u, D), predict_mean(&(x - e), u, D)),
            );
        }
        let mut g = ControlJacobian::zeros();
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

    /// Central differences of `predict_mean` at a scale of 1 and off 1 (the ∂/∂k column,
    /// and G's factor k, are only exercised by the latter).
    #[test]
    fn jacobians_match_central_differences() {
        let states = [
            StateVector::from_column_slice(&[1.0, -2.0, 2.5, 0.3, 0.01, -0.7, 1.0]),
            StateVector::from_column_slice(&[1.0, -2.0, 2.5, 0.3, 0.01, -0.7, 0.93]),
            StateVector::from_column_slice(&[-0.4, 3.0, -0.6, -0.1, 0.0, 2.0, 1.08]),
        ];
        for (x, u) in states.iter().flat_map(|x| {
            [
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
                // No interval: ω is kept.
                WheelIncrement {
                    left_m: 0.01,
                    right_m: 0.02,
                    dt_s: 0.0,
                },
            ]
            .map(|u| (x, u))
        }) {
            let (f, g) = prediction_jacobians(x, &u, D);
            let f = f.to_matrix();
            let (fn_, gn) = numeric(x, &u);
            assert!((f - fn_).abs().max() < 1e-8, "F {u:?}\n{f}\n{fn_}");
            assert!((g - gn).abs().max() < 1e-6, "G {u:?}\n{g}\n{gn}");
        }
    }

    #[test]
    fn the_mean_is_the_odometry_arc() {
        let x = StateVector::from_column_slice(&[0.5, 0.25, -1.0, 0.0, 0.0, 0.0, 1.0]);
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
