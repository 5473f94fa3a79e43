//! `scantwin simulate`: a scene through the simulator into `DIR/recording.mcap` and
//! `DIR/truth.json`.

use std::fs;
use std::path::Path;

use anyhow::{Context, bail};
use scantwin_core::frames::MountAngles;
use scantwin_core::recording::RecordingWriter;
use scantwin_scenes::Scene;
use scantwin_scenes::robot::RobotSpec;
use scantwin_sim::SimConfig;

use crate::cli::SimulateArgs;
use scantwin::output::Staged;
use scantwin::progress;
use scantwin::robot_file::{resolve_robot, with_robot};

pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let scene = Scene::resolve(&args.scene)?;
    let robot = resolve_robot(
        args.robot.robot.as_deref(),
        args.robot.lidar_link.as_deref(),
        Some(&scene),
    )?;
    let config = config(&args, &robot)?;
    let summary = simulate_into(&scene, &config, &args.out)?;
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

/// The simulator configuration the arguments ask for, with `robot` (its `[truth]`
/// mount plus `--mount-error`).
pub fn config(args: &SimulateArgs, robot: &RobotSpec) -> anyhow::Result<SimConfig> {
    if !(0.0..1.0).contains(&args.slip) {
        bail!("--slip {}: expected a fraction in [0, 1)", args.slip);
    }
    if let Some(duration) = args.duration
        && !(duration.is_finite() && duration > 0.0)
    {
        bail!("--duration {duration}: expected a positive number of seconds");
    }
    let config = with_robot(
        SimConfig {
            seed: args.seed,
            slip_fraction: args.slip,
            duration_s: args.duration,
            ..SimConfig::default()
        },
        robot,
        MountAngles::from_array(args.mount_error.unwrap_or_default()),
    );
    let config = if args.no_noise {
        config.without_noise()
    } else {
        config
    };
    config.validate()?;
    Ok(config)
}

/// Simulates `scene` into `out/recording.mcap` and `out/truth.json`. Both are written
/// under temporary names and renamed only when the run has finished, so a failed or
/// interrupted run leaves nothing that looks complete.
pub fn simulate_into(
    scene: &Scene,
    config: &SimConfig,
    out: &Path,
) -> anyhow::Result<scantwin_sim::SimSummary> {
    fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create directory", out.display()))?;
    let recording = Staged::new(out.join("recording.mcap"));
    let truth_path = Staged::new(out.join("truth.json"));

    let mut sim = scantwin_sim::Simulation::new(scene, config)?;
    let mut writer =
        RecordingWriter::create(recording.staging(), &config.robot, Some(&sim.truth()))?;
    let total_s = config
        .duration_s
        .unwrap_or(scene.robot.trajectory().duration_s() + config.tail_s);
    let bar = progress::bar((total_s * 10.0).ceil() as u64, "simulating");
    let mut messages = Vec::new();
    while sim.step(&mut messages)? {
        for message in messages.drain(..) {
            writer.write(&message)?;
        }
        bar.set_position((sim.time_s() * 10.0) as u64);
    }
    bar.finish_and_clear();
    let summary = sim.summary();
    writer.finish()?;
    let json = serde_json::to_string_pretty(&summary.truth)?;
    fs::write(truth_path.staging(), json + "\n")
        .with_context(|| format!("{}: cannot write", truth_path.staging().display()))?;
    recording.commit()?;
    truth_path.commit()?;
    Ok(summary)
}
