//! A bounded reorder window over the messages of all topics.

use serde::Serialize;

use super::{StampQueue, TopicCounts};
use crate::sensor::Message;

/// What the collator did, per topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct CollatorStats {
    /// Messages pushed.
    pub pushed: TopicCounts,
    /// Messages released in time order.
    pub released: TopicCounts,
    /// Messages dropped because they arrived after a newer message had been released
    /// (older than the last released stamp).
    pub dropped_late: TopicCounts,
}

/// Puts the messages of all sensors in time order.
///
/// A message is held until a message at least `window_ns` newer has been pushed, then
/// released; messages with equal stamps leave in arrival order. A message older than
/// the last released stamp can no longer be put in order: it is dropped and counted
/// per topic in [`CollatorStats::dropped_late`], never silently. The window bounds both
/// the delay and the memory (the messages of `window_ns` of recording).
///
/// ```
/// use scantwin_core::collate::Collator;
/// use scantwin_core::sensor::{Message, WheelState};
/// let wheels = |stamp_ns| Message::Wheels(WheelState { stamp_ns, ..Default::default() });
/// let mut collator = Collator::new(10);
/// assert_eq!(collator.push(wheels(5)).count(), 0);
/// assert_eq!(collator.push(wheels(3)).count(), 0);
/// let released: Vec<i64> = collator.push(wheels(14)).map(|m| m.stamp_ns()).collect();
/// assert_eq!(released, vec![3]);
/// assert_eq!(collator.push(wheels(2)).count(), 0); // late: dropped and counted
/// assert_eq!(collator.stats().dropped_late.joint_states, 1);
/// let rest: Vec<i64> = collator.flush().map(|m| m.stamp_ns()).collect();
/// assert_eq!(rest, vec![5, 14]);
/// ```
#[derive(Debug)]
pub struct Collator {
    window_ns: i64,
    /// Held messages by stamp, then arrival.
    held: StampQueue<Message>,
    arrivals: u64,
    newest_ns: Option<i64>,
    last_released_ns: Option<i64>,
    stats: CollatorStats,
}

impl Collator {
    /// A collator with a reorder window of `window_ns` (negative is taken as zero).
    pub fn new(window_ns: i64) -> Self {
        Self {
            window_ns: window_ns.max(0),
            held: StampQueue::new(),
            arrivals: 0,
            newest_ns: None,
            last_released_ns: None,
            stats: CollatorStats::default(),
        }
    }

    /// The reorder window, ns.
    pub fn window_ns(&self) -> i64 {
        self.window_ns
    }

    /// Takes one message and returns the messages it releases, oldest first. Messages
    /// the returned iterator does not yield stay held and leave with later pushes.
    pub fn push(&mut self, message: Message) -> Released<'_> {
        let topic = message.topic();
        let stamp_ns = message.stamp_ns();
        self.stats.pushed.increment(topic);
        if self.last_released_ns.is_some_and(|last| stamp_ns < last) {
            self.stats.dropped_late.increment(topic);
        } else {
            self.newest_ns = Some(self.newest_ns.map_or(stamp_ns, |n| n.max(stamp_ns)));
            self.held.push(stamp_ns, self.arrivals, message);
            self.arrivals += 1;
        }
        let release_until_ns = self
            .newest_ns
            .map_or(i64::MIN, |n| n.saturating_sub(self.window_ns));
        Released {
            collator: self,
            release_until_ns,
        }
    }

    /// Releases every held message, oldest first (at the end of a recording).
    pub fn flush(&mut self) -> Released<'_> {
        Released {
            collator: self,
            release_until_ns: i64::MAX,
        }
    }

    /// Messages held in the window.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// The stamp of the last released message.
    pub fn last_released_ns(&self) -> Option<i64> {
        self.last_released_ns
    }

    /// What the collator did so far.
    pub fn stats(&self) -> &CollatorStats {
        &self.stats
    }

    fn pop_until(&mut self, release_until_ns: i64) -> Option<Message> {
        if self.held.peek_stamp_ns()? > release_until_ns {
            return None;
        }
        let (stamp_ns, message) = self.held.pop()?;
        self.last_released_ns = Some(stamp_ns);
        self.stats.released.increment(message.topic());
        Some(message)
    }
}

/// The messages one [`Collator::push`] or [`Collator::flush`] releases, oldest first.
#[derive(Debug)]
pub struct Released<'a> {
    collator: &'a mut Collator,
    release_until_ns: i64,
}

