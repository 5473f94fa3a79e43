//! [`RecordingReader`]: a recording's messages, streamed, in stamp order.

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, ErrorKind, Read};
use std::path::{Path, PathBuf};

use mcap::records::{Channel, Metadata, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::error::RecordingError;
use super::messages::decode_message;
use super::metadata::{ROBOT_METADATA, TRUTH_METADATA, from_record};
use super::schemas::MESSAGE_ENCODING;
use crate::collate::{StampQueue, TopicCounts};
use crate::robot::RobotDescription;
use crate::sensor::{Message, Topic};
use crate::truth::SimulationTruth;

/// How far behind the newest log time read a message may still arrive and be put in
/// stamp order: 2 s. scantwin's writers store a scan when its revolution ends (≤ 0.2 s
/// after its stamp); the window holds ~2 s of messages (~400 KB) in memory.
pub const REORDER_WINDOW_NS: i64 = 2_000_000_000;

/// Longest top-level record (a chunk, with scantwin's writer ≤ ~300 KiB) the reader
/// accepts: a corrupt length cannot make it allocate more.
pub const RECORD_LENGTH_LIMIT: usize = 64 * 1024 * 1024;

/// What a reader has seen so far.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ReadStats {
    /// Messages yielded per topic.
    pub message_counts: BTreeMap<Topic, u64>,
    /// Messages skipped per topic name: topics scantwin does not know, and known topics
    /// on a channel of another type ([`RecordingError::UnexpectedChannel`]).
    pub skipped: BTreeMap<String, u64>,
    /// Messages yielded out of stamp order: they arrived more than
    /// [`REORDER_WINDOW_NS`] after a later-stamped one (not seen in scantwin's files).
    pub late: u64,
    /// Complete chunks read.
    pub chunks: u64,
    /// Corrupt chunks skipped.
    pub corrupt_chunks: u64,
}

impl ReadStats {
    /// Messages yielded on all topics.
    pub fn total_messages(&self) -> u64 {
        self.message_counts.values().sum()
    }

    /// Messages skipped on all topics.
    pub fn total_skipped(&self) -> u64 {
        self.skipped.values().sum()
    }
}

/// Reads a recording written by [`super::RecordingWriter`] (or any MCAP file of ROS 2 CDR
/// messages on scantwin's topics) as an iterator of `Result<Message, RecordingError>`.
///
/// - **Streaming**: the file is read front to back through a sans-IO MCAP reader; memory
///   holds one chunk and the reorder window, never the file.
/// - **Metadata**: [`RecordingReader::open`] reads up to the first chunk (or message),
///   which in scantwin's files passes the `scantwin.robot` and `scantwin.truth` records
///   written at creation. Metadata records after the first chunk are not looked for.
/// - **Order**: messages come out sorted by stamp (ties in file order, so the output is
///   deterministic) through a window of [`REORDER_WINDOW_NS`] of log time: after each
///   chunk, the pending messages stamped at least 2 s before the newest log time read so
///   far are released (all of them at the end). So a message up to 2 s late is always put
///   in order; one later than that whose chunk comes after the release is yielded at once
///   and counted in [`ReadStats::late`].
/// - **Truncation**: a file whose writer was killed ends without footer, perhaps inside a
///   chunk. The reader yields every message of every *complete* chunk (a chunk's messages
///   are released only after its CRC checks), then ends; [`RecordingReader::truncated`]
///   then says `true`. Truncation is not an error item: a killed recording is a normal
///   outcome on a robot, and its messages are good. Check `truncated()` after the loop
///   (iterate with `for m in &mut reader` or `reader.by_ref()`).
/// - **Errors** are items: a message that does not decode, a corrupt chunk, a channel of
///   the wrong type are reported and skipped, and reading goes on. Only an error that
///   leaves the rest of the file unreadable (I/O, broken record framing) ends the stream,
///   as its last item. Messages on topics scantwin does not know are skipped and counted
///   ([`ReadStats::skipped`]), without an error.
#[derive(Debug)]
pub struct RecordingReader<R: Read = BufReader<File>> {
    source: R,
    linear: LinearReaderDebug,
    state: State,
}

