//! Synthetic planes and rooms for the plane tests, and the tolerances they are held to.
//!
//! # The tolerances
//!
//! N points uniform over an `a × b` rectangle of a plane, with Gaussian noise σ along the
//! normal. The least-squares plane passes through the points' centroid, whose distance
//! to the true plane has standard deviation σ/√N; its tilt about the rectangle's b-axis is
//! a regression slope on a regressor uniform over `a`, of variance `a²/12`, so it has
//! standard deviation `σ / (a/√12 · √N) = √12 σ / (a √N)` (the shorter side bounds
//! both axes). The bounds are k = 5 of those standard deviations: a Gaussian estimator
//! exceeds 5 σ with probability 6e-7 and the 2-D tilt magnitude (a Rayleigh variable)
//! with 4e-6, so the tests hold for any seed, not just the one they use. The points are
//! stored as `f32` relative to the cloud's mean: ≤ 1e-6 m is added for that.

// Each test crate uses part of this module.
#![allow(dead_code)]

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scantwin_core::planes::{MeasureConfig, Plane, PlaneFit, RoomTruth};
use scantwin_core::truth::{TruthDimension, TruthPlane};

/// k: the bounds are k standard deviations of the estimate.
pub const K: f64 = 5.0;
/// Added to every bound for the f32 storage of the points, m.
pub const F32_FLOOR_M: f64 = 1e-6;

/// A standard normal draw (Box–Muller).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random::<f64>();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// A rectangle of a plane: centre, unit in-plane axes u and v (⊥ each other), unit normal.
#[derive(Clone, Copy)]
pub struct Patch {
    pub centre: [f64; 3],
    pub u: [f64; 3],
    pub v: [f64; 3],
    pub size: [f64; 2],
}

impl Patch {
    pub fn normal(&self) -> [f64; 3] {
        normalize(cross(self.u, self.v))
    }

    pub fn plane(&self) -> Plane {
        Plane::from_normal_and_point(self.normal(), self.centre).unwrap()
    }

    /// Point at in-plane coordinates (s, t) and height h along the normal.
    pub fn at(&self, s: f64, t: f64, h: f64) -> [f64; 3] {
        let n = self.normal();
        [0, 1, 2].map(|k| self.centre[k] + s * self.u[k] + t * self.v[k] + h * n[k])
    }

    /// `count` points uniform over the patch, noise σ along the normal.
    pub fn sample(&self, count: usize, sigma: f64, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
        (0..count)
            .map(|_| {
                let s = (rng.random::<f64>() - 0.5) * self.size[0];
                let t = (rng.random::<f64>() - 0.5) * self.size[1];
                self.at(s, t, sigma * gaussian(rng))
            })
            .collect()
    }

    /// Tilt bound `k √12 σ / (min side √N)`, rad.
    pub fn angle_bound_rad(&self, sigma: f64, n: usize) -> f64 {
        K * 12f64.sqrt() * sigma / (self.size[0].min(self.size[1]) * (n as f64).sqrt())
            + F32_FLOOR_M
    }
}

/// Offset bound at the patch centre `k σ / √N`, m.
pub fn offset_bound_m(sigma: f64, n: usize) -> f64 {
    K * sigma / (n as f64).sqrt() + F32_FLOOR_M
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|c| c / n)
}

/// Asserts that `fit` is the patch's plane within the bounds for `n` points of noise σ.
pub fn assert_recovered(fit: &Plane, patch: &Patch, sigma: f64, n: usize, what: &str) {
    let truth = patch.plane();
    let angle = fit.angle_to_rad(&truth);
    let angle = angle.min(std::f64::consts::PI - angle);
    let angle_bound = patch.angle_bound_rad(sigma, n);
    assert!(
        angle <= angle_bound,
        "{what}: normal off by {angle:.3e} rad > bound {angle_bound:.3e}"
    );
    let offset = fit.signed_distance_m(patch.centre).abs();
    let offset_bound = offset_bound_m(sigma, n);
    assert!(
        offset <= offset_bound,
        "{what}: offset off by {offset:.3e} m > bound {offset_bound:.3e}"
    );
}

