//! One place that puts the messages of all sensors in time order before the estimator
//! (the shape of cartographer's collator).

mod collator;
mod stamp_queue;
mod topic_counts;

pub use collator::{Collator, CollatorStats, Released};
pub use stamp_queue::StampQueue;
pub use topic_counts::TopicCounts;
