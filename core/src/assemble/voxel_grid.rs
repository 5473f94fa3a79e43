//! Streaming voxel downsampling: one centroid per occupied voxel.

use std::collections::HashMap;

use super::CloudPoint;

#[derive(Debug, Clone, Copy)]
struct Voxel {
    sum_m: [f64; 3],
    count: u64,
    first: CloudPoint,
}

/// A hash grid keyed by voxel index `floor(p / voxel_m)`; each voxel keeps the sum of
/// its points and its first point. Memory grows with the occupied voxels, not the
/// points. [`VoxelGrid::points`] gives one point per voxel at the centroid (with the
/// stamp, scan and beam of the voxel's first point), sorted by voxel index so the
/// output does not depend on the hash map's order.
///
/// ```
/// use scantwin_core::assemble::{CloudPoint, VoxelGrid};
/// let point = |x: f64| CloudPoint { position_m: [x, 0.5, 0.5], stamp_ns: 0, scan_index: 0, beam_index: 0 };
/// let mut grid = VoxelGrid::new(1.0);
/// for x in [0.2, 0.4, 1.5] {
///     grid.add(&point(x));
/// }
/// let points = grid.points();
/// assert_eq!(points.len(), 2);
/// assert!((points[0].position_m[0] - 0.3).abs() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct VoxelGrid {
    voxel_m: f64,
    voxels: HashMap<[i64; 3], Voxel>,
}

impl VoxelGrid {
    /// A grid of cubes `voxel_m` on a side.
    pub fn new(voxel_m: f64) -> Self {
        Self {
            voxel_m,
            voxels: HashMap::new(),
        }
    }

    /// The voxel's side, m.
    pub fn voxel_m(&self) -> f64 {
        self.voxel_m
    }

    /// Occupied voxels.
    pub fn len(&self) -> usize {
        self.voxels.len()
    }

    /// Whether no point was added.
    pub fn is_empty(&self) -> bool {
        self.voxels.is_empty()
    }

    /// Adds a point (non-finite positions are ignored).
    pub fn add(&mut self, point: &CloudPoint) {
        let p = point.position_m;
        if !p.iter().all(|c| c.is_finite()) {
            return;
        }
        let key = p.map(|c| (c / self.voxel_m).floor() as i64);
        let voxel = self.voxels.entry(key).or_insert(Voxel {
            sum_m: [0.0; 3],
            count: 0,
            first: *point,
        });
        for k in 0..3 {
            voxel.sum_m[k] += p[k];
        }
        voxel.count += 1;
    }

    /// One point per voxel at its centroid, sorted by voxel index.
    pub fn points(&self) -> Vec<CloudPoint> {
        let mut voxels: Vec<(&[i64; 3], &Voxel)> = self.voxels.iter().collect();
        voxels.sort_unstable_by_key(|(key, _)| **key);
        voxels
            .into_iter()
            .map(|(_, v)| CloudPoint {
                position_m: v.sum_m.map(|s| s / v.count as f64),
                ..v.first
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centroids_sorted_by_voxel_and_negative_coordinates_floor() {
        let mut grid = VoxelGrid::new(0.5);
        let mut add = |x: f64, y: f64, beam_index: u32| {
            grid.add(&CloudPoint {
                position_m: [x, y, 0.1],
                stamp_ns: i64::from(beam_index),
                scan_index: 0,
                beam_index,
            })
        };
        add(0.1, 0.1, 0);
        add(-0.1, 0.1, 1);
        add(0.3, 0.2, 2);
        add(-0.4, 0.4, 3);
        add(f64::NAN, 0.0, 4);
        let points = grid.points();
        assert_eq!(points.len(), 2);
        // Voxel x = −1 first, then x = 0.
        assert!((points[0].position_m[0] + 0.25).abs() < 1e-15);
        assert_eq!(points[0].beam_index, 1);
        assert!((points[1].position_m[0] - 0.2).abs() < 1e-15);
        assert!((points[1].position_m[1] - 0.15).abs() < 1e-15);
        assert_eq!(points[1].beam_index, 0);
    }
}
