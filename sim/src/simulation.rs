//! The simulation loop: physics steps, and every sensor sampled at its own instants in
//! between.
//!
//! Per physics step `k` (stamp `t_k = round(k·10⁹/rate)` ns):
//! 1. friction zones → wheel friction; the controller's last command → shaft rates →
//!    motor targets (through the slip/scale shaft model);
//! 2. rapier steps; the new state becomes [`TruthPose`] `t_k`;
//! 3. IMU samples, encoder readings (each feeding the controller, whose new command
//!    applies from the next step) and lidar beams with stamps in `[t_{k−1}, t_k)` are
//!    made by interpolating between the states at `t_{k−1}` and `t_k`;
//! 4. completed scans go out with their [`BeamHits`](scantwin_core::truth::BeamHits).
//!
//! Messages leave in nondecreasing stamp order per topic.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use scantwin_core::frames::{PlanarPose, wrap_angle};
use scantwin_core::sensor::{ImuSample, Message, WheelState};
use scantwin_core::truth::{SimulationTruth, TruthPose};
use scantwin_scenes::Scene;

use crate::config::SimConfig;
use crate::controller::Controller;
use crate::encoders::{Encoders, draw_scale_errors};
use crate::imu::{Imu, ImuTruth};
use crate::lidar::Lidar;
use crate::plan::{self, Leg};
use crate::raycast::LidarScene;
use crate::rng::{Stream, stream};
use crate::robot::{LEFT, RIGHT, Robot, RobotState};
use crate::rolling;
use crate::slip::{Slip, shaft_gain};
use crate::world::{REBASE_DISTANCE_M, World};
use crate::{SimError, SimSummary};

/// Physics time let pass before t = 0 so the robot settles on its wheels, s.
const SETTLE_S: f64 = 0.5;

/// Everything known at one physics step.
#[derive(Debug, Clone, Copy)]
struct StepRecord {
    truth: TruthPose,
    imu: ImuTruth,
    /// Unwrapped physical wheel angles, rad.
    wheel_angles_rad: [f64; 2],
    /// Shaft angles (what the encoders count), rad.
    shaft_angles_rad: [f64; 2],
}

/// A running simulation of one scene.
#[derive(Debug)]
pub struct Simulation {
    config: SimConfig,
    scene_name: String,
    truth_planes: Vec<scantwin_core::truth::TruthPlane>,
    truth_dimensions: Vec<scantwin_core::truth::TruthDimension>,
    friction: FrictionField,
    world: World,
    robot: Robot,
    controller: Controller,
    planned_end: PlanPoseOut,
    lidar: Lidar,
    imu: Imu,
    encoders: Encoders,
    slip: Slip,
    scale_errors: [f64; 2],
    rolling_radius_m: [f64; 2],
    /// The wheels' true radii, m.
    true_wheel_radius_m: [f64; 2],
    /// The wheels' shaft rates the controller asks for, rad/s.
    shaft_command_rps: [f64; 2],
    /// Shaft rates set from outside (`external.rs`), rad/s: they override the controller.
    pub(crate) external_command_rps: Option<[f64; 2]>,
    /// Shaft turns per physical wheel turn during the current step.
    gains: [f64; 2],
    step_index: u64,
    last: StepRecord,
    started: bool,
    finished: bool,
    plan_done_ns: Option<i64>,
    end_ns: Option<i64>,
    max_ns: i64,
    expected_s: f64,
    path_length_m: f64,
    last_encoder: Option<WheelState>,
    imu_buffer: Vec<ImuSample>,
}

/// The planned end pose (unwrapped yaw).
type PlanPoseOut = plan::PlanPose;

/// Floor friction by position: the scene's zones, sampled where each wheel touches.
#[derive(Debug, Clone)]
struct FrictionField {
    scene: Scene,
}

