//! [`RecordingWriter`]: messages into an MCAP file of ROS 2 CDR messages.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};

use super::error::RecordingError;
use super::messages::{encode_message, encode_scan_points};
use super::metadata::{ROBOT_METADATA, TRUTH_METADATA, to_record};
use super::schemas::{MESSAGE_ENCODING, PROFILE, SCHEMA_ENCODING, schema_text};
use crate::robot::RobotDescription;
use crate::sensor::{Message, Topic};
use crate::truth::SimulationTruth;

/// Target uncompressed size of a chunk: 256 KiB. With [`CHUNK_SPAN_NS`] it bounds what a
/// killed writer loses and what a reader holds in memory per chunk.
pub const CHUNK_SIZE_BYTES: u64 = 256 * 1024;

/// A chunk is closed, and the file flushed, once it spans 1 s of stamps: a writer killed
/// at any moment loses at most about the last second of messages (or the last 256 KiB,
/// whichever is less). A simulated recording (~180 KB/s with truth) and a robot's
/// (~60 KB/s) both close chunks on time rather than on size.
pub const CHUNK_SPAN_NS: i64 = 1_000_000_000;

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecordingSummary {
    /// Messages written per topic (topics with none are absent).
    pub message_counts: BTreeMap<Topic, u64>,
    /// The earliest stamp written, ns.
    pub first_stamp_ns: Option<i64>,
    /// The latest stamp written, ns.
    pub last_stamp_ns: Option<i64>,
}

impl RecordingSummary {
    /// Messages written on all topics.
    pub fn total_messages(&self) -> u64 {
        self.message_counts.values().sum()
    }

    /// Messages written on `topic`.
    pub fn count(&self, topic: Topic) -> u64 {
        self.message_counts.get(&topic).copied().unwrap_or(0)
    }
}

/// Writes [`Message`]s to an MCAP recording (`docs/formats.md`).
///
/// - profile `ros2`; one channel per [`Topic`], message encoding `cdr`, schema encoding
///   `ros2msg` ([`super::schemas`]); a channel is added when its first message comes, so
///   a robot's recording has no `/truth/*` channels;
/// - `log_time = publish_time = stamp_ns` (negative stamps are rejected), sequence = the
///   message's index on its channel; messages are stored in the order written (the
///   reader restores stamp order, see [`super::RecordingReader`]);
/// - metadata records `scantwin.robot` and (simulations) `scantwin.truth` hold the JSON of
///   the robot description and the truth; they are written and flushed at creation;
/// - zstd-compressed chunks of at most [`CHUNK_SIZE_BYTES`] or [`CHUNK_SPAN_NS`] of
///   stamps, compressed on this thread so the bytes do not depend on the machine's core
///   count (same messages → byte-identical file).
///
/// [`RecordingWriter::finish`] writes the summary and footer. A writer dropped without
/// `finish` (an error path, a panic) closes its open chunk but writes no footer: the file
/// reads back like one whose writer was killed, reported as truncated, never as complete.
///
/// ```
/// use std::io::Cursor;
/// use scantwin_core::recording::{RecordingReader, RecordingWriter};
/// use scantwin_core::robot::RobotDescription;
/// use scantwin_core::sensor::{Message, Topic, WheelState};
///
/// let robot = RobotDescription::default();
/// let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), "demo.mcap", &robot, None)?;
/// let wheels = WheelState { stamp_ns: 20_000_000, left_rate_rps: 5.7, ..Default::default() };
/// writer.write(&Message::Wheels(wheels))?;
/// let (summary, sink) = writer.finish_into_inner()?;
/// assert_eq!(summary.count(Topic::JointStates), 1);
///
/// let mut reader = RecordingReader::new(Cursor::new(sink.into_inner()), "demo.mcap")?;
/// assert_eq!(reader.robot_description(), Some(robot));
/// let messages = reader.by_ref().collect::<Result<Vec<_>, _>>()?;
/// assert_eq!(messages, [Message::Wheels(wheels)]);
/// assert!(!reader.truncated());
/// # Ok::<(), scantwin_core::recording::RecordingError>(())
/// ```
pub struct RecordingWriter<W: Write + Seek = BufWriter<File>> {
    /// `None` once finished or dropped.
    mcap: Option<mcap::Writer<W>>,
    path: PathBuf,
    channels: BTreeMap<Topic, u16>,
    summary: RecordingSummary,
    /// Earliest stamp in the chunk being written (if any was written since the last flush).
    chunk_start_ns: Option<i64>,
}

