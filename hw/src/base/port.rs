//! The base board on a serial port: [`BaseHost`] driven by [`crate::port::spawn`].

use std::io;
use std::sync::mpsc::Sender;

use super::{BaseConfig, BaseHost};
use crate::port::{self, Clock, Driver, Report, SerialConnector};

/// Opens the board at `path` at `config.baud` (57600) and runs its host on a thread,
/// polling the encoders every `poll_interval_ns` and reconnecting after losses;
/// reports go to `reports` as device `"base"`. Send wheel rates (left, right, rad/s)
/// with [`Driver::send`].
pub fn spawn_driver(
    path: &str,
    config: BaseConfig,
    poll_interval_ns: i64,
    clock: Clock,
    reports: Sender<Report>,
) -> io::Result<Driver<BaseHost>> {
    let connector = SerialConnector {
        path: path.to_owned(),
        baud: config.baud,
    };
    let host = BaseHost::new(config, poll_interval_ns);
    port::spawn("base", path.to_owned(), connector, host, clock, reports)
}
