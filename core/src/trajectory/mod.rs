//! Filtered poses over time: a store that interpolates between them, and their error
//! against ground truth.

mod stamped_point;
mod stamped_pose;
mod store;
mod trajectory_error;

pub use stamped_point::StampedPoint;
pub use stamped_pose::StampedPose;
pub use store::{PoseSegment, Trajectory, TrajectoryCursor};
pub use trajectory_error::{TrajectoryError, trajectory_error};