impl Simulation {
    /// Builds the world, places the robot at the plan's start and lets it settle.
    pub fn new(scene: &Scene, config: &SimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let solids = scene.solids();
        let lidar_scene = LidarScene::new(&solids)?;
        let drive = config.robot.drive;
        let body = config.true_robot();
        let start = plan::start_pose(&scene.robot.start);
        let floor_z = scene.room.floor_z_at(start.x_m, start.y_m);
        let mut world = World::new(
            &solids,
            config.physics_rate_hz,
            config.solver_iterations,
            [start.x_m, start.y_m],
        )?;
        let world_from_base = Isometry3::from_parts(
            Translation3::new(start.x_m, start.y_m, floor_z),
            UnitQuaternion::from_euler_angles(0.0, 0.0, start.yaw_rad),
        );
        let mut robot = Robot::build(&mut world, &body, &world_from_base);
        let friction = FrictionField {
            scene: scene.clone(),
        };
        let settle_steps = (SETTLE_S * config.physics_rate_hz).round() as usize;
        for _ in 0..settle_steps {
            let f = friction.at(&robot.wheel_contacts_xy(&world));
            robot.set_wheel_friction(&mut world, f);
            world.step();
        }
        let mean_radius_m = (body.wheel_radius_m[LEFT] + body.wheel_radius_m[RIGHT]) / 2.0;
        let contacts = robot.wheel_contacts_xy(&world);
        let axle_height_m = [LEFT, RIGHT].map(|i| {
            let h = robot.wheel_heights_m(&world)[i];
            let r = h - scene.room.floor_z_at(contacts[i][0], contacts[i][1]);
            if (0.9 * mean_radius_m..=1.01 * mean_radius_m).contains(&r) {
                r
            } else {
                mean_radius_m
            }
        });
        robot.set_axle_height((axle_height_m[LEFT] + axle_height_m[RIGHT]) / 2.0);
        let state = robot.state(&world).ok_or_else(|| SimError::Unstable {
            stamp_ns: 0,
            message: "the robot's bodies are missing".to_owned(),
        })?;

        let legs = plan::expand(start, &scene.robot.plan);
        let rolling_radius_m = rolling::calibrate(
            &body,
            config.physics_rate_hz,
            config.solver_iterations,
            calibration_speed_mps(&legs),
        )?;
        let planned_end = legs.last().map_or(start, Leg::end);
        let nominal_s: f64 = legs
            .iter()
            .map(|l| l.nominal_duration_s(&config.controller))
            .sum();
        let controller = Controller::new(config.controller, drive, legs, start);
        let true_mount = config.robot.lidar_mount.with_angles(config.mount_error);
        let lidar = Lidar::new(
            lidar_scene,
            config.robot.lidar,
            config.lidar,
            &true_mount,
            stream(config.seed, Stream::LidarRange),
            stream(config.seed, Stream::LidarDropout),
            [
                stream(config.seed, Stream::LidarHead),
                stream(config.seed, Stream::LidarReturns),
            ],
        );
        let imu = Imu::new(
            config.robot.imu,
            config.imu,
            stream(config.seed, Stream::Imu),
            stream(config.seed, Stream::ImuBias),
        );
        let encoders = Encoders::new(
            config.robot.encoder.rate_hz,
            config.robot.encoder.counts_per_rev,
        );
        let mut scale_rng = stream(config.seed, Stream::EncoderScale);
        let scale_errors = draw_scale_errors(
            &config.encoder,
            config.robot.encoder.distance_sigma_fraction,
            &mut scale_rng,
        );
        let slip = Slip::new(
            config.slip_fraction,
            config.slip_events,
            stream(config.seed, Stream::SlipEvents),
        );
        let last = record(0, &state, None, [0.0; 2]);
        let end_ns = config.duration_s.map(|d| (d * 1e9).round() as i64);
        let max_ns = ((3.0 * nominal_s + 60.0) * 1e9) as i64;
        Ok(Self {
            config: config.clone(),
            scene_name: scene.name.clone(),
            truth_planes: scene.truth_planes(),
            truth_dimensions: scene.truth_dimensions(),
            friction,
            world,
            robot,
            controller,
            planned_end,
            lidar,
            imu,
            encoders,
            slip,
            scale_errors,
            rolling_radius_m,
            true_wheel_radius_m: body.wheel_radius_m,
            shaft_command_rps: [0.0; 2],
            external_command_rps: None,
            gains: [1.0; 2],
            step_index: 0,
            last,
            started: false,
            finished: false,
            plan_done_ns: None,
            end_ns,
            max_ns,
            expected_s: config.duration_s.unwrap_or(nominal_s + config.tail_s),
            path_length_m: 0.0,
            last_encoder: None,
            imu_buffer: Vec::new(),
        })
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.last.truth.stamp_ns as f64 * 1e-9
    }

