//! Paper Eq. 18: `d̄ = (1/N) Σ_p d_p`, `d_p` the distance from p to its nearest other
//! point.

use super::KdTree;
use super::kd_tree::squared_distance;

/// `d_p` for every point (indexed as the input), through a [`KdTree`]; `+∞` for a lone
/// point.
pub fn nearest_neighbour_distances(points: &[[f64; 3]]) -> Vec<f64> {
    let mut distances = KdTree::new(points).nearest_other_squared_distances();
    for d in &mut distances {
        *d = d.sqrt();
    }
    distances
}

/// The mean nearest-neighbour distance `d̄` of paper Eq. 18 (smaller is denser),
/// through a kd-tree; `None` with fewer than two points. Equal to the bit to
/// [`mean_nearest_neighbour_distance_brute_force`]: the same squared distances, the
/// same square roots, summed in input order.
///
/// ```
/// use scantwin_core::density::mean_nearest_neighbour_distance;
/// let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 3.0, 0.0]];
/// assert_eq!(mean_nearest_neighbour_distance(&points), Some(5.0 / 3.0));
/// ```
pub fn mean_nearest_neighbour_distance(points: &[[f64; 3]]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let distances = nearest_neighbour_distances(points);
    Some(distances.iter().sum::<f64>() / points.len() as f64)
}

/// Eq. 18 by comparing every pair (O(N²)): the reference for the kd-tree.
pub fn mean_nearest_neighbour_distance_brute_force(points: &[[f64; 3]]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let distances: Vec<f64> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut best = f64::INFINITY;
            for (j, q) in points.iter().enumerate() {
                if i != j {
                    let d2 = squared_distance(p, q);
                    if d2 < best {
                        best = d2;
                    }
                }
            }
            best.sqrt()
        })
        .collect();
    Some(distances.iter().sum::<f64>() / points.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_regular_line_has_the_spacing_as_density() {
        let points: Vec<[f64; 3]> = (0..100).map(|i| [f64::from(i) * 0.5, 0.0, 0.0]).collect();
        assert_eq!(mean_nearest_neighbour_distance(&points), Some(0.5));
        assert_eq!(
            mean_nearest_neighbour_distance_brute_force(&points),
            Some(0.5)
        );
        assert_eq!(mean_nearest_neighbour_distance(&points[..1]), None);
    }
}
