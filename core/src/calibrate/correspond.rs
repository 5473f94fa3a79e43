//! Automatic correspondences between the two views: for a beam of one view, the local
//! plane of the other view's reconstruction where it lies.

use std::num::NonZero;

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::{PointToPlane, PosedBeam};

type Tree = ImmutableKdTree<f64, u32, 3, 32>;

/// A planar patch: centroid, unit normal, and the beam nearest the centroid (the patch
/// moves rigidly with it as the angles change).
#[derive(Debug, Clone, Copy)]
struct Patch {
    centroid: Vector3<f64>,
    normal: Vector3<f64>,
    anchor: usize,
}

/// One view reconstructed under given angles, with a kd-tree over its points.
pub(crate) struct ViewCloud<'a> {
    beams: &'a [PosedBeam],
    points: Vec<[f64; 3]>,
    tree: Tree,
}

impl<'a> ViewCloud<'a> {
    /// Reconstructs `beams` under `rotation` and indexes them.
    pub(crate) fn new(
        beams: &'a [PosedBeam],
        rotation: &Matrix3<f64>,
        lever: &Vector3<f64>,
    ) -> Self {
        let points: Vec<[f64; 3]> = beams
            .iter()
            .map(|b| b.point_in_world(rotation, lever).coords.into())
            .collect();
        let tree = Tree::new_from_slice(&points);
        Self {
            beams,
            points,
            tree,
        }
    }

    /// The number of points.
    pub(crate) fn len(&self) -> usize {
        self.points.len()
    }

    /// The plane fitted to `indices`, if they are planar (smallest scatter eigenvalue
    /// below `planarity` times the middle one).
    fn fit(&self, indices: impl Iterator<Item = usize> + Clone, planarity: f64) -> Option<Patch> {
        let n = indices.clone().count();
        if n < 4 {
            return None;
        }
        let centroid = indices
            .clone()
            .map(|i| Vector3::from(self.points[i]))
            .sum::<Vector3<f64>>()
            / n as f64;
        let scatter = indices
            .clone()
            .map(|i| {
                let d = Vector3::from(self.points[i]) - centroid;
                d * d.transpose()
            })
            .sum::<Matrix3<f64>>()
            / n as f64;
        let eigen = SymmetricEigen::new(scatter);
        let mut order = [0_usize, 1, 2];
        order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
        let (smallest, middle) = (eigen.eigenvalues[order[0]], eigen.eigenvalues[order[1]]);
        if smallest.is_nan() || smallest > planarity * middle || middle <= 0.0 {
            return None;
        }
        let normal = eigen.eigenvectors.column(order[0]).normalize();
        let anchor = indices.min_by(|&i, &j| {
            let di = (Vector3::from(self.points[i]) - centroid).norm_squared();
            let dj = (Vector3::from(self.points[j]) - centroid).norm_squared();
            di.total_cmp(&dj)
        })?;
        Some(Patch {
            centroid,
            normal,
            anchor,
        })
    }

    /// The patch of the `k` points nearest to point `seed`.
    fn patch_around_point(&self, seed: usize, k: usize, planarity: f64) -> Option<Patch> {
        let found = self
            .tree
            .nearest_n::<SquaredEuclidean>(&self.points[seed], NonZero::new(k)?);
        self.fit(found.iter().map(|n| n.item as usize), planarity)
    }

    /// The patch of every point within `radius_m` of `center`, if it has `min_points`.
    fn patch_within(
        &self,
        center: &Vector3<f64>,
        radius_m: f64,
        min_points: usize,
        planarity: f64,
    ) -> Option<Patch> {
        let query: [f64; 3] = (*center).into();
        let found = self
            .tree
            .within::<SquaredEuclidean>(&query, radius_m * radius_m);
        if found.len() < min_points {
            return None;
        }
        self.fit(found.iter().map(|n| n.item as usize), planarity)
    }
}

/// Patch-to-plane residuals from `source` to `target`: for every `seeds`-th point of
/// `source`, the centroid of its `k` nearest neighbours is pulled onto the plane fitted
/// to the `target` points within `radius_m` of that centroid.
///
/// Both sides are averages, so each residual carries a fraction of the range noise, and
/// the target points are chosen around the source *centroid*, not around a single noisy
/// point, which keeps the selection from pulling the plane toward its query.
pub(crate) fn associate(
    source: &ViewCloud<'_>,
    target: &ViewCloud<'_>,
    seeds: usize,
    k: usize,
    radius_m: f64,
    planarity: f64,
    max_distance_m: f64,
) -> Vec<PointToPlane> {
    let stride = source.len().div_ceil(seeds.max(1)).max(1);
    (0..source.len())
        .step_by(stride)
        .filter_map(|seed| {
            let from = source.patch_around_point(seed, k, planarity)?;
            let onto = target.patch_within(&from.centroid, radius_m, k / 2, planarity)?;
            let gap = onto.normal.dot(&(from.centroid - onto.centroid));
            if gap.abs() > max_distance_m {
                return None;
            }
            let a = source.beams[from.anchor];
            let b = target.beams[onto.anchor];
            let a0 = Vector3::from(source.points[from.anchor]);
            let b0 = Vector3::from(target.points[onto.anchor]);
            // r = n·(c_a − c_b) with each centroid rigidly attached to its anchor.
            let offset_m = onto
                .normal
                .dot(&((onto.centroid - b0) - (from.centroid - a0)));
            Some(PointToPlane {
                a,
                b,
                normal: onto.normal,
                offset_m,
            })
        })
        .collect()
}

/// The nearest point of the other view for each query (for the point-pair cost).
pub(crate) fn nearest_pairs(
    queries: &[PosedBeam],
    target: &ViewCloud<'_>,
    rotation: &Matrix3<f64>,
    lever: &Vector3<f64>,
    max_distance_m: f64,
) -> Vec<super::PointPair> {
    queries
        .iter()
        .filter_map(|beam| {
            let query: [f64; 3] = beam.point_in_world(rotation, lever).coords.into();
            let nearest = target.tree.nearest_one::<SquaredEuclidean>(&query);
            (nearest.distance <= max_distance_m * max_distance_m).then(|| super::PointPair {
                a: *beam,
                b: target.beams[nearest.item as usize],
            })
        })
        .collect()
}
