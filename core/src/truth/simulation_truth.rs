//! `truth.json` and the `scantwin.truth` metadata record of a simulated recording.

use serde::{Deserialize, Serialize};

use crate::frames::MountAngles;

/// A named plane of the scene: the points `p` with `normal · p = offset_m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthPlane {
    /// Name, e.g. `floor`, `wall_x_min`.
    pub name: String,
    /// Unit normal (pointing into the room for room walls).
    pub normal: [f64; 3],
    /// Offset along the normal, m.
    pub offset_m: f64,
}

/// A named distance between two parallel planes of the scene (e.g. `L1`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthDimension {
    /// Name, e.g. `L1`.
    pub name: String,
    /// The two planes, by name.
    pub planes: [String; 2],
    /// The distance between them, m.
    pub distance_m: f64,
}

/// What a simulation injected and what its scene is, exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationTruth {
    /// The scene's name.
    pub scene: String,
    /// The seed of every random draw.
    pub seed: u64,
    /// The injected (true) mount angles; the recording's robot description keeps the
    /// nominal ones.
    pub mount: MountAngles,
    /// The injected longitudinal wheel slip fraction.
    pub slip_fraction: f64,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// The scene's named planes.
    pub planes: Vec<TruthPlane>,
    /// The scene's named dimensions.
    pub dimensions: Vec<TruthDimension>,
}
