//! The device side [`record`](super::record) and [`live`](super::live) share: the request
//! checked before anything is opened or written, one driver thread per device (hw's
//! serial drivers: stamping on one clock, health query, reconnect after an unplug), the
//! `drive` plan follower, the stop conditions, and the recording written as messages come.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::Duration;

use anyhow::{Context, bail};
use scantwin_core::recording::{RecordingSummary, RecordingWriter};
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::Message;
use scantwin_hw::port::{Clock, Driver, Event, Report};
use scantwin_hw::{base, hipnuc, x4};
use scantwin_scenes::Scene;
use scantwin_sim::{ControllerConfig, PlanFollower};
use tracing::{info, warn};

use super::StopFlag;
use crate::robot_file::resolve_robot;

/// Wall time between forced chunk flushes of the recording, ns.
const FLUSH_EVERY_NS: i64 = 1_000_000_000;
/// Time recorded after a `drive` plan is done (without a duration), ns.
const DRIVE_TAIL_NS: i64 = 1_000_000_000;
/// Longest wait for a driver's report before the caller gets [`Poll::Idle`].
const POLL_WAIT: Duration = Duration::from_millis(50);

/// The devices to run and how the run ends (`scantwin record`'s and `live`'s device
/// flags).
#[derive(Debug, Clone)]
pub struct DeviceRequest {
    /// Serial port of the X4 lidar (`--lidar`).
    pub lidar: String,
    /// Serial port of the HiPNUC IMU, if there is one (`--imu`).
    pub imu: Option<String>,
    /// Serial port of the base board, if there is one (`--base`): its encoders are
    /// recorded, and with [`DeviceRequest::drive`] it drives the wheels.
    pub base: Option<String>,
    /// Stop after this many seconds of the devices' clock, a positive number
    /// (`--duration`); `None`: until stopped.
    pub duration_s: Option<f64>,
    /// A built-in scene's name or a scene file whose plan the base board follows
    /// (`--drive`); needs [`DeviceRequest::base`]. Without a duration the run ends a
    /// second after the plan is done.
    pub drive: Option<String>,
    /// The robot the devices belong to: a robot.toml, or a URDF with a robot.toml of the
    /// same name beside it (`--robot`); `None`: the driven scene's `[robot]
    /// description`, else the reference robot.
    pub robot: Option<PathBuf>,
    /// The URDF link of the lidar (`--lidar-link`), with a URDF [`DeviceRequest::robot`].
    pub lidar_link: Option<String>,
    /// Ends the run when raised.
    pub stop: StopFlag,
}

impl DeviceRequest {
    /// The lidar alone on `lidar`, until `stop` is raised, for the reference robot.
    pub fn new(lidar: impl Into<String>, stop: StopFlag) -> Self {
        Self {
            lidar: lidar.into(),
            imu: None,
            base: None,
            duration_s: None,
            drive: None,
            robot: None,
            lidar_link: None,
            stop,
        }
    }
}

/// The devices' request, checked; nothing opened yet.
#[derive(Debug)]
pub(crate) struct Devices {
    lidar: String,
    imu: Option<String>,
    base: Option<String>,
    end_ns: Option<i64>,
    follower: Option<PlanFollower>,
    robot: RobotDescription,
    stop: StopFlag,
}

impl Devices {
    /// Checks `request` (every port exists, the duration is positive, a plan to drive
    /// has a base board and a scene, the robot loads). Opens and writes nothing: a bad
    /// request is a one-line error with no file left behind.
    pub(crate) fn check(request: &DeviceRequest) -> anyhow::Result<Self> {
        if let Some(d) = request.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            bail!("--duration {d}: expected a positive number of seconds");
        }
        let ports = [
            ("--lidar", Some(&request.lidar)),
            ("--imu", request.imu.as_ref()),
            ("--base", request.base.as_ref()),
        ];
        for (flag, path) in ports {
            if let Some(path) = path
                && !Path::new(path).exists()
            {
                bail!("{flag} {path}: no such device");
            }
        }
        let scene = match &request.drive {
            Some(plan) => {
                if request.base.is_none() {
                    bail!("--drive {plan}: needs --base, the board that drives the wheels");
                }
                Some(Scene::resolve(plan)?)
            }
            None => None,
        };
        let robot = resolve_robot(
            request.robot.as_deref(),
            request.lidar_link.as_deref(),
            scene.as_ref(),
        )?
        .description();
        let follower = scene
            .as_ref()
            .map(|scene| PlanFollower::new(scene, &robot, ControllerConfig::default()));
        Ok(Self {
            lidar: request.lidar.clone(),
            imu: request.imu.clone(),
            base: request.base.clone(),
            end_ns: request.duration_s.map(|d| (d * 1e9).round() as i64),
            follower,
            robot,
            stop: request.stop.clone(),
        })
    }

    /// The robot the devices belong to (what the recording's metadata says).
    pub(crate) fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    /// How the run ends, for the opening log line.
    pub(crate) fn stop_hint(&self) -> String {
        format!(
            "stop with Ctrl-C{}",
            self.end_ns
                .map(|ns| format!(" or after {} s", ns as f64 * 1e-9))
                .unwrap_or_default()
        )
    }

    /// Starts the drivers; the clock starts now.
    pub(crate) fn start(self) -> anyhow::Result<Session> {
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

/// A port lost while the devices ran (its driver reopens it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Disconnect {
    /// The device: `lidar`, `imu` or `base`.
    pub device: &'static str,
    /// Why the port was lost, as the operating system or the driver said.
    pub reason: String,
}

