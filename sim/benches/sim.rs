#![allow(clippy::expect_used)] // A bench that cannot set up should stop.
//! Simulator throughput: push-broom lidar rays in the example scene and in a room with a
//! 200k-triangle sphere mesh, and one simulated second of the example scene.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use scantwin_scenes::Scene;
use scantwin_sim::{RayBench, SimConfig, Simulation};

const RAYS: usize = 100_000;

fn rays(c: &mut Criterion) {
    let scene = Scene::resolve("example").expect("example scene");
    let mut group = c.benchmark_group("lidar_rays");
    group.throughput(Throughput::Elements(RAYS as u64));
    let example = RayBench::of_scene(&scene).expect("lidar scene");
    group.bench_function("example", |b| b.iter(|| example.cast_push_broom(RAYS)));
    let mesh = RayBench::sphere_room(200_000).expect("mesh scene");
    group.bench_function(format!("sphere_room_{}_triangles", mesh.triangles()), |b| {
        b.iter(|| mesh.cast_push_broom(RAYS))
    });
    group.finish();
}

fn simulate(c: &mut Criterion) {
    let scene = Scene::resolve("example").expect("example scene");
    let config = SimConfig {
        duration_s: Some(1.0),
        ..SimConfig::default()
    };
    let mut group = c.benchmark_group("simulate");
    group.sample_size(20);
    // Throughput in simulated seconds: criterion's "elements/s" is the real-time factor.
    group.throughput(Throughput::Elements(1));
    group.bench_function("example_1s", |b| {
        b.iter_batched(
            || Simulation::new(&scene, &config).expect("simulation"),
            |mut sim| {
                let mut out = Vec::new();
                while sim.step(&mut out).expect("step") {
                    out.clear();
                }
                sim.time_s()
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, rays, simulate);
criterion_main!(benches);
