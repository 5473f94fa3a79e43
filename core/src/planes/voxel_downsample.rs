//! [`voxel_downsample`]: one point per occupied voxel, the centroid of its points.

use super::error::require_positive;
use super::{PlaneError, PointSet};

/// The cloud reduced to the centroid of the points in each occupied cube of side
/// `voxel_m`. The grid is anchored at the world origin: voxel `(i, j, k)` holds the
/// points with `⌊x / voxel_m⌋ = i`, `⌊y / voxel_m⌋ = j`, `⌊z / voxel_m⌋ = k`. The output
/// is in ascending `(i, j, k)` order and each centroid is summed in input order, so the
/// result is deterministic. The output keeps the input's origin.
///
/// Errors: [`PlaneError::InvalidSetting`] for a `voxel_m` that is not positive, or so
/// small that a voxel index overflows `i64`.
///
/// ```
/// use scantwin_core::planes::{PointSet, voxel_downsample};
/// let points = [[0.1, 0.1, 0.1], [0.3, 0.3, 0.3], [1.5, 0.2, 0.2]];
/// let set = PointSet::from_points(&points)?;
/// let down = voxel_downsample(&set, 1.0)?;
/// assert_eq!(down.len(), 2);
/// let first = down.point_m(0);
/// assert!((first[0] - 0.2).abs() < 1e-6 && (first[2] - 0.2).abs() < 1e-6);
/// # Ok::<(), scantwin_core::planes::PlaneError>(())
/// ```
pub fn voxel_downsample(set: &PointSet, voxel_m: f64) -> Result<PointSet, PlaneError> {
    require_positive("voxel_m", voxel_m)?;
    let mut keyed: Vec<([i64; 3], usize)> = Vec::with_capacity(set.len());
    for i in 0..set.len() {
        let p = set.point_m(i);
        let mut key = [0_i64; 3];
        for k in 0..3 {
            let cell = (p[k] / voxel_m).floor();
            if cell.is_nan() || cell.abs() >= 9.0e18 {
                return Err(PlaneError::InvalidSetting {
                    name: "voxel_m",
                    value: voxel_m,
                    expected: "a voxel size large enough for 64-bit voxel indices",
                });
            }
            key[k] = cell as i64;
        }
        keyed.push((key, i));
    }
    // (key, index) pairs are unique: the unstable sort is deterministic.
    keyed.sort_unstable();
    let origin = set.origin_m();
    let mut local: [Vec<f32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let mut start = 0;
    while start < keyed.len() {
        let key = keyed[start].0;
        let mut end = start;
        let mut sum = [0.0_f64; 3];
        while end < keyed.len() && keyed[end].0 == key {
            let p = set.local_point(keyed[end].1);
            for k in 0..3 {
                sum[k] += p[k];
            }
            end += 1;
        }
        let count = (end - start) as f64;
        for k in 0..3 {
            local[k].push((sum[k] / count) as f32);
        }
        start = end;
    }
    Ok(PointSet::from_local(origin, local))
}
