//! A room against its synthetic truth: sequential extraction finds and pairs the six
//! planes (and a worktop), the dimensions and their spread match within bounds derived
//! from the noise (the argument is in `planes_support`), and a seed fixes the result.

// The generators and assertion helpers outside the #[test] functions unwrap too: a
// failure there is the test's failure.
#![allow(clippy::unwrap_used)]

mod planes_support;

use std::collections::HashSet;

use planes_support::*;
use scantwin_core::planes::{
    Iterations, PlaneClass, PointSet, RansacConfig, extract_planes, measure_room, opposite_pairs,
    segment_plane,
};

#[test]
fn sequential_extraction_finds_the_room_planes_and_pairs_opposite_ones() {
    let room = room(0.005, 1000.0, 6);
    let set = PointSet::from_points(&room.points).unwrap();
    let config = room_config(room.sigma).extraction;
    let fits = extract_planes(&set, &config).unwrap();
    assert_eq!(fits.len(), 7, "six room planes and the worktop");
    let mut seen = HashSet::new();
    for fit in &fits {
        let (name, patch, count) = face_of(fit, &room);
        assert!(seen.insert(*name), "{name} found twice");
        assert!(
            fit.inliers.len().abs_diff(*count) <= 3,
            "{name}: {} of {count}",
            fit.inliers.len()
        );
        assert_recovered(&fit.plane, patch, room.sigma, fit.inliers.len(), name);
        // Normals face the centroid, i.e. into the room (as the truth's).
        let centroid = set.centroid_m();
        assert!(fit.plane.signed_distance_m(centroid) > 0.0, "{name}");
    }
    // The worktop is the smallest and found last.
    assert_eq!(face_of(&fits[6], &room).0, "bench_top");
    let names = |[a, b]: [usize; 2]| {
        let mut pair = [face_of(&fits[a], &room).0, face_of(&fits[b], &room).0];
        pair.sort();
        pair
    };
    let pairs: HashSet<_> = opposite_pairs(&fits, set.centroid_m(), 0.1)
        .into_iter()
        .map(names)
        .collect();
    let expected: HashSet<_> = [
        ["ceiling", "floor"],
        ["wall_x_max", "wall_x_min"],
        ["wall_y_max", "wall_y_min"],
        // The worktop faces the ceiling across the centroid (z 0.9 < 1.17 < 2.35).
        ["bench_top", "ceiling"],
    ]
    .into_iter()
    .collect();
    assert_eq!(pairs, expected);
}

#[test]
fn room_dimensions_and_spread_match_the_synthetic_truth() {
    let room = room(0.005, 1000.0, 7);
    let set = PointSet::from_points(&room.points).unwrap();
    let config = room_config(room.sigma);
    let truth = room_truth();
    for with_truth in [false, true] {
        let measurement = measure_room(&set, &config, with_truth.then_some(&truth)).unwrap();
        assert_eq!(measurement.planes.len(), 7);
        assert!(measurement.missing_dimensions.is_empty());
        let names: Vec<&str> = measurement
            .dimensions
            .iter()
            .map(|d| d.name.as_str())
            .collect();
        assert_eq!(names, ["L1", "L2", "L3"], "with truth: {with_truth}");
        let bench = measurement.planes.last().unwrap();
        assert_eq!(
            bench.class,
            PlaneClass::Horizontal,
            "the worktop is still reported"
        );
        for (dimension, truth_m) in measurement.dimensions.iter().zip(ROOM) {
            let inliers: Vec<usize> = dimension
                .planes
                .iter()
                .map(|name| {
                    measurement
                        .planes
                        .iter()
                        .find(|p| &p.name == name)
                        .unwrap()
                        .inliers
                })
                .collect();
            let n_min = inliers[0].min(inliers[1]);
            let bound = distance_bound_m(room.sigma, n_min);
            let error = dimension.distance_m - truth_m;
            assert!(
                error.abs() <= bound,
                "{}: error {error:.2e} > {bound:.2e}",
                dimension.name
            );
            // The pooled distances are D + noise σ: IQR = 1.349 σ, and the sample IQR of n
            // normal samples has standard deviation 1.573 σ / √n.
            let spread = dimension.spread;
            let iqr_bound = K * 1.573 * room.sigma / (spread.count as f64).sqrt();
            assert!(
                (spread.iqr() - 1.349 * room.sigma).abs() <= iqr_bound,
                "{}: IQR {:.3e}",
                dimension.name,
                spread.iqr()
            );
            // The inliers within 3 rms of their own plane: 99.7 % of Gaussian noise.
            let all = inliers[0] + inliers[1];
            assert!(
                spread.count <= all && spread.count * 100 >= all * 99,
                "{spread:?}"
            );
            assert!(dimension.first_to_second.count <= inliers[0]);
            assert!(spread.min <= spread.whisker_low && spread.whisker_low <= spread.q1);
            assert!(spread.q3 <= spread.whisker_high && spread.whisker_high <= spread.max);
            assert_eq!(spread.median, dimension.distance_m);
            for one_way in [dimension.first_to_second, dimension.second_to_first] {
                assert!((one_way.median - truth_m).abs() <= 2.0 * bound);
            }
            if with_truth {
                assert_eq!(dimension.truth_m, Some(truth_m));
                assert_eq!(dimension.error_m, Some(error));
            } else {
                assert_eq!((dimension.truth_m, dimension.error_m), (None, None));
            }
        }
        if with_truth {
            let mut named: Vec<&str> = measurement
                .planes
                .iter()
                .filter_map(|p| p.truth_name.as_deref())
                .collect();
            named.sort();
            assert_eq!(
                named,
                [
                    "bench_top",
                    "ceiling",
                    "floor",
                    "wall_x_max",
                    "wall_x_min",
                    "wall_y_max",
                    "wall_y_min"
                ]
            );
            assert_eq!(
                measurement.dimensions[0].planes,
                ["wall_x_min", "wall_x_max"]
            );
        }
    }
}