/// A message record's body as [`mcap::parse_record`] reads it (`None` where that fails:
/// shorter than its header), without its general-purpose parser: a chunk holds hundreds
/// of messages.
fn parse_message(body: &[u8]) -> Option<Record<'_>> {
    let (channel_id, rest) = body.split_first_chunk::<2>()?;
    let (sequence, rest) = rest.split_first_chunk::<4>()?;
    let (log_time, rest) = rest.split_first_chunk::<8>()?;
    let (publish_time, data) = rest.split_first_chunk::<8>()?;
    Some(Record::Message {
        header: mcap::records::MessageHeader {
            channel_id: u16::from_le_bytes(*channel_id),
            sequence: u32::from_le_bytes(*sequence),
            log_time: u64::from_le_bytes(*log_time),
            publish_time: u64::from_le_bytes(*publish_time),
        },
        data: std::borrow::Cow::Borrowed(data),
    })
}

/// `LinearReader` is not `Debug`.
struct LinearReaderDebug(LinearReader);

impl std::fmt::Debug for LinearReaderDebug {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LinearReader")
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum End {
    /// Footer and end magic read.
    Complete,
    /// The file ends before its footer.
    Truncated,
    /// An error left the rest unreadable.
    Failed,
}

#[derive(Debug)]
enum Route {
    Topic(Topic),
    Skip(String),
    /// `/scan` in a recording with `/scan/points`: the points are the scans, the
    /// LaserScans only their grid summary.
    Summary,
}

/// Everything but the byte source and the MCAP state machine (split so a record borrowed
/// from the latter can be handled while the former is updated).
#[derive(Debug)]
struct State {
    path: PathBuf,
    schemas: BTreeMap<u16, String>,
    /// Each channel's route, indexed by its id (looked up per message; ids are u16, so
    /// at most 65 536 slots).
    channels: Vec<Option<Route>>,
    /// Decoded messages by stamp, then file order.
    pending: StampQueue<Message>,
    errors: VecDeque<RecordingError>,
    fatal: Option<RecordingError>,
    next_seq: u64,
    /// The newest log time read, ns.
    watermark_ns: i64,
    last_yielded_ns: Option<i64>,
    robot: Option<RobotDescription>,
    truth: Option<SimulationTruth>,
    seen_record: bool,
    seen_data: bool,
    end: Option<End>,
    /// Everything but the per-topic counts, which are kept in `message_counts` (a
    /// count per message without a map look-up) until [`RecordingReader::stats`].
    stats: ReadStats,
    message_counts: TopicCounts,
    /// Whether a `/scan/points` channel was met.
    has_scan_points: bool,
    /// The zstd context for every chunk, made at the first.
    decompressor: Option<ZstdDecompressor>,
    /// The last chunk's decompressed bytes (the allocation is reused).
    chunk_buffer: Vec<u8>,
}

/// `zstd::bulk::Decompressor` is not `Debug`.
struct ZstdDecompressor(zstd::bulk::Decompressor<'static>);

impl std::fmt::Debug for ZstdDecompressor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ZstdDecompressor")
    }
}

impl RecordingReader<BufReader<File>> {
    /// Opens the recording at `path` and reads its metadata (see the type's docs).
    pub fn open(path: impl AsRef<Path>) -> Result<Self, RecordingError> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|source| RecordingError::Io {
            path: path.to_owned(),
            action: "cannot open",
            source,
        })?;
        Self::new(BufReader::with_capacity(64 * 1024, file), path)
    }
}

