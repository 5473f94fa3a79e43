//! Driving the simulated robot from outside, and the plan follower for a real robot.
//!
//! - [`Simulation::set_wheel_command`]: the wheels' shaft rates come from the caller (the
//!   base-board emulator obeying `m l r` on its port) instead of the scene's plan; from
//!   then on only `duration_s` ends the run. [`Simulation::clear_wheel_command`] hands the
//!   wheels back to the plan follower.
//! - [`PlanFollower`]: the very controller the simulated robot runs (`controller.rs`), on
//!   any robot's encoder readings, so `scantwin record --drive` follows a scene's plan on
//!   the real base board (or the emulated one) as the simulated robot does.

use scantwin_core::frames::PlanarPose;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{ImuSample, WheelState};
use scantwin_scenes::Scene;

use crate::Simulation;
use crate::config::ControllerConfig;
use crate::controller::Controller;
use crate::plan;

impl Simulation {
    /// Drives the wheels at these shaft (encoder) rates, rad/s, from the next physics step
    /// on, whatever the plan says; the run then ends only at `duration_s` (never without).
    pub fn set_wheel_command(&mut self, left_rps: f64, right_rps: f64) {
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        self.external_command_rps = Some([finite(left_rps), finite(right_rps)]);
    }

    /// Hands the wheels back to the scene's plan follower.
    pub fn clear_wheel_command(&mut self) {
        self.external_command_rps = None;
    }
}

/// The simulator's plan follower on a robot's own encoder readings.
#[derive(Debug, Clone)]
pub struct PlanFollower {
    controller: Controller,
    robot: RobotDescription,
    nominal_s: f64,
}

impl PlanFollower {
    /// Follows `scene`'s plan from its start pose, for `robot`'s drive geometry.
    pub fn new(scene: &Scene, robot: &RobotDescription, config: ControllerConfig) -> Self {
        let start = plan::start_pose(&scene.robot.start);
        let legs = plan::expand(start, &scene.robot.plan);
        let nominal_s = legs.iter().map(|l| l.nominal_duration_s(&config)).sum();
        Self {
            controller: Controller::new(config, robot.drive, legs, start),
            robot: *robot,
            nominal_s,
        }
    }

    /// Takes an encoder reading; returns the wheel (shaft) rates to drive, rad/s
    /// (left, right). The first reading only sets the reference angles.
    pub fn update(&mut self, wheels: &WheelState) -> (f64, f64) {
        let (v, w) = self.controller.update(wheels);
        self.robot.drive.wheel_rates(v, w)
    }

    /// Takes an IMU sample (for the heading, see [`ControllerConfig::imu_heading`]);
    /// without any the follower steers on wheel odometry alone.
    pub fn update_imu(&mut self, imu: &ImuSample) {
        self.controller.update_imu(imu);
    }

    /// Whether the plan is done (the robot then holds still).
    pub fn is_done(&self) -> bool {
        self.controller.is_done()
    }

    /// The pose the follower believes in (odometry, heading fused with the IMU's).
    pub fn odometry_pose(&self) -> PlanarPose {
        self.controller.odometry_pose()
    }

    /// The plan's nominal duration at the controller's limits, s.
    pub fn nominal_duration_s(&self) -> f64 {
        self.nominal_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimConfig;

    #[test]
    fn an_external_command_drives_the_robot_instead_of_the_plan() {
        let scene = Scene::resolve("corridor").expect("built-in scene");
        let config = SimConfig {
            duration_s: Some(1.0),
            ..SimConfig::default().without_noise()
        };
        let mut sim = Simulation::new(&scene, &config).expect("simulation");
        let start = sim.summary().true_end;
        // Backwards at 0.1 m/s: the corridor's plan would go forward at 0.3 m/s.
        let rate = -0.1 / config.robot.drive.wheel_radius_m;
        sim.set_wheel_command(rate, rate);
        let mut out = Vec::new();
        while sim.step(&mut out).expect("step") {
            out.clear();
        }
        let end = sim.summary().true_end;
        let (dx, dy) = (end.x_m - start.x_m, end.y_m - start.y_m);
        let (s, c) = start.yaw_rad.sin_cos();
        let along = dx * c + dy * s;
        assert!(
            (along + 0.1).abs() < 0.01,
            "moved {along} m along the heading"
        );
        assert!((-dx * s + dy * c).abs() < 0.005);
    }

    #[test]
    fn the_plan_follower_drives_an_ideal_robot_along_the_plan() {
        let scene = Scene::resolve("calibration").expect("built-in scene");
        let robot = RobotDescription::default();
        let mut follower = PlanFollower::new(&scene, &robot, ControllerConfig::default());
        let (mut left, mut right) = (0.0, 0.0);
        let mut t_ns = 0;
        while !follower.is_done() && t_ns < 200_000_000_000 {
            let (l, r) = follower.update(&WheelState {
                stamp_ns: t_ns,
                left_angle_rad: left,
                right_angle_rad: right,
                ..Default::default()
            });
            left += l * 0.02;
            right += r * 0.02;
            t_ns += 20_000_000;
        }
        assert!(follower.is_done());
        let t_s = t_ns as f64 * 1e-9;
        assert!(t_s < 1.5 * follower.nominal_duration_s() + 2.0, "{t_s} s");
    }
}
