//! [`fit_plane`]: the total-least-squares (PCA) plane of points, the one plane fit of
//! core (RANSAC's refits, the calibration's and the refinement's segmentation, the
//! calibration's point-to-plane patches, the refinement's local normals).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::{Plane, PointSet};

/// A least-squares plane and how well it fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeastSquaresPlane {
    /// The plane (world frame).
    pub plane: Plane,
    /// The mean of the points, m.
    pub centroid_m: [f64; 3],
    /// Root-mean-square distance of the points to the plane, m.
    pub rms_m: f64,
    /// Eigenvalues of the scatter matrix per point (the covariance), ascending, m²:
    /// the smallest is the mean squared distance to the plane, the other two the spread
    /// within it; their ratios say how planar the points are.
    pub eigenvalues_m2: [f64; 3],
}

/// The plane minimising the sum of squared orthogonal distances to `points`: through
/// their centroid, normal along the eigenvector of the smallest eigenvalue of their
/// covariance (PCA). Two passes (centroid, then scatter about it) in `f64`; points far
/// from the world origin are best passed relative to a nearby origin (as
/// [`fit_least_squares`] does), so nothing cancels.
///
/// `None` with fewer than three points or when the points are collinear (the middle
/// eigenvalue below `1e-10` of the largest: the normal is undetermined) or not finite.
/// The normal's sign is arbitrary; see [`Plane::facing`].
///
/// ```
/// use scantwin_core::planes::fit_plane;
/// let points = [[0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0], [1.0, 1.0, 2.0]];
/// let fit = fit_plane(points).unwrap();
/// assert_eq!(fit.plane.normal[2].abs(), 1.0);
/// assert_eq!(fit.centroid_m, [0.5, 0.5, 2.0]);
/// assert_eq!(fit.rms_m, 0.0);
/// ```
pub fn fit_plane<I>(points: I) -> Option<LeastSquaresPlane>
where
    I: IntoIterator<Item = [f64; 3]>,
    I::IntoIter: Clone,
{
    fit_about([0.0; 3], points.into_iter())
}

/// The least-squares plane ([`fit_plane`]) of the points of `set` at `indices`, fitted
/// in the set's local coordinates (relative to its origin).
pub fn fit_least_squares(set: &PointSet, indices: &[usize]) -> Option<LeastSquaresPlane> {
    fit_about(set.origin_m(), indices.iter().map(|&i| set.local_point(i)))
}

/// [`fit_plane`] of points given relative to `origin_m`; the result in world
/// coordinates.
fn fit_about(
    origin_m: [f64; 3],
    points: impl Iterator<Item = [f64; 3]> + Clone,
) -> Option<LeastSquaresPlane> {
    let mut count = 0_usize;
    let mut mean = Vector3::zeros();
    for p in points.clone() {
        mean += Vector3::from(p);
        count += 1;
    }
    if count < 3 {
        return None;
    }
    let n = count as f64;
    mean /= n;
    let mut scatter = Matrix3::zeros();
    for p in points {
        let d = Vector3::from(p) - mean;
        scatter += d * d.transpose();
    }
    scatter /= n;
    let eigen = SymmetricEigen::new(scatter);
    let mut order = [0_usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let eigenvalues_m2 = order.map(|k| eigen.eigenvalues[k]);
    let [smallest, middle, largest] = eigenvalues_m2;
    // Collinear points leave the middle eigenvalue at rounding level (a PointSet's local
    // coordinates are f32: relative 1e-7 in length, 1e-14 in squares).
    if !(middle > 1e-10 * largest && largest.is_finite()) {
        return None;
    }
    let normal = eigen.eigenvectors.column(order[0]).into_owned();
    let centroid_m = [
        origin_m[0] + mean.x,
        origin_m[1] + mean.y,
        origin_m[2] + mean.z,
    ];
    let plane = Plane::from_normal_and_point(normal.into(), centroid_m)?;
    Some(LeastSquaresPlane {
        plane,
        centroid_m,
        rms_m: smallest.max(0.0).sqrt(),
        eigenvalues_m2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tilted_grid_is_fitted_exactly() {
        // z = 0.1 x − 0.2 y + 3 on a 5 × 5 grid: the normal is (−0.1, 0.2, 1)/‖·‖.
        let mut points = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                let (x, y) = (f64::from(i) * 0.5, f64::from(j) * 0.5);
                points.push([x, y, 0.1 * x - 0.2 * y + 3.0]);
            }
        }
        let set = PointSet::from_points(&points).unwrap();
        let all: Vec<usize> = (0..points.len()).collect();
        let fit = fit_least_squares(&set, &all).unwrap();
        let want = Plane::from_normal_and_point([-0.1, 0.2, 1.0], [0.0, 0.0, 3.0]).unwrap();
        let plane = fit.plane.facing([0.0, 0.0, 100.0]);
        assert!(plane.angle_to_rad(&want) < 1e-6, "{plane:?}");
        assert!((plane.offset_m - want.offset_m).abs() < 1e-6, "{plane:?}");
        assert!(fit.rms_m < 1e-6);
    }

    #[test]
    fn collinear_and_tiny_sets_have_no_plane() {
        let line: Vec<[f64; 3]> = (0..10).map(|i| [f64::from(i), 0.0, 0.0]).collect();
        let set = PointSet::from_points(&line).unwrap();
        assert!(fit_least_squares(&set, &(0..10).collect::<Vec<_>>()).is_none());
        assert!(fit_least_squares(&set, &[0, 1]).is_none());
    }
}
