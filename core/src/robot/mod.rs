//! The robot description: geometry and the sensors' figures, stored in every recording.

mod description;

pub use description::{EncoderSpec, ImuMount, ImuSpec, LidarSampling, LidarSpec, RobotDescription};
