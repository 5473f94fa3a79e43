//! RANSAC plane fit on 1 M points, comparable with Open3D's
//! `segment_plane(distance_threshold=0.02, ransac_n=3, num_iterations=1000)`, which takes
//! 4.37 s on this machine (Open3D's `segment_plane` on the same cloud, best of 2; Open3D
//! runs the iterations on every core with OpenMP). Goal: ≤ 0.5× that.
//!
//! The cloud is that tool's synthetic room (10.33 × 5.85 × 2.35 m, each point on one of
//! the six faces chosen uniformly, 1 cm Gaussian noise on every axis) with 5 % of the
//! points replaced by outliers uniform in the room's box. The call is one
//! `segment_plane`: 1000 hypotheses (fixed, no adaptive stop), each counted over all
//! 1 M points (no early exit), then one least-squares refit on the final inliers as
//! Open3D does. Single thread. Also: voxel downsampling at 5 cm (Open3D's
//! `voxel_down_sample(0.05)` is in the same tool's output).
//!
//! A timing loop (best of 3, as the tool takes the best of its repetitions) rather than
//! criterion: one call takes about a second, and the figure to quote is seconds per call.
//! Run: `cargo bench -p scantwin-core --bench planes`.

use std::hint::black_box;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_core::planes::{Iterations, PointSet, RansacConfig, segment_plane, voxel_downsample};

const OPEN3D_RANSAC_S: f64 = 4.37;
const POINTS: usize = 1_000_000;
const ROOM_M: [f64; 3] = [10.33, 5.85, 2.35];

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random::<f64>();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn room_cloud() -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let outliers = POINTS / 20;
    let mut points = Vec::with_capacity(POINTS);
    for _ in 0..POINTS - outliers {
        let mut p = ROOM_M.map(|l| rng.random::<f64>() * l);
        let face = rng.random_range(0..6_usize);
        p[face / 2] = if face % 2 == 0 { 0.0 } else { ROOM_M[face / 2] };
        points.push(p.map(|c| c + 0.01 * gaussian(&mut rng)));
    }
    for _ in 0..outliers {
        points.push(ROOM_M.map(|l| rng.random::<f64>() * l));
    }
    points
}

#[allow(clippy::disallowed_methods, reason = "a benchmark times itself")]
fn best_of<T>(repetitions: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let start = Instant::now();
    let mut out = black_box(f());
    let mut best = start.elapsed().as_secs_f64();
    for _ in 1..repetitions {
        let start = Instant::now();
        out = black_box(f());
        best = best.min(start.elapsed().as_secs_f64());
    }
    (best, out)
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` passes nothing: run once
    // either way, quickly (a test run just checks the bench works).
    let quick = !std::env::args().any(|a| a == "--bench");
    let set = PointSet::from_points(&room_cloud()).unwrap_or_else(|e| panic!("{e}"));
    let config = RansacConfig {
        threshold_m: 0.02,
        iterations: Iterations::Fixed {
            iterations: if quick { 32 } else { 1000 },
        },
        refits: 1,
        seed: 1,
    };
    let repetitions = if quick { 1 } else { 3 };
    let (seconds, fit) = best_of(repetitions, || segment_plane(&set, &config));
    let fit = fit.unwrap_or_else(|e| panic!("{e}"));
    println!(
        "planes/segment_plane 1M points, {} iterations, 2 cm, 1 thread: {seconds:.3} s \
         (Open3D segment_plane, 1000 iterations: {OPEN3D_RANSAC_S} s; ratio {:.2}); \
         plane n = ({:.4}, {:.4}, {:.4}), offset {:.4} m, {} inliers",
        fit.iterations,
        seconds / OPEN3D_RANSAC_S,
        fit.plane.normal[0],
        fit.plane.normal[1],
        fit.plane.normal[2],
        fit.plane.offset_m,
        fit.inliers.len()
    );
    let evaluations = fit.iterations as f64 * POINTS as f64;
    println!(
        "planes/segment_plane: {:.2} ns per point and hypothesis ({:.2e} evaluations/s)",
        seconds * 1e9 / evaluations,
        evaluations / seconds
    );
    let (seconds, voxels) = best_of(repetitions, || voxel_downsample(&set, 0.05));
    let voxels = voxels.map_or(0, |v| v.len());
    println!("planes/voxel_downsample 5 cm, 1M points: {seconds:.3} s, {voxels} voxels");
}