impl<R: Read> RecordingReader<R> {
    /// Reads a recording from `source`; `name` names it in errors.
    pub fn new(source: R, name: impl Into<PathBuf>) -> Result<Self, RecordingError> {
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT);
        let mut reader = Self {
            source,
            linear: LinearReaderDebug(LinearReader::new_with_options(options)),
            state: State {
                path: name.into(),
                schemas: BTreeMap::new(),
                channels: Vec::new(),
                pending: StampQueue::new(),
                errors: VecDeque::new(),
                fatal: None,
                next_seq: 0,
                watermark_ns: i64::MIN,
                last_yielded_ns: None,
                robot: None,
                truth: None,
                seen_record: false,
                seen_data: false,
                end: None,
                stats: ReadStats::default(),
                message_counts: TopicCounts::default(),
                has_scan_points: false,
                decompressor: None,
                chunk_buffer: Vec::new(),
            },
        };
        while reader.state.end.is_none() && !reader.state.seen_data {
            reader.advance();
        }
        if reader.state.end == Some(End::Failed)
            && let Some(fatal) = reader.state.fatal.take()
        {
            return Err(fatal);
        }
        Ok(reader)
    }

    /// The file's path (or the name given to [`RecordingReader::new`]).
    pub fn path(&self) -> &Path {
        &self.state.path
    }

    /// The robot description of the `scantwin.robot` metadata record, if the file has one.
    pub fn robot_description(&self) -> Option<RobotDescription> {
        self.state.robot
    }

    /// The simulation truth of the `scantwin.truth` metadata record (simulations only).
    pub fn truth(&self) -> Option<SimulationTruth> {
        self.state.truth.clone()
    }

    /// Whether the file ends before its footer (a killed writer, an interrupted copy).
    /// Final once the iterator has returned `None`; `true` earlier only if the cut was
    /// already met.
    pub fn truncated(&self) -> bool {
        self.state.end == Some(End::Truncated)
    }

    /// Counts of what has been read so far.
    pub fn stats(&self) -> ReadStats {
        let mut stats = self.state.stats.clone();
        stats.message_counts = Topic::ALL
            .into_iter()
            .map(|topic| (topic, self.state.message_counts.get(topic)))
            .filter(|&(_, count)| count > 0)
            .collect();
        stats
    }

    /// Reads until one more top-level record has been handled, or the file ends.
    fn advance(&mut self) {
        loop {
            match self.linear.0.next_event() {
                None => {
                    self.state.end = Some(End::Complete);
                    return;
                }
                Some(Err(error)) => {
                    self.state.on_read_error(error);
                    return;
                }
                Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                    let buf = self.linear.0.insert(need);
                    match read_some(&mut self.source, buf) {
                        Ok(read) => self.linear.0.notify_read(read),
                        Err(source) => {
                            self.state.fail(RecordingError::Io {
                                path: self.state.path.clone(),
                                action: "cannot read",
                                source,
                            });
                            return;
                        }
                    }
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    self.state.on_record(opcode, data);
                    return;
                }
            }
        }
    }
}

impl<R: Read> Iterator for RecordingReader<R> {
    type Item = Result<Message, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(error) = self.state.errors.pop_front() {
                return Some(Err(error));
            }
            let ended = self.state.end.is_some();
            if let Some(message) = self.state.pop(ended) {
                return Some(Ok(message));
            }
            if ended {
                return self.state.fatal.take().map(Err);
            }
            self.advance();
        }
    }
}

/// One `read`, retried on `Interrupted`; 0 means end of file.
fn read_some(source: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match source.read(buf) {
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            result => return result,
        }
    }
}

impl State {
    fn fail(&mut self, error: RecordingError) {
        self.fatal = Some(error);
        self.end = Some(End::Failed);
    }

    fn on_read_error(&mut self, error: mcap::McapError) {
        use mcap::McapError as E;
        match error {
            E::BadMagic | E::UnexpectedEof if !self.seen_record => {
                self.fail(RecordingError::NotMcap {
                    path: self.path.clone(),
                })
            }
            // The file ends inside a record, or between records before the footer.
            E::UnexpectedEof => self.end = Some(End::Truncated),
            // A killed writer's open chunk keeps its placeholder length, u64::MAX.
            E::RecordTooLarge {
                opcode: op::CHUNK,
                len: u64::MAX,
            } => self.end = Some(End::Truncated),
            source => self.fail(RecordingError::Mcap {
                path: self.path.clone(),
                action: "read",
                source,
            }),
        }
    }

    fn on_record(&mut self, opcode: u8, data: &[u8]) {
        self.seen_record = true;
        let record = match mcap::parse_record(opcode, data) {
            Ok(record) => record,
            Err(source) => {
                self.errors.push_back(RecordingError::Mcap {
                    path: self.path.clone(),
                    action: "read",
                    source,
                });
                return;
            }
        };
        match record {
            Record::Metadata(metadata) => self.on_metadata(&metadata),
            Record::Chunk { header, data } => {
                self.seen_data = true;
                self.on_chunk(header, &data);
            }
            record => self.on_inner_record(record),
        }
    }

    fn on_metadata(&mut self, metadata: &Metadata) {
        let bad = |reason: String| RecordingError::BadMetadata {
            path: self.path.clone(),
            name: metadata.name.clone(),
            reason,
        };
        match metadata.name.as_str() {
            ROBOT_METADATA => match from_record(metadata) {
                Ok(robot) => self.robot = Some(robot),
                Err(reason) => self.errors.push_back(bad(reason)),
            },
            TRUTH_METADATA => match from_record(metadata) {
                Ok(truth) => self.truth = Some(truth),
                Err(reason) => self.errors.push_back(bad(reason)),
            },
            _ => {}
        }
    }

