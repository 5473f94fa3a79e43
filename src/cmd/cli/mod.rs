//! The command-line contract (docs/cli.md): tests and tooling rely on it. One file of
//! arguments per group of commands; the commands themselves are `src/cmd/*.rs`.

mod calibrate;
mod devices;
mod map;
mod other;
mod sweep;
#[cfg(test)]
mod tests;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

pub use self::calibrate::*;
pub use self::devices::*;
pub use self::map::*;
pub use self::other::*;
pub use self::sweep::*;

/// A simulation-first digital twin of a push-broom 2D-lidar mobile 3D scanner.
#[derive(Debug, Parser)]
#[command(name = "scantwin", version, about, long_about = None)]
pub struct Cli {
    /// More log output (-v debug, -vv trace).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,

    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The paper's experiment end to end: calibrate, map the lab, measure, report.
    Demo(DemoArgs),
    /// Simulate a scene: writes DIR/recording.mcap and DIR/truth.json.
    Simulate(SimulateArgs),
    /// Calibrate the lidar's mount angles from a circle-drive recording.
    ///
    /// Drive one full circle, as wide as the room allows: the yaw shows only through how
    /// far the lidar travels along each wall between its two views. In a 6 × 5 m room a
    /// circle of r = 1.8 m (scene `calibration-wide`) gives σ ≈ 0.4 mrad, the paper's
    /// r = 0.83 m about 1 mrad. With `/imu` in the recording the beams are posed by the
    /// gyro's heading and the wheels' distance, otherwise by the EKF.
    Calibrate(CalibrateArgs),
    /// Calibrate the wheel radii, the wheel separation and a sensor's planar pose from
    /// odometry tuples (Censi et al. 2013).
    ///
    /// TUPLES is a stream of JSON objects {"T": s, "phi_l": rad/s, "phi_r": rad/s, "sm":
    /// [x_m, y_m, theta_rad]}: per interval, the wheels' mean angular velocities and the
    /// sensor's own motion (from a scan matcher, visual odometry). The drive needs two
    /// wheel-speed ratios at least: straights and turns in place, or arcs of two radii.
    CalibrateOdometry(CalibrateOdometryArgs),
    /// Fuse odometry and IMU and assemble the 3D cloud of a recording.
    Map(MapArgs),
    /// Fit planes to a cloud and measure the room.
    Measure(MeasureArgs),
    /// Record the real (or emulated) devices into a recording.
    Record(RecordArgs),
    /// Emulate the devices of a simulated robot on pseudo-terminals.
    Emulate(EmulateArgs),
    /// Record and map online.
    Live(LiveArgs),
    /// Run a parameter grid in parallel and write one CSV row per run (or one shard of
    /// the grid, or a Slurm array job of its shards; `sweep merge` joins the shards).
    Sweep(Box<SweepCommand>),
    /// List the built-in scenes, or write a generated room.
    Scenes(ScenesArgs),
    /// Robot descriptions (`robot.toml`, URDF).
    #[command(subcommand)]
    Robot(RobotCommand),
    /// Print performance figures.
    Bench(BenchArgs),
}

/// `--robot FILE` and `--lidar-link LINK`: the robot a command runs with.
#[derive(Debug, Clone, Default, Args)]
pub struct RobotArgs {
    /// The robot: a robot.toml, or a URDF with a robot.toml of the same name beside it
    /// (default: the scene's `[robot] description`, else the reference robot).
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// The URDF link of the lidar (default: the first of laser, base_scan, lidar,
    /// laser_frame).
    #[arg(long, value_name = "LINK", requires = "robot")]
    pub lidar_link: Option<String>,
}

/// Parses `A,B,C` into three finite floats.
fn parse_angles(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [a, b, c] = parts.as_slice() else {
        return Err(format!(
            "expected three comma-separated angles in radians, got `{text}`"
        ));
    };
    let parse = |s: &str| -> Result<f64, String> {
        let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{s}` is not finite"))
        }
    };
    Ok([parse(a)?, parse(b)?, parse(c)?])
}
