//! A registration target: points with local-plane normals, indexed by a kd-tree.

use std::num::NonZero;

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use nalgebra::Vector3;

use crate::planes::fit_plane;

type Tree = ImmutableKdTree<f64, u32, 3, 32>;

/// Points of a submap, each with the unit normal of the plane fitted to its `k` nearest
/// neighbours when that neighbourhood is planar (smallest scatter eigenvalue below
/// `planarity` × the middle one), for point-to-plane matching.
#[derive(Debug)]
pub struct PlaneCloud {
    points: Vec<[f64; 3]>,
    normals: Vec<Option<Vector3<f64>>>,
    tree: Tree,
}

impl PlaneCloud {
    /// Indexes `points` and fits their normals.
    pub fn new(points: Vec<[f64; 3]>, neighbours: usize, planarity: f64) -> Self {
        let tree = Tree::new_from_slice(&points);
        let k = NonZero::new(neighbours.max(3)).unwrap_or(NonZero::<usize>::MIN);
        let normals = if points.len() < neighbours.max(3) {
            vec![None; points.len()]
        } else {
            points
                .iter()
                .map(|p| {
                    let found = tree.nearest_n::<SquaredEuclidean>(p, k);
                    fit_normal(found.iter().map(|n| &points[n.item as usize]), planarity)
                })
                .collect()
        };
        Self {
            points,
            normals,
            tree,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there is no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points.
    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }

    /// The nearest point to `query` within `max_distance_m` that has a normal:
    /// `(point, normal)`.
    pub fn nearest_plane(
        &self,
        query: &[f64; 3],
        max_distance_m: f64,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        if self.points.is_empty() {
            return None;
        }
        let nearest = self.tree.nearest_one::<SquaredEuclidean>(query);
        if nearest.distance > max_distance_m * max_distance_m {
            return None;
        }
        let i = nearest.item as usize;
        let normal = self.normals[i]?;
        Some((Vector3::from(self.points[i]), normal))
    }
}

/// The unit normal of the least-squares plane of `points`, if they are planar.
fn fit_normal<'a>(
    points: impl Iterator<Item = &'a [f64; 3]> + Clone,
    planarity: f64,
) -> Option<Vector3<f64>> {
    let fit = fit_plane(points.copied())?;
    let [smallest, middle, _] = fit.eigenvalues_m2;
    (smallest <= planarity * middle).then(|| Vector3::from(fit.plane.normal))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_of_a_floor_point_up_or_down() {
        let points: Vec<[f64; 3]> = (0..400)
            .map(|i| [(i % 20) as f64 * 0.05, (i / 20) as f64 * 0.05, 0.0])
            .collect();
        let cloud = PlaneCloud::new(points, 10, 0.05);
        let (_, normal) = cloud.nearest_plane(&[0.5, 0.5, 0.01], 0.1).unwrap();
        assert!(normal.z.abs() > 0.999);
        assert!(cloud.nearest_plane(&[0.5, 0.5, 1.0], 0.1).is_none());
    }
}
