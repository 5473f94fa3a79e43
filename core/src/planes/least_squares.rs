//! [`fit_least_squares`]: the total-least-squares (PCA) plane of a point set.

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
}

/// The plane minimising the sum of squared orthogonal distances to the points of `set`
/// at `indices`: through their centroid, normal along the eigenvector of the smallest
/// eigenvalue of their scatter matrix (PCA). Two passes (centroid, then scatter about
/// it) in `f64` over the local coordinates, so nothing cancels.
///
/// `None` with fewer than three points or when the points are collinear (the middle
/// eigenvalue below `1e-10` of the largest: the normal is undetermined). The normal's sign is arbitrary;
/// see [`Plane::facing`].
pub fn fit_least_squares(set: &PointSet, indices: &[usize]) -> Option<LeastSquaresPlane> {
    if indices.len() < 3 {
        return None;
    }
    let n = indices.len() as f64;
    let mut mean = Vector3::zeros();
    for &i in indices {
        mean += Vector3::from(set.local_point(i));
    }
    mean /= n;
    let mut scatter = Matrix3::zeros();
    for &i in indices {
        let d = Vector3::from(set.local_point(i)) - mean;
        scatter += d * d.transpose();
    }
    scatter /= n;
    let eigen = SymmetricEigen::new(scatter);
    let mut order = [0_usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let [smallest, middle, largest] = order.map(|k| eigen.eigenvalues[k]);
    // Collinear points leave the middle eigenvalue at rounding level (the local
    // coordinates are f32: relative 1e-7 in length, 1e-14 in squares).
    if !(middle > 1e-10 * largest && largest.is_finite()) {
        return None;
    }
    let normal = eigen.eigenvectors.column(order[0]).into_owned();
    let origin = set.origin_m();
    let centroid_m = [origin[0] + mean.x, origin[1] + mean.y, origin[2] + mean.z];
    let plane = Plane::from_normal_and_point(normal.into(), centroid_m)?;
    Some(LeastSquaresPlane {
        plane,
        centroid_m,
        rms_m: smallest.max(0.0).sqrt(),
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
