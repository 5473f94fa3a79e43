//! [`Spread`]: the five numbers and whiskers of a boxplot (paper Fig. 12B).

use serde::{Deserialize, Serialize};

/// A boxplot of samples: extremes, quartiles, median and Tukey whiskers.
///
/// Quartiles interpolate linearly between order statistics (Hyndman & Fan type 7, the
/// default of NumPy and R): the `p`-quantile of sorted `x[0..n]` is at position
/// `p·(n − 1)`. The whiskers are the most extreme samples within 1.5 IQR of the
/// quartiles (`whisker_low ≥ q1 − 1.5·(q3 − q1)`, `whisker_high ≤ q3 + 1.5·(q3 − q1)`);
/// samples beyond them are the boxplot's outliers.
///
/// ```
/// use scantwin_core::planes::Spread;
/// let spread = Spread::of(&[1.0, 2.0, 3.0, 4.0, 5.0, 100.0]).unwrap();
/// assert_eq!((spread.q1, spread.median, spread.q3), (2.25, 3.5, 4.75));
/// assert_eq!((spread.whisker_low, spread.whisker_high), (1.0, 5.0));
/// assert_eq!((spread.min, spread.max), (1.0, 100.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Samples.
    pub count: usize,
    /// Smallest sample.
    pub min: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// Largest sample.
    pub max: f64,
    /// Smallest sample ≥ q1 − 1.5 IQR.
    pub whisker_low: f64,
    /// Largest sample ≤ q3 + 1.5 IQR.
    pub whisker_high: f64,
}

impl Spread {
    /// The boxplot of `samples` (any order); `None` if empty or any sample is NaN.
    pub fn of(samples: &[f64]) -> Option<Self> {
        let mut sorted = samples.to_vec();
        Self::of_unsorted(&mut sorted)
    }

    /// As [`Self::of`], sorting `samples` in place instead of copying.
    pub fn of_unsorted(samples: &mut [f64]) -> Option<Self> {
        if samples.is_empty() || samples.iter().any(|s| s.is_nan()) {
            return None;
        }
        samples.sort_unstable_by(f64::total_cmp);
        let sorted = &*samples;
        let quantile = |p: f64| {
            let position = p * (sorted.len() - 1) as f64;
            let below = position.floor() as usize;
            let above = (below + 1).min(sorted.len() - 1);
            let fraction = position - below as f64;
            sorted[below] + fraction * (sorted[above] - sorted[below])
        };
        let (q1, median, q3) = (quantile(0.25), quantile(0.5), quantile(0.75));
        let reach = 1.5 * (q3 - q1);
        let (low_fence, high_fence) = (q1 - reach, q3 + reach);
        let whisker_low = sorted
            .iter()
            .copied()
            .find(|&s| s >= low_fence)
            .unwrap_or(q1);
        let whisker_high = sorted
            .iter()
            .rev()
            .copied()
            .find(|&s| s <= high_fence)
            .unwrap_or(q3);
        Some(Self {
            count: sorted.len(),
            min: sorted[0],
            q1,
            median,
            q3,
            max: sorted[sorted.len() - 1],
            whisker_low,
            whisker_high,
        })
    }

    /// The interquartile range `q3 − q1`.
    pub fn iqr(&self) -> f64 {
        self.q3 - self.q1
    }
}
