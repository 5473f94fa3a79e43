//! The command-line contract (README, "Commands"): tests and tooling rely on it.

use std::path::PathBuf;

use anyhow::bail;
use clap::{Args, Parser, Subcommand, ValueEnum};
use scantwin::bag::BagOptions;
use scantwin_core::recording::ros::BagTopics;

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
pub struct CalibrateArgs {
    /// The circle-drive recording: scantwin's MCAP, or a ROS 2 bag (a rosbag2 directory,
    /// an MCAP or SQLite `.db3` file; see docs/bags-and-clouds.md).
    pub recording: PathBuf,
    /// Where to write the calibration (TOML).
    #[arg(long)]
    pub out: PathBuf,
    /// Where to write the calibration report (JSON).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Where to write a rerun recording of the calibration.
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// How to read a ROS 2 bag.
    #[command(flatten)]
    pub bag: BagArgs,
}

#[derive(Debug, Args)]
pub struct CalibrateOdometryArgs {
    /// The tuples (the reference implementation's tuple format).
    pub tuples: PathBuf,
    /// Where to write the result (JSON).
    #[arg(long)]
    pub report: PathBuf,
}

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
    /// Correct drift: register submaps of the first pass, optimise a pose graph over
    /// them (loop closures included) and assemble again with the corrected trajectory.
    #[arg(long)]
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

/// `scantwin sweep`: the grid of runs, or `sweep merge` of its shards.
#[derive(Debug, Args)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_long_help = SWEEP_HELP
)]
pub struct SweepCommand {
    #[command(subcommand)]
    pub merge: Option<SweepSubcommand>,
    #[command(flatten)]
    pub run: SweepArgs,
}

/// `scantwin sweep merge`.
#[derive(Debug, Subcommand)]
pub enum SweepSubcommand {
    /// Merge the shard CSVs of `sweep --shard K/N` into the whole sweep's CSV, summary and
    /// baseline verdict (as `sweep` run in one piece writes them, apart from `wall_s`).
    ///
    /// Every run of the grid must be in exactly one shard: the error names the runs that
    /// are missing or doubled, the shards to run again and, for shards of `--emit slurm
    /// DIR`, the `sbatch` line that resubmits them. Exit 2 for bad arguments, 1 for
    /// missing, doubled or foreign shards and for a regression against `--baseline`.
    Merge(MergeArgs),
}

/// `scantwin sweep merge SHARD.csv… --out RESULTS.csv`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard CSVs (`sweep --shard K/N --out SHARD.csv`), in any order.
    #[arg(required = true, value_name = "SHARD.csv")]
    pub shards: Vec<PathBuf>,
    /// The CSV to write: one row per run of the whole grid.
    #[arg(long, value_name = "RESULTS.csv")]
    pub out: PathBuf,
    #[command(flatten)]
    pub baseline: BaselineArgs,
}

/// The grid of runs: `scantwin sweep --scene … --out …`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// A built-in scene name (see `scantwin scenes`) or a scene TOML file.
    #[arg(long, required = true)]
    pub scene: Option<String>,
    /// A parameter and its values, NAME=V1,V2,… (repeatable; the grid is the product).
    /// NAME: alpha, beta, gamma (injected mount error, rad), slip (fraction in [0, 1)),
    /// lidar_noise (factor on the range σ), imu_noise (factor on the IMU's errors),
    /// seed (integers, instead of --seeds). One left out keeps its default: angles 0,
    /// slip 0, noise factors 1.
    #[arg(long = "param", value_name = "NAME=V1,V2,…", allow_hyphen_values = true,
          value_parser = scantwin::sweep::grid::parse_axis)]
    pub params: Vec<scantwin::sweep::grid::Axis>,
    /// Seeds 0..N per grid point [default: 1].
    #[arg(long, value_name = "N")]
    pub seeds: Option<u32>,
    /// Runs in parallel [default: all cores; with --emit: CPUs per task, default 1].
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Simulated seconds of every run [default: the scene's whole plan].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// The CSV to write: one row per run (with --shard: the shard's CSV; with --emit:
    /// the CSV the merge job writes).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Keep every run's files (recording, truth, cloud, reports) in DIR/run-<n>/.
    #[arg(long, value_name = "DIR", conflicts_with = "emit")]
    pub keep: Option<PathBuf>,
    /// Run only shard K of N (K from 0): the runs whose index modulo N is K, each with
    /// its index, parameters and seed as in the whole grid. Writes a shard CSV for
    /// `sweep merge` (docs/sweep-shard-csv.md); baselines are for the merge.
    #[arg(long, value_name = "K/N", value_parser = scantwin::sweep::shard::parse_shard,
          conflicts_with_all = ["emit", "write_baseline", "baseline"])]
    pub shard: Option<scantwin::sweep::shard::Shard>,
    /// Instead of running, write a Slurm array job to DIR: `slurm DIR` writes
    /// DIR/sweep.sbatch (one task per shard, `sbatch DIR/sweep.sbatch` submits it and
    /// the merge job that writes --out) and DIR/merge.sbatch. Needs --shards.
    #[arg(long, num_args = 2, value_names = ["slurm", "DIR"], requires = "shards")]
    pub emit: Option<Vec<String>>,
    /// With --emit: the number of shards (array tasks).
    #[arg(long, value_name = "N", requires = "emit")]
    pub shards: Option<usize>,
    /// Score recorded drives of the scene's room instead of simulating: each FILE (a
    /// scantwin recording, or a ROS 2 bag with --robot) is one run, mapped as `map
    /// --calibration` maps (the nominal mount and the EKF without one) and measured
    /// against the room's truth dimensions.
    /// Without truth poses in a recording its map starts at the origin: the drive is
    /// taken to start at the scene's start pose.
    #[arg(long, value_name = "FILE", num_args = 1..,
          conflicts_with_all = ["params", "seeds", "duration", "shard", "emit",
                                "write_baseline", "baseline"])]
    pub recordings: Vec<PathBuf>,
    /// With --recordings: the calibration to map them with (as `map --calibration`).
    #[arg(long, value_name = "CAL.toml", requires = "recordings")]
    pub calibration: Option<PathBuf>,
    #[command(flatten)]
    pub baseline: BaselineArgs,
    #[command(flatten)]
    pub robot: RobotArgs,
    /// With --recordings: how to read a ROS 2 bag.
    #[command(flatten)]
    pub bag: BagTopicArgs,
}

