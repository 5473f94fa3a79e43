//! `scantwin bench sim`: the simulator's throughput on this machine, printed (benchmarks
//! are figures to read, never timed assertions).

use scantwin_scenes::Scene;

use crate::cli::{BenchArgs, BenchTarget};

/// Rays cast per figure: enough for a stable rate, a second or two of work.
const BENCH_RAYS: usize = 4_000_000;

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.what {
        BenchTarget::Sim => {
            println!("scene        rays/s (scene)   rays/s (mesh, triangles)   real-time factor");
            for name in ["lab", "example"] {
                let scene = Scene::resolve(name)?;
                let report = scantwin_sim::bench(&scene, BENCH_RAYS, 60.0)?;
                println!(
                    "{:<12} {:>11.2} M   {:>9.2} M ({:>7})      {:>8.0}× ({:.0} s simulated)",
                    report.scene,
                    report.scene_rays_per_s / 1e6,
                    report.mesh_rays_per_s / 1e6,
                    report.mesh_triangles,
                    report.real_time_factor,
                    report.simulated_s
                );
            }
            println!("(one thread; release build for meaningful figures)");
        }
    }
    Ok(())
}
