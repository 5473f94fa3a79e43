//! MCAP recordings of ROS 2 messages (`docs/formats.md`).
//!
//! [`RecordingWriter`] stores [`crate::sensor::Message`]s as CDR on the topics of
//! [`crate::sensor::Topic`], with the robot description and the simulation truth as
//! metadata records; [`RecordingReader`] streams them back in stamp order and says when
//! a file was cut short. `ros2 bag`, Foxglove, rerun and `mcap-ros2-support` read the
//! files; the CDR codec ([`cdr`]) and the schema texts ([`schemas`]) are written here by
//! hand.

pub mod cdr;
mod error;
mod messages;
mod metadata;
mod points;
mod reader;
pub mod ros;
pub mod schemas;
mod writer;

pub use cdr::CdrError;
pub use error::RecordingError;
pub use messages::{
    SUMMARY_BINS_PER_TURN, decode_message, encode_message, encode_scan_points, ros_time_to_stamp,
    stamp_to_ros_time,
};
pub use metadata::{JSON_KEY, ROBOT_METADATA, TRUTH_METADATA};
pub use points::POINT_FIELDS;
pub use reader::{RECORD_LENGTH_LIMIT, REORDER_WINDOW_NS, ReadStats, RecordingReader};
pub use writer::{CHUNK_SIZE_BYTES, CHUNK_SPAN_NS, RecordingSummary, RecordingWriter};

#[cfg(test)]
mod tests;
