//! The measurement model: the sensor's motion over a tuple predicted from the wheel
//! radii, the wheel separation and the sensor's planar pose on the base, and its
//! Jacobian.
//!
//! Over an interval the wheels turn `a_L = φ_L T`, `a_R = φ_R T`; the base moves along
//! an arc of length `d = (r_L a_L + r_R a_R)/2` and turns by `θ = (r_R a_R − r_L a_L)/b`,
//! ending at `o = (d sin θ/θ, d (1 − cos θ)/θ, θ)`. The sensor at `ℓ` on the base sees
//! `s = ℓ⁻¹ ⊕ o ⊕ ℓ`.

use nalgebra::{Matrix2, Matrix3x6, Vector2, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::OdometryTuple;
use crate::frames::wrap_angle;

/// What the calibration estimates: the odometry's intrinsics and the sensor's planar
/// pose on the base.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OdometryParameters {
    /// r_L, the left wheel's radius, m.
    pub wheel_radius_left_m: f64,
    /// r_R, the right wheel's radius, m.
    pub wheel_radius_right_m: f64,
    /// b, the distance between the wheels' contacts (the axle), m.
    pub wheel_separation_m: f64,
    /// ℓx, the sensor's position ahead of the centre of the axle, m.
    pub sensor_x_m: f64,
    /// ℓy, the sensor's position to the left, m.
    pub sensor_y_m: f64,
    /// ℓθ, the sensor's heading on the base, rad.
    pub sensor_theta_rad: f64,
}

impl OdometryParameters {
    /// `(r_L, r_R, b, ℓx, ℓy, ℓθ)`, the order of [`Parameter::ALL`](super::Parameter::ALL)
    /// and of the covariance.
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.wheel_radius_left_m,
            self.wheel_radius_right_m,
            self.wheel_separation_m,
            self.sensor_x_m,
            self.sensor_y_m,
            self.sensor_theta_rad,
        )
    }

    /// The inverse of [`OdometryParameters::to_vector`].
    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Self {
            wheel_radius_left_m: v[0],
            wheel_radius_right_m: v[1],
            wheel_separation_m: v[2],
            sensor_x_m: v[3],
            sensor_y_m: v[4],
            sensor_theta_rad: v[5],
        }
    }

    /// The base's motion over `tuple` as these intrinsics dead-reckon it,
    /// `(x m, y m, θ rad)` in the base's frame at the interval's start.
    pub fn base_motion(&self, tuple: &OdometryTuple) -> [f64; 3] {
        let (distance, theta) = self.arc(tuple);
        let arc = ArcFactors::new(theta);
        [distance * arc.along, distance * arc.across, theta]
    }

    /// The sensor's motion over `tuple` these parameters predict, `ℓ⁻¹ ⊕ o ⊕ ℓ`.
    pub fn sensor_motion(&self, tuple: &OdometryTuple) -> [f64; 3] {
        let (prediction, _) = predict(self, tuple);
        [prediction[0], prediction[1], prediction[2]]
    }

    /// The arc's length and the base's rotation over `tuple`.
    fn arc(&self, tuple: &OdometryTuple) -> (f64, f64) {
        let (a_l, a_r) = tuple.wheel_angles_rad();
        let distance = 0.5 * (self.wheel_radius_left_m * a_l + self.wheel_radius_right_m * a_r);
        let theta = (self.wheel_radius_right_m * a_r - self.wheel_radius_left_m * a_l)
            / self.wheel_separation_m;
        (distance, theta)
    }
}

/// The chord of an arc of unit length turning by θ, `(sin θ/θ, (1 − cos θ)/θ)`, and
/// their derivatives in θ; by series near θ = 0, where the closed forms cancel.
#[derive(Debug, Clone, Copy)]
pub(super) struct ArcFactors {
    pub(super) along: f64,
    pub(super) across: f64,
    d_along: f64,
    d_across: f64,
}

