//! The device side `record` and `live` share: the arguments checked before anything is
//! opened or written, one driver thread per device (hw's serial drivers: stamping on one
//! clock, health query, reconnect after an unplug), `--drive`'s plan follower, the stop
//! conditions (SIGINT / SIGTERM, `--duration`, the plan done), the recording written as
//! messages come, and the closing summary.
//!
//! `--drive` follows a scene's plan on the base board with the simulator's own plan
//! follower, fed with the measured odometry and, with an IMU, its heading. Stopping
//! stops the motors first, then the lidar, and hands on what the drivers still had.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::Duration;

use anyhow::{Context, bail};
use scantwin_core::recording::{RecordingSummary, RecordingWriter};
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{Message, Topic};
use scantwin_hw::port::{Clock, Driver, Event, Report};
use scantwin_hw::{base, hipnuc, x4};
use scantwin_scenes::Scene;
use scantwin_sim::{ControllerConfig, PlanFollower};
use tracing::{info, warn};

use crate::cli::DeviceArgs;
use scantwin::robot_file::resolve_robot;

/// Wall time between forced chunk flushes of the recording, ns.
const FLUSH_EVERY_NS: i64 = 1_000_000_000;
/// Time recorded after a `--drive` plan is done (without `--duration`), ns.
const DRIVE_TAIL_NS: i64 = 1_000_000_000;
/// Longest wait for a driver's report before the caller gets [`Poll::Idle`].
const POLL_WAIT: Duration = Duration::from_millis(50);

/// The devices' arguments, checked; nothing opened yet.
#[derive(Debug)]
pub struct Devices {
    lidar: String,
    imu: Option<String>,
    base: Option<String>,
    end_ns: Option<i64>,
    follower: Option<PlanFollower>,
    robot: RobotDescription,
    stop: Arc<AtomicBool>,
}

impl Devices {
    /// Checks `args` (every port exists, `--duration` is positive, `--drive` has a base
    /// board and a scene) and catches SIGINT and SIGTERM from now on. Opens and writes
    /// nothing: a bad argument is a one-line error with no file left behind.
    pub fn check(args: &DeviceArgs) -> anyhow::Result<Self> {
        if let Some(d) = args.duration
            && !(d.is_finite() && d > 0.0)
        {
            bail!("--duration {d}: expected a positive number of seconds");
        }
        let ports = [
            ("--lidar", Some(&args.lidar)),
            ("--imu", args.imu.as_ref()),
            ("--base", args.base.as_ref()),
        ];
        for (flag, path) in ports {
            if let Some(path) = path
                && !Path::new(path).exists()
            {
                bail!("{flag} {path}: no such device");
            }
        }
        let scene = match &args.drive {
            Some(plan) => {
                if args.base.is_none() {
                    bail!("--drive {plan}: needs --base, the board that drives the wheels");
                }
                Some(Scene::resolve(plan)?)
            }
            None => None,
        };
        // `--robot`, else the description the driven scene names, else the reference.
        let robot = resolve_robot(
            args.robot.robot.as_deref(),
            args.robot.lidar_link.as_deref(),
            scene.as_ref(),
        )?
        .description();
        let follower = scene
            .as_ref()
            .map(|scene| PlanFollower::new(scene, &robot, ControllerConfig::default()));
        let stop = Arc::new(AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(signal, Arc::clone(&stop))?;
        }
        Ok(Self {
            lidar: args.lidar.clone(),
            imu: args.imu.clone(),
            base: args.base.clone(),
            end_ns: args.duration.map(|d| (d * 1e9).round() as i64),
            follower,
            robot,
            stop,
        })
    }

    /// The robot the devices belong to (what the recording's metadata says).
    pub fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    /// How the run ends, for the opening log line.
    pub fn stop_hint(&self) -> String {
        format!(
            "stop with Ctrl-C{}",
            self.end_ns
                .map(|ns| format!(" or after {} s", ns as f64 * 1e-9))
                .unwrap_or_default()
        )
    }

