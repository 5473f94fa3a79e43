//! The serial drivers' shared half: the only code that touches a serial port.
//!
//! ```text
//!   Connect::connect ──Link (Read + Write + DTR)──► serve(): read ── stamp (Clock) ──► Device::handle_bytes
//!        ▲  backoff 0.1 → 2 s                            write ◄── Device::poll_transmit
//!        └── unplugged: BrokenPipe, EOF (Ok(0)),               timers ◄── poll_timeout / handle_timeout
//!            an I/O error, or silence past the              events ──► Report ──► the application
//!            device's limit (a streak of timeouts)
//! ```
//!
//! A [`Device`] is a sans-IO host-side state machine (quinn's shape: `handle_bytes(now)`,
//! `poll_transmit`, `poll_timeout`, `handle_timeout(now)`); [`spawn`] runs one on its
//! own thread with a reconnect loop, so an unplugged device comes back on its own and
//! the application keeps everything it already got. Stamps come from one [`Clock`]
//! shared by every driver: nanoseconds since the application's start instant, monotonic,
//! taken as a read returns.

use std::io::{self, Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use scantwin_core::sensor::Message;

/// The recording clock: ns since a start instant, monotonic.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    start: Instant,
}

impl Clock {
    /// A clock starting now.
    // The drivers own the clock (clippy.toml): this is where host time enters.
    #[allow(clippy::disallowed_methods)]
    pub fn start() -> Self {
        Self {
            start: Instant::now(),
        }
    }

    /// Nanoseconds since the start.
    // The drivers own the clock (clippy.toml): this is where host time enters.
    #[allow(clippy::disallowed_methods)]
    pub fn now_ns(&self) -> i64 {
        i64::try_from(self.start.elapsed().as_nanos()).unwrap_or(i64::MAX)
    }

    /// Sleeps until `deadline_ns` (at most `max`), or not at all if it has passed.
    // Drivers and emulators pace real time (clippy.toml).
    #[allow(clippy::disallowed_methods)]
    pub fn sleep_until(&self, deadline_ns: i64, max: Duration) {
        let left = deadline_ns.saturating_sub(self.now_ns());
        if left > 0 {
            let d = Duration::from_nanos(left as u64).min(max);
            std::thread::sleep(d);
        }
    }
}

/// What a device state machine asks the port to do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Transmit {
    /// Send these bytes.
    Bytes(Vec<u8>),
    /// Set the DTR line (the X4's motor follows it).
    Dtr(bool),
}

/// What a driver tells the application.
// Messages dominate the stream and move by value, as core's `Message` does.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A decoded sensor message, stamped on the [`Clock`].
    Message(Message),
    /// The port is open.
    Connected,
    /// The port was lost (unplugged, I/O error, silence); the driver tries again.
    Disconnected {
        /// Why.
        reason: String,
    },
    /// The port could not be opened (reported once per streak of failures).
    ConnectFailed {
        /// Why.
        reason: String,
    },
    /// Something the operator should know (a missing health reply, a degraded lidar,
    /// decode errors).
    Warning(String),
    /// Something worth a line in the log (device info).
    Info(String),
}

/// An [`Event`] and the driver it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The device (`"lidar"`, `"imu"`, `"base"`).
    pub device: &'static str,
    /// The port (path).
    pub port: String,
    /// What happened.
    pub event: Event,
}

/// A host-side device state machine, sans-IO.
pub trait Device: Send + 'static {
    /// What the application may tell the device (the base board's wheel targets).
    type Input: Send + 'static;
    /// The port was (re)opened at `now_ns`: start over (queue the start commands).
    fn on_connect(&mut self, now_ns: i64);
    /// The application stops: queue the goodbye (stop scan, stop motors).
    fn on_stop(&mut self, now_ns: i64);
    /// Input from the application.
    fn handle_input(&mut self, now_ns: i64, input: Self::Input);
    /// Bytes received; `now_ns` is when the read returned (the last byte's arrival).
    fn handle_bytes(&mut self, now_ns: i64, bytes: &[u8]);
    /// The next thing to send, if any.
    fn poll_transmit(&mut self) -> Option<Transmit>;
    /// When [`Device::handle_timeout`] wants to run next.
    fn poll_timeout(&self) -> Option<i64>;
    /// Runs the timers due at `now_ns`.
    fn handle_timeout(&mut self, now_ns: i64);
    /// The next event for the application, if any.
    fn poll_event(&mut self) -> Option<Event>;
    /// How long the port may stay silent before it counts as lost, ns.
    fn silence_limit_ns(&self) -> i64;
}

/// A serial link: bytes both ways and the DTR line.
pub trait Link: Read + Write {
    /// Sets DTR. Links without modem lines (a pty) fail; drivers go on.
    fn set_dtr(&mut self, on: bool) -> io::Result<()>;
}

