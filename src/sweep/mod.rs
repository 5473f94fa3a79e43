//! `scantwin sweep`'s parts: the parameter grid, the result table (CSV and summary) and
//! baselines. The subcommand itself is `cmd/sweep.rs`; one run is `pipeline.rs`.

pub mod baseline;
pub mod grid;
pub mod table;