    fn on_chunk(&mut self, header: mcap::records::ChunkHeader, data: &[u8]) {
        // Decode the whole chunk first: its messages count only if its CRC checks. The
        // fast path decompresses with the reader's own zstd context (one for the file,
        // not one per chunk) and reads the records in place; a chunk it does not take
        // whole (other compression, oversized, any error) goes through mcap's chunk
        // reader, which decides what is wrong with it.
        let mut buffer = std::mem::take(&mut self.chunk_buffer);
        if let Some(records) = self.chunk_fast_path(&header, data, &mut buffer) {
            self.stats.chunks += 1;
            for record in records {
                self.on_inner_record(record);
            }
            self.chunk_buffer = buffer;
            return;
        }
        self.chunk_buffer = buffer;
        let chunk_index = self.stats.chunks + self.stats.corrupt_chunks;
        let corrupt = |source| RecordingError::CorruptChunk {
            path: self.path.clone(),
            chunk_index,
            source,
        };
        let records: Result<Vec<Record<'_>>, _> =
            mcap::read::ChunkReader::new(header, data).and_then(|records| records.collect());
        match records {
            Ok(records) => {
                self.stats.chunks += 1;
                for record in records {
                    self.on_inner_record(record);
                }
            }
            Err(source) => {
                let error = corrupt(source);
                self.stats.corrupt_chunks += 1;
                self.errors.push_back(error);
            }
        }
    }

