//! ROS 2 bags from other robots (`ros2 bag record`): a rosbag2 directory, or one of its
//! files, MCAP or SQLite (`.db3`), converted into a scantwin recording that `map` and
//! `calibrate` then read as they read their own.
//!
//! The bag is read here (MCAP through the `mcap` crate, SQLite through `rusqlite` with
//! its bundled SQLite); its messages are turned into scantwin's by core's sans-IO
//! [`BagConverter`], put in stamp order (ties in the bag's order) and written with core's
//! [`RecordingWriter`] under a staging name beside the command's output, with a robot
//! description whose lidar mount comes from `/tf_static`: the staged copy is removed
//! when the command ends, whatever way it ends ([`Staged`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use scantwin_core::frames::LidarMount;
use scantwin_core::recording::ros::{
    BagConverter, BagCounts, BagTopics, RosType, StaticTransforms, header_frame,
};
use scantwin_core::recording::{RecordingReader, RecordingWriter};
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::Message;
use serde::Serialize;

use crate::output::Staged;

/// How to read a ROS 2 bag: its topics and frames, and the robot it was recorded with.
#[derive(Debug, Clone, Default)]
pub struct BagOptions {
    /// The bag's topics and frames.
    pub topics: BagTopics,
    /// The robot a ROS 2 bag was recorded with (a robot.toml, or a URDF with a
    /// robot.toml of the same name beside it): what the bag cannot say, the wheels'
    /// geometry and the sensors' figures. Required for a bag; scantwin's own recordings
    /// carry theirs.
    pub robot: Option<PathBuf>,
    /// The URDF link of the lidar (default: the first of laser, base_scan, lidar,
    /// laser_frame).
    pub lidar_link: Option<String>,
}

/// What the conversion of a bag did (`MAP.json`'s and `CAL.json`'s `bag`).
#[derive(Debug, Clone, Serialize)]
pub struct BagReport {
    /// The bag's files, in the order read.
    pub files: Vec<PathBuf>,
    /// `mcap` or `sqlite`.
    pub storage: &'static str,
    /// Messages converted per scantwin topic.
    pub converted: BTreeMap<String, u64>,
    /// Messages skipped per bag topic (types and topics not used).
    pub skipped: BTreeMap<String, u64>,
    /// LaserScans whose `time_increment` was 0, timed from `scan_time / beams`.
    pub scans_timed_from_scan_time: u64,
    /// LaserScans whose `time_increment` and `scan_time` were 0, timed from the robot
    /// description's lidar sample rate.
    pub scans_timed_from_sample_rate: u64,
    /// The LaserScans' frame.
    pub lidar_frame: String,
    /// The lidar mount used: from the transforms, else the robot description's.
    pub lidar_mount: LidarMount,
    /// Where the mount came from: `tf_static` or `robot description`.
    pub lidar_mount_from: &'static str,
    /// The IMU's frame, when the bag has IMU messages.
    pub imu_frame: Option<String>,
    /// The wheels' source: the JointState or the Odometry topic.
    pub wheels_from: String,
}

impl BagReport {
    /// One line per note worth a warning (scans timed without their own increment).
    pub fn notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if self.scans_timed_from_scan_time > 0 {
            notes.push(format!(
                "{} LaserScans had time_increment 0: their beams were timed from scan_time / beams",
                self.scans_timed_from_scan_time
            ));
        }
        if self.scans_timed_from_sample_rate > 0 {
            notes.push(format!(
                "{} LaserScans had time_increment and scan_time 0: their beams were timed from the lidar's sample rate in the robot description",
                self.scans_timed_from_sample_rate
            ));
        }
        if self.lidar_mount_from != "tf_static" {
            notes.push(format!(
                "no transform to `{}` in the bag: the lidar mount is the robot description's",
                self.lidar_frame
            ));
        }
        notes
    }
}

/// A recording `map` or `calibrate` reads: the file given, or the staged conversion of a
/// bag (removed when dropped).
#[derive(Debug)]
pub struct Input {
    staged: Option<(Staged, BagReport)>,
    path: PathBuf,
}

impl Input {
    /// The scantwin recording to read.
    pub fn recording(&self) -> &Path {
        self.staged
            .as_ref()
            .map_or(self.path.as_path(), |(staged, _)| staged.staging())
    }

    /// What the conversion did, for a bag.
    pub fn bag(&self) -> Option<&BagReport> {
        self.staged.as_ref().map(|(_, report)| report)
    }
}

