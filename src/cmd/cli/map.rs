//! The arguments of `map` and `measure`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::*;

/// How `map` estimates the trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Fusion {
    /// EKF of wheel odometry and IMU; it estimates the odometry scale (slip, tyre
    /// radius) from the turns.
    Ekf,
    /// The same EKF with the odometry scale held at 1: for encoders calibrated on this
    /// floor, or a noise-free simulation. With the scale free, one 90° turn leaves it
    /// uncertain by ≈ 1.7 % under the filter's noise model, and what the turn's
    /// encoder quantisation moves it by goes into every straight after.
    EkfFixedScale,
    /// Wheel odometry alone.
    Odometry,
}

#[derive(Debug, Args)]
pub struct MapArgs {
    /// The recording: scantwin's MCAP, or a ROS 2 bag (a rosbag2 directory, an MCAP or
    /// SQLite `.db3` file; see docs/bags-and-clouds.md).
    pub recording: PathBuf,
    /// A calibration from `scantwin calibrate` (default: the recording's nominal mount).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Trajectory estimator (default: `ekf`; `ekf-fixed-scale` when --calibration holds
    /// calibrated odometry intrinsics, `[odometry]`).
    #[arg(long, value_enum)]
    pub fusion: Option<Fusion>,
    /// The cloud; its extension (any case) selects the format: `.ply` (binary PLY, float
    /// x y z, double time, uint scan), `.las` (ASPRS LAS 1.2, point format 1: 0.1 mm
    /// scale, GPS time = beam time in s, point source id = scan index mod 65536) or `.laz`
    /// (the same, LASzip-compressed). Any other extension is a usage error.
    #[arg(long, value_parser = parse_cloud_path)]
    pub out: PathBuf,
    /// Where to write the map report (JSON).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Where to write a rerun recording of the map.
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// Voxel size for downsampling, m.
    #[arg(long)]
    pub voxel: Option<f64>,
    /// Map with the estimator's trajectory as it is, without the refinement that by
    /// default corrects it (the trajectory fitted to the room's large planes, heading
    /// and distance scale free, after a pose graph of submap registrations; kept only
    /// when it leaves the cloud at least as consistent with its planes).
    #[arg(long, conflicts_with = "refine")]
    pub no_refine: bool,
    /// The refinement, which is the default (accepted for scripts written when it was
    /// not).
    #[arg(long, hide = true)]
    pub refine: bool,
    /// Score against the simulation behind emulated devices (`emulate --truth-out
    /// SIM.mcap`), for a recording made through them: scans paired by their wire
    /// content, each point against the true hit of its beam, the trajectory against the
    /// true poses shifted by the clock offset of the paired scans.
    #[arg(long, value_name = "SIM.mcap")]
    pub truth_from: Option<PathBuf>,
    /// How to read a ROS 2 bag.
    #[command(flatten)]
    pub bag: BagArgs,
}

#[derive(Debug, Args)]
pub struct MeasureArgs {
    /// The cloud: PLY, or LAS / LAZ as `map` writes them (by extension).
    pub cloud: PathBuf,
    /// The simulation's truth.json, to compare against.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Where to write the measurement report (JSON).
    #[arg(long)]
    pub report: PathBuf,
}

/// `--out` of `map`: a path whose extension names a cloud format.
pub(super) fn parse_cloud_path(text: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(text);
    scantwin::cloud_out::CloudFormat::from_path(&path)?;
    Ok(path)
}

impl From<Fusion> for scantwin::mapping::Fusion {
    fn from(fusion: Fusion) -> Self {
        match fusion {
            Fusion::Ekf => Self::Ekf,
            Fusion::EkfFixedScale => Self::EkfFixedScale,
            Fusion::Odometry => Self::Odometry,
        }
    }
}
