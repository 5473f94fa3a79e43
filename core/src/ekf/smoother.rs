//! Rauch–Tung–Striebel smoothing of the filter's trajectory: every pose revised with
//! what the filter learnt after it (the odometry scale found in a turn, above all).

use super::motion_model::{OFFSET, THETA, X, Y};
use super::{StateMatrix, StateVector};
use crate::frames::wrap_angle;
use crate::trajectory::StampedPose;

/// One prediction: the filtered state it started from, its Jacobian, and the predicted
/// state it produced.
#[derive(Debug, Clone, Copy)]
struct Step {
    filtered_x: StateVector,
    filtered_p: StateMatrix,
    f: StateMatrix,
    predicted_x: StateVector,
    predicted_p: StateMatrix,
}

/// What the filter records for [`SmootherLog::smooth`]: each prediction and each
/// emitted pose with the number of predictions before it (≈ 1.3 kB per prediction:
/// ~30 MB for the two-minute lab loop, so it is off unless asked for).
#[derive(Debug, Clone, Default)]
pub(crate) struct SmootherLog {
    steps: Vec<Step>,
    emitted: Vec<(usize, StampedPose)>,
}

impl SmootherLog {
    pub(crate) fn record_prediction(
        &mut self,
        filtered: (&StateVector, &StateMatrix),
        f: &StateMatrix,
        predicted: (&StateVector, &StateMatrix),
    ) {
        self.steps.push(Step {
            filtered_x: *filtered.0,
            filtered_p: *filtered.1,
            f: *f,
            predicted_x: *predicted.0,
            predicted_p: *predicted.1,
        });
    }

    pub(crate) fn record_emitted(&mut self, pose: StampedPose) {
        self.emitted.push((self.steps.len(), pose));
    }

    /// The emitted poses, smoothed with `last` (the filter's final state):
    ///
    /// `C_k = P_k Fᵀ_{k+1} P⁻_{k+1}⁻¹`, `x̃_k = x_k + C_k (x̃_{k+1} − x⁻_{k+1})`,
    /// `P̃_k = P_k + C_k (P̃_{k+1} − P⁻_{k+1}) C_kᵀ`, angle differences wrapped.
    pub(crate) fn smooth(&self, last: (&StateVector, &StateMatrix)) -> Vec<StampedPose> {
        let n = self.steps.len();
        // smoothed[k]: the state before prediction k (k = n: the final state).
        let mut smoothed: Vec<(StateVector, StateMatrix)> = vec![(*last.0, *last.1); n + 1];
        for k in (0..n).rev() {
            let step = &self.steps[k];
            let Some(inverse) = masked_inverse(&step.predicted_p) else {
                smoothed[k] = (step.filtered_x, step.filtered_p);
                continue;
            };
            let gain = step.filtered_p * step.f.transpose() * inverse;
            let (next_x, next_p) = smoothed[k + 1];
            let mut dx = next_x - step.predicted_x;
            dx[THETA] = wrap_angle(dx[THETA]);
            dx[OFFSET] = wrap_angle(dx[OFFSET]);
            let mut x = step.filtered_x + gain * dx;
            x[THETA] = wrap_angle(x[THETA]);
            let p = step.filtered_p + gain * (next_p - step.predicted_p) * gain.transpose();
            smoothed[k] = (x, 0.5 * (p + p.transpose()));
        }
        self.emitted
            .iter()
            .map(|(k, pose)| {
                let (x, p) = &smoothed[*k];
                let mut out = *pose;
                out.pose.x_m = x[X];
                out.pose.y_m = x[Y];
                out.pose.yaw_rad = x[THETA];
                out.covariance = p.fixed_view::<3, 3>(0, 0).into_owned();
                out
            })
            .collect()
    }
}

/// The inverse of `p` on the components with non-zero variance (a state held exactly,
/// such as an unestimated bias, has a zero row and column and gets zero gain).
fn masked_inverse(p: &StateMatrix) -> Option<StateMatrix> {
    let free: Vec<usize> = (0..p.nrows()).filter(|&i| p[(i, i)] > 0.0).collect();
    let n = free.len();
    let block = nalgebra::DMatrix::from_fn(n, n, |r, c| p[(free[r], free[c])]);
    let inverse = block.try_inverse()?;
    let mut out = StateMatrix::zeros();
    for (r, &i) in free.iter().enumerate() {
        for (c, &j) in free.iter().enumerate() {
            out[(i, j)] = inverse[(r, c)];
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::PlanarPose;

    /// A constant state (F = I, no process noise) measured directly with noise: the
    /// smoothed state at every step is the final filtered one (the mean of all readings).
    #[test]
    fn without_process_noise_every_smoothed_state_is_the_final_one() {
        let mut log = SmootherLog::default();
        let mut x = StateVector::zeros();
        let mut p = StateMatrix::identity() * 100.0;
        let r = 0.04;
        let readings = [0.3, 0.1, 0.25, 0.18, 0.22, 0.05, 0.4];
        for (k, z) in readings.iter().enumerate() {
            // Predict (identity), then update every component with the same reading.
            log.record_prediction((&x, &p), &StateMatrix::identity(), (&x, &p));
            for i in 0..STATE_DIM_TEST {
                let gain = p[(i, i)] / (p[(i, i)] + r);
                x[i] += gain * (z - x[i]);
                p[(i, i)] *= 1.0 - gain;
            }
            log.record_emitted(StampedPose::exact(k as i64, PlanarPose::default()));
        }
        let smoothed = log.smooth((&x, &p));
        assert_eq!(smoothed.len(), readings.len());
        for pose in &smoothed {
            assert!((pose.pose.x_m - x[X]).abs() < 1e-12, "{pose:?} vs {}", x[X]);
            assert!((pose.pose.y_m - x[Y]).abs() < 1e-12);
        }
        let mean = readings.iter().sum::<f64>() / readings.len() as f64;
        assert!((x[X] - mean).abs() < 1e-3);
    }

    const STATE_DIM_TEST: usize = super::super::STATE_DIM;
}