    /// Whether the run is over.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Advances one physics step and appends the messages it produced to `out`;
    /// returns `false` (and appends nothing) once the run is over.
    pub fn step(&mut self, out: &mut Vec<Message>) -> Result<bool, SimError> {
        if self.finished {
            return Ok(false);
        }
        if !self.started {
            self.started = true;
            out.push(Message::TruthPose(self.last.truth));
        }
        let from = self.last;
        if let Some(command) = self.external_command_rps {
            self.shaft_command_rps = command;
        }
        let slip = self.slip.at(from.truth.stamp_ns);
        // The shaft turns with the physical wheel (the physics' rolling radius against
        // the wheel's true radius); the encoder's counts are read against the nominal
        // radius, so a true radius off the nominal reaches the odometry as it would.
        let true_radius = self.true_wheel_radius_m;
        let mut body_rates = [0.0; 2];
        for i in [LEFT, RIGHT] {
            self.gains[i] = shaft_gain(
                self.rolling_radius_m[i],
                true_radius[i],
                slip[i],
                self.scale_errors[i],
            );
            body_rates[i] = self.shaft_command_rps[i] / self.gains[i];
        }
        let base = from.truth.world_from_base.translation.vector;
        let origin = self
            .world
            .to_scene(&Isometry3::identity())
            .translation
            .vector;
        if (base - origin).xy().norm() > REBASE_DISTANCE_M {
            self.world.rebase([base.x, base.y]);
        }
        self.robot.set_wheel_rates(&mut self.world, body_rates);
        let friction = self.friction.at(&self.robot.wheel_contacts_xy(&self.world));
        self.robot.set_wheel_friction(&mut self.world, friction);
        self.world.step();
        self.step_index += 1;
        let stamp_ns = (self.step_index as f64 * 1e9 / self.config.physics_rate_hz).round() as i64;
        let state = self
            .robot
            .state(&self.world)
            .filter(is_finite)
            .ok_or_else(|| SimError::Unstable {
                stamp_ns,
                message: "the robot's pose or velocity is not finite".to_owned(),
            })?;
        let to = record(stamp_ns, &state, Some(&from), self.gains);
        self.path_length_m += (to.truth.world_from_base.translation.vector
            - from.truth.world_from_base.translation.vector)
            .xy()
            .norm();

        self.imu_buffer.clear();
        self.imu.advance(&from.imu, &to.imu, &mut self.imu_buffer);
        out.extend(
            self.imu_buffer
                .iter()
                .cloned()
                .map(|sample| Message::Imu(Box::new(sample))),
        );
        // The controller takes both sensors in stamp order (IMU first on a tie).
        let mut imu_fed = 0;
        while self.encoders.next_stamp_ns() < to.truth.stamp_ns {
            let t = (self.encoders.next_stamp_ns() - from.truth.stamp_ns) as f64
                / (to.truth.stamp_ns - from.truth.stamp_ns) as f64;
            let shaft = [LEFT, RIGHT].map(|i| {
                from.shaft_angles_rad[i] + (to.shaft_angles_rad[i] - from.shaft_angles_rad[i]) * t
            });
            let reading = self.encoders.read(shaft);
            while let Some(sample) = self
                .imu_buffer
                .get(imu_fed)
                .filter(|s| s.stamp_ns <= reading.stamp_ns)
            {
                self.controller.update_imu(sample);
                imu_fed += 1;
            }
            let (v, w) = self.controller.update(&reading);
            let (left, right) = self.config.robot.drive.wheel_rates(v, w);
            self.shaft_command_rps = [left, right];
            self.last_encoder = Some(reading);
            out.push(Message::Wheels(reading));
        }
        for sample in &self.imu_buffer[imu_fed..] {
            self.controller.update_imu(sample);
        }
        self.lidar.advance(&from.truth, &to.truth, out);
        out.push(Message::TruthPose(to.truth));
        self.last = to;

        if self.controller.is_done() && self.plan_done_ns.is_none() {
            self.plan_done_ns = Some(stamp_ns);
        }
        let end = match (self.end_ns, self.plan_done_ns) {
            (Some(end), _) => end,
            (None, Some(done)) => done + (self.config.tail_s * 1e9) as i64,
            (None, None) => self.max_ns,
        };
        // Driven from outside (`external.rs`), only `duration_s` ends the run.
        let end = match self.external_command_rps {
            Some(_) => self.end_ns.unwrap_or(i64::MAX),
            None => end.min(self.max_ns),
        };
        if stamp_ns >= end {
            self.finished = true;
        }
        Ok(true)
    }