/// Baselines of `sweep` and `sweep merge`.
#[derive(Debug, Clone, Args)]
pub struct BaselineArgs {
    /// Store every run's metrics as a baseline (JSON).
    #[arg(long, value_name = "BASE.json", conflicts_with = "baseline")]
    pub write_baseline: Option<PathBuf>,
    /// Compare against a stored baseline; exit 1 when a metric got worse beyond the
    /// tolerance.
    #[arg(long, value_name = "BASE.json")]
    pub baseline: Option<PathBuf>,
    /// [METRIC=]REL[+ABS] (repeatable): a metric is worse when
    /// |now| > |baseline|·(1 + REL) + ABS. Without METRIC it applies to every metric
    /// without its own; without +ABS, ABS is 0.1 mrad for angles and 1 mm for lengths
    /// [default: 0.05].
    #[arg(long, value_name = "[METRIC=]REL[+ABS]", requires = "baseline",
          value_parser = scantwin::sweep::baseline::parse_tolerance)]
    pub tolerance: Vec<scantwin::sweep::baseline::Tolerance>,
}

/// The long help's closing text of `sweep`.
const SWEEP_HELP: &str = "\
Each run simulates the scene with its settings, calibrates the mount when the scene's plan \
drives a `circle` (then maps with the calibrated mount, else with the nominal one), maps \
with the EKF and measures the room's truth dimensions on that cloud.

CSV columns: run, scene, seed, alpha, beta, gamma, slip, lidar_noise, imu_noise, then the \
metrics (empty when they do not apply or were not produced; `notes` says why):
  alpha_err_rad, beta_err_rad, gamma_err_rad  calibrated minus injected angle
  dim_<NAME>_err_m                            measured minus true dimension (L1, L2, L3)
  traj_rms_m, traj_final_m                    EKF trajectory error (RMS, at the end)
  cloud_rms_m                                 RMS distance of the points to their true hits
  wall_s                                      wall time of the run
and `notes`.

Baselines: --write-baseline BASE.json stores each run's parameters and metrics; \
--baseline BASE.json compares against it run by run: a run meets the baseline's run of the \
same seed and values of the parameters swept over two values or more, and settings that \
differ from the baseline's (a one-valued --param, --duration) are listed. Every metric is an \
error, so a larger magnitude is worse; wall_s is never compared. Each metric that got \
worse beyond the tolerance is printed with its baseline and new values, and the exit \
code is 1; it is 0 otherwise. A metric the baseline has but the run no longer produces \
is worse.

Shards and clusters: --shard K/N runs the runs whose index modulo N is K into a shard CSV; \
`scantwin sweep merge SHARD.csv… --out RESULTS.csv` (with --write-baseline, --baseline, \
--tolerance) writes what the sweep in one piece writes. --emit slurm DIR --shards N writes \
DIR/sweep.sbatch, an array job of the N shards that also submits the merge; \
`sbatch DIR/sweep.sbatch` runs the sweep on a Slurm cluster.

Example: scantwin sweep --scene calibration --param slip=0,0.02 --param imu_noise=1,2 \
--seeds 3 --out sweep.csv --write-baseline base.json";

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

#[derive(Debug, Args)]
pub struct ScenesArgs {
    /// Without one: list the built-in scenes.
    #[command(subcommand)]
    pub action: Option<ScenesAction>,
}

