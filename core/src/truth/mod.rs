//! Ground truth of a simulation: the true pose, the true hit of every beam, and the
//! injected errors and scene facts (`truth.json`). Estimators never read it; tests and
//! reports score against it.

mod attitude;
mod beam_hits;
mod simulation_truth;
mod truth_pose;

pub use attitude::{mount_relative_to_base, mount_relative_to_floor, resting_attitude};
pub use beam_hits::BeamHits;
pub use simulation_truth::{SimulationTruth, TruthDimension, TruthPlane};
pub use truth_pose::TruthPose;
