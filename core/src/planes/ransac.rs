//! [`segment_plane`]: the RANSAC plane of a point set, refitted by least squares.

use serde::{Deserialize, Serialize};

use super::error::require_positive;
use super::inlier_count::{LocalPlane, NO_PLANE, count_inliers, inlier_indices, local_plane};
use super::least_squares::fit_least_squares;
use super::{Plane, PlaneError, PointSet};
use crate::rng::SplitMix64;

/// Hypotheses counted per pass over the points (and the granularity of the adaptive
/// stop: a run ends at a multiple of this or at the cap).
pub const HYPOTHESES_PER_PASS: usize = 32;

/// How many hypotheses RANSAC draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Iterations {
    /// Until the probability of never having drawn three inliers of the best plane so
    /// far falls below `1 − confidence`: with `w` the best inlier ratio,
    /// `N = ⌈ln(1 − confidence) / ln(1 − w³)⌉` (Fischler & Bolles 1981; Hartley &
    /// Zisserman §4.7.1), re-evaluated after every pass of
    /// [`HYPOTHESES_PER_PASS`] hypotheses, never more than `max_iterations`.
    Adaptive {
        /// Probability of drawing at least one all-inlier sample, in (0, 1).
        confidence: f64,
        /// The cap.
        max_iterations: usize,
    },
    /// Exactly `iterations` hypotheses (as Open3D's `segment_plane(…, num_iterations)`).
    Fixed {
        /// Hypotheses to draw.
        iterations: usize,
    },
}

impl Iterations {
    /// The hypotheses needed when the best plane so far has `inliers` of `points`.
    pub fn required(&self, inliers: usize, points: usize) -> usize {
        match *self {
            Self::Fixed { iterations } => iterations,
            Self::Adaptive {
                confidence,
                max_iterations,
            } => {
                let w = inliers as f64 / points.max(1) as f64;
                let all_inliers = w * w * w;
                if all_inliers >= 1.0 {
                    return 1.min(max_iterations);
                }
                let n = (1.0 - confidence).ln() / (-all_inliers).ln_1p();
                if n.is_finite() && n < max_iterations as f64 {
                    (n.ceil() as usize).max(1)
                } else {
                    max_iterations
                }
            }
        }
    }

    fn cap(&self) -> usize {
        match *self {
            Self::Fixed { iterations } => iterations,
            Self::Adaptive { max_iterations, .. } => max_iterations,
        }
    }
}

/// RANSAC settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RansacConfig {
    /// A point is an inlier of a plane within this distance, m.
    pub threshold_m: f64,
    /// How many hypotheses to draw.
    pub iterations: Iterations,
    /// Least-squares refits of the winning plane (0 keeps the three-point plane). The
    /// first fits the hypothesis's inliers; each further one fits the points within
    /// `min(threshold, 3 · rms)` of the previous plane ([`REFIT_CLIP_RMS`], σ-clipping),
    /// so the strips of adjacent perpendicular surfaces that fall inside the threshold
    /// band at a room's edges do not shift the plane (with a 5 cm band on a 4 m room
    /// they moved each wall by about 1 mm). The reported inliers are all points within
    /// the threshold of the final plane.
    pub refits: usize,
    /// Seed of the sample stream: the same seed and points give the same planes.
    pub seed: u64,
}

impl Default for RansacConfig {
    /// 2 cm threshold, adaptive iterations at confidence 0.999 capped at 5000, three
    /// refits, seed 0.
    fn default() -> Self {
        Self {
            threshold_m: 0.02,
            iterations: Iterations::Adaptive {
                confidence: 0.999,
                max_iterations: 5000,
            },
            refits: 3,
            seed: 0,
        }
    }
}

impl RansacConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), PlaneError> {
        require_positive("threshold_m", self.threshold_m)?;
        match self.iterations {
            Iterations::Adaptive {
                confidence,
                max_iterations,
            } => {
                if !(confidence > 0.0 && confidence < 1.0) {
                    return Err(PlaneError::InvalidSetting {
                        name: "confidence",
                        value: confidence,
                        expected: "a probability strictly between 0 and 1",
                    });
                }
                require_positive("max_iterations", max_iterations as f64)
            }
            Iterations::Fixed { iterations } => require_positive("iterations", iterations as f64),
        }
    }
}