#[derive(Debug, Subcommand)]
pub enum ScenesAction {
    /// Write the generated room of a seed as an ordinary scene file (the scene
    /// `generated:N` names).
    Generate {
        /// The seed.
        #[arg(long)]
        seed: u64,
        /// The scene file to write.
        #[arg(long)]
        out: PathBuf,
    },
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

/// Parses `A,B,C` into three finite floats.
/// `--out` of `map`: a path whose extension names a cloud format.
fn parse_cloud_path(text: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(text);
    scantwin::cloud_out::CloudFormat::from_path(&path)?;
    Ok(path)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_mount_error_after_equals_parses() {
        let cli = Cli::try_parse_from([
            "scantwin",
            "simulate",
            "--scene",
            "lab",
            "--out",
            "x",
            "--mount-error=-0.0058,0.0126,0.0355",
        ])
        .unwrap();
        let Command::Simulate(args) = cli.command else {
            panic!("not simulate")
        };
        assert_eq!(args.mount_error, Some([-0.0058, 0.0126, 0.0355]));
    }

    #[test]
    fn negative_mount_error_as_separate_value_parses() {
        let cli = Cli::try_parse_from([
            "scantwin",
            "simulate",
            "--scene",
            "lab",
            "--out",
            "x",
            "--mount-error",
            "-0.1,0,0",
        ])
        .unwrap();
        let Command::Simulate(args) = cli.command else {
            panic!("not simulate")
        };
        assert_eq!(args.mount_error, Some([-0.1, 0.0, 0.0]));
    }

    #[test]
    fn bad_mount_error_is_refused() {
        for bad in ["1,2", "a,b,c", "1,2,nan", "1,2,3,4"] {
            let arg = format!("--mount-error={bad}");
            let result =
                Cli::try_parse_from(["scantwin", "simulate", "--scene", "lab", "--out", "x", &arg]);
            assert!(result.is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}

/// The options of a command that reads bags (`--scan-topic`, …, `--robot`).
#[derive(Debug, Clone, Args)]
pub struct BagArgs {
    /// The bag's topics and frames.
    #[command(flatten)]
    pub topics: BagTopicArgs,
    /// The robot a ROS 2 bag was recorded with (a robot.toml, or a URDF with a
    /// robot.toml of the same name beside it): what the bag cannot say, the wheels'
    /// geometry and the sensors' figures. Required for a bag; scantwin's own recordings
    /// carry theirs.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// The URDF link of the lidar (default: the first of laser, base_scan, lidar,
    /// laser_frame).
    #[arg(long, value_name = "LINK", requires = "robot")]
    pub lidar_link: Option<String>,
}

/// The topics and frames of a ROS 2 bag.
#[derive(Debug, Clone, Args)]
pub struct BagTopicArgs {
    /// The bag's `sensor_msgs/msg/LaserScan` topic.
    #[arg(long, value_name = "TOPIC", default_value = "/scan")]
    pub scan_topic: String,
    /// The bag's `sensor_msgs/msg/Imu` topic (none in the bag: wheels only).
    #[arg(long, value_name = "TOPIC", default_value = "/imu")]
    pub imu_topic: String,
    /// The bag's `sensor_msgs/msg/JointState` topic with the wheel joints.
    #[arg(long, value_name = "TOPIC", default_value = "/joint_states")]
    pub joint_states_topic: String,
    /// The bag's `nav_msgs/msg/Odometry` topic, used when it has no joint states.
    #[arg(long, value_name = "TOPIC", default_value = "/odom")]
    pub odom_topic: String,
    /// The bag's `tf2_msgs/msg/TFMessage` topic with the sensors' mounts.
    #[arg(long, value_name = "TOPIC", default_value = "/tf_static")]
    pub tf_static_topic: String,
    /// The robot's base frame in the transforms.
    #[arg(long, value_name = "FRAME", default_value = "base_link")]
    pub base_frame: String,
    /// The left and right wheel joints of the JointState.
    #[arg(
        long,
        value_name = "LEFT,RIGHT",
        value_delimiter = ',',
        num_args = 2,
        default_values_t = ["left_wheel_joint".to_owned(), "right_wheel_joint".to_owned()]
    )]
    pub wheel_joints: Vec<String>,
}

impl BagTopicArgs {
    /// The topics and frames to read.
    pub fn topics(&self) -> anyhow::Result<BagTopics> {
        let [left, right] = self.wheel_joints.as_slice() else {
            bail!("--wheel-joints: expected LEFT,RIGHT");
        };
        Ok(BagTopics {
            scan: self.scan_topic.clone(),
            imu: self.imu_topic.clone(),
            joint_states: self.joint_states_topic.clone(),
            odom: self.odom_topic.clone(),
            tf_static: self.tf_static_topic.clone(),
            base_frame: self.base_frame.clone(),
            wheel_joints: [left.clone(), right.clone()],
        })
    }
}

impl BagArgs {
    /// The library's options for reading a bag.
    pub fn options(&self) -> anyhow::Result<BagOptions> {
        Ok(BagOptions {
            topics: self.topics.topics()?,
            robot: self.robot.clone(),
            lidar_link: self.lidar_link.clone(),
        })
    }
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