impl ArcFactors {
    pub(super) fn new(theta: f64) -> Self {
        let t2 = theta * theta;
        if theta.abs() < 1e-3 {
            // Truncation below 1e-17 at |θ| = 1e-3.
            Self {
                along: 1.0 - t2 / 6.0 + t2 * t2 / 120.0,
                across: theta * (0.5 - t2 / 24.0 + t2 * t2 / 720.0),
                d_along: theta * (-1.0 / 3.0 + t2 / 30.0),
                d_across: 0.5 - t2 / 8.0 + t2 * t2 / 144.0,
            }
        } else {
            let (sin, cos) = theta.sin_cos();
            let versine = 2.0 * (0.5 * theta).sin().powi(2);
            Self {
                along: sin / theta,
                across: versine / theta,
                d_along: (theta * cos - sin) / t2,
                d_across: (theta * sin - versine) / t2,
            }
        }
    }
}

fn rotation(angle: f64) -> Matrix2<f64> {
    let (sin, cos) = angle.sin_cos();
    Matrix2::new(cos, -sin, sin, cos)
}

/// The predicted sensor motion `ℓ⁻¹ ⊕ o ⊕ ℓ` and its Jacobian in
/// `(r_L, r_R, b, ℓx, ℓy, ℓθ)`.
pub(super) fn predict(
    p: &OdometryParameters,
    tuple: &OdometryTuple,
) -> (Vector3<f64>, Matrix3x6<f64>) {
    let (a_l, a_r) = tuple.wheel_angles_rad();
    let b = p.wheel_separation_m;
    let (distance, theta) = p.arc(tuple);
    let arc = ArcFactors::new(theta);
    let lever = Vector2::new(p.sensor_x_m, p.sensor_y_m);
    let turn = rotation(theta);
    let back = rotation(-p.sensor_theta_rad);
    // u = o_t + (R(θ) − I) ℓ_t, the lever's end displaced, in the base's start frame.
    let chord = Vector2::new(arc.along, arc.across);
    let u = distance * chord + (turn - Matrix2::identity()) * lever;
    let translation = back * u;

    let d_theta = [-a_l / b, a_r / b, -theta / b];
    let d_distance = [0.5 * a_l, 0.5 * a_r, 0.0];
    let du_dtheta =
        distance * Vector2::new(arc.d_along, arc.d_across) + turn * Vector2::new(-lever.y, lever.x);
    let mut jacobian = Matrix3x6::zeros();
    for k in 0..3 {
        let column = back * (du_dtheta * d_theta[k] + chord * d_distance[k]);
        jacobian[(0, k)] = column.x;
        jacobian[(1, k)] = column.y;
        jacobian[(2, k)] = d_theta[k];
    }
    let d_lever = back * (turn - Matrix2::identity());
    jacobian.fixed_view_mut::<2, 2>(0, 3).copy_from(&d_lever);
    let d_heading = back * Vector2::new(u.y, -u.x);
    jacobian[(0, 5)] = d_heading.x;
    jacobian[(1, 5)] = d_heading.y;
    (Vector3::new(translation.x, translation.y, theta), jacobian)
}

/// The two disagreements of a tuple with a set of parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Disagreement {
    /// `ℓ ⊕ s − o ⊕ ℓ` (translation m, m; rotation rad): what outlier rejection ranks.
    pub(super) closure: [f64; 3],
    /// The predicted sensor motion less the measured one: what the noise is estimated
    /// from.
    pub(super) sensor: [f64; 3],
}

