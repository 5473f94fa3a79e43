//! [`match_truth_planes`]: which named plane of the scene each fitted plane is.

use crate::truth::TruthPlane;

use super::{Plane, PlaneFit};

/// For each of `planes`, the index in `truth` of the scene plane it is, if any.
///
/// A fitted plane is a candidate for a truth plane when their normals agree within
/// `normal_tolerance_rad` (either sign: fitted normals face the cloud's centroid, truth
/// normals of box faces point outward) and the fitted inliers' centroid lies within
/// `offset_tolerance_m` of the truth plane (measured where the data is, so a small tilt
/// far from the world origin does not count as an offset). Candidates are assigned
/// greedily, the fitted plane with the most inliers first, then the nearest truth plane;
/// each truth plane and each fitted plane is used at most once, so the largest plane
/// near a scene plane gets its name and smaller duplicates stay unnamed.
pub fn match_truth_planes(
    planes: &[PlaneFit],
    truth: &[TruthPlane],
    normal_tolerance_rad: f64,
    offset_tolerance_m: f64,
) -> Vec<Option<usize>> {
    let mut candidates: Vec<(usize, f64, usize, usize)> = Vec::new();
    for (f, fit) in planes.iter().enumerate() {
        for (t, named) in truth.iter().enumerate() {
            let Some(plane) = Plane::from_normal_and_point(named.normal, [0.0; 3]) else {
                continue;
            };
            let plane = Plane {
                offset_m: named.offset_m / norm(named.normal),
                ..plane
            };
            let angle = fit.plane.angle_to_rad(&plane);
            let aligned = angle.min(std::f64::consts::PI - angle) <= normal_tolerance_rad;
            let offset = plane.signed_distance_m(fit.centroid_m).abs();
            if aligned && offset <= offset_tolerance_m {
                candidates.push((fit.inliers.len(), offset, f, t));
            }
        }
    }
    candidates.sort_by(|a, b| {
        b.0.cmp(&a.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.cmp(&b.2))
            .then(a.3.cmp(&b.3))
    });
    let mut matched = vec![None; planes.len()];
    let mut taken = vec![false; truth.len()];
    for (_, _, f, t) in candidates {
        if matched[f].is_none() && !taken[t] {
            matched[f] = Some(t);
            taken[t] = true;
        }
    }
    matched
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