impl Link for serialport::TTYPort {
    fn set_dtr(&mut self, on: bool) -> io::Result<()> {
        serialport::SerialPort::write_data_terminal_ready(self, on).map_err(io::Error::from)
    }
}

/// Any `Read + Write` as a link without modem lines (tests, pipes).
#[derive(Debug)]
pub struct NoModemLines<T>(pub T);

impl<T: Read> Read for NoModemLines<T> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

impl<T: Write> Write for NoModemLines<T> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

impl<T: Read + Write> Link for NoModemLines<T> {
    fn set_dtr(&mut self, _on: bool) -> io::Result<()> {
        Ok(())
    }
}

/// Opens a link; called again after every loss.
pub trait Connect: Send + 'static {
    /// The link type.
    type Link: Link;
    /// Opens the link (its reads must time out after a few ms, so timers run).
    fn connect(&mut self) -> io::Result<Self::Link>;
}

impl<F, L> Connect for F
where
    F: FnMut() -> io::Result<L> + Send + 'static,
    L: Link,
{
    type Link = L;
    fn connect(&mut self) -> io::Result<L> {
        self()
    }
}

/// Read timeout of the serial ports: the loop's granularity for timers.
pub const READ_TIMEOUT: Duration = Duration::from_millis(5);

/// Opens a serial port by path at a baud rate (8N1, no flow control), raw, with
/// [`READ_TIMEOUT`], and drops whatever was received before.
#[derive(Debug, Clone)]
pub struct SerialConnector {
    /// The device path (`/dev/ttyUSB0`, a pty link).
    pub path: String,
    /// The baud rate.
    pub baud: u32,
}

impl Connect for SerialConnector {
    type Link = serialport::TTYPort;
    fn connect(&mut self) -> io::Result<serialport::TTYPort> {
        let port = serialport::new(&self.path, self.baud)
            .timeout(READ_TIMEOUT)
            .open_native()?;
        serialport::SerialPort::clear(&port, serialport::ClearBuffer::Input)?;
        Ok(port)
    }
}

/// Reconnect backoff: first retry after this long, doubling.
pub const BACKOFF_MIN: Duration = Duration::from_millis(100);
/// Reconnect backoff: at most this long between tries.
pub const BACKOFF_MAX: Duration = Duration::from_secs(2);

/// A running driver: its thread, its stop flag and its input channel.
#[derive(Debug)]
pub struct Driver<D: Device> {
    stop: Arc<AtomicBool>,
    input: Sender<D::Input>,
    thread: Option<JoinHandle<D>>,
}

impl<D: Device> Driver<D> {
    /// Sends input to the device (ignored once the driver has ended).
    pub fn send(&self, input: D::Input) {
        let _ = self.input.send(input);
    }

    /// Asks the driver to stop (it sends the device's goodbye first), waits for it and
    /// hands back the device state machine (for its counters); `None` if it panicked.
    pub fn stop(mut self) -> Option<D> {
        self.stop.store(true, Ordering::SeqCst);
        self.thread.take().and_then(|t| t.join().ok())
    }
}

impl<D: Device> Drop for Driver<D> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Runs `device` on `port` (opened by `connector`) on its own thread, reconnecting
/// with backoff; every event goes to `reports`.
pub fn spawn<C: Connect, D: Device>(
    device_name: &'static str,
    port: String,
    mut connector: C,
    mut device: D,
    clock: Clock,
    reports: Sender<Report>,
) -> io::Result<Driver<D>> {
    let stop = Arc::new(AtomicBool::new(false));
    let (input, inputs) = mpsc::channel();
    let flag = Arc::clone(&stop);
    let thread = std::thread::Builder::new()
        .name(format!("driver-{device_name}"))
        .spawn(move || {
            let send = |event| {
                let _ = reports.send(Report {
                    device: device_name,
                    port: port.clone(),
                    event,
                });
            };
            let mut backoff = BACKOFF_MIN;
            let mut failing = false;
            while !flag.load(Ordering::SeqCst) {
                match connector.connect() {
                    Ok(mut link) => {
                        failing = false;
                        backoff = BACKOFF_MIN;
                        send(Event::Connected);
                        let end = serve(&mut link, &mut device, &clock, &flag, &inputs, &send);
                        drop(link);
                        match end {
                            End::Stopped => return device,
                            End::Lost(reason) => send(Event::Disconnected { reason }),
                        }
                    }
                    Err(e) => {
                        if !failing {
                            send(Event::ConnectFailed {
                                reason: e.to_string(),
                            });
                        }
                        failing = true;
                    }
                }
                // Wait out the backoff in short slices, so a stop is quick.
                let until = clock.now_ns() + backoff.as_nanos() as i64;
                while !flag.load(Ordering::SeqCst) && clock.now_ns() < until {
                    clock.sleep_until(until, Duration::from_millis(20));
                }
                backoff = (backoff * 2).min(BACKOFF_MAX);
            }
            device
        })?;
    Ok(Driver {
        stop,
        input,
        thread: Some(thread),
    })
}