const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// The recording at `path`: a scantwin recording as it is, or a ROS 2 bag (a rosbag2
/// directory, a `.db3`, an MCAP without scantwin's robot description) converted under a
/// staging name beside `beside` (the command's output). `robot` says what the bag cannot
/// (drive geometry, sensor figures; its lidar mount when the bag has no transform).
pub fn open_input(path: &Path, options: &BagOptions, beside: &Path) -> anyhow::Result<Input> {
    let files = bag_files(path)?;
    let Some(files) = files else {
        return Ok(Input {
            staged: None,
            path: path.to_owned(),
        });
    };
    let Some(robot_path) = &options.robot else {
        bail!(
            "{}: no robot description (metadata record `scantwin.robot`): a ROS 2 bag needs --robot FILE (robot.toml or URDF)",
            path.display()
        );
    };
    let robot =
        &crate::robot_file::load_robot(robot_path, options.lidar_link.as_deref())?.description();
    let mut name = beside.file_name().unwrap_or_default().to_os_string();
    name.push(".bag.mcap");
    let staged = Staged::new(beside.with_file_name(name));
    let report = convert(&files, path, &options.topics, robot, staged.staging())?;
    Ok(Input {
        staged: Some((staged, report)),
        path: path.to_owned(),
    })
}

/// The bag's files, or `None` for a scantwin recording.
fn bag_files(path: &Path) -> anyhow::Result<Option<Vec<PathBuf>>> {
    if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .with_context(|| format!("{}: cannot read the directory", path.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension().is_some_and(|e| {
                    e.eq_ignore_ascii_case("mcap") || e.eq_ignore_ascii_case("db3")
                })
            })
            .collect();
        files.sort();
        if files.is_empty() {
            bail!(
                "{}: a directory without a .mcap or .db3 file: not a rosbag2 bag",
                path.display()
            );
        }
        return Ok(Some(files));
    }
    let mut head = [0u8; 16];
    let read = {
        use std::io::Read;
        let mut file = std::fs::File::open(path)
            .with_context(|| format!("{}: cannot open", path.display()))?;
        let mut n = 0;
        while n < head.len() {
            match file.read(&mut head[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(e) => return Err(anyhow!("{}: cannot read: {e}", path.display())),
            }
        }
        n
    };
    let head = &head[..read];
    if head.starts_with(SQLITE_MAGIC) {
        return Ok(Some(vec![path.to_owned()]));
    }
    if head.starts_with(MCAP_MAGIC) {
        // scantwin's own recordings carry the robot description; a bag does not.
        let native = RecordingReader::open(path)
            .map(|r| r.robot_description().is_some())
            .unwrap_or(true);
        return Ok((!native).then(|| vec![path.to_owned()]));
    }
    Ok(None)
}

/// One message of a bag, as stored.
struct Raw {
    topic: usize,
    data: Vec<u8>,
}

/// A bag's topics (name, type) and messages in the bag's order.
#[derive(Default)]
struct Bag {
    topics: Vec<(String, String)>,
    messages: Vec<Raw>,
}

impl Bag {
    fn topic_index(&mut self, name: &str, type_name: &str) -> usize {
        if let Some(i) = self
            .topics
            .iter()
            .position(|(n, t)| n == name && t == type_name)
        {
            return i;
        }
        self.topics.push((name.to_owned(), type_name.to_owned()));
        self.topics.len() - 1
    }

    fn type_of(&self, topic: &str) -> Option<&str> {
        self.topics
            .iter()
            .find(|(n, _)| n == topic)
            .map(|(_, t)| t.as_str())
    }

    fn count(&self, topic: &str) -> usize {
        let ids: Vec<usize> = (0..self.topics.len())
            .filter(|&i| self.topics[i].0 == topic)
            .collect();
        self.messages
            .iter()
            .filter(|m| ids.contains(&m.topic))
            .count()
    }

