//! The host side of the HiPNUC link, sans-IO ([`crate::port::Device`]): the IMU streams
//! frames unasked; each becomes an [`ImuSample`] stamped with the time it was sampled,
//! taken as the arrival of its last byte less its wire time at the baud rate (the
//! device sends a frame as soon as it has it).
//!
//! [`ImuSample`]: scantwin_core::sensor::ImuSample

use std::collections::VecDeque;

use scantwin_core::sensor::Message;

use super::{Decoder, HEADER_LEN, ImuConfig};
use crate::port::{Device, Event, Transmit};

/// Decode errors reported per connection before they are only counted.
const ERRORS_REPORTED: u64 = 5;

/// Counters of the IMU host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ImuHostCounters {
    /// Connections (1 + reconnects).
    pub connections: u64,
    /// Samples converted.
    pub samples: u64,
    /// Frames that decoded but could not be converted (missing quantities).
    pub unconvertible: u64,
    /// Decode errors.
    pub decode_errors: u64,
}

/// The HiPNUC host state machine.
#[derive(Debug)]
pub struct ImuHost {
    config: ImuConfig,
    baud: u32,
    decoder: Decoder,
    events: VecDeque<Event>,
    errors_this_connection: u64,
    counters: ImuHostCounters,
}

impl ImuHost {
    /// Silence that counts as an unplugged IMU, ns (it streams at 100 Hz).
    pub const SILENCE_LIMIT_NS: i64 = 1_000_000_000;

    /// A host converting with `config`, the link at `baud`.
    pub fn new(config: ImuConfig, baud: u32) -> Self {
        Self {
            config,
            baud,
            decoder: Decoder::new(),
            events: VecDeque::new(),
            errors_this_connection: 0,
            counters: ImuHostCounters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> ImuHostCounters {
        self.counters
    }

    fn warn(&mut self, text: String) {
        self.errors_this_connection += 1;
        if self.errors_this_connection <= ERRORS_REPORTED {
            self.events.push_back(Event::Warning(text));
        }
    }
}

impl Device for ImuHost {
    type Input = ();

    fn on_connect(&mut self, _now_ns: i64) {
        self.counters.connections += 1;
        self.decoder.clear();
        self.errors_this_connection = 0;
    }

    fn on_stop(&mut self, _now_ns: i64) {}

    fn handle_input(&mut self, _now_ns: i64, _input: ()) {}

    fn handle_bytes(&mut self, now_ns: i64, bytes: &[u8]) {
        self.decoder.push(bytes);
        let byte_ns = 1e10 / f64::from(self.baud.max(1));
        while let Some(item) = self.decoder.next() {
            match item {
                Ok(frame) => {
                    let after = self.decoder.pending_len() + HEADER_LEN + frame.payload_len();
                    let stamp_ns = now_ns - (after as f64 * byte_ns).round() as i64;
                    match self.config.to_imu_sample(stamp_ns, &frame.reading()) {
                        Ok(sample) => {
                            self.counters.samples += 1;
                            self.events
                                .push_back(Event::Message(Message::Imu(Box::new(sample))));
                        }
                        Err(e) => {
                            self.counters.unconvertible += 1;
                            self.warn(format!("imu frame: {e}"));
                        }
                    }
                }
                Err(e) => {
                    self.counters.decode_errors += 1;
                    self.warn(format!("imu stream: {e}"));
                }
            }
        }
    }

    fn poll_transmit(&mut self) -> Option<Transmit> {
        None
    }

    fn poll_timeout(&self) -> Option<i64> {
        None
    }

    fn handle_timeout(&mut self, _now_ns: i64) {}

    fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    fn silence_limit_ns(&self) -> i64 {
        Self::SILENCE_LIMIT_NS
    }
}