/// How [`serve`] ended.
enum End {
    Stopped,
    Lost(String),
}

/// Serves one connection until it is lost or the driver stops.
fn serve<L: Link, D: Device>(
    link: &mut L,
    device: &mut D,
    clock: &Clock,
    stop: &AtomicBool,
    inputs: &Receiver<D::Input>,
    send: &impl Fn(Event),
) -> End {
    let mut buf = vec![0u8; 4096];
    let mut last_rx_ns = clock.now_ns();
    device.on_connect(last_rx_ns);
    let mut dtr_warned = false;
    loop {
        let stopping = stop.load(Ordering::SeqCst);
        if stopping {
            device.on_stop(clock.now_ns());
        }
        while let Ok(input) = inputs.try_recv() {
            device.handle_input(clock.now_ns(), input);
        }
        while let Some(t) = device.poll_transmit() {
            match t {
                Transmit::Bytes(bytes) => {
                    if let Err(e) = link.write_all(&bytes).and_then(|()| link.flush()) {
                        if e.kind() != io::ErrorKind::TimedOut {
                            return End::Lost(format!("write failed: {e}"));
                        }
                        send(Event::Warning(format!("write timed out: {e}")));
                    }
                }
                Transmit::Dtr(on) => {
                    if let Err(e) = link.set_dtr(on)
                        && !dtr_warned
                    {
                        // A pty has no modem lines; a real port that refuses DTR leaves
                        // the X4's motor as it is.
                        dtr_warned = true;
                        send(Event::Info(format!("cannot set DTR: {e}")));
                    }
                }
            }
        }
        while let Some(event) = device.poll_event() {
            send(event);
        }
        if stopping {
            return End::Stopped;
        }
        match link.read(&mut buf) {
            Ok(0) => return End::Lost("end of file (unplugged?)".to_owned()),
            Ok(n) => {
                let now = clock.now_ns();
                last_rx_ns = now;
                device.handle_bytes(now, &buf[..n]);
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) => {}
            Err(e) => return End::Lost(format!("read failed: {e}")),
        }
        let now = clock.now_ns();
        if device.poll_timeout().is_some_and(|t| t <= now) {
            device.handle_timeout(now);
        }
        let silent_ns = now - last_rx_ns;
        if silent_ns > device.silence_limit_ns() {
            return End::Lost(format!("no bytes for {:.1} s", silent_ns as f64 * 1e-9));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::{BaseConfig, BaseHost};
    use std::collections::VecDeque;
    use std::sync::Mutex;

    /// A scripted link: each read gives the next chunk, then end of file (an unplug).
    struct Scripted {
        chunks: VecDeque<Vec<u8>>,
        written: Arc<Mutex<Vec<u8>>>,
    }

    impl Read for Scripted {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            match self.chunks.pop_front() {
                Some(c) => {
                    buf[..c.len()].copy_from_slice(&c);
                    Ok(c.len())
                }
                None => Ok(0),
            }
        }
    }

    impl Write for Scripted {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            self.written.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn an_eof_is_an_unplug_and_the_driver_connects_again() {
        let written = Arc::new(Mutex::new(Vec::new()));
        let log = Arc::clone(&written);
        let mut opened = 0;
        let connector = move || {
            opened += 1;
            if opened > 2 {
                return Err(io::Error::new(io::ErrorKind::NotFound, "gone"));
            }
            Ok(NoModemLines(Scripted {
                chunks: VecDeque::from([b"10 20\r\n".to_vec()]),
                written: Arc::clone(&log),
            }))
        };
        let (tx, rx) = mpsc::channel();
        let host = BaseHost::new(BaseConfig::default(), 20_000_000);
        let driver = spawn("base", "fake".into(), connector, host, Clock::start(), tx).unwrap();
        let mut events = Vec::new();
        while events.len() < 7 {
            let r = rx.recv_timeout(Duration::from_secs(5)).unwrap();
            events.push(r.event);
        }
        driver.stop();
        assert_eq!(events[0], Event::Connected);
        assert!(matches!(events[1], Event::Message(Message::Wheels(_))));
        assert!(
            matches!(&events[2], Event::Disconnected { reason } if reason.contains("end of file"))
        );
        assert_eq!(events[3], Event::Connected);
        assert!(matches!(events[4], Event::Message(Message::Wheels(_))));
        assert!(matches!(&events[5], Event::Disconnected { .. }));
        assert!(
            matches!(&events[6], Event::ConnectFailed { .. }),
            "{events:?}"
        );
        // The host polled the encoders on both connections.
        assert!(written.lock().unwrap().starts_with(b"e\r"));
    }
}