impl Iterator for Released<'_> {
    type Item = Message;

    fn next(&mut self) -> Option<Message> {
        self.collator.pop_until(self.release_until_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::{ImuSample, LidarScan, Topic, WheelState};
    use nalgebra::{UnitQuaternion, Vector3};

    fn wheels(stamp_ns: i64) -> Message {
        Message::Wheels(WheelState {
            stamp_ns,
            ..Default::default()
        })
    }

    fn imu(stamp_ns: i64) -> Message {
        Message::Imu(Box::new(ImuSample {
            stamp_ns,
            orientation: UnitQuaternion::identity(),
            orientation_covariance: [0.0; 9],
            angular_velocity_rps: Vector3::zeros(),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration_mps2: Vector3::zeros(),
            linear_acceleration_covariance: [0.0; 9],
        }))
    }

    fn scan(stamp_ns: i64) -> Message {
        Message::Scan(LidarScan {
            stamp_ns,
            ..Default::default()
        })
    }

    #[test]
    fn releases_in_time_order_within_the_window() {
        let mut collator = Collator::new(100);
        let mut out = Vec::new();
        // Three sensors, each in order, interleaved out of order by up to 60 ns.
        for m in [
            wheels(0),
            imu(50),
            scan(20),
            wheels(100),
            imu(60),
            scan(120),
            wheels(200),
            imu(150),
            wheels(300),
        ] {
            out.extend(collator.push(m).map(|m| (m.stamp_ns(), m.topic())));
        }
        assert_eq!(
            out,
            vec![
                (0, Topic::JointStates),
                (20, Topic::Scan),
                (50, Topic::Imu),
                (60, Topic::Imu),
                (100, Topic::JointStates),
                (120, Topic::Scan),
                (150, Topic::Imu),
                (200, Topic::JointStates),
            ]
        );
        assert_eq!(collator.held(), 1);
        let rest: Vec<i64> = collator.flush().map(|m| m.stamp_ns()).collect();
        assert_eq!(rest, vec![300]);
        let stats = collator.stats();
        assert_eq!(stats.pushed.total(), 9);
        assert_eq!(stats.released.total(), 9);
        assert_eq!(stats.dropped_late.total(), 0);
    }

    #[test]
    fn late_messages_are_dropped_and_counted_per_topic() {
        let mut collator = Collator::new(10);
        assert_eq!(collator.push(wheels(100)).count(), 0);
        // Releases 100.
        assert_eq!(collator.push(imu(115)).count(), 1);
        assert_eq!(collator.last_released_ns(), Some(100));
        // Older than the last released stamp: dropped.
        assert_eq!(collator.push(imu(99)).count(), 0);
        assert_eq!(collator.push(scan(50)).count(), 0);
        assert_eq!(collator.push(scan(40)).count(), 0);
        // Equal to the last released stamp: still in order, kept.
        assert_eq!(collator.push(wheels(100)).count(), 1);
        let stats = *collator.stats();
        assert_eq!(stats.dropped_late.imu, 1);
        assert_eq!(stats.dropped_late.scan, 2);
        assert_eq!(stats.dropped_late.joint_states, 0);
        assert_eq!(stats.pushed.total(), 6);
        let rest: Vec<i64> = collator.flush().map(|m| m.stamp_ns()).collect();
        assert_eq!(rest, vec![115]);
        assert_eq!(
            collator.stats().released.total() + collator.stats().dropped_late.total(),
            6
        );
    }

    #[test]
    fn equal_stamps_leave_in_arrival_order() {
        let mut collator = Collator::new(0);
        let mut topics = Vec::new();
        for m in [imu(5), wheels(5), scan(5)] {
            topics.extend(collator.push(m).map(|m| m.topic()));
        }
        topics.extend(collator.flush().map(|m| m.topic()));
        assert_eq!(topics, vec![Topic::Imu, Topic::JointStates, Topic::Scan]);
    }

    #[test]
    fn zero_window_passes_an_ordered_stream_straight_through() {
        let mut collator = Collator::new(0);
        for t in 0..10 {
            let released: Vec<i64> = collator.push(wheels(t)).map(|m| m.stamp_ns()).collect();
            assert_eq!(released, vec![t]);
        }
        assert_eq!(collator.held(), 0);
    }

    #[test]
    fn unconsumed_releases_stay_held() {
        let mut collator = Collator::new(0);
        collator.push(wheels(1));
        assert_eq!(collator.held(), 1);
        let released: Vec<i64> = collator.push(wheels(2)).map(|m| m.stamp_ns()).collect();
        assert_eq!(released, vec![1, 2]);
    }
}
