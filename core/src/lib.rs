//! scantwin-core: the pure math and data of the scanner.
//!
//! # Concepts
//!
//! ```text
//!            world W (z up)
//!              │  world_from_base  A(X, Y, θ [, roll, pitch])      paper Eq. 11
//!              ▼
//!            base B (centre of motion, x forward)
//!              │  base_from_lidar  R(α, β, γ) = Rz·Ry·Rx, T1 = (l1, 0, h)
//!              ▼
//!            lidar L (scan plane = L's y–z plane, vertical)
//!                 beam (θ, ρ) → p_L = (0, ρ cos θ, ρ sin θ)        paper Eq. 1
//!
//!            p_W = A (R p_L + T1)                                   paper Eq. 14
//! ```
//!
//! Sensor messages ([`sensor`]) arrive stamped on one clock; odometry ([`odometry`])
//! and fusion turn them into a trajectory; every beam, placed with the pose at its own
//! instant, becomes a world point. Recordings ([`recording`]) are MCAP files of ROS 2
//! messages; clouds ([`cloud_io`]) are binary PLY. Nothing here touches physics,
//! serial ports, a viewer or a clock: time is passed in as `stamp_ns`.

pub mod assemble;
pub mod calibrate;
pub mod cloud_io;
pub mod collate;
pub mod density;
pub mod ekf;
pub mod frames;
pub mod lsq;
pub mod odometry;
pub mod planar_constraint;
pub mod planes;
pub mod recording;
pub mod refine;
mod rng;
pub mod robot;
pub mod sensor;
pub mod trajectory;
pub mod truth;
