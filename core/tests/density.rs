//! Eq. 18 through the kd-tree equals the brute force exactly.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_core::density::{
    KdTree, mean_nearest_neighbour_distance, mean_nearest_neighbour_distance_brute_force,
};

#[test]
fn density_equals_brute_force_exactly_on_10k_random_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let points: Vec<[f64; 3]> = (0..10_000)
        .map(|_| {
            [
                rng.random::<f64>() * 10.0,
                rng.random::<f64>() * 5.0,
                rng.random::<f64>() * 2.5,
            ]
        })
        .collect();
    let tree = mean_nearest_neighbour_distance(&points).unwrap();
    let brute = mean_nearest_neighbour_distance_brute_force(&points).unwrap();
    assert_eq!(tree.to_bits(), brute.to_bits(), "{tree} vs {brute}");
    assert!(tree > 0.0);
}

#[test]
fn density_equals_brute_force_exactly_on_a_scanner_like_cloud() {
    // Points on planes and lines with quantised coordinates: many ties, duplicates and
    // points exactly on splitting planes.
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let q = |v: f64| (v * 200.0).round() / 200.0;
    let points: Vec<[f64; 3]> = (0..6_000)
        .map(|i| match i % 3 {
            0 => [
                q(rng.random::<f64>() * 4.0),
                q(rng.random::<f64>() * 3.0),
                0.0,
            ],
            1 => [
                0.0,
                q(rng.random::<f64>() * 3.0),
                q(rng.random::<f64>() * 2.5),
            ],
            _ => [q(rng.random::<f64>() * 4.0), 1.5, 1.0],
        })
        .collect();
    let tree = mean_nearest_neighbour_distance(&points).unwrap();
    let brute = mean_nearest_neighbour_distance_brute_force(&points).unwrap();
    assert_eq!(tree.to_bits(), brute.to_bits(), "{tree} vs {brute}");
}

#[test]
fn nearest_other_never_returns_the_query_itself() {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let points: Vec<[f64; 3]> = (0..2_000)
        .map(|_| {
            [
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            ]
        })
        .collect();
    let tree = KdTree::new(&points);
    for i in (0..points.len()).step_by(37) {
        let (j, _) = tree.nearest_other(i).unwrap();
        assert_ne!(i, j);
    }
}

/// The squared distance to the nearest other point, by comparing every pair, in the
/// arithmetic of the library (`dx² + dy² + dz²`, in this order).
fn brute_force_squared(points: &[[f64; 3]]) -> Vec<f64> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut best = f64::INFINITY;
            for (j, q) in points.iter().enumerate() {
                let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                let d2 = dx * dx + dy * dy + dz * dz;
                if i != j && d2 < best {
                    best = d2;
                }
            }
            best
        })
        .collect()
}

#[test]
fn every_point_s_distance_equals_brute_force_exactly_on_surfaces_and_clusters() {
    // Thin noisy walls (the boxes of the tree are slabs), tight clusters with
    // duplicates, and a few far outliers whose leaves reach far.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut points: Vec<[f64; 3]> = (0..4_000)
        .map(|i| {
            let noise = 1e-3 * (rng.random::<f64>() - 0.5);
            let (u, v) = (rng.random::<f64>() * 5.0, rng.random::<f64>() * 2.5);
            match i % 3 {
                0 => [u, noise, v],
                1 => [noise, u, v],
                _ => [u, v * 2.0, noise],
            }
        })
        .collect();
    for c in 0..50 {
        let centre = [f64::from(c) * 0.1, 1.0, 1.0];
        for k in 0..7 {
            let jitter = if k < 2 {
                0.0
            } else {
                1e-4 * rng.random::<f64>()
            };
            points.push([centre[0] + jitter, centre[1], centre[2] - jitter]);
        }
    }
    points.extend([[40.0, 40.0, 40.0], [-30.0, 1.0, 1.0], [1.0, 1.0, 25.0]]);
    let tree = KdTree::new(&points);
    let got = tree.nearest_other_squared_distances();
    let expected = brute_force_squared(&points);
    assert_eq!(got.len(), points.len());
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g.to_bits(), e.to_bits(), "point {i}: {g} vs {e}");
        assert_eq!(
            tree.nearest_other(i).unwrap().1.to_bits(),
            e.to_bits(),
            "{i}"
        );
    }
}
