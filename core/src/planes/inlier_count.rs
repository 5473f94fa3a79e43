//! The RANSAC hot loop: inliers of many plane hypotheses in one pass over the points.
//!
//! Points are three `f32` arrays (structure of arrays); a hypothesis is
//! `[a, b, c, d]` in local coordinates, and point `i` is its inlier when
//! `|a·x[i] + b·y[i] + c·z[i] − d| ≤ threshold`. The loop body is branch-free
//! (the comparison is added as 0 or 1), so the compiler vectorises it over points; four
//! hypotheses share each load; and the points go by in chunks that stay in the L1/L2
//! cache while every hypothesis of a batch is counted over them. Every hypothesis is
//! counted over every point: no early exit.

use super::{Plane, PointSet};

/// A plane in a set's local coordinates, `[a, b, c, d]`: distance `a x + b y + c z − d`.
pub(crate) type LocalPlane = [f32; 4];

/// A plane that no point lies on (its distance is infinite everywhere): stands in for a
/// degenerate sample so that every iteration is counted the same way.
pub(crate) const NO_PLANE: LocalPlane = [0.0, 0.0, 0.0, f32::INFINITY];

/// Points per chunk: 3 × 4 B × 2048 = 24 KiB, inside a 32 KiB L1 data cache.
const CHUNK: usize = 2048;

/// `plane` (world frame) in the local coordinates of `set`, as `f32`.
pub(crate) fn local_plane(set: &PointSet, plane: &Plane) -> LocalPlane {
    let local = plane.relative_to(set.origin_m());
    [
        local.normal[0] as f32,
        local.normal[1] as f32,
        local.normal[2] as f32,
        local.offset_m as f32,
    ]
}

/// Adds to `counts[h]` the number of points of `set` within `threshold_m` of
/// `planes[h]`.
pub(crate) fn count_inliers(
    set: &PointSet,
    planes: &[LocalPlane],
    threshold_m: f32,
    counts: &mut [usize],
) {
    debug_assert_eq!(planes.len(), counts.len());
    let [xs, ys, zs] = set.local_arrays();
    for start in (0..xs.len()).step_by(CHUNK) {
        let end = (start + CHUNK).min(xs.len());
        let (x, y, z) = (&xs[start..end], &ys[start..end], &zs[start..end]);
        let mut groups = planes.chunks_exact(4);
        let mut h = 0;
        for group in groups.by_ref() {
            let group = [group[0], group[1], group[2], group[3]];
            let found = count_four(x, y, z, &group, threshold_m);
            for k in 0..4 {
                counts[h + k] += found[k] as usize;
            }
            h += 4;
        }
        for plane in groups.remainder() {
            counts[h] += count_one(x, y, z, plane, threshold_m) as usize;
            h += 1;
        }
    }
}

/// Indices of the points of `set` within `threshold_m` of `plane`, in order; the same
/// arithmetic as [`count_inliers`], so the two agree exactly.
pub(crate) fn inlier_indices(set: &PointSet, plane: &LocalPlane, threshold_m: f32) -> Vec<usize> {
    let [xs, ys, zs] = set.local_arrays();
    let [a, b, c, d] = *plane;
    xs.iter()
        .zip(ys)
        .zip(zs)
        .enumerate()
        .filter(|(_, ((x, y), z))| (a * **x + b * **y + c * **z - d).abs() <= threshold_m)
        .map(|(i, _)| i)
        .collect()
}

/// Inliers of four planes over one chunk (at most `CHUNK` points: `u32` cannot
/// overflow).
#[inline]
fn count_four(x: &[f32], y: &[f32], z: &[f32], planes: &[LocalPlane; 4], t: f32) -> [u32; 4] {
    let n = x.len().min(y.len()).min(z.len());
    let (x, y, z) = (&x[..n], &y[..n], &z[..n]);
    let [p0, p1, p2, p3] = *planes;
    let mut c = [0_u32; 4];
    for i in 0..n {
        let (xi, yi, zi) = (x[i], y[i], z[i]);
        c[0] += u32::from((p0[0] * xi + p0[1] * yi + p0[2] * zi - p0[3]).abs() <= t);
        c[1] += u32::from((p1[0] * xi + p1[1] * yi + p1[2] * zi - p1[3]).abs() <= t);
        c[2] += u32::from((p2[0] * xi + p2[1] * yi + p2[2] * zi - p2[3]).abs() <= t);
        c[3] += u32::from((p3[0] * xi + p3[1] * yi + p3[2] * zi - p3[3]).abs() <= t);
    }
    c
}

/// Inliers of one plane over one chunk.
#[inline]
fn count_one(x: &[f32], y: &[f32], z: &[f32], plane: &LocalPlane, t: f32) -> u32 {
    let [a, b, c, d] = *plane;
    x.iter()
        .zip(y)
        .zip(z)
        .map(|((x, y), z)| u32::from((a * x + b * y + c * z - d).abs() <= t))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batched_counts_equal_the_indices_and_a_degenerate_plane_counts_nothing() {
        // 5000 points (more than two chunks) on z = 0.001·i mod 7.
        let points: Vec<[f64; 3]> = (0..5000)
            .map(|i| {
                let f = f64::from(i);
                [f * 0.01, (f * 0.37) % 3.0, (f * 0.001) % 7.0]
            })
            .collect();
        let set = PointSet::from_points(&points).unwrap();
        let planes: Vec<LocalPlane> = (0..7)
            .map(|k| {
                let plane = Plane::from_normal_and_point(
                    [0.0, 0.1 * f64::from(k), 1.0],
                    [0.0, 1.0, f64::from(k)],
                )
                .unwrap();
                local_plane(&set, &plane)
            })
            .chain([NO_PLANE])
            .collect();
        let mut counts = vec![0; planes.len()];
        count_inliers(&set, &planes, 0.2, &mut counts);
        for (plane, count) in planes.iter().zip(&counts) {
            assert_eq!(inlier_indices(&set, plane, 0.2).len(), *count);
        }
        assert!(counts[0] > 0);
        assert_eq!(counts[7], 0);
    }
}