    /// Starts the drivers; the clock starts now.
    pub fn start(self) -> anyhow::Result<Session> {
        let robot = &self.robot;
        let clock = Clock::start();
        let (reports, inbox) = mpsc::channel();
        let lidar = x4::spawn_driver(
            &self.lidar,
            x4::ScanConfig::for_lidar_spec(&robot.lidar),
            clock,
            reports.clone(),
        )
        .context("cannot start the lidar driver")?;
        let imu = match &self.imu {
            Some(path) => Some(
                hipnuc::spawn_driver(
                    path,
                    hipnuc::ImuConfig::from_spec(&robot.imu),
                    hipnuc::DEFAULT_BAUD,
                    clock,
                    reports.clone(),
                )
                .context("cannot start the IMU driver")?,
            ),
            None => None,
        };
        let board = match &self.base {
            Some(path) => Some(
                base::spawn_driver(
                    path,
                    base::BaseConfig::from_spec(&robot.encoder),
                    (1e9 / robot.encoder.rate_hz).round() as i64,
                    clock,
                    reports.clone(),
                )
                .context("cannot start the base-board driver")?,
            ),
            None => None,
        };
        Ok(Session {
            clock,
            inbox,
            lidar,
            imu,
            board,
            follower: self.follower,
            stop: self.stop,
            end_ns: self.end_ns,
            plan_done_ns: None,
            tally: Tally::default(),
        })
    }
}

/// What the devices reported, for the closing summary.
#[derive(Debug, Default)]
pub struct Tally {
    /// Each lost port: the device and why.
    pub disconnects: Vec<(&'static str, String)>,
    /// Warnings the drivers raised.
    pub warnings: u64,
    /// Messages stamped before the clock's start, dropped.
    pub negative_stamps: u64,
}

/// What [`Session::poll`] found.
// Messages dominate and move by value, as core's `Message` does.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum Poll {
    /// A sensor message, stamped on the session's clock.
    Message(Message),
    /// No message this time: nothing arrived within 50 ms, or an event that is not a
    /// message (logged). The caller's chance to do timed work.
    Idle,
    /// Time to stop: interrupted, `--duration` reached, the plan done, or every driver
    /// gone.
    End,
}

/// The running drivers.
#[derive(Debug)]
pub struct Session {
    clock: Clock,
    inbox: Receiver<Report>,
    lidar: Driver<x4::X4Host>,
    imu: Option<Driver<hipnuc::ImuHost>>,
    board: Option<Driver<base::BaseHost>>,
    follower: Option<PlanFollower>,
    stop: Arc<AtomicBool>,
    end_ns: Option<i64>,
    plan_done_ns: Option<i64>,
    tally: Tally,
}

/// How a session ended: a line per device and what the drivers reported.
#[derive(Debug)]
pub struct Closing {
    /// One line of counters per device (lidar, base, imu).
    pub devices: Vec<String>,
    /// Lost ports, warnings, dropped messages.
    pub tally: Tally,
}

impl Session {
    /// The session's clock (ns since the drivers started).
    pub fn now_ns(&self) -> i64 {
        self.clock.now_ns()
    }

    /// The next message (waiting at most 50 ms), after acting on the drivers' other
    /// events (logged, counted) and feeding `--drive`'s follower.
    pub fn poll(&mut self) -> Poll {
        let now = self.clock.now_ns();
        if self.stop.load(Ordering::SeqCst) {
            info!("interrupted: finishing");
            return Poll::End;
        }
        if self.end_ns.is_some_and(|end| now >= end) {
            return Poll::End;
        }
        if let Some(f) = &self.follower
            && f.is_done()
        {
            let done = *self.plan_done_ns.get_or_insert_with(|| {
                info!("the plan is done");
                now
            });
            if self.end_ns.is_none() && now >= done + DRIVE_TAIL_NS {
                return Poll::End;
            }
        }
        match self.inbox.recv_timeout(POLL_WAIT) {
            Ok(report) => match self.handle(report) {
                Some(message) => Poll::Message(message),
                None => Poll::Idle,
            },
            Err(RecvTimeoutError::Timeout) => Poll::Idle,
            Err(RecvTimeoutError::Disconnected) => Poll::End,
        }
    }

    /// Stops the motors, then the lidar and the IMU, and hands every message the
    /// drivers still had to `sink`.
    pub fn stop(
        self,
        mut sink: impl FnMut(Message) -> anyhow::Result<()>,
    ) -> anyhow::Result<Closing> {
        let Self {
            inbox,
            lidar,
            imu,
            board,
            mut tally,
            ..
        } = self;
        // Motors first, then the lidar, then the IMU.
        let base = board.and_then(Driver::stop).map(|h| {
            let c = h.counters();
            format!(
                "base: {} readings, {} unanswered, {} motor commands, {} connections",
                c.readings, c.unanswered, c.motor_commands, c.connections
            )
        });
        let lidar = lidar.stop().map(|h| {
            let c = h.counters();
            format!(
                "lidar: {} revolutions ({} all-zero), {} decode errors, health reply missing {}×, {} connections",
                c.revolutions, c.all_zero_revolutions, c.decode_errors, c.health_missing, c.connections
            )
        });
        let imu = imu.and_then(Driver::stop).map(|h| {
            let c = h.counters();
            format!(
                "imu: {} samples, {} decode errors, {} connections",
                c.samples, c.decode_errors, c.connections
            )
        });
        let devices = [lidar, base, imu].into_iter().flatten().collect();
        while let Ok(report) = inbox.try_recv() {
            if let Some(message) = handle_event(report, &mut tally) {
                sink(message)?;
            }
        }
        Ok(Closing { devices, tally })
    }

