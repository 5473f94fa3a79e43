//! `scantwin bench sim|mapping|rays`: the benchmarks of [`scantwin::bench`], printed
//! (benchmarks are figures to read, never timed assertions).

use scantwin::bench::{RaysRequest, mapping_bench, rays_bench, sim_bench};

use crate::cmd::cli::{BenchArgs, BenchTarget};

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.what {
        BenchTarget::Sim => {
            println!("scene        rays/s (scene)   rays/s (mesh, triangles)   real-time factor");
            for name in ["lab", "example"] {
                let report = sim_bench(name)?;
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
        BenchTarget::Mapping => mapping_bench(args.duration_s, &mut std::io::stdout())?,
        BenchTarget::Rays => print!(
            "{}",
            rays_bench(&RaysRequest {
                mesh: args.mesh,
                rays: args.rays,
                fan: args.fan,
                count: args.count,
                write_rays: args.write_rays,
            })?
        ),
    }
    Ok(())
}
