//! `scantwin simulate`: a scene through the simulator into `DIR/recording.mcap` and
//! `DIR/truth.json`.

use scantwin::simulate::{SimulateRequest, simulate};

use crate::cmd::cli::SimulateArgs;

pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let summary = simulate(&SimulateRequest {
        scene: args.scene,
        out: args.out.clone(),
        seed: args.seed,
        mount_error: args.mount_error.unwrap_or_default(),
        slip: args.slip,
        duration_s: args.duration,
        no_noise: args.no_noise,
        robot: args.robot.robot,
        lidar_link: args.robot.lidar_link,
    })?;
    println!(
        "simulated `{}` for {:.1} s: {} beams, true path {:.2} m, plan {}",
        summary.truth.scene,
        summary.truth.duration_s,
        summary.beams,
        summary.true_path_length_m,
        if summary.plan_completed {
            "completed"
        } else {
            "not completed"
        }
    );
    let [left, right] = summary.encoder_scale_errors;
    println!(
        "encoders: per-run scale errors left {:+.4} %, right {:+.4} % (the wheels roll \
         r·(1 + e) per encoder radian, r the true radius); rolling radii {:.6} / {:.6} m",
        left * 100.0,
        right * 100.0,
        summary.rolling_radius_m[0],
        summary.rolling_radius_m[1]
    );
    println!(
        "wrote {} and {}",
        args.out.join("recording.mcap").display(),
        args.out.join("truth.json").display()
    );
    Ok(())
}
