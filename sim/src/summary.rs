//! Running a whole simulation into a sink, and what it reports.

use scantwin_core::frames::PlanarPose;
use scantwin_core::sensor::Message;
use scantwin_core::truth::SimulationTruth;
use scantwin_scenes::Scene;

use crate::{SimConfig, SimError, Simulation};

/// Facts about a finished (or running) simulation, for reports and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSummary {
    /// What was injected and the scene's truth (`truth.json`).
    pub truth: SimulationTruth,
    /// Physics steps taken.
    pub steps: u64,
    /// Whether the controller finished the plan.
    pub plan_completed: bool,
    /// Lidar beams cast.
    pub beams: u64,
    /// The per-run encoder scale errors `[e_left, e_right]` (true rolling radius
    /// `r·(1 + e)`).
    pub encoder_scale_errors: [f64; 2],
    /// The physics wheels' effective rolling radii (ground advance per radian) from the
    /// run's calibration roll, m.
    pub rolling_radius_m: [f64; 2],
    /// `r ×` the last encoder angle of each wheel, m.
    pub encoder_distance_m: [f64; 2],
    /// Length of the base's true path on the floor, m.
    pub true_path_length_m: f64,
    /// The pose the robot's odometry ended at.
    pub odometry_end: PlanarPose,
    /// The plan's end pose.
    pub planned_end: PlanarPose,
    /// The base's true end pose.
    pub true_end: PlanarPose,
}

/// Simulates `scene` to the end, handing every message to `sink` in emission order
/// (nondecreasing stamps per topic) and the simulated time (s) to `progress` about
/// every 0.1 s of simulated time.
pub fn run(
    scene: &Scene,
    config: &SimConfig,
    sink: &mut dyn FnMut(Message) -> Result<(), Box<dyn std::error::Error + Send + Sync>>,
    progress: &mut dyn FnMut(f64),
) -> Result<SimSummary, SimError> {
    let mut sim = Simulation::new(scene, config)?;
    let mut out = Vec::new();
    let mut next_progress_s = 0.0;
    while sim.step(&mut out)? {
        for message in out.drain(..) {
            sink(message).map_err(SimError::Sink)?;
        }
        if sim.time_s() >= next_progress_s {
            progress(sim.time_s());
            next_progress_s += 0.1;
        }
    }
    progress(sim.time_s());
    Ok(sim.summary())
}
