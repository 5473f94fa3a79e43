//! Helpers shared by the simulator's tests.
#![allow(dead_code)]

use scantwin_core::sensor::{Message, Topic};
use scantwin_scenes::Scene;
use scantwin_sim::{SimConfig, SimSummary, Simulation};

/// The example scene.
pub fn example() -> Scene {
    Scene::resolve("example").expect("the example scene loads")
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
