//! scantwin-sim: a rapier3d differential-drive robot with a vertical 2D lidar, an IMU
//! and wheel encoders, producing exactly the sensor messages the real robot produces.
//!
//! # Concepts
//!
//! ```text
//!  Scene ──solids()──┬──▶ World (rapier3d, z up, fixed colliders)      world.rs
//!                    │       ▲ motor targets, wheel friction (zones)
//!                    │       │            ▼ chassis + wheel states each step
//!                    │    Robot (chassis, 2 motor wheels, caster)      robot.rs
//!                    │       │ wheel angles → shaft model (slip, scale) slip.rs
//!                    │       ▼
//!                    │    Encoders ──WheelState──▶ Controller ──(v, ω)──┘   encoders.rs,
//!                    │       │   (odometry + IMU heading, plan legs)        controller.rs
//!                    │       │ TruthPose per step (interpolated per beam / sample)
//!                    │       ├──▶ Imu ──ImuSample                            imu.rs
//!                    └──▶ LidarScene (parry shapes, ◀── Lidar ──LidarScan + BeamHits
//!                          mesh BVHs)      raycast.rs, bvh.rs                lidar.rs
//!            all of it ──▶ Message (core) ──▶ the caller's sink (e.g. RecordingWriter)
//! ```
//!
//! The robot really drives: the controller follows the scene's plan on the odometry of
//! the encoder readings it publishes (distance) and its IMU's yaw (heading), so slip,
//! scale errors and yaw drift move the true path away from the plan. Every beam is cast at its own instant from the pose interpolated
//! between the two truth poses around it, through the *true* mount (injected error);
//! the recording's robot description keeps the nominal one. All randomness comes from
//! the seed, one stream per source ([`SimConfig::without_noise`] switches it all off).
//! Physics types never leave this crate (`convert.rs` is the only bridge).

mod bench;
mod bvh;
mod config;
mod controller;
mod convert;
mod encoders;
mod error;
mod external;
mod imu;
mod lidar;
mod plan;
mod raycast;
mod rng;
mod robot;
mod rolling;
mod simulation;
mod slip;
mod summary;
mod world;
mod x4_head;

pub use bench::{BenchReport, RayBench, bench};
pub use config::{ControllerConfig, EncoderNoise, ImuNoise, LidarNoise, SimConfig, SlipEvents};
pub use error::SimError;
pub use external::PlanFollower;
pub use simulation::Simulation;
pub use summary::{SimSummary, run};
