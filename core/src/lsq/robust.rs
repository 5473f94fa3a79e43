//! Robust losses as weights of iteratively reweighted least squares, and the robust
//! scale of residuals.

/// `1 / Φ⁻¹(3/4)`: the MAD of a normal distribution times this is its σ.
const MAD_TO_SIGMA: f64 = 1.4826;

/// A robust loss `ρ` on a residual, used through its IRLS weight: minimising
/// `Σ wᵢ rᵢ²` with `wᵢ` from the residuals at the current parameters and re-weighting
/// has the robust cost's stationary points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Loss {
    /// Least squares: every weight 1.
    Squared,
    /// Huber with threshold `k` on `|r|`: quadratic inside, linear outside; weight
    /// `min(1, k / |r|)`.
    Huber {
        /// The threshold, in the residual's unit.
        threshold: f64,
    },
    /// Cauchy with scale `c` on a squared norm `s = eᵀΩe`: `ρ(s) = c² ln(1 + s/c²)`,
    /// weight `ρ'(s) = 1 / (1 + s/c²)`.
    Cauchy {
        /// The scale `c`, in the unit of `√s`.
        scale: f64,
    },
}

impl Loss {
    /// The IRLS weight of a residual `r` (for [`Loss::Cauchy`], `r` is `√s`).
    pub fn weight(&self, r: f64) -> f64 {
        match *self {
            Loss::Squared => 1.0,
            Loss::Huber { threshold } => {
                if r.abs() <= threshold {
                    1.0
                } else {
                    threshold / r.abs()
                }
            }
            Loss::Cauchy { .. } => self.weight_of_squared(r * r),
        }
    }

    /// The IRLS weight `ρ'(s)` of a squared residual `s`.
    pub fn weight_of_squared(&self, s: f64) -> f64 {
        match *self {
            Loss::Squared => 1.0,
            Loss::Huber { .. } => self.weight(s.sqrt()),
            Loss::Cauchy { scale } => 1.0 / (1.0 + s / (scale * scale)),
        }
    }

    /// The robust cost `ρ(s)` of a squared residual `s` (`s` itself for least squares;
    /// for Huber `s` inside, `2k|r| − k²` outside).
    pub fn cost_of_squared(&self, s: f64) -> f64 {
        match *self {
            Loss::Squared => s,
            Loss::Huber { threshold } => {
                let r = s.sqrt();
                if r <= threshold {
                    s
                } else {
                    2.0 * threshold * r - threshold * threshold
                }
            }
            Loss::Cauchy { scale } => {
                let c2 = scale * scale;
                c2 * (s / c2).ln_1p()
            }
        }
    }
}

/// The median of `values` (the upper one of an even count); NaN when empty.
pub fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mid = values.len() / 2;
    values.select_nth_unstable_by(mid, f64::total_cmp);
    values[mid]
}

/// The robust σ of zero-centred residuals: `1.4826 · median |r|` (the MAD about zero,
/// scaled to a normal distribution's σ); NaN when empty.
pub fn mad_sigma(residuals: &[f64]) -> f64 {
    MAD_TO_SIGMA * median(residuals.iter().map(|r| r.abs()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_mad_of_known_values() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
        assert!(median(Vec::new()).is_nan());
        assert_eq!(mad_sigma(&[-1.0, 2.0, 0.5]), 1.4826);
    }

    #[test]
    fn huber_and_cauchy_down_weight_an_outlier() {
        let huber = Loss::Huber { threshold: 1.0 };
        assert_eq!(huber.weight(0.5), 1.0);
        assert_eq!(huber.weight(-4.0), 0.25);
        assert_eq!(huber.cost_of_squared(16.0), 7.0);
        let cauchy = Loss::Cauchy { scale: 3.0 };
        assert!((cauchy.weight(0.1) - 1.0).abs() < 2e-3);
        assert_eq!(cauchy.weight_of_squared(81.0), 0.1);
        assert!((cauchy.cost_of_squared(81.0) - 9.0 * 10f64.ln()).abs() < 1e-12);
        assert_eq!(Loss::Squared.weight(100.0), 1.0);
    }

    /// A line fitted through points with one gross outlier: plain least squares is
    /// pulled off, IRLS with Huber weights set by the MAD comes back to the line.
    #[test]
    fn irls_with_huber_weights_ignores_an_outlier() {
        let xs: Vec<f64> = (0..21).map(|i| i as f64 * 0.5).collect();
        // y = 2x + 1 with a small alternating noise, one point 40 off.
        let mut ys: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| 2.0 * x + 1.0 + if i % 2 == 0 { 0.01 } else { -0.01 })
            .collect();
        ys[7] += 40.0;
        let fit = |weights: &[f64]| {
            let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for ((x, y), w) in xs.iter().zip(&ys).zip(weights) {
                sw += w;
                sx += w * x;
                sy += w * y;
                sxx += w * x * x;
                sxy += w * x * y;
            }
            let slope = (sw * sxy - sx * sy) / (sw * sxx - sx * sx);
            (slope, (sy - slope * sx) / sw)
        };
        let mut weights = vec![1.0; xs.len()];
        let plain = fit(&weights);
        assert!((plain.0 - 2.0).abs() > 0.05 || (plain.1 - 1.0).abs() > 0.5);
        let mut line = plain;
        for _ in 0..20 {
            let residuals: Vec<f64> = xs
                .iter()
                .zip(&ys)
                .map(|(x, y)| y - line.0 * x - line.1)
                .collect();
            let loss = Loss::Huber {
                threshold: 1.345 * mad_sigma(&residuals),
            };
            weights = residuals.iter().map(|r| loss.weight(*r)).collect();
            line = fit(&weights);
        }
        assert!(weights[7] < 0.01, "outlier weight {}", weights[7]);
        assert!((line.0 - 2.0).abs() < 0.01, "slope {}", line.0);
        assert!((line.1 - 1.0).abs() < 0.05, "intercept {}", line.1);
    }
}
