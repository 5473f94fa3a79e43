//! Helpers shared by the simulator's tests.
#![allow(dead_code, clippy::expect_used)] // Test helpers: a failure is a test failure.

use nalgebra::{Isometry3, Vector3};
use scantwin_core::sensor::{LidarScan, Message, Topic};
use scantwin_core::truth::{BeamHits, TruthPose};
use scantwin_scenes::{PlanSegment, Scene, Shape};
use scantwin_sim::{SimConfig, SimSummary, Simulation};

/// The example scene.
pub fn example() -> Scene {
    Scene::resolve("example").expect("the example scene loads")
}

/// The example scene with another plan.
pub fn example_with_plan(plan: Vec<PlanSegment>) -> Scene {
    let mut scene = example();
    scene.robot.plan = plan;
    scene
}

/// Runs a simulation and collects every message.
pub fn simulate(scene: &Scene, config: &SimConfig) -> (Vec<Message>, SimSummary) {
    let mut sim = Simulation::new(scene, config).expect("simulation starts");
    let mut messages = Vec::new();
    while sim.step(&mut messages).expect("step") {}
    (messages, sim.summary())
}

/// The messages of one topic.
pub fn of_topic(messages: &[Message], topic: Topic) -> Vec<&Message> {
    messages.iter().filter(|m| m.topic() == topic).collect()
}

/// Every truth pose, in order.
pub fn truth_poses(messages: &[Message]) -> Vec<TruthPose> {
    messages
        .iter()
        .filter_map(|m| match m {
            Message::TruthPose(p) => Some(*p),
            _ => None,
        })
        .collect()
}

/// Every scan with the hits of the same stamp.
pub fn scans_with_hits(messages: &[Message]) -> Vec<(LidarScan, BeamHits)> {
    let hits: Vec<&BeamHits> = messages
        .iter()
        .filter_map(|m| match m {
            Message::TruthHits(h) => Some(h),
            _ => None,
        })
        .collect();
    messages
        .iter()
        .filter_map(|m| match m {
            Message::Scan(s) => Some(s),
            _ => None,
        })
        .map(|scan| {
            let h = hits
                .iter()
                .find(|h| h.stamp_ns == scan.stamp_ns)
                .expect("hits for every scan");
            (scan.clone(), (*h).clone())
        })
        .collect()
}

/// `world_from_base` at `stamp_ns`, interpolated between the recorded truth poses
/// around it exactly as the simulator does.
pub fn base_at(poses: &[TruthPose], stamp_ns: i64) -> Isometry3<f64> {
    let k = poses.partition_point(|p| p.stamp_ns <= stamp_ns);
    assert!(
        k >= 1 && k < poses.len(),
        "stamp {stamp_ns} outside the truth poses"
    );
    let (a, b) = (&poses[k - 1], &poses[k]);
    let t = (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
    a.interpolate(b, t)
}

/// Distance from `p` to the nearest surface of the scene's solids (room planes, box
/// faces), computed analytically.
pub fn distance_to_scene(scene: &Scene, p: &Vector3<f64>) -> f64 {
    let mut best = f64::INFINITY;
    for solid in scene.solids() {
        let d = match &solid.shape {
            Shape::Room { min_m, max_m } => (0..3)
                .flat_map(|i| [(p[i] - min_m[i]).abs(), (p[i] - max_m[i]).abs()])
                .fold(f64::INFINITY, f64::min),
            Shape::Cuboid {
                world_from_box,
                half_extents_m,
            } => {
                let q = world_from_box.inverse_transform_point(&(*p).into());
                let h = Vector3::from(*half_extents_m);
                let outside = Vector3::from_fn(|i, _| (q[i].abs() - h[i]).max(0.0));
                if outside.norm() > 0.0 {
                    outside.norm()
                } else {
                    (0..3)
                        .map(|i| h[i] - q[i].abs())
                        .fold(f64::INFINITY, f64::min)
                }
            }
            Shape::TriMesh { .. } => f64::INFINITY,
        };
        best = best.min(d);
    }
    best
}

/// The messages as text (Debug prints floats so they round-trip): equal texts mean
/// bit-identical messages (NaN aside, which `PartialEq` cannot compare).
pub fn fingerprint(messages: &[Message]) -> Vec<String> {
    messages.iter().map(|m| format!("{m:?}")).collect()
}