impl<W: Write + Seek> std::fmt::Debug for RecordingWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingWriter")
            .field("path", &self.path)
            .field("finished", &self.mcap.is_none())
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}

impl RecordingWriter<BufWriter<File>> {
    /// Creates (or truncates) the file at `path` and writes the header and metadata.
    pub fn create(
        path: impl AsRef<Path>,
        robot: &RobotDescription,
        truth: Option<&SimulationTruth>,
    ) -> Result<Self, RecordingError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| RecordingError::Io {
            path: path.to_owned(),
            action: "cannot create",
            source,
        })?;
        Self::new(
            BufWriter::with_capacity(64 * 1024, file),
            path,
            robot,
            truth,
        )
    }
}

impl<W: Write + Seek> RecordingWriter<W> {
    /// Starts a recording in `sink`; `name` names it in errors (a path, or e.g. `"<memory>"`).
    pub fn new(
        sink: W,
        name: impl Into<PathBuf>,
        robot: &RobotDescription,
        truth: Option<&SimulationTruth>,
    ) -> Result<Self, RecordingError> {
        let path = name.into();
        let options = WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("scantwin-core ", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE_BYTES));
        let mcap = options
            .create(sink)
            .map_err(|source| mcap_error(&path, source))?;
        let mut writer = Self {
            mcap: Some(mcap),
            path,
            channels: BTreeMap::new(),
            summary: RecordingSummary::default(),
            chunk_start_ns: None,
        };
        writer.write_metadata(ROBOT_METADATA, robot)?;
        if let Some(truth) = truth {
            writer.write_metadata(TRUTH_METADATA, truth)?;
        }
        writer.flush()?;
        Ok(writer)
    }

    /// The file's path (or the name given to [`RecordingWriter::new`]).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What has been written so far.
    pub fn summary(&self) -> &RecordingSummary {
        &self.summary
    }

    fn mcap(&mut self) -> Result<&mut mcap::Writer<W>, RecordingError> {
        // Only `finish` and `drop` take the writer, and both consume `self`: `None` cannot
        // be seen here, but an error is cheaper to reason about than a panic.
        match &mut self.mcap {
            Some(mcap) => Ok(mcap),
            None => Err(RecordingError::Mcap {
                path: self.path.clone(),
                action: "write",
                source: mcap::McapError::AttemptedWriteAfterFailure,
            }),
        }
    }

    fn write_metadata<T: serde::Serialize>(
        &mut self,
        name: &str,
        value: &T,
    ) -> Result<(), RecordingError> {
        let record = to_record(name, value).map_err(|e| RecordingError::BadMetadata {
            path: self.path.clone(),
            name: name.to_owned(),
            reason: e.to_string(),
        })?;
        let result = self.mcap()?.write_metadata(&record);
        result.map_err(|source| mcap_error(&self.path, source))
    }

    fn channel(&mut self, topic: Topic) -> Result<u16, RecordingError> {
        if let Some(&id) = self.channels.get(&topic) {
            return Ok(id);
        }
        let mcap = self.mcap()?;
        let result = mcap
            .add_schema(
                topic.schema_name(),
                SCHEMA_ENCODING,
                schema_text(topic).as_bytes(),
            )
            .and_then(|schema_id| {
                mcap.add_channel(schema_id, topic.name(), MESSAGE_ENCODING, &BTreeMap::new())
            });
        let id = result.map_err(|source| mcap_error(&self.path, source))?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    /// Appends one message. A scan of samples at their own angles goes to
    /// [`Topic::ScanPoints`] first, then its grid summary to [`Topic::Scan`]: the points'
    /// channel is defined before any `/scan` message, so a streaming reader knows to
    /// read the points before it meets a scan.
    pub fn write(&mut self, message: &Message) -> Result<(), RecordingError> {
        let topic = message.topic();
        let stamp_ns = message.stamp_ns();
        let Ok(log_time) = u64::try_from(stamp_ns) else {
            return Err(RecordingError::NegativeStamp {
                path: self.path.clone(),
                topic,
                stamp_ns,
            });
        };
        if let Message::Scan(scan) = message
            && scan.has_sample_angles()
        {
            let data = encode_scan_points(scan).map_err(|source| RecordingError::Encode {
                path: self.path.clone(),
                topic: Topic::ScanPoints,
                source,
            })?;
            self.write_record(Topic::ScanPoints, stamp_ns, log_time, &data)?;
        }
        let data = encode_message(message).map_err(|source| RecordingError::Encode {
            path: self.path.clone(),
            topic,
            source,
        })?;
        self.write_record(topic, stamp_ns, log_time, &data)
    }

    /// Appends the CDR bytes of one message on `topic` (`log_time` is `stamp_ns`).
    fn write_record(
        &mut self,
        topic: Topic,
        stamp_ns: i64,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordingError> {
        let channel_id = self.channel(topic)?;

        if let Some(start) = self.chunk_start_ns
            && stamp_ns.saturating_sub(start) >= CHUNK_SPAN_NS
        {
            self.flush()?;
        }
        self.chunk_start_ns = Some(self.chunk_start_ns.map_or(stamp_ns, |s| s.min(stamp_ns)));

        let count = self.summary.message_counts.entry(topic).or_insert(0);
        let header = MessageHeader {
            channel_id,
            sequence: *count as u32,
            log_time,
            publish_time: log_time,
        };
        let result = self.mcap()?.write_to_known_channel(&header, data);
        result.map_err(|source| mcap_error(&self.path, source))?;

        *self.summary.message_counts.entry(topic).or_insert(0) += 1;
        let s = &mut self.summary;
        s.first_stamp_ns = Some(s.first_stamp_ns.map_or(stamp_ns, |f| f.min(stamp_ns)));
        s.last_stamp_ns = Some(s.last_stamp_ns.map_or(stamp_ns, |l| l.max(stamp_ns)));
        Ok(())
    }

    /// Closes the open chunk and flushes the sink: everything written so far survives a
    /// kill. [`RecordingWriter::write`] does this on its own every [`CHUNK_SPAN_NS`].
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.chunk_start_ns = None;
        let result = self.mcap()?.flush();
        result.map_err(|source| mcap_error(&self.path, source))
    }

    /// Writes the summary section and footer, flushes, and returns what was written.
    pub fn finish(self) -> Result<RecordingSummary, RecordingError> {
        self.finish_into_inner().map(|(summary, _)| summary)
    }

    /// Like [`RecordingWriter::finish`], and hands back the sink (e.g. a `Cursor<Vec<u8>>`).
    pub fn finish_into_inner(mut self) -> Result<(RecordingSummary, W), RecordingError> {
        let Some(mut mcap) = self.mcap.take() else {
            return Err(RecordingError::Mcap {
                path: self.path.clone(),
                action: "finish",
                source: mcap::McapError::AttemptedWriteAfterFailure,
            });
        };
        mcap.finish()
            .map_err(|source| mcap_error(&self.path, source))?;
        let mut sink = mcap.into_inner();
        sink.flush().map_err(|source| RecordingError::Io {
            path: self.path.clone(),
            action: "cannot write",
            source,
        })?;
        Ok((std::mem::take(&mut self.summary), sink))
    }
}

impl<W: Write + Seek> Drop for RecordingWriter<W> {
    /// Not finished: close the open chunk so no message is lost, but write no footer, so
    /// the file reads as truncated (`mcap::Writer`'s own drop would finish it).
    fn drop(&mut self) {
        if let Some(mut mcap) = self.mcap.take() {
            // Best effort: nothing can report an error from drop.
            let _ = mcap.flush();
            let mut sink = mcap.into_inner();
            let _ = sink.flush();
        }
    }
}

fn mcap_error(path: &Path, source: mcap::McapError) -> RecordingError {
    match source {
        mcap::McapError::Io(source) => RecordingError::Io {
            path: path.to_owned(),
            action: "cannot write",
            source,
        },
        source => RecordingError::Mcap {
            path: path.to_owned(),
            action: "write",
            source,
        },
    }
}
