//! Simulating a scene (`scantwin simulate`): the simulated robot's drive through a
//! scene into a recording (`recording.mcap`, every sensor and the truth) and the
//! scene's truth (`truth.json`).

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use scantwin_core::frames::MountAngles;
use scantwin_core::recording::RecordingWriter;
use scantwin_scenes::Scene;
use scantwin_sim::{SimConfig, SimSummary};

use crate::output::Staged;
use crate::progress;
use crate::robot_file::{resolve_robot, with_robot};

/// A simulation as a user asks for it.
#[derive(Debug, Clone)]
pub struct SimulateRequest {
    /// A built-in scene's name or a scene file.
    pub scene: String,
    /// The directory of `recording.mcap` and `truth.json`.
    pub out: PathBuf,
    /// The noise's seed.
    pub seed: u64,
    /// Added to the robot's true mount (α, β, γ), rad.
    pub mount_error: [f64; 3],
    /// Fraction of the wheels' travel lost to slip.
    pub slip: f64,
    /// Simulated time, s (default: the scene's plan and its tail).
    pub duration_s: Option<f64>,
    /// Every sensor without noise.
    pub no_noise: bool,
    /// A robot description (robot.toml or URDF) instead of the scene's.
    pub robot: Option<PathBuf>,
    /// The URDF link of the lidar.
    pub lidar_link: Option<String>,
}

impl SimulateRequest {
    /// `scene` into `out` with the defaults: seed 0, no slip or mount error, noise on.
    pub fn new(scene: impl Into<String>, out: impl Into<PathBuf>) -> Self {
        Self {
            scene: scene.into(),
            out: out.into(),
            seed: 0,
            mount_error: [0.0; 3],
            slip: 0.0,
            duration_s: None,
            no_noise: false,
            robot: None,
            lidar_link: None,
        }
    }
}

/// Simulates a request: resolves its scene and robot, checks its settings, and writes
/// the recording and the truth ([`simulate_into`]).
pub fn simulate(request: &SimulateRequest) -> anyhow::Result<SimSummary> {
    let scene = Scene::resolve(&request.scene)?;
    let robot = resolve_robot(
        request.robot.as_deref(),
        request.lidar_link.as_deref(),
        Some(&scene),
    )?;
    if !(0.0..1.0).contains(&request.slip) {
        bail!("--slip {}: expected a fraction in [0, 1)", request.slip);
    }
    if let Some(duration) = request.duration_s
        && !(duration.is_finite() && duration > 0.0)
    {
        bail!("--duration {duration}: expected a positive number of seconds");
    }
    let config = with_robot(
        SimConfig {
            seed: request.seed,
            slip_fraction: request.slip,
            duration_s: request.duration_s,
            ..SimConfig::default()
        },
        &robot,
        MountAngles::from_array(request.mount_error),
    );
    let config = if request.no_noise {
        config.without_noise()
    } else {
        config
    };
    config.validate()?;
    simulate_into(&scene, &config, &request.out)
}

/// Simulates `scene` into `out/recording.mcap` and `out/truth.json`. Both are written
/// under temporary names and renamed only when the run has finished, so a failed or
/// interrupted run leaves nothing that looks complete.
pub fn simulate_into(scene: &Scene, config: &SimConfig, out: &Path) -> anyhow::Result<SimSummary> {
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
