//! The observability verdict and the delete-one-block jackknife of a calibration.

use nalgebra::{Matrix3, SymmetricEigen};

use super::{CalibrationError, Observability};

pub(super) const ANGLE_NAMES: [&str; 3] = ["alpha (yaw)", "beta (pitch)", "gamma (roll)"];

/// Refuses when some direction of the angles would have σ above `limit_rad` given the
/// residual variance `s2`, naming the angle that direction is mostly made of.
pub(super) fn verdict(
    normal: &Matrix3<f64>,
    s2: f64,
    limit_rad: f64,
) -> Result<Observability, CalibrationError> {
    let eigen = SymmetricEigen::new(*normal);
    let mut order = [0_usize, 1, 2];
    order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
    let eigenvalues = order.map(|i| eigen.eigenvalues[i]);
    let eigenvectors = order.map(|i| {
        let v = eigen.eigenvectors.column(i);
        [v[0], v[1], v[2]]
    });
    // No positive eigenvalue at all: the information is zero to rounding, nothing is
    // determined (the ratio of two rounding errors could come out small or negative).
    let condition = if eigenvalues[2] > 0.0 {
        eigenvalues[2] / eigenvalues[0].max(f64::MIN_POSITIVE)
    } else {
        f64::INFINITY
    };
    for (value, vector) in eigenvalues.iter().zip(&eigenvectors) {
        let sigma_rad = (s2 / value.max(f64::MIN_POSITIVE)).sqrt();
        if sigma_rad > limit_rad || !sigma_rad.is_finite() {
            let weakest = (0..3)
                .max_by(|&i, &j| vector[i].abs().total_cmp(&vector[j].abs()))
                .unwrap_or(0);
            return Err(CalibrationError::Unobservable {
                angle: ANGLE_NAMES[weakest],
                sigma_rad,
                limit_rad,
                condition,
            });
        }
    }
    Ok(Observability {
        eigenvalues,
        eigenvectors,
        condition_number: condition,
    })
}

/// The block of each of `stamps` when their time span is cut into `blocks` equal parts.
pub(super) fn time_blocks(stamps: &[i64], blocks: usize) -> Vec<usize> {
    let blocks = blocks.max(1);
    let t0 = stamps.iter().copied().min().unwrap_or(0);
    let t1 = stamps.iter().copied().max().unwrap_or(0);
    let span = (t1 - t0).max(1) as f64;
    stamps
        .iter()
        .map(|&t| (((t - t0) as f64 / span * blocks as f64) as usize).min(blocks - 1))
        .collect()
}

/// The delete-one-block jackknife's σ of each angle from the `B` re-fits:
/// `σ² = (B − 1)/B Σ (θ_b − θ̄)²`; NaN with fewer than two re-fits.
pub(super) fn jackknife_sigma(estimates: &[[f64; 3]]) -> [f64; 3] {
    if estimates.len() < 2 {
        return [f64::NAN; 3];
    }
    let n = estimates.len() as f64;
    [0, 1, 2].map(|k| {
        let mean = estimates.iter().map(|e| e[k]).sum::<f64>() / n;
        ((n - 1.0) / n * estimates.iter().map(|e| (e[k] - mean).powi(2)).sum::<f64>()).sqrt()
    })
}
