//! [`remove_statistical_outliers`]: drop points far from their neighbours (as PCL's
//! `StatisticalOutlierRemoval` and Open3D's `remove_statistical_outlier`).

use std::num::NonZero;

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use serde::{Deserialize, Serialize};

use super::{PlaneError, PointSet};

type Tree = ImmutableKdTree<f64, u32, 3, 32>;

/// Settings of [`remove_statistical_outliers`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OutlierConfig {
    /// k: neighbours whose mean distance is each point's statistic.
    pub neighbours: usize,
    /// A point goes when its statistic exceeds the mean by more than this many standard
    /// deviations.
    pub n_sigma: f64,
}

impl Default for OutlierConfig {
    /// k = 20, 2 σ (Open3D's tutorial values).
    fn default() -> Self {
        Self {
            neighbours: 20,
            n_sigma: 2.0,
        }
    }
}

impl OutlierConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), PlaneError> {
        if self.neighbours == 0 {
            return Err(PlaneError::InvalidSetting {
                name: "neighbours",
                value: 0.0,
                expected: "at least 1",
            });
        }
        if !(self.n_sigma.is_finite() && self.n_sigma >= 0.0) {
            return Err(PlaneError::InvalidSetting {
                name: "n_sigma",
                value: self.n_sigma,
                expected: "a finite number ≥ 0",
            });
        }
        Ok(())
    }
}

/// What [`remove_statistical_outliers`] kept.
#[derive(Debug, Clone, PartialEq)]
pub struct OutlierRemoval {
    /// Indices of the points kept, ascending.
    pub kept: Vec<usize>,
    /// Points removed.
    pub removed: usize,
    /// Mean over all points of the mean distance to their k nearest neighbours, m.
    pub mean_distance_m: f64,
    /// Sample standard deviation (n − 1) of that statistic, m.
    pub std_distance_m: f64,
    /// Points with a statistic above this were removed, m.
    pub threshold_m: f64,
}

/// Statistical outlier removal: for every point the mean distance `d_i` to its `k`
/// nearest other points (a kd-tree query of k + 1, itself left out, as PCL does; Open3D
/// counts the point itself as one of the k); `μ` and `s` the mean and sample standard
/// deviation of the `d_i`; points with `d_i > μ + n_sigma · s` are removed.
/// Deterministic: no randomness, `kept` in input order.
///
/// Errors: [`PlaneError::TooFewPoints`] with k or fewer points,
/// [`PlaneError::InvalidSetting`].
///
/// ```
/// use scantwin_core::planes::{OutlierConfig, PointSet, remove_statistical_outliers};
/// let mut points: Vec<[f64; 3]> =
///     (0..100).map(|i| [f64::from(i % 10) * 0.1, f64::from(i / 10) * 0.1, 0.0]).collect();
/// points.push([0.5, 0.5, 3.0]);
/// let set = PointSet::from_points(&points)?;
/// let config = OutlierConfig { neighbours: 8, n_sigma: 2.0 };
/// let removal = remove_statistical_outliers(&set, &config)?;
/// assert_eq!(removal.removed, 1);
/// assert_eq!(removal.kept, (0..100).collect::<Vec<_>>());
/// # Ok::<(), scantwin_core::planes::PlaneError>(())
/// ```
pub fn remove_statistical_outliers(
    set: &PointSet,
    config: &OutlierConfig,
) -> Result<OutlierRemoval, PlaneError> {
    config.validate()?;
    let k = config.neighbours;
    if set.len() <= k {
        return Err(PlaneError::TooFewPoints {
            step: "statistical outlier removal",
            found: set.len(),
            needed: k + 1,
        });
    }
    let points = set.points_m();
    let tree = Tree::new_from_slice(&points);
    let query = NonZero::new(k + 1).unwrap_or(NonZero::<usize>::MIN);
    let statistic: Vec<f64> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let neighbours = tree.nearest_n::<SquaredEuclidean>(p, query);
            // Leave the point itself out; with more than k exact duplicates it may not be
            // among the results, and then the first k (all at distance 0) are the k.
            let others = neighbours
                .iter()
                .filter(|n| n.item as usize != i)
                .take(k)
                .map(|n| n.distance.sqrt());
            others.sum::<f64>() / k as f64
        })
        .collect();
    let n = statistic.len() as f64;
    let mean = statistic.iter().sum::<f64>() / n;
    let variance = statistic.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let std = variance.sqrt();
    let threshold_m = mean + config.n_sigma * std;
    let kept: Vec<usize> = (0..statistic.len())
        .filter(|&i| statistic[i] <= threshold_m)
        .collect();
    Ok(OutlierRemoval {
        removed: statistic.len() - kept.len(),
        kept,
        mean_distance_m: mean,
        std_distance_m: std,
        threshold_m,
    })
}
