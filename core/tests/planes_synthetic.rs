//! Single planes and the filters against synthetic clouds of known equations: RANSAC
//! recovers each plane within a bound derived from the noise and the inlier count (the
//! argument is in `planes_support`), a pair's distance is the planes' separation, and
//! outlier removal and voxel downsampling do what they say.

// The generators and assertion helpers outside the #[test] functions unwrap too: a
// failure there is the test's failure.
#![allow(clippy::unwrap_used)]

mod planes_support;

use std::collections::HashSet;

use planes_support::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_core::planes::{
    ExtractionConfig, OutlierConfig, PointSet, RansacConfig, extract_planes, pair_distance,
    remove_statistical_outliers, segment_plane, voxel_downsample,
};

fn tilted_patches() -> Vec<(Patch, f64, usize)> {
    let tilt = normalize([1.0, 0.0, 0.3]);
    vec![
        // A 4 × 3 m floor-like patch far from the origin, σ = 5 mm.
        (
            Patch {
                centre: [40.0, -25.0, 0.5],
                u: [1.0, 0.0, 0.0],
                v: [0.0, 1.0, 0.0],
                size: [4.0, 3.0],
            },
            0.005,
            20_000,
        ),
        // A tilted 2 × 1 m board, σ = 2 mm.
        (
            Patch {
                centre: [1.0, 2.0, 3.0],
                u: tilt,
                v: [0.0, 1.0, 0.0],
                size: [2.0, 1.0],
            },
            0.002,
            5_000,
        ),
        // A wall, σ = 1 cm.
        (
            Patch {
                centre: [0.0, 3.0, 1.2],
                u: [1.0, 0.0, 0.0],
                v: [0.0, 0.0, 1.0],
                size: [8.0, 2.4],
            },
            0.01,
            50_000,
        ),
    ]
}

#[test]
fn ransac_recovers_noisy_planes_within_the_noise_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    for (k, (patch, sigma, n)) in tilted_patches().into_iter().enumerate() {
        let points = patch.sample(n, sigma, &mut rng);
        let set = PointSet::from_points(&points).unwrap();
        // A threshold of 5 σ keeps all but a fraction 6e-7 of the plane's points.
        let config = RansacConfig {
            threshold_m: 5.0 * sigma,
            ..RansacConfig::default()
        };
        let fit = segment_plane(&set, &config).unwrap();
        assert!(
            fit.inliers.len() + 3 >= n,
            "patch {k}: {} inliers of {n}",
            fit.inliers.len()
        );
        assert_recovered(
            &fit.plane,
            &patch,
            sigma,
            fit.inliers.len(),
            &format!("patch {k}"),
        );
        // The rms of the inliers estimates σ (relative error ~1/√(2N)).
        assert!(
            (fit.rms_m / sigma - 1.0).abs() < K / (2.0 * n as f64).sqrt(),
            "{}",
            fit.rms_m
        );
    }
}

#[test]
fn ransac_recovers_a_plane_among_half_outliers() {
    // Outliers uniform over the patch and ±2 m along its normal. Those that land inside
    // the inlier band (|h| ≤ t) are uniform in ±t (variance t²/3) and become inliers of
    // the refit: the bound takes the effective σ² = (N σ² + M t²/3) / (N + M).
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (patch, sigma, n) = tilted_patches()[2];
    let threshold = 5.0 * sigma;
    let mut points = patch.sample(n, sigma, &mut rng);
    let mut in_band = 0;
    for _ in 0..n {
        let s = (rng.random::<f64>() - 0.5) * patch.size[0];
        let t = (rng.random::<f64>() - 0.5) * patch.size[1];
        let h = (rng.random::<f64>() - 0.5) * 4.0;
        in_band += usize::from(h.abs() <= threshold);
        points.push(patch.at(s, t, h));
    }
    let set = PointSet::from_points(&points).unwrap();
    let config = RansacConfig {
        threshold_m: threshold,
        ..RansacConfig::default()
    };
    let fit = segment_plane(&set, &config).unwrap();
    let total = n + in_band;
    let sigma_eff = ((n as f64 * sigma * sigma + in_band as f64 * threshold * threshold / 3.0)
        / total as f64)
        .sqrt();
    assert!(
        fit.inliers.len().abs_diff(total) < 50,
        "{} vs {total}",
        fit.inliers.len()
    );
    assert_recovered(
        &fit.plane,
        &patch,
        sigma_eff,
        fit.inliers.len(),
        "plane in outliers",
    );
    // w ≈ 0.5 → ln(0.001)/ln(1 − w³) ≈ 52 hypotheses: two passes of 32.
    assert!(fit.iterations <= 96, "{} iterations", fit.iterations);
}

