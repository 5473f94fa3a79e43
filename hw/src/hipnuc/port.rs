//! The HiPNUC IMU on a serial port: [`ImuHost`] driven by [`crate::port::spawn`].

use std::io;
use std::sync::mpsc::Sender;

use super::{ImuConfig, ImuHost};
use crate::port::{self, Clock, Driver, Report, SerialConnector};

/// Opens the IMU at `path` at `baud` (115200 for the HI219) and runs its host on a
/// thread, reconnecting after losses; reports go to `reports` as device `"imu"`.
pub fn spawn_driver(
    path: &str,
    config: ImuConfig,
    baud: u32,
    clock: Clock,
    reports: Sender<Report>,
) -> io::Result<Driver<ImuHost>> {
    let connector = SerialConnector {
        path: path.to_owned(),
        baud,
    };
    let host = ImuHost::new(config, baud);
    port::spawn("imu", path.to_owned(), connector, host, clock, reports)
}