    /// What this run injected and what its scene is. `duration_s` is the simulated time
    /// once the run is over; before, the expected length (`config.duration_s`, else the
    /// plan's nominal time at the controller's limits plus the tail).
    pub fn truth(&self) -> SimulationTruth {
        SimulationTruth {
            scene: self.scene_name.clone(),
            seed: self.config.seed,
            mount: self.config.mount_error,
            slip_fraction: self.config.slip_fraction,
            duration_s: if self.finished {
                self.time_s()
            } else {
                self.expected_s
            },
            planes: self.truth_planes.clone(),
            dimensions: self.truth_dimensions.clone(),
        }
    }

    /// Facts about the run so far.
    pub fn summary(&self) -> SimSummary {
        let pose = &self.last.truth.world_from_base;
        let drive = &self.config.robot.drive;
        let encoder_distance_m = self.last_encoder.map_or([0.0; 2], |w| {
            let (left, right) = drive.wheel_distances(w.left_angle_rad, w.right_angle_rad);
            [left, right]
        });
        SimSummary {
            truth: self.truth(),
            steps: self.step_index,
            plan_completed: self.plan_done_ns.is_some(),
            beams: self.lidar.beams_cast(),
            encoder_scale_errors: self.scale_errors,
            rolling_radius_m: self.rolling_radius_m,
            encoder_distance_m,
            true_path_length_m: self.path_length_m,
            odometry_end: self.controller.odometry_pose(),
            planned_end: PlanarPose::new(
                self.planned_end.x_m,
                self.planned_end.y_m,
                wrap_angle(self.planned_end.yaw_rad),
            ),
            true_end: PlanarPose::from_isometry(pose),
        }
    }
}

impl FrictionField {
    fn at(&self, contacts: &[[f64; 2]; 2]) -> [f64; 2] {
        contacts.map(|[x, y]| self.scene.friction_at(x, y))
    }
}

/// The record of a step: unwraps the wheel angles against the previous step (wrapped
/// readings differ from the unwrapped ones by whole turns) and moves the shafts by the
/// physical wheel increments times the gains.
fn record(
    stamp_ns: i64,
    state: &RobotState,
    previous: Option<&StepRecord>,
    gains: [f64; 2],
) -> StepRecord {
    let mut wheel_angles_rad = state.wheel_angles_rad;
    let mut shaft_angles_rad = [0.0; 2];
    if let Some(previous) = previous {
        for i in [LEFT, RIGHT] {
            let delta = wrap_angle(state.wheel_angles_rad[i] - previous.wheel_angles_rad[i]);
            wheel_angles_rad[i] = previous.wheel_angles_rad[i] + delta;
            shaft_angles_rad[i] = previous.shaft_angles_rad[i] + delta * gains[i];
        }
    }
    StepRecord {
        truth: TruthPose {
            stamp_ns,
            world_from_base: state.world_from_base,
        },
        imu: ImuTruth {
            stamp_ns,
            orientation: state.world_from_base.rotation,
            angvel_rps: state.angvel_rps,
            linvel_mps: state.linvel_mps,
        },
        wheel_angles_rad,
        shaft_angles_rad,
    }
}

/// The speed of the calibration roll: the plan's first straight or arc, within
/// 0.05–1 m/s (0.2 m/s for a plan without one).
fn calibration_speed_mps(legs: &[Leg]) -> f64 {
    legs.iter()
        .find_map(|leg| match *leg {
            Leg::Line { speed_mps, .. } | Leg::Arc { speed_mps, .. } => Some(speed_mps.abs()),
            Leg::Rotate { .. } | Leg::Hold { .. } => None,
        })
        .map_or(0.2, |v| v.clamp(0.05, 1.0))
}

fn is_finite(state: &RobotState) -> bool {
    let p = &state.world_from_base;
    p.translation.vector.iter().all(|v| v.is_finite())
        && p.rotation.coords.iter().all(|v| v.is_finite())
        && state.linvel_mps.iter().all(|v| v.is_finite())
        && state.angvel_rps.iter().all(|v| v.is_finite())
}
