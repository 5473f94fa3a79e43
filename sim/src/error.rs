//! The simulator's errors.

use thiserror::Error;

/// Why a simulation could not be set up or run.
#[derive(Debug, Error)]
pub enum SimError {
    /// A configuration value is out of its valid range.
    #[error("simulation config `{key}`: {message}")]
    InvalidConfig {
        /// The field, e.g. `physics_rate_hz`.
        key: &'static str,
        /// What was expected.
        message: String,
    },
    /// A scene solid cannot become a collider (e.g. a degenerate mesh).
    #[error("scene solid `{solid}`: {message}")]
    InvalidSolid {
        /// The solid's name.
        solid: String,
        /// What is wrong.
        message: String,
    },
    /// The physics became non-finite or the robot left the floor for good.
    #[error("physics unstable at t = {stamp_ns} ns: {message}")]
    Unstable {
        /// Simulation time, ns.
        stamp_ns: i64,
        /// What happened.
        message: String,
    },
    /// The message sink refused a message.
    #[error("message sink failed: {0}")]
    Sink(#[source] Box<dyn std::error::Error + Send + Sync>),
}
