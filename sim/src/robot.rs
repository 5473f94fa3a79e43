//! The physical robot: a dynamic chassis, two motor-driven wheels, a caster.
//!
//! ```text
//!            top view (x forward)                 side view
//!
//!             ┌──────────────┐                   lidar ● (0.15, 0, 0.30)
//!      left ◯ │      ●───────┼─▶ x                       │
//!             │   axle (0,0) │                  ┌────────┴───┐ chassis 5 kg
//!     right ◯ │              │               ○  └──◯─────────┘
//!             └──────────────┘            caster   wheel r = 0.035
//! ```
//!
//! Measured choices: revolute joints with velocity motors
//! and **ball** wheel colliders (cylinders jitter and scrub), ≥ 240 Hz steps, ≥ 4
//! solver iterations, `contacts_enabled(false)` on the wheel joints (wheels touching the
//! chassis make it bounce), `CoefficientCombineRule::Min` on the wheels (the floor's
//! friction zones decide). The caster is a frictionless ball on the chassis. Added here
//! (world.rs): 4 PGS sweeps per iteration and 200 Hz contacts against fixed bodies.
//!
//! Measured (example scene, noise off, 240 Hz, 4 iterations): a 5 m straight at
//! 0.2 m/s yaws 2 mrad and drifts 5 mm sideways (one PGS sweep: 51 mrad, 13 cm); the
//! chassis sinks 0.08 mm (0.88 mm with rapier's 60 Hz default, which makes the wheels
//! roll 1.3 % short of nominal); the ground advance per wheel radian is 0.1 % above the
//! measured axle height (hence the calibration roll of `rolling.rs`); the 10.2 m
//! example plan (straight, half turn, circle) ends
//! 5 mm and 14 mrad from the plan. The motor gain matters: 10³ lags the command by
//! ~60 ms (a turn overshoots 18 mrad), 10⁴ follows within a step.
//!
//! Cost (lab, noise off, CPU time of the whole 125 s run on this machine, 0.38–0.42 s
//! with these settings; the physics is about three quarters of it, the revolute joints'
//! constraint solve alone a quarter): 3 PGS sweeps 0.95×; 2 sweeps 0.90× with the
//! rolling radii 0.26 % apart left to right; 1 sweep 0.85× and 0.38 % apart; 2
//! iterations of 2 sweeps 0.70× and 1 iteration of 4 sweeps 0.63×, both with rolling
//! radii 4.5 % above `r`; the wheels as multibody links 1.9× (0.93× at 1 iteration:
//! rolling radii 0.034993 m on both sides, but the base's path 1.5 % longer); 120 Hz
//! steps of 8 iterations 0.84× with the rolling radii within 10⁻⁴ and the end yaw
//! within 0.4 mrad (but truth poses at 120 Hz). rapier's fixed cost per step bounds
//! all of these: 0.26 s for the run's 31 000 steps at 1 iteration, everything included.
//!
//! The chassis body's origin is the axle midpoint; the base frame B (centre of motion,
//! on the floor) is `r` below it: `world_from_base = world_from_chassis · T(0, 0, −r)`.

use ::nalgebra::{Isometry3, Translation3, Vector3};
use rapier3d::prelude::*;
use scantwin_scenes::robot::TrueRobot;

use crate::convert::{
    pose_from_physics, pose_to_physics, rotation_from_physics, vector_from_physics,
};
use crate::world::World;

/// Mass of the caster ball, kg.
const CASTER_MASS_KG: f32 = 0.05;
/// Wheel motor: velocity gain (acceleration-based motor, 1/s; a stepper is a stiff
/// velocity source) and torque limit (N·m).
const MOTOR_GAIN: f32 = 10_000.0;
const MOTOR_MAX_TORQUE_NM: f32 = 3.0;

/// Left and right, in this order everywhere.
pub(crate) const LEFT: usize = 0;
/// The right wheel's index.
pub(crate) const RIGHT: usize = 1;