/// A fitted plane and its inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFit {
    /// The plane, normal toward the centroid of the points searched.
    pub plane: Plane,
    /// Indices of the points within the threshold of `plane`, ascending.
    pub inliers: Vec<usize>,
    /// Mean of the inliers, m.
    pub centroid_m: [f64; 3],
    /// Root-mean-square distance of the inliers to the plane, m.
    pub rms_m: f64,
    /// Hypotheses drawn.
    pub iterations: usize,
    /// Inliers of the winning three-point hypothesis (before the refits).
    pub hypothesis_inliers: usize,
}

/// The best plane of `set` by RANSAC: `config.iterations` hypotheses, each the plane
/// through three distinct points drawn from the seeded stream and scored by its inlier
/// count over all points (ties: the first drawn wins); then `config.refits`
/// least-squares refits on the inliers, σ-clipped ([`RansacConfig::refits`]). The normal points toward the centroid of `set`.
///
/// Errors: [`PlaneError::TooFewPoints`] below three points,
/// [`PlaneError::NoPlane`] when every sample was degenerate (collinear),
/// [`PlaneError::InvalidSetting`] for a setting out of range.
///
/// ```
/// use scantwin_core::planes::{PointSet, RansacConfig, segment_plane};
/// let mut points = Vec::new();
/// for i in 0..20 {
///     for j in 0..20 {
///         points.push([f64::from(i) * 0.1, f64::from(j) * 0.1, 1.5]);
///     }
/// }
/// points.push([0.5, 0.5, 0.0]); // one point below: the normal faces the centroid
/// let set = PointSet::from_points(&points)?;
/// let fit = segment_plane(&set, &RansacConfig::default())?;
/// assert_eq!(fit.inliers.len(), 400);
/// assert!((fit.plane.normal[2] + 1.0).abs() < 1e-9 && (fit.plane.offset_m + 1.5).abs() < 1e-6);
/// # Ok::<(), scantwin_core::planes::PlaneError>(())
/// ```
pub fn segment_plane(set: &PointSet, config: &RansacConfig) -> Result<PlaneFit, PlaneError> {
    config.validate()?;
    if set.len() < 3 {
        return Err(PlaneError::TooFewPoints {
            step: "RANSAC",
            found: set.len(),
            needed: 3,
        });
    }
    let mut rng = SplitMix64::new(config.seed);
    let best = best_hypothesis(set, config, &mut rng);
    match best.plane {
        Some(plane) => Ok(refine(set, &plane, best, config, set.centroid_m())),
        None => Err(PlaneError::NoPlane {
            points: set.len(),
            best_inliers: 0,
            min_inliers: 3,
            iterations: best.iterations,
            threshold_m: config.threshold_m,
        }),
    }
}

/// The winner of the hypothesis draws.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Hypothesis {
    /// Its plane (world frame); `None` if every sample was degenerate.
    pub(crate) plane: Option<Plane>,
    /// Its inliers.
    pub(crate) inliers: usize,
    /// Hypotheses drawn.
    pub(crate) iterations: usize,
}

/// Draws and scores hypotheses on `set` (at least three points) from `rng`.
pub(crate) fn best_hypothesis(
    set: &PointSet,
    config: &RansacConfig,
    rng: &mut SplitMix64,
) -> Hypothesis {
    let n = set.len();
    debug_assert!(n >= 3);
    let threshold = config.threshold_m as f32;
    let cap = config.iterations.cap();
    let mut best = Hypothesis {
        plane: None,
        inliers: 0,
        iterations: 0,
    };
    let mut planes: Vec<LocalPlane> = Vec::with_capacity(HYPOTHESES_PER_PASS);
    let mut candidates: Vec<Option<Plane>> = Vec::with_capacity(HYPOTHESES_PER_PASS);
    let mut counts = vec![0_usize; HYPOTHESES_PER_PASS];
    while best.iterations < cap {
        let batch = HYPOTHESES_PER_PASS.min(cap - best.iterations);
        planes.clear();
        candidates.clear();
        for _ in 0..batch {
            let [i, j, k] = distinct_triple(rng, n);
            let plane = Plane::through_points(set.point_m(i), set.point_m(j), set.point_m(k));
            planes.push(plane.map_or(NO_PLANE, |p| local_plane(set, &p)));
            candidates.push(plane);
        }
        counts[..batch].fill(0);
        count_inliers(set, &planes, threshold, &mut counts[..batch]);
        for (candidate, &count) in candidates.iter().zip(&counts[..batch]) {
            if candidate.is_some() && (best.plane.is_none() || count > best.inliers) {
                best.plane = *candidate;
                best.inliers = count;
            }
        }
        best.iterations += batch;
        if best.iterations >= config.iterations.required(best.inliers, n) {
            break;
        }
    }
    best
}

