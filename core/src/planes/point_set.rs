//! [`PointSet`]: a validated cloud as structure-of-arrays `f32`, relative to an origin.

use crate::cloud_io::Cloud;

use super::PlaneError;

/// Points with finite coordinates, stored as three `f32` arrays (x, y, z) relative to
/// an `f64` origin (the mean of the input), so the RANSAC inlier count runs over
/// contiguous `f32` data and keeps µm resolution at any distance from the world origin.
///
/// Point `i` is `origin_m + (x[i], y[i], z[i])`. Indices of a set are its input order.
///
/// ```
/// use scantwin_core::planes::PointSet;
/// let set = PointSet::from_points(&[[10.0, 0.0, 1.0], [12.0, 2.0, 1.0]])?;
/// assert_eq!(set.len(), 2);
/// assert_eq!(set.origin_m(), [11.0, 1.0, 1.0]);
/// assert_eq!(set.point_m(1), [12.0, 2.0, 1.0]);
/// # Ok::<(), scantwin_core::planes::PlaneError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PointSet {
    origin_m: [f64; 3],
    local: [Vec<f32>; 3],
}

impl PointSet {
    /// Validates `points` (world frame, m): [`PlaneError::Empty`] without points,
    /// [`PlaneError::NonFinite`] with the count and the first offender if any coordinate
    /// is NaN or infinite.
    pub fn from_points(points: &[[f64; 3]]) -> Result<Self, PlaneError> {
        Self::from_iter(points.len(), points.iter().copied())
    }

    /// Validates the positions of a [`Cloud`] read from PLY (see [`Self::from_points`]).
    pub fn from_cloud(cloud: &Cloud) -> Result<Self, PlaneError> {
        Self::from_iter(
            cloud.points.len(),
            cloud.points.iter().map(|p| p.position_m.map(f64::from)),
        )
    }

    fn from_iter(
        len: usize,
        points: impl Iterator<Item = [f64; 3]> + Clone,
    ) -> Result<Self, PlaneError> {
        if len == 0 {
            return Err(PlaneError::Empty);
        }
        let mut bad = None;
        let mut bad_count = 0;
        let mut sum = [0.0_f64; 3];
        for (i, p) in points.clone().enumerate() {
            if p.iter().all(|c| c.is_finite()) {
                for k in 0..3 {
                    sum[k] += p[k];
                }
            } else {
                bad_count += 1;
                bad.get_or_insert((i, p));
            }
        }
        if let Some((first_index, first_point)) = bad {
            return Err(PlaneError::NonFinite {
                count: bad_count,
                first_index,
                first_point,
            });
        }
        let origin_m = sum.map(|s| s / len as f64);
        let mut local = [
            Vec::with_capacity(len),
            Vec::with_capacity(len),
            Vec::with_capacity(len),
        ];
        for p in points {
            for k in 0..3 {
                local[k].push((p[k] - origin_m[k]) as f32);
            }
        }
        Ok(Self { origin_m, local })
    }

    /// A set with the given origin and local coordinates (all of equal length).
    pub(crate) fn from_local(origin_m: [f64; 3], local: [Vec<f32>; 3]) -> Self {
        debug_assert!(local[0].len() == local[1].len() && local[1].len() == local[2].len());
        Self { origin_m, local }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.local[0].len()
    }

    /// Whether there are no points (only a [`Self::subset`] can be empty).
    pub fn is_empty(&self) -> bool {
        self.local[0].is_empty()
    }

    /// The origin the local coordinates are relative to, m.
    pub fn origin_m(&self) -> [f64; 3] {
        self.origin_m
    }

    /// Point `index` in the world frame, m. Panics if `index` is out of range, like
    /// slice indexing.
    pub fn point_m(&self, index: usize) -> [f64; 3] {
        let local = self.local_point(index);
        [
            self.origin_m[0] + local[0],
            self.origin_m[1] + local[1],
            self.origin_m[2] + local[2],
        ]
    }

    /// Point `index` relative to [`Self::origin_m`], m.
    pub fn local_point(&self, index: usize) -> [f64; 3] {
        [
            f64::from(self.local[0][index]),
            f64::from(self.local[1][index]),
            f64::from(self.local[2][index]),
        ]
    }

    /// The x, y and z arrays relative to [`Self::origin_m`].
    pub fn local_arrays(&self) -> [&[f32]; 3] {
        [&self.local[0], &self.local[1], &self.local[2]]
    }

    /// Every point in the world frame, m.
    pub fn points_m(&self) -> Vec<[f64; 3]> {
        (0..self.len()).map(|i| self.point_m(i)).collect()
    }

    /// The mean of the points, m (the origin, up to rounding, for a set built from
    /// points; recomputed for subsets).
    pub fn centroid_m(&self) -> [f64; 3] {
        let n = self.len().max(1) as f64;
        let mut mean = self.origin_m;
        for k in 0..3 {
            mean[k] += self.local[k].iter().map(|&c| f64::from(c)).sum::<f64>() / n;
        }
        mean
    }

    /// The points at `indices` (in that order), with the same origin.
    pub fn subset(&self, indices: &[usize]) -> Self {
        let pick = |k: usize| indices.iter().map(|&i| self.local[k][i]).collect();
        Self {
            origin_m: self.origin_m,
            local: [pick(0), pick(1), pick(2)],
        }
    }
}
