//! The arguments of `calibrate` and `calibrate-odometry`, and of reading a ROS 2 bag.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use scantwin::bag::BagOptions;
use scantwin_core::recording::ros::BagTopics;

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The circle-drive recording: scantwin's MCAP, or a ROS 2 bag (a rosbag2 directory,
    /// an MCAP or SQLite `.db3` file; see docs/bags-and-clouds.md).
    pub recording: PathBuf,
    /// Where to write the calibration (TOML).
    #[arg(long)]
    pub out: PathBuf,
    /// Where to write the calibration report (JSON).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Where to write a rerun recording of the calibration.
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// How to read a ROS 2 bag.
    #[command(flatten)]
    pub bag: BagArgs,
}

#[derive(Debug, Args)]
pub struct CalibrateOdometryArgs {
    /// The tuples (the reference implementation's tuple format).
    pub tuples: PathBuf,
    /// Where to write the result (JSON).
    #[arg(long)]
    pub report: PathBuf,
}

/// The options of a command that reads bags (`--scan-topic`, …, `--robot`).
#[derive(Debug, Clone, Args)]
pub struct BagArgs {
    /// The bag's topics and frames.
    #[command(flatten)]
    pub topics: BagTopicArgs,
    /// The robot a ROS 2 bag was recorded with (a robot.toml, or a URDF with a
    /// robot.toml of the same name beside it): what the bag cannot say, the wheels'
    /// geometry and the sensors' figures. Required for a bag; scantwin's own recordings
    /// carry theirs.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// The URDF link of the lidar (default: the first of laser, base_scan, lidar,
    /// laser_frame).
    #[arg(long, value_name = "LINK", requires = "robot")]
    pub lidar_link: Option<String>,
}

/// The topics and frames of a ROS 2 bag.
#[derive(Debug, Clone, Args)]
pub struct BagTopicArgs {
    /// The bag's `sensor_msgs/msg/LaserScan` topic.
    #[arg(long, value_name = "TOPIC", default_value = "/scan")]
    pub scan_topic: String,
    /// The bag's `sensor_msgs/msg/Imu` topic (none in the bag: wheels only).
    #[arg(long, value_name = "TOPIC", default_value = "/imu")]
    pub imu_topic: String,
    /// The bag's `sensor_msgs/msg/JointState` topic with the wheel joints.
    #[arg(long, value_name = "TOPIC", default_value = "/joint_states")]
    pub joint_states_topic: String,
    /// The bag's `nav_msgs/msg/Odometry` topic, used when it has no joint states.
    #[arg(long, value_name = "TOPIC", default_value = "/odom")]
    pub odom_topic: String,
    /// The bag's `tf2_msgs/msg/TFMessage` topic with the sensors' mounts.
    #[arg(long, value_name = "TOPIC", default_value = "/tf_static")]
    pub tf_static_topic: String,
    /// The robot's base frame in the transforms.
    #[arg(long, value_name = "FRAME", default_value = "base_link")]
    pub base_frame: String,
    /// The left and right wheel joints of the JointState.
    #[arg(
        long,
        value_name = "LEFT,RIGHT",
        value_delimiter = ',',
        num_args = 2,
        default_values_t = ["left_wheel_joint".to_owned(), "right_wheel_joint".to_owned()]
    )]
    pub wheel_joints: Vec<String>,
}

impl BagTopicArgs {
    /// The topics and frames to read.
    pub fn topics(&self) -> anyhow::Result<BagTopics> {
        let [left, right] = self.wheel_joints.as_slice() else {
            bail!("--wheel-joints: expected LEFT,RIGHT");
        };
        Ok(BagTopics {
            scan: self.scan_topic.clone(),
            scan_points: None,
            imu: self.imu_topic.clone(),
            joint_states: self.joint_states_topic.clone(),
            odom: self.odom_topic.clone(),
            tf_static: self.tf_static_topic.clone(),
            base_frame: self.base_frame.clone(),
            wheel_joints: [left.clone(), right.clone()],
        })
    }
}

impl BagArgs {
    /// The library's options for reading a bag.
    pub fn options(&self) -> anyhow::Result<BagOptions> {
        Ok(BagOptions {
            topics: self.topics.topics()?,
            robot: self.robot.clone(),
            lidar_link: self.lidar_link.clone(),
        })
    }
}