/// Points farther than this many rms distances from a refitted plane are left out of
/// the next refit (but stay inliers).
pub const REFIT_CLIP_RMS: f64 = 3.0;

/// Refits `plane` by least squares `config.refits` times (see [`RansacConfig::refits`])
/// and orients it toward `toward`.
pub(crate) fn refine(
    set: &PointSet,
    plane: &Plane,
    hypothesis: Hypothesis,
    config: &RansacConfig,
    toward: [f64; 3],
) -> PlaneFit {
    let threshold = config.threshold_m as f32;
    let mut plane = *plane;
    let mut inliers = inlier_indices(set, &local_plane(set, &plane), threshold);
    let mut fitted_on = inliers.clone();
    for _ in 0..config.refits {
        let Some(fit) = fit_least_squares(set, &fitted_on) else {
            break;
        };
        let refitted = inlier_indices(set, &local_plane(set, &fit.plane), threshold);
        if refitted.len() < 3 {
            break;
        }
        plane = fit.plane;
        inliers = refitted;
        let band = (REFIT_CLIP_RMS * rms_m(set, &plane, &inliers)).min(config.threshold_m);
        fitted_on = inlier_indices(set, &local_plane(set, &plane), band as f32);
        if fitted_on.len() < 3 {
            fitted_on.clone_from(&inliers);
        }
    }
    let plane = plane.facing(toward);
    let count = inliers.len().max(1) as f64;
    let mut sum = [0.0; 3];
    for &i in &inliers {
        let p = set.local_point(i);
        for k in 0..3 {
            sum[k] += p[k];
        }
    }
    let origin = set.origin_m();
    PlaneFit {
        plane,
        centroid_m: [0, 1, 2].map(|k| origin[k] + sum[k] / count),
        rms_m: rms_m(set, &plane, &inliers),
        inliers,
        iterations: hypothesis.iterations,
        hypothesis_inliers: hypothesis.inliers,
    }
}

/// Root-mean-square distance of the points `indices` of `set` to `plane`, m.
fn rms_m(set: &PointSet, plane: &Plane, indices: &[usize]) -> f64 {
    let local = plane.relative_to(set.origin_m());
    let squares: f64 = indices
        .iter()
        .map(|&i| local.signed_distance_m(set.local_point(i)).powi(2))
        .sum();
    (squares / indices.len().max(1) as f64).sqrt()
}

/// Three distinct indices below `n` (`n ≥ 3`), by rejection.
fn distinct_triple(rng: &mut SplitMix64, n: usize) -> [usize; 3] {
    let i = rng.below(n);
    let mut j = rng.below(n);
    while j == i {
        j = rng.below(n);
    }
    let mut k = rng.below(n);
    while k == i || k == j {
        k = rng.below(n);
    }
    [i, j, k]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_count_follows_the_formula() {
        let adaptive = Iterations::Adaptive {
            confidence: 0.999,
            max_iterations: 10_000,
        };
        // w = 0.5: ln(0.001) / ln(1 − 0.125) = 51.7 → 52.
        assert_eq!(adaptive.required(50, 100), 52);
        assert_eq!(adaptive.required(100, 100), 1);
        assert_eq!(adaptive.required(0, 100), 10_000);
        assert_eq!(adaptive.required(1, 1_000_000), 10_000);
        assert_eq!(Iterations::Fixed { iterations: 7 }.required(100, 100), 7);
    }

    #[test]
    fn fixed_iterations_are_drawn_exactly() {
        let points: Vec<[f64; 3]> = (0..100)
            .map(|i| [f64::from(i % 10), f64::from(i / 10), 0.0])
            .collect();
        let set = PointSet::from_points(&points).unwrap();
        let config = RansacConfig {
            iterations: Iterations::Fixed { iterations: 45 },
            ..RansacConfig::default()
        };
        let fit = segment_plane(&set, &config).unwrap();
        assert_eq!(fit.iterations, 45);
        assert_eq!(fit.inliers.len(), 100);
    }

    #[test]
    fn collinear_points_have_no_plane() {
        let line: Vec<[f64; 3]> = (0..10).map(|i| [f64::from(i), 0.0, 0.0]).collect();
        let set = PointSet::from_points(&line).unwrap();
        assert!(matches!(
            segment_plane(&set, &RansacConfig::default()),
            Err(PlaneError::NoPlane { .. })
        ));
    }
}
