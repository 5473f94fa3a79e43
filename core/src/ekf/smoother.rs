//! Rauch–Tung–Striebel smoothing of the filter's trajectory: every pose revised with
//! what the filter learnt after it (the odometry scale found in a turn, above all).

use super::motion_model::{OFFSET, THETA, X, Y};
use super::{STATE_DIM, StateMatrix, StateVector};
use crate::frames::wrap_angle;
use crate::trajectory::StampedPose;

/// One prediction: the filtered state it started from, its Jacobian, and the predicted
/// state it produced (the covariances as upper triangles).
#[derive(Debug, Clone, Copy)]
struct Step {
    filtered_x: StateVector,
    filtered_p: Packed,
    f: StateMatrix,
    predicted_x: StateVector,
    predicted_p: Packed,
}

/// Entries of a symmetric state matrix's upper triangle.
const PACKED: usize = STATE_DIM * (STATE_DIM + 1) / 2;

/// A symmetric state matrix by its upper triangle, row by row.
#[derive(Debug, Clone, Copy)]
struct Packed([f64; PACKED]);

impl Packed {
    fn of(m: &StateMatrix) -> Self {
        let mut out = [0.0; PACKED];
        let mut k = 0;
        for r in 0..STATE_DIM {
            for c in r..STATE_DIM {
                out[k] = m[(r, c)];
                k += 1;
            }
        }
        Self(out)
    }

    fn unpack(&self) -> StateMatrix {
        let mut m = StateMatrix::zeros();
        let mut k = 0;
        for r in 0..STATE_DIM {
            for c in r..STATE_DIM {
                m[(r, c)] = self.0[k];
                m[(c, r)] = self.0[k];
                k += 1;
            }
        }
        m
    }
}

/// What the filter records for [`SmootherLog::smooth`]: each prediction and each
/// emitted pose with the number of predictions before it (≈ 0.95 kB per prediction:
/// ~20 MB for the two-minute lab loop, so it is off unless asked for).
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
            filtered_p: Packed::of(filtered.1),
            f: *f,
            predicted_x: *predicted.0,
            predicted_p: Packed::of(predicted.1),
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
        // Backwards from the final state, one smoothed state at a time (the state before
        // prediction k), each emitted pose read off as its step is reached.
        let mut out: Vec<StampedPose> = Vec::with_capacity(self.emitted.len());
        let mut emitted = self.emitted.iter().rev().peekable();
        let (mut x, mut p) = (*last.0, *last.1);
        let mut k = self.steps.len();
        loop {
            while let Some((_, pose)) = emitted.next_if(|(at, _)| *at == k) {
                let mut pose = *pose;
                pose.pose.x_m = x[X];
                pose.pose.y_m = x[Y];
                pose.pose.yaw_rad = x[THETA];
                pose.covariance = p.fixed_view::<3, 3>(0, 0).into_owned();
                out.push(pose);
            }
            if k == 0 {
                break;
            }
            k -= 1;
            let step = &self.steps[k];
            let (filtered_p, predicted_p) = (step.filtered_p.unpack(), step.predicted_p.unpack());
            let Some(inverse) = masked_inverse(&predicted_p) else {
                (x, p) = (step.filtered_x, filtered_p);
                continue;
            };
            let gain = filtered_p * step.f.transpose() * inverse;
            let mut dx = x - step.predicted_x;
            dx[THETA] = wrap_angle(dx[THETA]);
            dx[OFFSET] = wrap_angle(dx[OFFSET]);
            let mut smoothed_x = step.filtered_x + gain * dx;
            smoothed_x[THETA] = wrap_angle(smoothed_x[THETA]);
            let smoothed_p = filtered_p + gain * (p - predicted_p) * gain.transpose();
            (x, p) = (smoothed_x, 0.5 * (smoothed_p + smoothed_p.transpose()));
        }
        out.reverse();
        out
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