pub(super) fn disagreement(p: &OdometryParameters, tuple: &OdometryTuple) -> Disagreement {
    let o = p.base_motion(tuple);
    let s = tuple.sensor_motion;
    let lever = Vector2::new(p.sensor_x_m, p.sensor_y_m);
    let l_plus_s = lever + rotation(p.sensor_theta_rad) * Vector2::new(s[0], s[1]);
    let o_plus_l = Vector2::new(o[0], o[1]) + rotation(o[2]) * lever;
    let closure = l_plus_s - o_plus_l;
    let predicted = p.sensor_motion(tuple);
    Disagreement {
        closure: [closure.x, closure.y, wrap_angle(s[2] - o[2])],
        sensor: [
            predicted[0] - s[0],
            predicted[1] - s[1],
            wrap_angle(predicted[2] - s[2]),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parameters() -> OdometryParameters {
        OdometryParameters {
            wheel_radius_left_m: 0.0345,
            wheel_radius_right_m: 0.0353,
            wheel_separation_m: 0.204,
            sensor_x_m: 0.15,
            sensor_y_m: -0.03,
            sensor_theta_rad: 0.4,
        }
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let p = parameters();
        let tuples = [
            (1.0, 2.0, 3.0),
            (0.8, -4.0, 4.1),
            (0.5, 5.0, 5.0),
            (1.2, 3.0, 3.0 + 1e-5),
        ];
        for (t, pl, pr) in tuples {
            let tuple = OdometryTuple {
                interval_s: t,
                left_rate_rps: pl,
                right_rate_rps: pr,
                sensor_motion: [0.0; 3],
            };
            let (_, jacobian) = predict(&p, &tuple);
            let x = p.to_vector();
            for k in 0..6 {
                let h = 1e-6;
                let mut plus = x;
                plus[k] += h;
                let mut minus = x;
                minus[k] -= h;
                let (fp, _) = predict(&OdometryParameters::from_vector(&plus), &tuple);
                let (fm, _) = predict(&OdometryParameters::from_vector(&minus), &tuple);
                let numeric = (fp - fm) / (2.0 * h);
                for row in 0..3 {
                    // Central differences err by h² f''' ≈ 1e-12 and ε f/h ≈ 1e-10.
                    assert!(
                        (numeric[row] - jacobian[(row, k)]).abs() < 1e-8,
                        "{t} {pl} {pr}: d{row}/d{k}: {} vs {}",
                        numeric[row],
                        jacobian[(row, k)]
                    );
                }
            }
        }
    }

    #[test]
    fn arc_factors_join_their_series() {
        for theta in [1e-3_f64, -1e-3] {
            let series = ArcFactors::new(theta * (1.0 - 1e-12));
            let closed = ArcFactors::new(theta * (1.0 + 1e-12));
            assert!((series.along - closed.along).abs() < 1e-12);
            assert!((series.across - closed.across).abs() < 1e-12);
            assert!((series.d_along - closed.d_along).abs() < 1e-9);
            assert!((series.d_across - closed.d_across).abs() < 1e-9);
        }
    }

    #[test]
    fn sensor_at_the_centre_sees_the_base_motion() {
        let p = OdometryParameters {
            sensor_x_m: 0.0,
            sensor_y_m: 0.0,
            sensor_theta_rad: 0.0,
            ..parameters()
        };
        let tuple = OdometryTuple {
            interval_s: 1.0,
            left_rate_rps: 2.0,
            right_rate_rps: 3.0,
            sensor_motion: [0.0; 3],
        };
        let o = p.base_motion(&tuple);
        let s = p.sensor_motion(&tuple);
        for k in 0..3 {
            assert!((o[k] - s[k]).abs() < 1e-15);
        }
        // Turned by (r_R·3 − r_L·2)/b along an arc of (r_L·2 + r_R·3)/2.
        let theta = (0.0353 * 3.0 - 0.0345 * 2.0) / 0.204;
        let distance = (0.0345 * 2.0 + 0.0353 * 3.0) / 2.0;
        assert!((o[2] - theta).abs() < 1e-15);
        let radius = distance / theta;
        assert!((o[0] - radius * theta.sin()).abs() < 1e-15);
        assert!((o[1] - radius * (1.0 - theta.cos())).abs() < 1e-15);
    }
}
