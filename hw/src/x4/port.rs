//! The X4 on a serial port: [`X4Host`] driven by [`crate::port::spawn`].

use std::io;
use std::sync::mpsc::Sender;

use super::{AssemblerConfig, ScanConfig, X4Host};
use crate::port::{self, Clock, Driver, Report, SerialConnector};

/// Opens the X4 at `path` at `scan.baud` (128000) and runs its host on a thread,
/// reconnecting after losses; reports go to `reports` as device `"lidar"`.
pub fn spawn_driver(
    path: &str,
    scan: ScanConfig,
    clock: Clock,
    reports: Sender<Report>,
) -> io::Result<Driver<X4Host>> {
    let connector = SerialConnector {
        path: path.to_owned(),
        baud: scan.baud,
    };
    let host = X4Host::new(scan, AssemblerConfig::default());
    port::spawn("lidar", path.to_owned(), connector, host, clock, reports)
}
