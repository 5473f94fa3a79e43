//! `scantwin sweep`'s parts: the parameter grid, the scenes its runs drive, the result
//! table (CSV and summary), baselines, shards and their merge, and the Slurm array job
//! of the shards. The
//! subcommand itself is `src/cmd/sweep/` in the binary; one run is [`crate::pipeline`].

pub mod baseline;
pub mod grid;
pub mod merge;
pub mod runner;
pub mod scenes;
pub mod shard;
pub mod slurm;
pub mod table;
