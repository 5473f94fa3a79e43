//! The arguments of `record`, `emulate` and `live`.

use std::path::PathBuf;

use clap::Args;

use super::*;

/// The devices `record` and `live` drive.
#[derive(Debug, Args)]
pub struct DeviceArgs {
    /// Serial port of the lidar.
    #[arg(long)]
    pub lidar: String,
    /// Serial port of the IMU.
    #[arg(long)]
    pub imu: Option<String>,
    /// Serial port of the base board.
    #[arg(long)]
    pub base: Option<String>,
    /// Stop after this many seconds (default: until interrupted).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Drive a plan: a scene name or file whose plan the base board follows.
    #[arg(long)]
    pub drive: Option<String>,
    #[command(flatten)]
    pub robot: RobotArgs,
}

#[derive(Debug, Args)]
pub struct RecordArgs {
    #[command(flatten)]
    pub devices: DeviceArgs,
    /// The recording to write.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct EmulateArgs {
    /// The scene to simulate.
    #[arg(long)]
    pub scene: String,
    /// Where to create the lidar's pseudo-terminal link.
    #[arg(long)]
    pub lidar_pty: PathBuf,
    /// Where to create the IMU's pseudo-terminal link.
    #[arg(long)]
    pub imu_pty: Option<PathBuf>,
    /// Where to create the base board's pseudo-terminal link.
    #[arg(long)]
    pub base_pty: Option<PathBuf>,
    /// Also write the simulation's own recording here, with its truth (`/truth/pose`,
    /// `/truth/hits`), stamped on the simulation's clock: `map REC.mcap --truth-from
    /// SIM.mcap` scores a recording made through the devices against it.
    #[arg(long, value_name = "SIM.mcap")]
    pub truth_out: Option<PathBuf>,
    #[command(flatten)]
    pub robot: RobotArgs,
}

#[derive(Debug, Args)]
pub struct LiveArgs {
    #[command(flatten)]
    pub devices: DeviceArgs,
    /// The recording to write (as `record --out` does): `map` makes the same cloud from it.
    #[arg(long)]
    pub recording: PathBuf,
    /// The cloud, streamed as it grows; the extension selects the format as for `map`
    /// (`.ply`, `.las`, `.laz`). Required when built without the `viewer` feature.
    #[arg(long, value_parser = parse_cloud_path)]
    pub out: Option<PathBuf>,
    /// Log the trajectory and the cloud to this rerun recording instead of a spawned
    /// rerun viewer (`viewer` feature).
    #[arg(long)]
    pub rrd: Option<PathBuf>,
}
