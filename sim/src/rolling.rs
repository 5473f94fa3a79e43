//! The physics wheels' effective rolling radius, measured once per run in a calibration
//! roll.
//!
//! A rapier ball wheel does not advance `r` per radian: contact compliance sinks it
//! (the axle sits ≈ 0.08 mm low), the friction constraint acts between the two contact
//! surfaces, and the solver's finite iterations leave a small, speed- and side-
//! dependent creep. Measured (example scene, noise off, 240 Hz, 4 × 4 PGS): ground
//! advance per wheel radian at 0.2 m/s is 0.034956 m (left) and 0.034959 m (right),
//! 0.10–0.11 % above the axle height and 0.13 % below `r`; at 0.05 m/s 0.034946 /
//! 0.034957. Before, the encoder model used the axle height and the encoders
//! under-read the ground by 0.1 % (3.5 mm RMS cloud error over the lab's 7.7 m legs).
//!
//! So before a run the robot is built a second time on a plain floor, in a scratch
//! world with the run's step rate and solver settings, let settle, ramped to the
//! plan's speed and rolled straight for [`MEASURE_S`]: each wheel's rolling radius is
//! the advance of its centre along the chassis heading over its rotation. The encoder
//! model (`slip.rs`) maps physical wheel rotation to shaft angle by `r_eff / r`, so
//! with noise off the encoders read the ground advance; everything else the wheel
//! does (spin on a low-friction zone, the slip model's excess) still reaches them.

use ::nalgebra::{Isometry3, Translation3};
use scantwin_core::frames::wrap_angle;
use scantwin_scenes::robot::TrueRobot;
use scantwin_scenes::{Shape, Solid};

use crate::SimError;
use crate::robot::{LEFT, RIGHT, Robot};
use crate::world::{REBASE_DISTANCE_M, World};

/// Settling time before the roll, s.
const SETTLE_S: f64 = 0.5;
/// Cruise time before the measurement starts (motor and chassis transients), s.
const STEADY_S: f64 = 0.25;
/// Measured cruise, s.
pub(crate) const MEASURE_S: f64 = 1.0;
/// Linear acceleration of the ramp, m/s².
const RAMP_MPS2: f64 = 0.4;

/// Each wheel's ground advance per radian, m, rolling straight at `speed_mps` on a
/// level floor with the run's physics settings (each wheel turning at `v / r` of its
/// own true radius).
pub(crate) fn calibrate(
    body: &TrueRobot,
    rate_hz: f64,
    solver_iterations: usize,
    speed_mps: f64,
) -> Result<[f64; 2], SimError> {
    let floor = Solid {
        name: "calibration floor".to_owned(),
        shape: Shape::Room {
            min_m: [-5.0, -5.0, 0.0],
            max_m: [5.0, 5.0, 3.0],
        },
        reflectivity: 0.5,
    };
    let start_x_m = -0.5 * speed_mps * (speed_mps / RAMP_MPS2 + STEADY_S + MEASURE_S);
    let mut world = World::new(&[floor], rate_hz, solver_iterations, [start_x_m, 0.0])?;
    let start = Isometry3::from(Translation3::new(start_x_m, 0.0, 0.0));
    let robot = Robot::build(&mut world, body, &start);
    let dt = 1.0 / rate_hz;
    let steps = |s: f64| (s * rate_hz).round() as usize;
    for _ in 0..steps(SETTLE_S) {
        world.step();
    }
    let unstable = || SimError::Unstable {
        stamp_ns: 0,
        message: "the rolling-radius calibration roll diverged".to_owned(),
    };
    let mut state = robot.state(&world).ok_or_else(unstable)?;
    let mut centres = robot.wheel_contacts_xy(&world);
    let ramp_steps = steps(speed_mps / RAMP_MPS2 + STEADY_S);
    let mut advance_m = [0.0; 2];
    let mut angle_rad = [0.0; 2];
    for k in 0..ramp_steps + steps(MEASURE_S) {
        let v = (RAMP_MPS2 * (k + 1) as f64 * dt).min(speed_mps);
        let rates = body.wheel_radius_m.map(|r| v / r);
        let base = state.world_from_base.translation.vector;
        let origin = world.to_scene(&Isometry3::identity()).translation.vector;
        if (base - origin).xy().norm() > REBASE_DISTANCE_M {
            world.rebase([base.x, base.y]);
        }
        robot.set_wheel_rates(&mut world, rates);
        world.step();
        let next = robot.state(&world).ok_or_else(unstable)?;
        let next_centres = robot.wheel_contacts_xy(&world);
        if k >= ramp_steps {
            let (s, c) = next.world_from_base.rotation.euler_angles().2.sin_cos();
            for i in [LEFT, RIGHT] {
                let (dx, dy) = (
                    next_centres[i][0] - centres[i][0],
                    next_centres[i][1] - centres[i][1],
                );
                advance_m[i] += dx * c + dy * s;
                angle_rad[i] += wrap_angle(next.wheel_angles_rad[i] - state.wheel_angles_rad[i]);
            }
        }
        state = next;
        centres = next_centres;
    }
    let r = body.wheel_radius_m;
    let radius = [LEFT, RIGHT].map(|i| advance_m[i] / angle_rad[i]);
    if [LEFT, RIGHT]
        .iter()
        .all(|&i| (0.95 * r[i]..=1.05 * r[i]).contains(&radius[i]))
    {
        Ok(radius)
    } else {
        Err(SimError::Unstable {
            stamp_ns: 0,
            message: format!(
                "the calibration roll measured rolling radii {radius:?} m for r = {r:?} m"
            ),
        })
    }
}
