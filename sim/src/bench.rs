//! Throughput of the simulator on this machine (`scantwin bench sim`, `scantwin bench
//! rays`).
//!
//! Two figures: lidar rays per wall second through the lidar's scene, for push-
//! broom rays (a vertical fan swept along a line, as the robot makes them) in a scene's
//! own geometry and in a room holding a ≥ 200k-triangle sphere mesh; and the real-time
//! factor of a whole simulation (sim seconds per wall second, one thread). This is the
//! only module that reads a clock.

use std::f64::consts::{PI, TAU};
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use scantwin_scenes::{Scene, Shape, Solid};

use crate::raycast::LidarScene;
use crate::{SimConfig, SimError, Simulation};

/// What [`bench()`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    /// The scene measured.
    pub scene: String,
    /// Push-broom rays per wall second in the scene's geometry.
    pub scene_rays_per_s: f64,
    /// Triangles of the mesh scene.
    pub mesh_triangles: usize,
    /// Push-broom rays per wall second in a room with a sphere mesh.
    pub mesh_rays_per_s: f64,
    /// Simulated seconds per wall second of a full simulation of the scene.
    pub real_time_factor: f64,
    /// Simulated seconds of that run.
    pub simulated_s: f64,
}

/// A lidar scene with a push-broom ray generator, for throughput measurements.
#[derive(Debug)]
pub struct RayBench {
    scene: LidarScene,
    origin: Vector3<f64>,
    triangles: usize,
}

impl RayBench {
    /// The lidar's view of `scene`, rays starting 0.3 m above the robot's start.
    pub fn of_scene(scene: &Scene) -> Result<Self, SimError> {
        let start = &scene.robot.start;
        Ok(Self {
            scene: LidarScene::new(&scene.solids())?,
            origin: Vector3::new(start.x_m, start.y_m, scene.room.min_m[2] + 0.3),
            triangles: 0,
        })
    }

    /// A 10 × 6 × 3 m room (one cuboid) holding a UV-sphere mesh of at least
    /// `triangles` triangles (radius 1 m); the fans sweep past it at y = −1.8 m.
    pub fn sphere_room(triangles: usize) -> Result<Self, SimError> {
        let (room, sphere) = sphere_room(triangles);
        let triangles = match &sphere.shape {
            Shape::TriMesh { triangles, .. } => triangles.len(),
            _ => 0,
        };
        Ok(Self {
            scene: LidarScene::new(&[room, sphere])?,
            origin: Vector3::new(-2.0, -1.8, 0.3),
            triangles,
        })
    }

    /// The lidar's view of one mesh (`bench rays --mesh`): its triangles and nothing
    /// else; the fans of [`RayBench::fans`] sweep along the mesh's longest horizontal
    /// side through the middle of its bounding box, 0.3 m above its bottom.
    pub fn of_mesh(mesh: Solid) -> Result<Self, SimError> {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let triangles = match &mesh.shape {
            Shape::TriMesh {
                vertices_m,
                triangles,
            } => {
                for v in vertices_m {
                    for k in 0..3 {
                        lo[k] = lo[k].min(v[k]);
                        hi[k] = hi[k].max(v[k]);
                    }
                }
                triangles.len()
            }
            _ => 0,
        };
        let middle = |k: usize| 0.5 * (lo[k] + hi[k]);
        Ok(Self {
            scene: LidarScene::new(&[mesh])?,
            origin: Vector3::new(lo[0], middle(1), (lo[2] + 0.3).min(middle(2))),
            triangles,
        })
    }

    /// Triangles in the scene's meshes.
    pub fn triangles(&self) -> usize {
        self.triangles
    }

    /// `count` rays of the simulator's scan fans, as [`RayBench::cast_push_broom`]
    /// casts them: origin xyz and unit direction xyz per ray.
    pub fn fans(&self, count: usize) -> Vec<[f32; 6]> {
        (0..count)
            .map(|k| {
                let (o, d) = self.push_broom_ray(k);
                [o.x, o.y, o.z, d.x, d.y, d.z].map(|v| v as f32)
            })
            .collect()
    }

    /// Casts the given rays (origin xyz, unit direction xyz) up to 10 m, one after the
    /// other on the calling thread, each with the part the previous one hit as its hint
    /// (as the lidar casts its fans); how many hit.
    pub fn cast_rays(&self, rays: &[[f32; 6]]) -> usize {
        let mut hint = None;
        rays.iter()
            .filter(|r| {
                let o = Vector3::new(f64::from(r[0]), f64::from(r[1]), f64::from(r[2]));
                let d = Vector3::new(f64::from(r[3]), f64::from(r[4]), f64::from(r[5]));
                let hit = self.scene.cast(&o, &d, 10.0, hint);
                hint = hit.map(|h| h.part).or(hint);
                hit.is_some()
            })
            .count()
    }