#[test]
fn a_seed_fixes_the_planes() {
    let room = room(0.005, 300.0, 13);
    let set = PointSet::from_points(&room.points).unwrap();
    let config = room_config(room.sigma);
    let first = extract_planes(&set, &config.extraction).unwrap();
    let again = extract_planes(&set, &config.extraction).unwrap();
    assert_eq!(first, again);
    assert_eq!(
        measure_room(&set, &config, None).unwrap(),
        measure_room(&set, &config, None).unwrap()
    );
    // Another seed draws other samples; the planes found are the same surfaces.
    let mut other = config.extraction;
    other.ransac.seed = 99;
    let other = extract_planes(&set, &other).unwrap();
    // The refits converge to the same least-squares planes; the three-point winners
    // (no refit) show that the samples differ.
    let unrefined = |seed| {
        let config = RansacConfig {
            refits: 0,
            seed,
            ..config.extraction.ransac
        };
        segment_plane(&set, &config).unwrap().plane
    };
    assert_eq!(unrefined(3), unrefined(3));
    assert_ne!(unrefined(3), unrefined(99));
    assert_eq!(first.len(), other.len());
    for fit in &other {
        let (name, patch, _) = face_of(fit, &room);
        assert_recovered(&fit.plane, patch, room.sigma, fit.inliers.len(), name);
    }
}

#[test]
fn fixed_iterations_draw_exactly_that_many_hypotheses() {
    let room = room(0.005, 100.0, 14);
    let set = PointSet::from_points(&room.points).unwrap();
    let config = RansacConfig {
        threshold_m: 0.02,
        iterations: Iterations::Fixed { iterations: 1000 },
        ..RansacConfig::default()
    };
    let fit = segment_plane(&set, &config).unwrap();
    assert_eq!(fit.iterations, 1000);
    // The largest face wins: floor or ceiling.
    let (name, _, _) = face_of(&fit, &room);
    assert!(["floor", "ceiling"].contains(name), "{name}");
}

/// What broke: with the faces meeting at the room's edges, a plane's 5 cm band held a
/// strip of every adjacent face not yet extracted, all on the room's side; the
/// least-squares refit moved floor and ceiling inward and L3 came out short. The σ-clipped refits and
/// distance samples keep only the points within 3 rms of a plane.
#[test]
fn junction_strips_do_not_bias_the_room_dimensions() {
    let sigma = 0.003;
    let density = 1000.0;
    let threshold = 0.05;
    let room = room_with_margin(sigma, density, 15, 0.0);
    let set = PointSet::from_points(&room.points).unwrap();
    let mut config = room_config(sigma);
    config.extraction.ransac.threshold_m = threshold;
    let truth = room_truth();
    let measure = |refits| {
        let mut config = config;
        config.extraction.ransac.refits = refits;
        measure_room(&set, &config, Some(&truth)).unwrap()
    };
    let clipped = measure(3);
    let [lx, ly, lz] = ROOM;
    let perimeters = [2.0 * (ly + lz), 2.0 * (lx + lz), 2.0 * (lx + ly)];
    for (dimension, perimeter) in clipped.dimensions.iter().zip(perimeters) {
        let n_min = clipped
            .planes
            .iter()
            .filter(|p| dimension.planes.contains(&p.name))
            .map(|p| p.inliers)
            .min()
            .unwrap();
        // What clipping leaves: the adjacent strips within the final band b ≈ 3 rms
        // (≤ 4 σ): density · perimeter · b points at b/2 on average, per plane.
        let band = 4.0 * sigma;
        let strips_m = 2.0 * density * perimeter * band * band / 2.0 / n_min as f64;
        let bound = distance_bound_m(sigma, n_min) + strips_m;
        let error = dimension.error_m.unwrap();
        assert!(
            error.abs() <= bound,
            "{}: {error:.2e} > {bound:.2e}",
            dimension.name
        );
    }
    // Without the clipping (one refit on the whole band) the strips show where they
    // are: the floor, extracted first, takes the bottom strip of every wall (32.4 m of
    // edge × 5 cm × 1000 /m² = 1620 points 2.5 cm up among 61 600: +0.66 mm), the
    // ceiling likewise: up to 1.3 mm short (0.8 mm here: the distance samples are
    // still clipped at 3 rms of the biased planes).
    let unclipped = measure(1);
    let l3 = unclipped.dimensions[2].error_m.unwrap();
    assert!(l3 < -5e-4, "L3 error without clipping: {l3:.2e}");
}
