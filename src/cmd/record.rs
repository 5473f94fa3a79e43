//! `scantwin record`: the real (or emulated) devices into a recording.
//!
//! One driver thread per device (hw's serial drivers: stamping on one clock, health
//! query, reconnect after an unplug); this thread writes every message to the recording
//! as it comes and closes a chunk at least every second of wall time, so a killed
//! `record` leaves a file readable up to its last second. `--drive` follows a scene's
//! plan on the base board with the simulator's own plan follower, fed with the measured
//! odometry and, with an IMU, its heading. SIGINT or SIGTERM stops cleanly: the motors
//! are stopped, the lidar is stopped, the recording is finished.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use anyhow::{Context, bail};
use scantwin_core::recording::RecordingWriter;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{Message, Topic};
use scantwin_hw::port::{Clock, Driver, Event, Report};
use scantwin_hw::{base, hipnuc, x4};
use scantwin_scenes::Scene;
use scantwin_sim::{ControllerConfig, PlanFollower};
use tracing::{info, warn};

use crate::cli::RecordArgs;

/// Wall time between forced chunk flushes, ns.
const FLUSH_EVERY_NS: i64 = 1_000_000_000;
/// Time recorded after a `--drive` plan is done (without `--duration`), ns.
const DRIVE_TAIL_NS: i64 = 1_000_000_000;

/// What the devices reported, for the closing summary.
#[derive(Debug, Default)]
struct Tally {
    disconnects: Vec<(&'static str, String)>,
    warnings: u64,
    negative_stamps: u64,
}

pub fn run(args: RecordArgs) -> anyhow::Result<()> {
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
    let robot = RobotDescription::default();
    let mut follower = match &args.drive {
        Some(plan) => {
            if args.base.is_none() {
                bail!("--drive {plan}: needs --base, the board that drives the wheels");
            }
            let scene = Scene::resolve(plan)?;
            Some(PlanFollower::new(
                &scene,
                &robot,
                ControllerConfig::default(),
            ))
        }
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    let mut writer = RecordingWriter::create(&args.out, &robot, None)?;

    let clock = Clock::start();
    let (reports, inbox) = mpsc::channel();
    let lidar = x4::spawn_driver(
        &args.lidar,
        x4::ScanConfig::for_lidar_spec(&robot.lidar),
        clock,
        reports.clone(),
    )
    .context("cannot start the lidar driver")?;
    let imu = match &args.imu {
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
    let board: Option<Driver<base::BaseHost>> = match &args.base {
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
    drop(reports);
    info!(
        "recording to {} (stop with Ctrl-C{})",
        args.out.display(),
        args.duration
            .map(|d| format!(" or after {d} s"))
            .unwrap_or_default()
    );

    let end_ns = args.duration.map(|d| (d * 1e9).round() as i64);
    let mut tally = Tally::default();
    let mut last_flush_ns = 0;
    let mut unflushed = false;
    let mut plan_done_ns = None;
    let handle = |report: Report,
                  writer: &mut RecordingWriter,
                  tally: &mut Tally,
                  follower: &mut Option<PlanFollower>,
                  board: Option<&Driver<base::BaseHost>>|
     -> anyhow::Result<bool> {
        let Report {
            device,
            port,
            event,
        } = report;
        match event {
            Event::Message(message) => {
                if message.stamp_ns() < 0 {
                    tally.negative_stamps += 1;
                    return Ok(false);
                }
                writer.write(&message)?;
                match (&message, follower.as_mut(), board) {
                    (Message::Wheels(wheels), Some(f), Some(b)) => b.send(f.update(wheels)),
                    (Message::Imu(imu), Some(f), _) => f.update_imu(imu),
                    _ => {}
                }
                return Ok(true);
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
        Ok(false)
    };

    loop {
        let now = clock.now_ns();
        if stop.load(Ordering::SeqCst) {
            info!("interrupted: finishing the recording");
            break;
        }
        if end_ns.is_some_and(|end| now >= end) {
            break;
        }
        if let Some(f) = &follower
            && f.is_done()
        {
            let done = *plan_done_ns.get_or_insert_with(|| {
                info!("the plan is done");
                now
            });
            if end_ns.is_none() && now >= done + DRIVE_TAIL_NS {
                break;
            }
        }
        match inbox.recv_timeout(Duration::from_millis(50)) {
            Ok(report) => {
                unflushed |= handle(
                    report,
                    &mut writer,
                    &mut tally,
                    &mut follower,
                    board.as_ref(),
                )?;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        let now = clock.now_ns();
        if unflushed && now - last_flush_ns >= FLUSH_EVERY_NS {
            writer.flush()?;
            last_flush_ns = now;
            unflushed = false;
        }
    }

    // Motors first, then the lidar; then whatever the drivers still had.
    let mut devices = Vec::new();
    if let Some(c) = board.and_then(Driver::stop).map(|h| h.counters()) {
        devices.push(format!(
            "base: {} readings, {} unanswered, {} motor commands, {} connections",
            c.readings, c.unanswered, c.motor_commands, c.connections
        ));
    }
    if let Some(c) = lidar.stop().map(|h| h.counters()) {
        devices.insert(
            0,
            format!(
                "lidar: {} revolutions ({} all-zero), {} decode errors, health reply missing {}×, {} connections",
                c.revolutions, c.all_zero_revolutions, c.decode_errors, c.health_missing, c.connections
            ),
        );
    }
    if let Some(c) = imu.and_then(Driver::stop).map(|h| h.counters()) {
        devices.push(format!(
            "imu: {} samples, {} decode errors, {} connections",
            c.samples, c.decode_errors, c.connections
        ));
    }
    let mut no_follower = None;
    while let Ok(report) = inbox.try_recv() {
        handle(report, &mut writer, &mut tally, &mut no_follower, None)?;
    }
    let summary = writer.finish()?;
    let counts = [Topic::Scan, Topic::Imu, Topic::JointStates]
        .map(|t| format!("{} {}", summary.count(t), t.name()))
        .join(", ");
    let span_s = match (summary.first_stamp_ns, summary.last_stamp_ns) {
        (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
        _ => 0.0,
    };
    println!(
        "recorded {span_s:.1} s to {}: {counts}; {} disconnects, {} warnings",
        args.out.display(),
        tally.disconnects.len(),
        tally.warnings
    );
    for line in &devices {
        println!("  {line}");
    }
    for (device, reason) in &tally.disconnects {
        println!("  {device} was lost: {reason}");
    }
    if tally.negative_stamps > 0 {
        println!(
            "  {} messages stamped before the start were dropped",
            tally.negative_stamps
        );
    }
    Ok(())
}
