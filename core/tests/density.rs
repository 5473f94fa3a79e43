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