    /// The rays per wall second and the hit count of the best of `repeats` casts of
    /// `rays`.
    pub fn time_rays(&self, rays: &[[f32; 6]], repeats: usize) -> (f64, usize) {
        let mut best = f64::INFINITY;
        let mut hits = 0;
        for _ in 0..repeats.max(1) {
            let wall = clock();
            hits = std::hint::black_box(self.cast_rays(rays));
            best = best.min(seconds(wall.elapsed()));
        }
        (rays.len() as f64 / best, hits)
    }

    /// Ray `k` of the push-broom fans: 714 beams a fan in the lidar's vertical plane,
    /// origins advancing 0.2 m/s × 1/7 s per fan along +x, wrapping every 4 m.
    fn push_broom_ray(&self, k: usize) -> (Vector3<f64>, Vector3<f64>) {
        let beams = 714;
        let fan = k / beams;
        let angle = -PI + TAU * (k % beams) as f64 / beams as f64;
        let o = self.origin + Vector3::new((0.2 / 7.0 * fan as f64) % 4.0, 0.0, 0.0);
        (o, Vector3::new(0.0, angle.cos(), angle.sin()))
    }

    /// Casts `rays` push-broom rays (fans of 714 beams in the lidar's vertical plane,
    /// origins advancing 0.2 m/s × 1/7 s per fan along +x, wrapping every 4 m) and
    /// returns how many hit.
    pub fn cast_push_broom(&self, rays: usize) -> usize {
        let mut hits = 0;
        let mut hint = None;
        for k in 0..rays {
            let (o, dir) = self.push_broom_ray(k);
            let hit = self.scene.cast(&o, &dir, 10.0, hint);
            hint = hit.map(|h| h.part).or(hint);
            hits += usize::from(hit.is_some());
        }
        hits
    }

    /// Rays per wall second over `rays` rays.
    pub fn rays_per_s(&self, rays: usize) -> f64 {
        let wall = clock();
        std::hint::black_box(self.cast_push_broom(rays));
        rays as f64 / seconds(wall.elapsed())
    }
}

/// Measures ray throughput with `rays` push-broom rays in `scene` and in the 200k-
/// triangle sphere room, and the real-time factor of `sim_seconds` of `scene` (default
/// config, noise on), on the calling thread.
pub fn bench(scene: &Scene, rays: usize, sim_seconds: f64) -> Result<BenchReport, SimError> {
    let scene_rays_per_s = RayBench::of_scene(scene)?.rays_per_s(rays);
    let mesh = RayBench::sphere_room(200_000)?;
    let mesh_rays_per_s = mesh.rays_per_s(rays);
    let config = SimConfig {
        duration_s: Some(sim_seconds),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(scene, &config)?;
    let mut out = Vec::new();
    let wall = clock();
    while sim.step(&mut out)? {
        out.clear();
    }
    let elapsed = wall.elapsed();
    Ok(BenchReport {
        scene: scene.name.clone(),
        scene_rays_per_s,
        mesh_triangles: mesh.triangles(),
        mesh_rays_per_s,
        real_time_factor: sim.time_s() / seconds(elapsed),
        simulated_s: sim.time_s(),
    })
}

/// A 10 × 6 × 3 m room and a sphere mesh of at least `triangles` triangles (radius 1 m,
/// at (0, 0, 1.2)).
pub(crate) fn sphere_room(triangles: usize) -> (Solid, Solid) {
    // A UV sphere with n rings and 2n segments has 4n(n − 1) triangles.
    let mut n = 4;
    while 4 * n * (n - 1) < triangles {
        n += 1;
    }
    let (rings, segments) = (n, 2 * n);
    let center = Vector3::new(0.0, 0.0, 1.2);
    let mut vertices_m = vec![[center.x, center.y, center.z + 1.0]];
    for i in 1..rings {
        let polar = PI * i as f64 / rings as f64;
        for j in 0..segments {
            let azimuth = TAU * j as f64 / segments as f64;
            let p = center
                + Vector3::new(
                    polar.sin() * azimuth.cos(),
                    polar.sin() * azimuth.sin(),
                    polar.cos(),
                );
            vertices_m.push([p.x, p.y, p.z]);
        }
    }
    vertices_m.push([center.x, center.y, center.z - 1.0]);
    let south = (vertices_m.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let mut tris = Vec::new();
    for j in 0..segments {
        tris.push([0, ring(1, j), ring(1, j + 1)]);
        tris.push([south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j),
                ring(i + 1, j + 1),
            );
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    let room = Solid {
        name: "room".to_owned(),
        shape: Shape::Room {
            min_m: [-5.0, -3.0, 0.0],
            max_m: [5.0, 3.0, 3.0],
        },
        reflectivity: 0.8,
    };
    let sphere = Solid {
        name: "sphere".to_owned(),
        shape: Shape::TriMesh {
            vertices_m,
            triangles: tris,
        },
        reflectivity: 0.8,
    };
    (room, sphere)
}

#[allow(clippy::disallowed_methods)] // A benchmark measures wall time; nothing else does.
fn clock() -> Instant {
    Instant::now()
}

fn seconds(d: Duration) -> f64 {
    d.as_secs_f64().max(1e-9)
}