/// The room of the lab scene (10.33 × 5.85 × 2.35 m) sampled at `density` points per m²,
/// each face inset by 10 cm from its edges (so no face has points within the inlier
/// threshold of another), plus a 2 × 0.6 m worktop at 0.9 m.
pub struct Room {
    pub faces: Vec<(&'static str, Patch, usize)>,
    pub points: Vec<[f64; 3]>,
    pub sigma: f64,
}

pub const ROOM: [f64; 3] = [10.33, 5.85, 2.35];

pub fn room(sigma: f64, density: f64, seed: u64) -> Room {
    room_with_margin(sigma, density, seed, 0.1)
}

/// [`room`] with the faces inset by `margin` (0: they meet at the edges).
pub fn room_with_margin(sigma: f64, density: f64, seed: u64, margin: f64) -> Room {
    let [lx, ly, lz] = ROOM;
    let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let inset = |a: f64, b: f64| [a - 2.0 * margin, b - 2.0 * margin];
    let mid = [lx / 2.0, ly / 2.0, lz / 2.0];
    // u × v is the normal into the room, as the scene's truth planes.
    let faces = [
        ("floor", [mid[0], mid[1], 0.0], x, y, inset(lx, ly)),
        ("ceiling", [mid[0], mid[1], lz], y, x, inset(ly, lx)),
        ("wall_x_min", [0.0, mid[1], mid[2]], y, z, inset(ly, lz)),
        ("wall_x_max", [lx, mid[1], mid[2]], z, y, inset(lz, ly)),
        ("wall_y_min", [mid[0], 0.0, mid[2]], z, x, inset(lz, lx)),
        ("wall_y_max", [mid[0], ly, mid[2]], x, z, inset(lx, lz)),
        ("bench_top", [3.0, 1.0, 0.9], x, y, [2.0, 0.6]),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = Vec::new();
    let faces: Vec<_> = faces
        .into_iter()
        .map(|(name, centre, u, v, size)| {
            let patch = Patch { centre, u, v, size };
            let count = (size[0] * size[1] * density) as usize;
            points.extend(patch.sample(count, sigma, &mut rng));
            (name, patch, count)
        })
        .collect();
    Room {
        faces,
        points,
        sigma,
    }
}

pub fn room_truth() -> RoomTruth {
    let [lx, ly, lz] = ROOM;
    let plane = |name: &str, normal: [f64; 3], offset_m: f64| TruthPlane {
        name: name.to_owned(),
        normal,
        offset_m,
    };
    let dim = |name: &str, a: &str, b: &str, distance_m: f64| TruthDimension {
        name: name.to_owned(),
        planes: [a.to_owned(), b.to_owned()],
        distance_m,
    };
    RoomTruth {
        planes: vec![
            plane("floor", [0.0, 0.0, 1.0], 0.0),
            plane("ceiling", [0.0, 0.0, -1.0], -lz),
            plane("wall_x_min", [1.0, 0.0, 0.0], 0.0),
            plane("wall_x_max", [-1.0, 0.0, 0.0], -lx),
            plane("wall_y_min", [0.0, 1.0, 0.0], 0.0),
            plane("wall_y_max", [0.0, -1.0, 0.0], -ly),
            plane("bench_top", [0.0, 0.0, 1.0], 0.9),
        ],
        dimensions: vec![
            dim("L1", "wall_x_min", "wall_x_max", lx),
            dim("L2", "wall_y_min", "wall_y_max", ly),
            dim("L3", "floor", "ceiling", lz),
        ],
    }
}

pub fn room_config(sigma: f64) -> MeasureConfig {
    let mut config = MeasureConfig {
        voxel_m: None,
        outliers: None,
        ..MeasureConfig::default()
    };
    config.extraction.ransac.threshold_m = 6.0 * sigma;
    config.extraction.ransac.seed = 3;
    config
}

/// The face a fitted plane is, by its inliers' centroid.
pub fn face_of<'a>(fit: &PlaneFit, room: &'a Room) -> &'a (&'static str, Patch, usize) {
    room.faces
        .iter()
        .min_by(|a, b| {
            let d = |p: &Patch| {
                p.plane().signed_distance_m(fit.centroid_m).abs()
                    + (1.0 - fit.plane.angle_to_rad(&p.plane()).cos().abs())
            };
            d(&a.1).total_cmp(&d(&b.1))
        })
        .unwrap()
}

/// Distance bound for a pair: the pooled median of 2N samples of noise σ has standard
/// deviation 1.2533 σ / √(2N) = 0.886 σ/√N; the other plane's offset error (σ/√N) shifts
/// each direction's samples; tilt errors average out over the centred patches. k = 5
/// times the sum.
pub fn distance_bound_m(sigma: f64, n_min: usize) -> f64 {
    K * (0.886 + 1.0) * sigma / (n_min as f64).sqrt() + F32_FLOOR_M
}
