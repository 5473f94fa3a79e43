//! A counter per topic.

use serde::Serialize;

use crate::sensor::Topic;

/// One count per [`Topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct TopicCounts {
    /// `/scan`.
    pub scan: u64,
    /// `/scan/points`.
    pub scan_points: u64,
    /// `/imu`.
    pub imu: u64,
    /// `/joint_states`.
    pub joint_states: u64,
    /// `/truth/pose`.
    pub truth_pose: u64,
    /// `/truth/hits`.
    pub truth_hits: u64,
}

impl TopicCounts {
    /// The count of `topic`.
    pub fn get(&self, topic: Topic) -> u64 {
        match topic {
            Topic::Scan => self.scan,
            Topic::ScanPoints => self.scan_points,
            Topic::Imu => self.imu,
            Topic::JointStates => self.joint_states,
            Topic::TruthPose => self.truth_pose,
            Topic::TruthHits => self.truth_hits,
        }
    }

    /// Adds one to the count of `topic`.
    pub fn increment(&mut self, topic: Topic) {
        let count = match topic {
            Topic::Scan => &mut self.scan,
            Topic::ScanPoints => &mut self.scan_points,
            Topic::Imu => &mut self.imu,
            Topic::JointStates => &mut self.joint_states,
            Topic::TruthPose => &mut self.truth_pose,
            Topic::TruthHits => &mut self.truth_hits,
        };
        *count += 1;
    }

    /// The sum over all topics.
    pub fn total(&self) -> u64 {
        Topic::ALL.iter().map(|&t| self.get(t)).sum()
    }
}