#[test]
fn pair_distance_of_two_parallel_patches_is_their_separation() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let sigma = 0.003;
    let a = Patch {
        centre: [0.0, 0.0, 0.0],
        u: [1.0, 0.0, 0.0],
        v: [0.0, 1.0, 0.0],
        size: [3.0, 3.0],
    };
    let b = Patch {
        centre: [0.0, 0.0, 1.75],
        u: [0.0, 1.0, 0.0],
        v: [1.0, 0.0, 0.0],
        size: [3.0, 3.0],
    };
    let mut points = a.sample(20_000, sigma, &mut rng);
    points.extend(b.sample(20_000, sigma, &mut rng));
    let set = PointSet::from_points(&points).unwrap();
    let config = ExtractionConfig {
        ransac: RansacConfig {
            threshold_m: 6.0 * sigma,
            ..RansacConfig::default()
        },
        ..ExtractionConfig::default()
    };
    let fits = extract_planes(&set, &config).unwrap();
    assert_eq!(fits.len(), 2);
    let distance = pair_distance(&set, &fits[0], &fits[1]).unwrap();
    let n_min = fits[0].inliers.len().min(fits[1].inliers.len());
    assert!((distance.distance_m - 1.75).abs() <= distance_bound_m(sigma, n_min));
    // The samples are the inliers within 3 rms of their own plane: 99.7 % of Gaussian
    // noise.
    let inliers = fits[0].inliers.len() + fits[1].inliers.len();
    assert!(distance.spread.count <= inliers && distance.spread.count * 100 >= inliers * 99);
    assert_eq!(
        distance.spread.count,
        distance.first_to_second.count + distance.second_to_first.count
    );
}

#[test]
fn outlier_removal_removes_far_outliers_and_keeps_the_surface() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let patch = Patch {
        centre: [2.0, 1.0, 0.0],
        u: [1.0, 0.0, 0.0],
        v: [0.0, 1.0, 0.0],
        size: [4.0, 4.0],
    };
    let surface = 20_000;
    let mut points = patch.sample(surface, 0.003, &mut rng);
    // 100 outliers 0.5–2 m off the surface: their 20 nearest neighbours are ≥ 0.5 m away,
    // against ~3 cm on the surface, and they inflate the statistic's σ so far that the
    // cut lies well above every surface point.
    for _ in 0..100 {
        let s = (rng.random::<f64>() - 0.5) * 8.0;
        let t = (rng.random::<f64>() - 0.5) * 8.0;
        let h = (0.5 + 1.5 * rng.random::<f64>()) * if rng.random::<bool>() { 1.0 } else { -1.0 };
        points.push(patch.at(s, t, h));
    }
    let set = PointSet::from_points(&points).unwrap();
    let removal = remove_statistical_outliers(&set, &OutlierConfig::default()).unwrap();
    assert_eq!(removal.removed, 100);
    assert_eq!(removal.kept, (0..surface).collect::<Vec<_>>());
    assert!(removal.threshold_m > removal.mean_distance_m);
    // Without outliers, a 2 σ cut trims only the sparse fringe.
    let clean = PointSet::from_points(&points[..surface]).unwrap();
    let trimmed = remove_statistical_outliers(&clean, &OutlierConfig::default()).unwrap();
    assert!(
        trimmed.removed < surface / 20,
        "{} removed",
        trimmed.removed
    );
}

#[test]
fn voxel_downsampling_keeps_one_centroid_per_occupied_voxel() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let points: Vec<[f64; 3]> = (0..20_000)
        .map(|_| [0, 1, 2].map(|_| rng.random::<f64>() * 3.0 - 1.0))
        .collect();
    let set = PointSet::from_points(&points).unwrap();
    for voxel in [0.05, 0.25, 1.0] {
        let key = |p: &[f64; 3]| p.map(|c| (c / voxel).floor() as i64);
        let occupied: HashSet<[i64; 3]> = points.iter().map(key).collect();
        let down = voxel_downsample(&set, voxel).unwrap();
        assert_eq!(down.len(), occupied.len(), "voxel {voxel}");
        // Ascending voxel order; each output point lies in its own voxel.
        let keys: Vec<[i64; 3]> = down.points_m().iter().map(key).collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]), "voxel {voxel}");
    }
    // 8 voxels of 1 m with known members: centroids are the means.
    let grid: Vec<[f64; 3]> = (0..64)
        .map(|i| {
            [
                0.25 + 0.5 * f64::from(i % 4),
                0.25 + 0.5 * f64::from((i / 4) % 4),
                0.25 + 0.5 * f64::from(i / 16),
            ]
        })
        .collect();
    let down = voxel_downsample(&PointSet::from_points(&grid).unwrap(), 1.0).unwrap();
    assert_eq!(down.len(), 8);
    for p in down.points_m() {
        for c in p {
            assert!((c - 0.5).abs() < 1e-6 || (c - 1.5).abs() < 1e-6, "{p:?}");
        }
    }
}