    /// The records of a chunk that decompresses (zstd or none) to its stated size, with
    /// a matching CRC, complete record framing and only schemas, channels and messages
    /// inside; `None` for anything else.
    fn chunk_fast_path<'b>(
        &mut self,
        header: &mcap::records::ChunkHeader,
        data: &'b [u8],
        buffer: &'b mut Vec<u8>,
    ) -> Option<Vec<Record<'b>>> {
        let size = usize::try_from(header.uncompressed_size)
            .ok()
            .filter(|&size| size <= RECORD_LENGTH_LIMIT)?;
        let uncompressed: &[u8] = match header.compression.as_str() {
            "" => data,
            "zstd" => {
                let decompressor = match &mut self.decompressor {
                    Some(d) => &mut d.0,
                    slot => {
                        &mut slot
                            .insert(ZstdDecompressor(zstd::bulk::Decompressor::new().ok()?))
                            .0
                    }
                };
                buffer.clear();
                buffer.reserve(size);
                decompressor.decompress_to_buffer(data, buffer).ok()?;
                buffer
            }
            _ => return None,
        };
        if uncompressed.len() != size
            || (header.uncompressed_crc != 0
                && crc32fast::hash(uncompressed) != header.uncompressed_crc)
        {
            return None;
        }
        let mut records = Vec::new();
        let mut rest = uncompressed;
        while !rest.is_empty() {
            let (&opcode, after) = rest.split_first()?;
            // A chunk holds schemas, channels and messages; anything else is left to
            // mcap's reader to judge.
            if ![op::SCHEMA, op::CHANNEL, op::MESSAGE].contains(&opcode) {
                return None;
            }
            let (length, after) = after.split_first_chunk::<8>()?;
            let length = usize::try_from(u64::from_le_bytes(*length)).ok()?;
            let (body, after) = after.split_at_checked(length)?;
            records.push(if opcode == op::MESSAGE {
                parse_message(body)?
            } else {
                mcap::parse_record(opcode, body).ok()?
            });
            rest = after;
        }
        Some(records)
    }

    fn on_inner_record(&mut self, record: Record<'_>) {
        match record {
            Record::Schema { header, .. } => {
                self.schemas.entry(header.id).or_insert(header.name);
            }
            Record::Channel(channel) => self.on_channel(channel),
            Record::Message { header, data } => {
                self.seen_data = true;
                self.on_message(header.channel_id, header.log_time, &data);
            }
            _ => {}
        }
    }

    fn on_channel(&mut self, channel: Channel) {
        // The summary section repeats the channels: the first definition stands.
        let id = usize::from(channel.id);
        if self.channels.get(id).is_some_and(Option::is_some) {
            return;
        }
        let route = match Topic::from_name(&channel.topic) {
            None => Route::Skip(channel.topic),
            Some(topic) => {
                let schema = self.schemas.get(&channel.schema_id);
                if schema.map(String::as_str) == Some(topic.schema_name())
                    && channel.message_encoding == MESSAGE_ENCODING
                {
                    Route::Topic(topic)
                } else {
                    self.errors.push_back(RecordingError::UnexpectedChannel {
                        path: self.path.clone(),
                        topic: channel.topic.clone(),
                        schema: schema.cloned().unwrap_or_default(),
                        message_encoding: channel.message_encoding.clone(),
                        expected: topic.schema_name(),
                    });
                    Route::Skip(channel.topic)
                }
            }
        };
        // With `/scan/points` present, `/scan` (met before or after) is its summary.
        let route = match route {
            Route::Topic(Topic::ScanPoints) => {
                for existing in self.channels.iter_mut().flatten() {
                    if matches!(existing, Route::Topic(Topic::Scan)) {
                        *existing = Route::Summary;
                    }
                }
                self.has_scan_points = true;
                Route::Topic(Topic::ScanPoints)
            }
            Route::Topic(Topic::Scan) if self.has_scan_points => Route::Summary,
            route => route,
        };
        if self.channels.len() <= id {
            self.channels.resize_with(id + 1, || None);
        }
        self.channels[id] = Some(route);
    }

    fn on_message(&mut self, channel_id: u16, log_time_ns: u64, data: &[u8]) {
        let log_time = i64::try_from(log_time_ns).unwrap_or(i64::MAX);
        self.watermark_ns = self.watermark_ns.max(log_time);
        match self
            .channels
            .get(usize::from(channel_id))
            .and_then(Option::as_ref)
        {
            None => self.errors.push_back(RecordingError::UnknownChannel {
                path: self.path.clone(),
                channel_id,
            }),
            Some(Route::Skip(topic)) => *self.stats.skipped.entry(topic.clone()).or_insert(0) += 1,
            Some(Route::Summary) => {}
            Some(&Route::Topic(topic)) => match decode_message(topic, data) {
                Ok(message) => {
                    self.pending
                        .push(message.stamp_ns(), self.next_seq, message);
                    self.next_seq += 1;
                }
                Err(source) => self.errors.push_back(RecordingError::Decode {
                    path: self.path.clone(),
                    topic,
                    log_time_ns,
                    source,
                }),
            },
        }
    }

    /// The earliest pending message, if it has left the reorder window (or `drain`).
    fn pop(&mut self, drain: bool) -> Option<Message> {
        let top_ns = self.pending.peek_stamp_ns()?;
        let released = self.watermark_ns.saturating_sub(REORDER_WINDOW_NS);
        if !drain && top_ns > released {
            return None;
        }
        let (stamp_ns, message) = self.pending.pop()?;
        if self.last_yielded_ns.is_some_and(|last| stamp_ns < last) {
            self.stats.late += 1;
        }
        self.last_yielded_ns = Some(
            self.last_yielded_ns
                .map_or(stamp_ns, |last| last.max(stamp_ns)),
        );
        self.message_counts.increment(message.topic());
        Some(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fast path's message parser gives what mcap's does, on every cut of a body.
    #[test]
    fn message_bodies_parse_as_mcap_parses_them() {
        let mut body = Vec::new();
        body.extend_from_slice(&7u16.to_le_bytes());
        body.extend_from_slice(&0x0102_0304u32.to_le_bytes());
        body.extend_from_slice(&1_234_567_891_011u64.to_le_bytes());
        body.extend_from_slice(&(u64::MAX - 5).to_le_bytes());
        body.extend_from_slice(b"\0\x01\0\0payload");
        for cut in 0..=body.len() {
            let fields = |record: Option<Record<'_>>| match record {
                Some(Record::Message { header, data }) => Some((header, data.into_owned())),
                Some(other) => panic!("not a message: {other:?}"),
                None => None,
            };
            let ours = fields(parse_message(&body[..cut]));
            let theirs = fields(mcap::parse_record(op::MESSAGE, &body[..cut]).ok());
            assert_eq!(ours, theirs, "cut {cut}");
        }
        let Some(Record::Message { header, data }) = parse_message(&body) else {
            panic!("not a message")
        };
        assert_eq!((header.channel_id, header.sequence), (7, 0x0102_0304));
        assert_eq!(header.publish_time, u64::MAX - 5);
        assert_eq!(&data[4..], b"payload");
    }
}
