//! Frames of the scanner: lidar `L`, base `B`, world `W` (`docs/model.md`).

mod lidar_mount;
mod planar_pose;

pub use lidar_mount::{LidarMount, MountAngles, beam_point_in_lidar, lidar_from_laser_scan};
pub use planar_pose::{PlanarPose, wrap_angle};
