//! The arguments of `sweep` and `sweep merge`.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::*;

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

/// The grid of runs: `scantwin sweep --scene … --out …`, or `scantwin sweep --param
/// room=A..B --out …` over generated rooms.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// A built-in scene name (see `scantwin scenes`), `generated:N` or a scene TOML
    /// file. Not with --param room=… (each run's room is its scene).
    #[arg(long)]
    pub scene: Option<String>,
    /// A parameter and its values, NAME=V1,V2,… (repeatable; the grid is the product);
    /// an integer parameter also takes ranges A..B (A to B − 1), e.g. room=0..20.
    /// NAME: room (generated rooms: each run drives `generated:N`, calibrated on the
    /// room's calibration drive; instead of --scene), seed (integers, instead of
    /// --seeds), alpha, beta, gamma (injected mount error, rad), slip (fraction in
    /// [0, 1)), lidar_noise (factor on the range σ), imu_noise (factor on the IMU's
    /// errors). One left out keeps its default: angles 0, slip 0, noise factors 1.
    #[arg(long = "param", value_name = "NAME=V1,V2,…", allow_hyphen_values = true,
          value_parser = scantwin::sweep::grid::parse_axis)]
    pub params: Vec<scantwin::sweep::grid::Axis>,
    /// Seeds 0..N per grid point [default: 1].
    #[arg(long, value_name = "N")]
    pub seeds: Option<u32>,
    /// Runs in parallel [default: all cores; with --emit: CPUs per task, default 1].
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Simulated seconds of every run's mapped drive [default: the scene's whole plan];
    /// a generated room's calibration drive always runs whole.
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
    /// without its own; without +ABS, ABS is 0.1 mrad for angles, 1 mm for lengths and
    /// 0.01 for ratios [default: 0.05].
    #[arg(long, value_name = "[METRIC=]REL[+ABS]", requires = "baseline",
          value_parser = scantwin::sweep::baseline::parse_tolerance)]
    pub tolerance: Vec<scantwin::sweep::baseline::Tolerance>,
}

/// The long help's closing text of `sweep`.
const SWEEP_HELP: &str = "\
Each run simulates the scene with its settings and calibrates the mount when the scene's \
plan drives a `circle`; in a generated room (`--param room=…`, or --scene generated:N) it \
simulates the room's calibration drive (`generated-circle:N`: the largest circle that keeps \
0.6 m from every obstacle, two turns in place) with the same settings and calibrates on it. \
It then maps as `map` does by default (with the calibration when one ran, else the nominal \
mount: the EKF, then the refinement) and measures the room's truth dimensions on that cloud.

CSV columns: run, scene (the run's: generated:N in a sweep over rooms), room (empty without \
one), seed, alpha, beta, gamma, slip, lidar_noise, imu_noise, then the metrics (empty when \
they do not apply or were not produced; `notes` says why):
  alpha_err_rad, beta_err_rad, gamma_err_rad  calibrated minus injected angle
  dim_<NAME>_err_m                            measured minus true dimension (L1, L2, L3)
  traj_rms_m, traj_final_m                    the map's trajectory error (RMS, at the end)
  traj_ekf_rms_m                              the EKF's trajectory error before refinement
  cloud_rms_m                                 RMS distance of the points to their true hits
  cloud_noise_ratio                           cloud_rms_m over that of the cloud placed with
                                              the true trajectory (1: the lidar's own noise)
  wall_s                                      wall time of the run (calibration drive included)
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

Examples: scantwin sweep --scene calibration --param slip=0,0.02 --param imu_noise=1,2 \
--seeds 3 --out sweep.csv --write-baseline base.json
  scantwin sweep --param room=0..20 --param slip=0,0.02,0.05 --out rooms.csv";