/// What the drivers reported besides their messages.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tally {
    /// Each lost port, in order.
    pub disconnects: Vec<Disconnect>,
    /// Warnings the drivers raised (logged as they came).
    pub warnings: u64,
    /// Messages stamped before the clock's start, dropped.
    pub negative_stamps: u64,
}

/// The drivers' counters when they stopped; `None` for a device not run, or whose
/// driver ended without handing its counters back.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeviceCounters {
    /// The lidar's host.
    pub lidar: Option<x4::X4HostCounters>,
    /// The base board's host.
    pub base: Option<base::BaseHostCounters>,
    /// The IMU's host.
    pub imu: Option<hipnuc::ImuHostCounters>,
}

/// What [`Session::poll`] found.
// Messages dominate and move by value, as core's `Message` does.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum Poll {
    /// A sensor message, stamped on the session's clock.
    Message(Message),
    /// No message this time: nothing arrived within 50 ms, or an event that is not a
    /// message (logged). The caller's chance to do timed work.
    Idle,
    /// Time to stop: the stop flag raised, the duration reached, the plan done, or every
    /// driver gone.
    End,
}

/// The running drivers.
#[derive(Debug)]
pub(crate) struct Session {
    clock: Clock,
    inbox: Receiver<Report>,
    lidar: Driver<x4::X4Host>,
    imu: Option<Driver<hipnuc::ImuHost>>,
    board: Option<Driver<base::BaseHost>>,
    follower: Option<PlanFollower>,
    stop: StopFlag,
    end_ns: Option<i64>,
    plan_done_ns: Option<i64>,
    tally: Tally,
}

impl Session {
    /// The session's clock (ns since the drivers started).
    pub(crate) fn now_ns(&self) -> i64 {
        self.clock.now_ns()
    }

    /// The next message (waiting at most 50 ms), after acting on the drivers' other
    /// events (logged, counted) and feeding the plan follower.
    pub(crate) fn poll(&mut self) -> Poll {
        let now = self.clock.now_ns();
        if self.stop.is_raised() {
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
    pub(crate) fn stop(
        self,
        mut sink: impl FnMut(Message) -> anyhow::Result<()>,
    ) -> anyhow::Result<(DeviceCounters, Tally)> {
        let Self {
            inbox,
            lidar,
            imu,
            board,
            mut tally,
            ..
        } = self;
        // Motors first, then the lidar, then the IMU.
        let base = board.and_then(Driver::stop).map(|h| h.counters());
        let lidar = lidar.stop().map(|h| h.counters());
        let imu = imu.and_then(Driver::stop).map(|h| h.counters());
        while let Ok(report) = inbox.try_recv() {
            if let Some(message) = handle_event(report, &mut tally) {
                sink(message)?;
            }
        }
        Ok((DeviceCounters { lidar, base, imu }, tally))
    }

    /// A report while running: its message also feeds the plan follower.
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
            tally.disconnects.push(Disconnect { device, reason });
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
pub(crate) struct Recorder {
    writer: RecordingWriter,
    last_flush_ns: i64,
    unflushed: bool,
}

impl Recorder {
    /// Creates the recording at `path` for `robot`.
    pub(crate) fn create(path: &Path, robot: &RobotDescription) -> anyhow::Result<Self> {
        Ok(Self {
            writer: RecordingWriter::create(path, robot, None)?,
            last_flush_ns: 0,
            unflushed: false,
        })
    }

    /// Writes one message.
    pub(crate) fn write(&mut self, message: &Message) -> anyhow::Result<()> {
        self.writer.write(message)?;
        self.unflushed = true;
        Ok(())
    }

    /// Closes the chunk if a second has passed since the last one (`now_ns` on the
    /// session's clock).
    pub(crate) fn tick(&mut self, now_ns: i64) -> anyhow::Result<()> {
        if self.unflushed && now_ns - self.last_flush_ns >= FLUSH_EVERY_NS {
            self.writer.flush()?;
            self.last_flush_ns = now_ns;
            self.unflushed = false;
        }
        Ok(())
    }

    /// Finishes the file (summary and footer).
    pub(crate) fn finish(self) -> anyhow::Result<RecordingSummary> {
        Ok(self.writer.finish()?)
    }
}
