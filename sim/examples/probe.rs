//! Prints what a run of a scene does: `cargo run -p scantwin-sim --example probe -- [scene] [slip] [noise 0|1]`.
#![allow(clippy::print_stdout, clippy::unwrap_used, clippy::disallowed_methods)]

use scantwin_scenes::Scene;
use scantwin_sim::{SimConfig, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut scene = Scene::resolve(args.get(1).map_or("example", |s| s.as_str())).unwrap();
    if let Some(k) = args.get(4) {
        let k: usize = k.parse().unwrap();
        scene.robot.plan = vec![scene.robot.plan[k].clone()];
    }
    let slip: f64 = args.get(2).map_or(0.0, |s| s.parse().unwrap());
    let noise = args.get(3).is_none_or(|s| s == "1");
    let mut config = SimConfig {
        slip_fraction: slip,
        ..SimConfig::default()
    };
    if !noise {
        config = config.without_noise();
    }
    if let Ok(which) = std::env::var("RAYS") {
        let bench = if which == "mesh" {
            scantwin_sim::RayBench::sphere_room(200_000).unwrap()
        } else {
            scantwin_sim::RayBench::of_scene(&scene).unwrap()
        };
        let t = std::time::Instant::now();
        let hits = bench.cast_push_broom(5_000_000);
        println!(
            "{hits} hits, {:.0} rays/s wall",
            5e6 / t.elapsed().as_secs_f64()
        );
        return;
    }
    if std::env::var("BENCH").is_ok() {
        println!("{:#?}", scantwin_sim::bench(&scene, 500_000, 20.0).unwrap());
        return;
    }
    let t0 = std::time::Instant::now();
    let mut sim = Simulation::new(&scene, &config).unwrap();
    let mut out = Vec::new();
    let mut n = 0;
    let mut max_dev: f64 = 0.0;
    while sim.step(&mut out).unwrap() {
        for m in out.drain(..) {
            n += 1;
            if let scantwin_core::sensor::Message::TruthPose(p) = m {
                max_dev = max_dev.max(p.world_from_base.translation.z.abs());
                if std::env::var("TRACE").is_ok() && p.stamp_ns % 1_000_000_000 < 4_000_000 {
                    let t = p.world_from_base.translation;
                    println!(
                        "t {:.2} x {:.4} y {:.5} yaw {:.5}",
                        p.stamp_ns as f64 * 1e-9,
                        t.x,
                        t.y,
                        p.world_from_base.rotation.euler_angles().2
                    );
                }
            }
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let s = sim.summary();
    println!(
        "{n} messages, {:.1} s sim in {wall:.3} s wall: {:.0}x",
        sim.time_s(),
        sim.time_s() / wall
    );
    println!("max |z| {max_dev:.6}");
    println!(
        "odo {:?}\nplan {:?}\ntrue {:?}\nenc {:?} path {} r_eff {:?}",
        s.odometry_end,
        s.planned_end,
        s.true_end,
        s.encoder_distance_m,
        s.true_path_length_m,
        s.rolling_radius_m
    );
}
