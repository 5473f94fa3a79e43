//! Opposite parallel planes ([`opposite_pairs`]) and the distance between two planes
//! with its spread ([`pair_distance`]).

use serde::{Deserialize, Serialize};

use super::{PlaneFit, PointSet, REFIT_CLIP_RMS, Spread};

/// Pairs `[i, j]` (`i < j`, in index order) of `planes` that face each other across
/// `centroid_m`: with both normals turned toward the centroid
/// ([`super::Plane::facing`]), the normals are antiparallel within
/// `parallel_tolerance_rad` (the angle between them is at least `π − tolerance`) and the
/// centroid lies strictly on the inner side of both, so the planes are on opposite sides
/// of it and their offsets differ.
pub fn opposite_pairs(
    planes: &[PlaneFit],
    centroid_m: [f64; 3],
    parallel_tolerance_rad: f64,
) -> Vec<[usize; 2]> {
    let faced: Vec<_> = planes.iter().map(|p| p.plane.facing(centroid_m)).collect();
    let mut pairs = Vec::new();
    for i in 0..faced.len() {
        for j in i + 1..faced.len() {
            let (a, b) = (&faced[i], &faced[j]);
            let antiparallel = a.angle_to_rad(b) >= std::f64::consts::PI - parallel_tolerance_rad;
            let across =
                a.signed_distance_m(centroid_m) > 0.0 && b.signed_distance_m(centroid_m) > 0.0;
            if antiparallel && across {
                pairs.push([i, j]);
            }
        }
    }
    pairs
}

/// The distance between two (near-)parallel planes and its spread, from the data: the
/// distances of `first`'s inliers to `second`'s plane (`first_to_second`) and of
/// `second`'s inliers to `first`'s plane (`second_to_first`), each signed so that its
/// median is positive. `distance_m` and `spread` pool both directions (the symmetric
/// combination: neither plane is the reference); `distance_m` is the pooled median.
///
/// Only the inliers within [`REFIT_CLIP_RMS`] rms of their own plane count (the points
/// the final refit saw, σ-clipped): the strips of adjacent perpendicular surfaces that
/// fall inside the RANSAC band at a room's edges lie on one side of the plane and would
/// pull the median. The spread is therefore that of the surface points, truncated at
/// about 3 rms (and at the threshold): the scatter of the points the planes were fitted
/// to (the paper's Fig. 12B), not the raw sensor noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairDistance {
    /// The pooled median distance, m.
    pub distance_m: f64,
    /// Boxplot of both directions pooled, m.
    pub spread: Spread,
    /// Boxplot of the distances of `first`'s inliers to `second`'s plane, m.
    pub first_to_second: Spread,
    /// Boxplot of the distances of `second`'s inliers to `first`'s plane, m.
    pub second_to_first: Spread,
}

/// See [`PairDistance`]. `first` and `second` index `set` (as [`super::extract_planes`]
/// returns them); `None` if either has no inliers.
pub fn pair_distance(set: &PointSet, first: &PlaneFit, second: &PlaneFit) -> Option<PairDistance> {
    let mut forward = distances(set, first, second);
    let mut backward = distances(set, second, first);
    let mut pooled: Vec<f64> = forward.iter().chain(&backward).copied().collect();
    let first_to_second = Spread::of_unsorted(&mut forward)?;
    let second_to_first = Spread::of_unsorted(&mut backward)?;
    let spread = Spread::of_unsorted(&mut pooled)?;
    Some(PairDistance {
        distance_m: spread.median,
        spread,
        first_to_second,
        second_to_first,
    })
}

/// Signed distances to `to`'s plane of `from`'s inliers within
/// [`REFIT_CLIP_RMS`]` · rms` of `from`'s own plane, flipped if their median is negative.
fn distances(set: &PointSet, from: &PlaneFit, to: &PlaneFit) -> Vec<f64> {
    let origin = set.origin_m();
    let own = from.plane.relative_to(origin);
    let band = REFIT_CLIP_RMS * from.rms_m;
    let plane = to.plane.relative_to(origin);
    let mut out: Vec<f64> = from
        .inliers
        .iter()
        .map(|&i| set.local_point(i))
        .filter(|&p| own.signed_distance_m(p).abs() <= band)
        .map(|p| plane.signed_distance_m(p))
        .collect();
    let negative = out.iter().filter(|d| **d < 0.0).count();
    if 2 * negative > out.len() {
        for d in &mut out {
            *d = -*d;
        }
    }
    out
}
