//! scantwin as a library: the pipelines the command line runs, callable from Rust.
//!
//! The crates underneath do the work — `scantwin_core` (estimation, calibration,
//! mapping, measurement; pure), `scantwin_sim` (the simulated robot), `scantwin_scenes`
//! (rooms and robot descriptions), `scantwin_hw` (the devices' drivers) — and this crate
//! strings them into whole jobs on files: each entry point takes a request and returns
//! an outcome that the command line prints and its JSON reports serialise.

pub mod bag;
pub mod bench;
pub mod calibration;
pub mod cloud_out;
pub mod demo;
pub mod error;
pub mod figures;
pub mod mapping;
pub mod measure;
pub mod output;
pub mod pipeline;
pub mod progress;
pub mod robot_file;
pub mod score;
pub mod simulate;
pub mod sweep;
pub mod truth_align;
pub mod twin;
pub mod viewer;