    fn describe_topics(&self) -> String {
        if self.topics.is_empty() {
            return "no topics".to_owned();
        }
        self.topics
            .iter()
            .map(|(n, t)| format!("{n} ({t})"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn read_mcap(&mut self, file: &Path) -> anyhow::Result<()> {
        let bytes =
            std::fs::read(file).with_context(|| format!("{}: cannot read", file.display()))?;
        let bad = |e: mcap::McapError| anyhow!("{}: cannot read as MCAP: {e}", file.display());
        for message in mcap::MessageStream::new(&bytes).map_err(bad)? {
            let message = message.map_err(bad)?;
            let channel = &message.channel;
            if channel.message_encoding != "cdr" {
                bail!(
                    "{}: topic {} is encoded `{}`: scantwin reads ROS 2 CDR",
                    file.display(),
                    channel.topic,
                    channel.message_encoding
                );
            }
            let type_name = channel
                .schema
                .as_ref()
                .map_or(String::new(), |s| s.name.clone());
            let topic = self.topic_index(&channel.topic, &type_name);
            self.messages.push(Raw {
                topic,
                data: message.data.into_owned(),
            });
        }
        Ok(())
    }

    fn read_sqlite(&mut self, file: &Path) -> anyhow::Result<()> {
        use rusqlite::{Connection, OpenFlags};
        let bad = |e: rusqlite::Error| {
            anyhow!(
                "{}: cannot read as a rosbag2 SQLite file: {}",
                file.display(),
                e.to_string().replace('\n', " ")
            )
        };
        let db = Connection::open_with_flags(
            file,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(bad)?;
        let mut ids = BTreeMap::new();
        {
            let mut topics = db
                .prepare("SELECT id, name, type, serialization_format FROM topics")
                .map_err(bad)?;
            let mut rows = topics.query([]).map_err(bad)?;
            while let Some(row) = rows.next().map_err(bad)? {
                let id: i64 = row.get(0).map_err(bad)?;
                let name: String = row.get(1).map_err(bad)?;
                let type_name: String = row.get(2).map_err(bad)?;
                let format: String = row.get(3).map_err(bad)?;
                if format != "cdr" {
                    bail!(
                        "{}: topic {name} is serialised `{format}`: scantwin reads ROS 2 CDR",
                        file.display()
                    );
                }
                ids.insert(id, self.topic_index(&name, &type_name));
            }
        }
        let mut messages = db
            .prepare("SELECT topic_id, data FROM messages ORDER BY timestamp, id")
            .map_err(bad)?;
        let mut rows = messages.query([]).map_err(bad)?;
        while let Some(row) = rows.next().map_err(bad)? {
            let id: i64 = row.get(0).map_err(bad)?;
            let data: Vec<u8> = row.get(1).map_err(bad)?;
            let topic = *ids.get(&id).ok_or_else(|| {
                anyhow!(
                    "{}: a message of topic id {id}, which the topics table lacks",
                    file.display()
                )
            })?;
            self.messages.push(Raw { topic, data });
        }
        Ok(())
    }
}

/// Reads the bag's `files`, converts and writes the recording to `out`.
fn convert(
    files: &[PathBuf],
    name: &Path,
    topics: &BagTopics,
    robot: &RobotDescription,
    out: &Path,
) -> anyhow::Result<BagReport> {
    let mut bag = Bag::default();
    let mut storage = "mcap";
    for file in files {
        let mut head = [0u8; 16];
        {
            use std::io::Read;
            let _ = std::fs::File::open(file).and_then(|mut f| f.read(&mut head));
        }
        if head.starts_with(SQLITE_MAGIC) {
            storage = "sqlite";
            bag.read_sqlite(file)?;
        } else {
            bag.read_mcap(file)?;
        }
    }
    let named = |e: &dyn std::fmt::Display| anyhow!("{}: {e}", name.display());

    // What must be there.
    let need = |topic: &str, ty: RosType| -> anyhow::Result<bool> {
        match bag.type_of(topic) {
            None => Ok(false),
            Some(t) if ty.matches(t) => Ok(bag.count(topic) > 0),
            Some(t) => Err(named(&format!(
                "topic {topic} is `{t}`, not `{}`",
                ty.name()
            ))),
        }
    };
    if !need(&topics.scan, RosType::LaserScan)? {
        return Err(named(&format!(
            "no {} messages on {} (the bag has {}): set --scan-topic",
            RosType::LaserScan.name(),
            topics.scan,
            bag.describe_topics()
        )));
    }
    let wheels_from = if need(&topics.joint_states, RosType::JointState)? {
        topics.joint_states.clone()
    } else if need(&topics.odom, RosType::Odometry)? {
        topics.odom.clone()
    } else {
        return Err(named(&format!(
            "no wheel motion: no JointState on {} nor Odometry on {} (the bag has {}): set --joint-states-topic or --odom-topic",
            topics.joint_states,
            topics.odom,
            bag.describe_topics()
        )));
    };
    // A scantwin recording's `/scan/points` beside `/scan`: the scans as measured.
    let mut topics = topics.clone();
    let points_topic = format!("{}/points", topics.scan);
    if topics.scan_points.is_none() && need(&points_topic, RosType::PointCloud2)? {
        topics.scan_points = Some(points_topic);
    }
    let topics = &topics;
    let has_imu = need(&topics.imu, RosType::Imu)?;
    let has_tf = need(&topics.tf_static, RosType::TfMessage)?;

    // The frames and the transforms.
    let first_frame = |topic: &str| -> anyhow::Result<String> {
        let message = bag
            .messages
            .iter()
            .find(|m| bag.topics[m.topic].0 == topic)
            .ok_or_else(|| named(&format!("no message on {topic}")))?;
        header_frame(&message.data).map_err(|e| named(&format!("{topic} message 0: {e}")))
    };
    let lidar_frame = first_frame(&topics.scan)?;
    let imu_frame = has_imu.then(|| first_frame(&topics.imu)).transpose()?;
    let mut transforms = StaticTransforms::default();
    if has_tf {
        for (index, message) in bag
            .messages
            .iter()
            .filter(|m| bag.topics[m.topic].0 == topics.tf_static)
            .enumerate()
        {
            transforms.add(&message.data).map_err(|e| {
                named(&format!(
                    "{} message {index} ({}): {e}",
                    topics.tf_static,
                    RosType::TfMessage.name()
                ))
            })?;
        }
    }
    let no_transform = |frame: &str| {
        named(&format!(
            "no transform from `{}` to `{frame}` on {} (it holds: {})",
            topics.base_frame,
            topics.tf_static,
            transforms.describe()
        ))
    };
    let (lidar_mount, lidar_mount_from) = if has_tf {
        let base_from_laser = transforms
            .lookup(&topics.base_frame, &lidar_frame)
            .ok_or_else(|| no_transform(&lidar_frame))?;
        (
            LidarMount::from_laser_scan_pose(&base_from_laser),
            "tf_static",
        )
    } else {
        (robot.lidar_mount, "robot description")
    };
    let base_from_imu = match &imu_frame {
        Some(frame) if has_tf => Some(
            transforms
                .lookup(&topics.base_frame, frame)
                .ok_or_else(|| no_transform(frame))?
                .rotation,
        ),
        _ => None,
    };

    // The messages, converted, in stamp order (ties in the bag's order).
    let mut robot = *robot;
    robot.lidar_mount = lidar_mount;
    let mut converter = BagConverter::new(topics.clone(), robot, base_from_imu);
    let mut messages: Vec<Message> = Vec::new();
    let mut unused: BTreeMap<String, u64> = BTreeMap::new();
    for raw in &bag.messages {
        let (topic, type_name) = &bag.topics[raw.topic];
        if *topic == topics.tf_static {
            continue;
        }
        // Odometry is read only when there are no joint states.
        if *topic == topics.odom && wheels_from != topics.odom {
            *unused.entry(topic.clone()).or_insert(0) += 1;
            continue;
        }
        if let Some(message) = converter
            .push(topic, type_name, &raw.data)
            .map_err(|e| named(&e))?
        {
            messages.push(message);
        }
    }
    drop(bag);
    messages.sort_by_key(Message::stamp_ns);
    if let Some(first) = messages.first()
        && first.stamp_ns() < 0
    {
        return Err(named(&format!(
            "{} message stamped {} ns, before 0: scantwin records stamps from 0 on",
            first.topic().name(),
            first.stamp_ns()
        )));
    }
    let mut writer = RecordingWriter::create(out, &robot, None)?;
    for message in &messages {
        writer.write(message)?;
    }
    writer.finish()?;

    let counts: &BagCounts = converter.counts();
    Ok(BagReport {
        files: files.to_vec(),
        storage,
        converted: counts
            .converted
            .iter()
            .map(|(t, n)| (t.name().to_owned(), *n))
            .collect(),
        skipped: {
            let mut skipped = counts.skipped.clone();
            skipped.extend(unused);
            skipped
        },
        scans_timed_from_scan_time: counts.scans_timed_from_scan_time,
        scans_timed_from_sample_rate: counts.scans_timed_from_sample_rate,
        lidar_frame,
        lidar_mount,
        lidar_mount_from,
        imu_frame,
        wheels_from,
    })
}
