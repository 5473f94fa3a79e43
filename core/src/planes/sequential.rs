//! [`extract_planes`]: sequential RANSAC, one plane at a time, inliers removed.

use serde::{Deserialize, Serialize};

use super::ransac::{best_hypothesis, refine};
use super::{PlaneError, PlaneFit, PointSet, RansacConfig};
use crate::rng::SplitMix64;

/// Settings of [`extract_planes`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExtractionConfig {
    /// RANSAC for each plane (one sample stream, seeded once, runs through all planes).
    pub ransac: RansacConfig,
    /// A plane needs at least this many inliers; extraction stops at the first that has
    /// fewer.
    pub min_inliers: usize,
    /// Extraction stops after this many planes.
    pub max_planes: usize,
}

impl Default for ExtractionConfig {
    /// [`RansacConfig::default`], planes of at least 500 inliers, at most 12 planes.
    fn default() -> Self {
        Self {
            ransac: RansacConfig::default(),
            min_inliers: 500,
            max_planes: 12,
        }
    }
}

impl ExtractionConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), PlaneError> {
        self.ransac.validate()?;
        if self.min_inliers < 3 {
            return Err(PlaneError::InvalidSetting {
                name: "min_inliers",
                value: self.min_inliers as f64,
                expected: "at least 3",
            });
        }
        if self.max_planes == 0 {
            return Err(PlaneError::InvalidSetting {
                name: "max_planes",
                value: 0.0,
                expected: "at least 1",
            });
        }
        Ok(())
    }
}

/// Planes of `set`, largest first (as found): RANSAC ([`super::segment_plane`]) on the
/// points no earlier plane took, until a plane has fewer than `min_inliers` inliers,
/// fewer points than that remain, or `max_planes` are found. Inliers are indices into
/// `set`, each point in at most one plane; every normal points toward the centroid of
/// all of `set`. The same seed and points give the same planes.
///
/// Errors: [`PlaneError::TooFewPoints`] when `set` has fewer than `min_inliers` points,
/// [`PlaneError::NoPlane`] when not even the first plane has enough inliers,
/// [`PlaneError::InvalidSetting`].
pub fn extract_planes(
    set: &PointSet,
    config: &ExtractionConfig,
) -> Result<Vec<PlaneFit>, PlaneError> {
    extract_planes_with(set, config, &mut SplitMix64::new(config.ransac.seed))
}

/// [`extract_planes`] drawing its samples from `rng` (`config.ransac.seed` unused): a
/// caller that segments several clouds in turn continues one stream through them.
pub(crate) fn extract_planes_with(
    set: &PointSet,
    config: &ExtractionConfig,
    rng: &mut SplitMix64,
) -> Result<Vec<PlaneFit>, PlaneError> {
    config.validate()?;
    let needed = config.min_inliers;
    if set.len() < needed {
        return Err(PlaneError::TooFewPoints {
            step: "plane extraction",
            found: set.len(),
            needed,
        });
    }
    let toward = set.centroid_m();
    let mut remaining = set.clone();
    let mut ids: Vec<usize> = (0..set.len()).collect();
    let mut planes: Vec<PlaneFit> = Vec::new();
    let mut last_failure = None;
    while planes.len() < config.max_planes && remaining.len() >= needed {
        let hypothesis = best_hypothesis(&remaining, &config.ransac, rng);
        let fit = hypothesis
            .plane
            .map(|plane| refine(&remaining, &plane, hypothesis, &config.ransac, toward));
        let Some(mut fit) = fit.filter(|f| f.inliers.len() >= needed) else {
            last_failure = Some((remaining.len(), hypothesis));
            break;
        };
        let mut taken = vec![false; remaining.len()];
        for &i in &fit.inliers {
            taken[i] = true;
        }
        for i in &mut fit.inliers {
            *i = ids[*i];
        }
        let keep: Vec<usize> = (0..remaining.len()).filter(|&i| !taken[i]).collect();
        ids = keep.iter().map(|&i| ids[i]).collect();
        remaining = remaining.subset(&keep);
        planes.push(fit);
    }
    if planes.is_empty() {
        let (points, hypothesis) = last_failure.unwrap_or_default();
        return Err(PlaneError::NoPlane {
            points,
            best_inliers: hypothesis.inliers,
            min_inliers: needed,
            iterations: hypothesis.iterations,
            threshold_m: config.ransac.threshold_m,
        });
    }
    Ok(planes)
}
