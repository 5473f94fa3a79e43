//! Mount calibration time per circle, in an analytic box room, σ = 1 % of range, the
//! paper's mount angles, from zero angles (goal < 2 s): one lap of the paper's circle
//! (r = 0.83 m, 0.2 m/s, 26 s, ≈130 k beams of a 5 kHz X4) with the filtered
//! trajectory's priors, and one of the wide circle (r = 1.8 m, 57 s, ≈280 k beams) with
//! the gyro odometry's.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scantwin_core::calibrate::{CalibrationConfig, PosedBeam, calibrate_mount};
use scantwin_core::frames::{MountAngles, beam_point_in_lidar};
use scantwin_core::robot::ImuSpec;

const ROOM_MIN: [f64; 3] = [-3.0, -2.5, 0.0];
const ROOM_MAX: [f64; 3] = [4.0, 3.0, 2.6];
const LEVER: [f64; 3] = [0.15, 0.0, 0.30];

fn cast_room(origin: &Point3<f64>, dir: &Vector3<f64>) -> f64 {
    (0..3)
        .filter(|&k| dir[k].abs() > 1e-12)
        .map(|k| {
            let bound = if dir[k] > 0.0 {
                ROOM_MAX[k]
            } else {
                ROOM_MIN[k]
            };
            (bound - origin[k]) / dir[k]
        })
        .fold(f64::INFINITY, f64::min)
}

fn circle(radius: f64) -> Vec<PosedBeam> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let truth = MountAngles {
        alpha_rad: -0.0058,
        beta_rad: 0.0126,
        gamma_rad: 0.0355,
    };
    let rotation = truth.rotation();
    let lever = Vector3::from(LEVER);
    let (speed, rate_hz, per_rev) = (0.2, 5000.0, 714);
    let count = (std::f64::consts::TAU * radius / speed * rate_hz) as usize;
    (0..count)
        .filter_map(|i| {
            let t = i as f64 / rate_hz;
            let theta = -std::f64::consts::PI
                + (i % per_rev) as f64 * std::f64::consts::TAU / per_rev as f64;
            let heading = 0.3 + speed / radius * t;
            let position = Vector3::new(0.5, 0.3, 0.0)
                + radius * Vector3::new(heading.sin(), -heading.cos(), 0.0);
            let world_from_base = Isometry3::new(position, Vector3::z() * heading);
            let origin = world_from_base * Point3::from(lever);
            let dir =
                world_from_base.rotation * (rotation * beam_point_in_lidar(1.0, theta).coords);
            let range = cast_room(&origin, &dir);
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            let gaussian = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            let noisy = range * (1.0 + 0.01 * gaussian);
            (0.12..=10.0).contains(&noisy).then(|| PosedBeam {
                world_from_base,
                point_in_lidar: beam_point_in_lidar(noisy, theta),
                stamp_ns: (t * 1e9) as i64,
            })
        })
        .collect()
}

fn calibrate(c: &mut Criterion) {
    let mut group = c.benchmark_group("calibrate");
    group.sample_size(10);
    let paper = circle(0.83);
    let config = CalibrationConfig::default();
    group.bench_function("paper_circle_planes_1pct_noise", |b| {
        b.iter(|| calibrate_mount(black_box(&paper), LEVER, &config))
    });
    let wide = circle(1.8);
    let config = CalibrationConfig::for_gyro_odometry(&ImuSpec::default());
    group.bench_function("wide_circle_gyro_odometry_1pct_noise", |b| {
        b.iter(|| calibrate_mount(black_box(&wide), LEVER, &config))
    });
    group.finish();
}

criterion_group!(benches, calibrate);
criterion_main!(benches);