/// Handles of the robot's bodies in the world.
#[derive(Debug, Clone)]
pub(crate) struct Robot {
    chassis: RigidBodyHandle,
    wheels: [RigidBodyHandle; 2],
    wheel_colliders: [ColliderHandle; 2],
    joints: [ImpulseJointHandle; 2],
    wheel_friction: [f32; 2],
    chassis_from_base: Isometry3<f64>,
}

/// What the physics says about the robot after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RobotState {
    /// `world_from_base`.
    pub(crate) world_from_base: Isometry3<f64>,
    /// Linear velocity of the chassis' centre of mass (world), m/s.
    pub(crate) linvel_mps: Vector3<f64>,
    /// Angular velocity of the chassis (world), rad/s.
    pub(crate) angvel_rps: Vector3<f64>,
    /// Each wheel's rotation relative to the chassis about the axle (wrapped to ±π).
    pub(crate) wheel_angles_rad: [f64; 2],
}

impl Robot {
    /// Builds the physical robot `body` (its true wheels and its chassis; the chassis
    /// box, the caster and the masses as `[chassis]` describes them) with its base at
    /// `world_from_base` (scene frame, on the floor). The axle is the wheels' mean
    /// radius up; a wheel of another radius sits as much higher or lower on the floor.
    pub(crate) fn build(
        world: &mut World,
        body: &TrueRobot,
        world_from_base: &Isometry3<f64>,
    ) -> Self {
        let r = (body.wheel_radius_m[LEFT] + body.wheel_radius_m[RIGHT]) / 2.0;
        let half_track_m = body.wheel_separation_m / 2.0;
        let chassis_spec = &body.chassis;
        let chassis_from_base =
            Isometry3::from_parts(Translation3::new(0.0, 0.0, -r), Default::default());
        // Bodies live in the physics frame (the world's floating origin).
        let world_from_chassis = world.to_physics(world_from_base) * chassis_from_base.inverse();
        let physics = &mut world.physics;
        let r32 = r as f32;
        let d32 = half_track_m as f32;

        let chassis = physics.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(pose_to_physics(&world_from_chassis))
                .can_sleep(false),
        );
        let [hx, hy, hz] = chassis_spec.size_m.map(|v| (v / 2.0) as f32);
        let [cx, cy, cz] = chassis_spec.center_m.map(|v| v as f32);
        physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(hx, hy, hz)
                .translation(Vector::new(cx, cy, cz))
                .mass(chassis_spec.mass_kg as f32)
                .friction(0.5),
            chassis,
            &mut physics.bodies,
        );
        // Caster: touches the floor when the chassis is level (centre at caster height).
        let caster_radius = chassis_spec.caster_radius_m as f32;
        let [caster_x, caster_y] = chassis_spec.caster_xy_m.map(|v| v as f32);
        physics.colliders.insert_with_parent(
            ColliderBuilder::ball(caster_radius)
                .translation(Vector::new(caster_x, caster_y, caster_radius - r32))
                .mass(CASTER_MASS_KG)
                .friction(0.0)
                .friction_combine_rule(CoefficientCombineRule::Min),
            chassis,
            &mut physics.bodies,
        );

        let mut wheels = [RigidBodyHandle::invalid(); 2];
        let mut wheel_colliders = [ColliderHandle::invalid(); 2];
        let mut joints = [ImpulseJointHandle::invalid(); 2];
        for (i, side) in [(LEFT, 1.0_f32), (RIGHT, -1.0_f32)] {
            // A wheel of its own radius: its centre that radius above the floor.
            let radius = body.wheel_radius_m[i];
            let dz = radius - r;
            let anchor = Vector::new(0.0, side * d32, dz as f32);
            let world_from_wheel =
                world_from_chassis * Translation3::new(0.0, f64::from(side) * half_track_m, dz);
            wheels[i] = physics.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(pose_to_physics(&world_from_wheel))
                    .can_sleep(false),
            );
            wheel_colliders[i] = physics.colliders.insert_with_parent(
                ColliderBuilder::ball(radius as f32)
                    .mass(chassis_spec.wheel_mass_kg as f32)
                    .friction(0.8)
                    .friction_combine_rule(CoefficientCombineRule::Min),
                wheels[i],
                &mut physics.bodies,
            );
            let joint = RevoluteJointBuilder::new(Vector::Y)
                .local_anchor1(anchor)
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false)
                .motor_velocity(0.0, MOTOR_GAIN)
                .motor_max_force(MOTOR_MAX_TORQUE_NM);
            joints[i] = physics
                .impulse_joints
                .insert(chassis, wheels[i], joint, true);
        }
        Self {
            chassis,
            wheels,
            wheel_colliders,
            joints,
            wheel_friction: [0.8; 2],
            chassis_from_base,
        }
    }

    /// The robot's state now (scene frame).
    pub(crate) fn state(&self, world: &World) -> Option<RobotState> {
        let physics = &world.physics;
        let chassis = physics.bodies.get(self.chassis)?;
        let world_from_chassis = world.to_scene(&pose_from_physics(chassis.position()));
        let mut wheel_angles_rad = [0.0; 2];
        for i in [LEFT, RIGHT] {
            let wheel = physics.bodies.get(self.wheels[i])?;
            // The wheel's rotation relative to the chassis is about the chassis' y axis.
            let rel = rotation_from_physics(chassis.rotation().inverse() * *wheel.rotation());
            let q = rel.quaternion();
            wheel_angles_rad[i] = 2.0 * q.j.atan2(q.w);
        }
        Some(RobotState {
            world_from_base: world_from_chassis * self.chassis_from_base,
            linvel_mps: vector_from_physics(chassis.linvel()),
            angvel_rps: vector_from_physics(chassis.angvel()),
            wheel_angles_rad,
        })
    }

    /// Height of each wheel's centre, world z, m (after settling: the rolling radius
    /// above a level floor).
    pub(crate) fn wheel_heights_m(&self, world: &World) -> [f64; 2] {
        [LEFT, RIGHT].map(|i| {
            world
                .physics
                .bodies
                .get(self.wheels[i])
                .map_or(f64::NAN, |w| f64::from(w.translation().z))
        })
    }

    /// Puts the base frame `height_m` below the axle (the measured rolling radius, so
    /// the base origin sits on the floor).
    pub(crate) fn set_axle_height(&mut self, height_m: f64) {
        self.chassis_from_base =
            Isometry3::from_parts(Translation3::new(0.0, 0.0, -height_m), Default::default());
    }

    /// Sets the wheels' motor targets (rad/s about the axle, positive forward).
    pub(crate) fn set_wheel_rates(&self, world: &mut World, rates_rps: [f64; 2]) {
        for i in [LEFT, RIGHT] {
            if let Some(joint) = world.physics.impulse_joints.get_mut(self.joints[i], true) {
                joint
                    .data
                    .set_motor_velocity(JointAxis::AngX, rates_rps[i] as f32, MOTOR_GAIN);
            }
        }
    }

    /// Where each wheel touches the floor (below its centre), scene (x, y), m.
    pub(crate) fn wheel_contacts_xy(&self, world: &World) -> [[f64; 2]; 2] {
        let mut xy = [[0.0; 2]; 2];
        for i in [LEFT, RIGHT] {
            if let Some(wheel) = world.physics.bodies.get(self.wheels[i]) {
                let t = wheel.translation();
                xy[i] = world.xy_to_scene(f64::from(t.x), f64::from(t.y));
            }
        }
        xy
    }

    /// Sets each wheel's friction (the lower of wheel and floor wins); touches the
    /// collider only when the value changes.
    pub(crate) fn set_wheel_friction(&mut self, world: &mut World, friction: [f64; 2]) {
        for i in [LEFT, RIGHT] {
            let f = friction[i] as f32;
            if f != self.wheel_friction[i]
                && let Some(collider) = world.physics.colliders.get_mut(self.wheel_colliders[i])
            {
                collider.set_friction(f);
                self.wheel_friction[i] = f;
            }
        }
    }
}