    /// A report while running: its message also feeds `--drive`'s follower.
    fn handle(&mut self, report: Report) -> Option<Message> {
        let message = handle_event(report, &mut self.tally)?;
        match (&message, self.follower.as_mut(), self.board.as_ref()) {
            (Message::Wheels(wheels), Some(f), Some(b)) => b.send(f.update(wheels)),
            (Message::Imu(imu), Some(f), _) => f.update_imu(imu),
            _ => {}
        }
        Some(message)
    }
}

/// Logs and counts a driver's event; a message stamped on the clock comes back.
fn handle_event(report: Report, tally: &mut Tally) -> Option<Message> {
    let Report {
        device,
        port,
        event,
    } = report;
    match event {
        Event::Message(message) => {
            if message.stamp_ns() < 0 {
                tally.negative_stamps += 1;
                return None;
            }
            return Some(message);
        }
        Event::Connected => info!("{device}: connected to {port}"),
        Event::Disconnected { reason } => {
            warn!("{device}: lost {port}: {reason}; reconnecting");
            tally.disconnects.push((device, reason));
        }
        Event::ConnectFailed { reason } => {
            warn!("{device}: cannot open {port}: {reason}; retrying")
        }
        Event::Warning(text) => {
            tally.warnings += 1;
            warn!("{device}: {text}");
        }
        Event::Info(text) => info!("{device}: {text}"),
    }
    None
}

/// The recording being written: every message as it comes, a chunk closed at least
/// every second of wall time, so a killed process leaves a file readable up to its last
/// second.
#[derive(Debug)]
pub struct Recorder {
    writer: RecordingWriter,
    last_flush_ns: i64,
    unflushed: bool,
}

impl Recorder {
    /// Creates the recording at `path` for `robot`.
    pub fn create(path: &Path, robot: &RobotDescription) -> anyhow::Result<Self> {
        Ok(Self {
            writer: RecordingWriter::create(path, robot, None)?,
            last_flush_ns: 0,
            unflushed: false,
        })
    }

    /// Writes one message.
    pub fn write(&mut self, message: &Message) -> anyhow::Result<()> {
        self.writer.write(message)?;
        self.unflushed = true;
        Ok(())
    }

    /// Closes the chunk if a second has passed since the last one (`now_ns` on the
    /// session's clock).
    pub fn tick(&mut self, now_ns: i64) -> anyhow::Result<()> {
        if self.unflushed && now_ns - self.last_flush_ns >= FLUSH_EVERY_NS {
            self.writer.flush()?;
            self.last_flush_ns = now_ns;
            self.unflushed = false;
        }
        Ok(())
    }

    /// Finishes the file (summary and footer).
    pub fn finish(self) -> anyhow::Result<RecordingSummary> {
        Ok(self.writer.finish()?)
    }
}

impl Closing {
    /// Prints `recorded … s to PATH: counts; disconnects, warnings` and the device lines.
    pub fn print(&self, summary: &RecordingSummary, path: &Path) {
        let counts = [Topic::Scan, Topic::Imu, Topic::JointStates]
            .map(|t| format!("{} {}", summary.count(t), t.name()))
            .join(", ");
        let span_s = match (summary.first_stamp_ns, summary.last_stamp_ns) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        };
        println!(
            "recorded {span_s:.1} s to {}: {counts}; {} disconnects, {} warnings",
            path.display(),
            self.tally.disconnects.len(),
            self.tally.warnings
        );
        for line in &self.devices {
            println!("  {line}");
        }
        for (device, reason) in &self.tally.disconnects {
            println!("  {device} was lost: {reason}");
        }
        if self.tally.negative_stamps > 0 {
            println!(
                "  {} messages stamped before the start were dropped",
                self.tally.negative_stamps
            );
        }
    }
}
