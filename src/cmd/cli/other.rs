//! The arguments of `demo`, `simulate`, `scenes`, `robot` and `bench`.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};

use super::*;

/// `scantwin robot …`.
#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Print the resolved description: every key with its value, unit and source (file,
    /// URDF element, default), as a complete robot.toml (or JSON with --json).
    Show(RobotShowArgs),
}

#[derive(Debug, Args)]
pub struct RobotShowArgs {
    /// A robot.toml, or a URDF (with a robot.toml of the same name beside it for what a
    /// URDF cannot say).
    pub file: PathBuf,
    /// JSON instead: {"drive": {"wheel_radius_m": {"value": …, "unit": "m", "source": "…"}, …}, …}.
    #[arg(long)]
    pub json: bool,
    /// The URDF link of the lidar (default: the first of laser, base_scan, lidar,
    /// laser_frame).
    #[arg(long, value_name = "LINK")]
    pub lidar_link: Option<String>,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// A built-in scene name (see `scantwin scenes`) or a scene TOML file.
    #[arg(long)]
    pub scene: String,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Injected lidar mount error ALPHA,BETA,GAMMA in radians (yaw, pitch, roll), e.g.
    /// `--mount-error=-0.0058,0.0126,0.0355`.
    #[arg(long, value_name = "ALPHA,BETA,GAMMA", allow_hyphen_values = true,
          value_parser = parse_angles)]
    pub mount_error: Option<[f64; 3]>,
    /// Longitudinal wheel slip fraction (0.1: the encoders overstate distance by 10 %).
    #[arg(long, default_value_t = 0.0)]
    pub slip: f64,
    /// Simulated duration in seconds (default: the scene's whole plan).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Turn every sensor noise off (truth-exact sensors, for regression checks).
    #[arg(long)]
    pub no_noise: bool,
    #[command(flatten)]
    pub robot: RobotArgs,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to measure.
    #[arg(value_enum)]
    pub what: BenchTarget,
    /// `mapping`: seconds of drive in the synthetic recording (an hour is 18 M beams).
    #[arg(long, default_value_t = 3600.0)]
    pub duration_s: f64,
    /// `rays`: the mesh to cast against (.obj, .stl or .ply, ASCII or binary).
    #[arg(long, value_name = "MESH")]
    pub mesh: Option<PathBuf>,
    /// `rays`: the rays to cast, little-endian float32, six per ray (origin xyz,
    /// direction xyz of unit length), as another ray caster reads them.
    #[arg(long, value_name = "RAYS.bin", conflicts_with = "fan")]
    pub rays: Option<PathBuf>,
    /// `rays`: cast the simulator's own scan fans (714 beams a fan, in a vertical plane,
    /// swept along the mesh) instead of --rays.
    #[arg(long)]
    pub fan: bool,
    /// `rays --fan`: how many fan rays.
    #[arg(long, value_name = "N", default_value_t = 2_000_000, requires = "fan")]
    pub count: usize,
    /// `rays --fan`: also write the fan rays to RAYS.bin (the format of --rays), so that
    /// another ray caster casts the same rays.
    #[arg(long, value_name = "RAYS.bin", requires = "fan")]
    pub write_rays: Option<PathBuf>,
}

/// The benchmarks `scantwin bench` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchTarget {
    /// Simulator: lidar rays/s and real-time factor.
    Sim,
    /// Mapping a long synthetic recording: points/s and peak memory (streaming keeps it
    /// bounded).
    Mapping,
    /// Ray casts against a mesh, on one thread: rays/s and the hit fraction (--mesh with
    /// --rays or --fan).
    Rays,
}

#[derive(Debug, Args)]
pub struct ScenesArgs {
    /// Without one: list the built-in scenes.
    #[command(subcommand)]
    pub action: Option<ScenesAction>,
}

#[derive(Debug, Subcommand)]
pub enum ScenesAction {
    /// Write the generated room of a seed as an ordinary scene file (the scene
    /// `generated:N` names), or with --calibration its calibration drive
    /// (`generated-circle:N`).
    Generate {
        /// The seed.
        #[arg(long)]
        seed: u64,
        /// Write the room's calibration drive: the same solids, the largest circle that
        /// keeps 0.6 m from them (radius 0.5–1.8 m), two turns in place.
        #[arg(long)]
        calibration: bool,
        /// The scene file to write.
        #[arg(long)]
        out: PathBuf,
    },
}
