//! `scantwin live`: record and map online.
//!
//! The devices run as for `record` ([`super::devices`]: the same drivers, clock,
//! `--drive`, stop conditions) and every message is written to `--recording` as `record`
//! writes it. The same messages, in arrival order, go through the pipeline `map` runs
//! ([`Mapper`]: collator → EKF → per-beam assembly), and each point leaves as soon as
//! the trajectory covers its beam: to `--out` (streamed, renamed from `NAME.partial`
//! when complete) and, with the `viewer` feature, to rerun (a spawned viewer, or the
//! `--rrd` file).
//!
//! # Same cloud as `map`
//! `map` reads the recording in stamp order (ties in file order); `live` pushes the
//! messages as they arrive, and its collator releases them in stamp order (ties in
//! arrival order, which is the file order). So the estimator sees the same sequence and
//! the cloud is the same, point for point, as long as no message reaches the collator
//! later than its reorder window allows. A scan leaves the lidar's driver only once its
//! revolution is complete, about a scan period after its stamp, so `live`'s window is
//! a scan period plus [`LIVE_WINDOW_MARGIN_NS`] (0.29 s at 7 Hz; `map`'s default, 0.2 s,
//! would drop scans of a slower lidar). A message later than that is dropped, counted
//! and reported: the one way the two clouds can differ.
//!
//! # Latency
//! The collator holds a window of messages, so the poses, and with them the points,
//! trail the devices by about the window: a scan's points appear together once the
//! poses pass its last beam, about a window after that beam was measured. The closing
//! line gives the measured delay (the clock, less the newest point's beam time, at each
//! push that released points: median and max over the run).

use std::path::PathBuf;

use anyhow::{Context, bail};
use indicatif::ProgressBar;
use scantwin_core::assemble::{CloudPoint, MapReport, Mapper, MapperConfig};
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{Message, Topic};
use scantwin_core::trajectory::StampedPose;

use super::UsageError;
use super::devices::{Devices, Poll, Recorder};
use crate::cli::LiveArgs;
use scantwin::cloud_out::{CloudFormat, CloudWriter};
use scantwin::output::Staged;
use scantwin::progress;
use scantwin::viewer::LiveViewer;

/// The reorder window's margin over a scan period, ns (see the module docs).
pub const LIVE_WINDOW_MARGIN_NS: i64 = 150_000_000;
/// Wall time between progress updates (and lag samples), ns.
const TICK_NS: i64 = 100_000_000;

/// `map`'s pipeline for `robot` with `live`'s reorder window; no truth to keep or score.
pub fn live_mapper_config(robot: &RobotDescription) -> MapperConfig {
    let mut config = MapperConfig::from_robot(robot);
    let scan_period_ns = (1e9 / robot.lidar.scan_rate_hz).round() as i64;
    config.reorder_window_ns = config
        .reorder_window_ns
        .max(scan_period_ns + LIVE_WINDOW_MARGIN_NS);
    config.keep_trajectory = false;
    config.score_cloud = false;
    config
}

pub fn run(args: LiveArgs) -> anyhow::Result<()> {
    let format = args
        .out
        .as_deref()
        .map(CloudFormat::from_path)
        .transpose()
        .map_err(|e| UsageError(format!("--out {e}")))?;
    if args.out.is_none() && !cfg!(feature = "viewer") {
        return Err(UsageError(
            "--out CLOUD.ply is needed: this scantwin was built without the `viewer` feature, so the cloud has nowhere else to go".to_owned(),
        )
        .into());
    }
    if args.out.as_ref() == Some(&args.recording) || args.rrd.as_ref() == Some(&args.recording) {
        return Err(UsageError(format!(
            "--recording {}: the same file as another output",
            args.recording.display()
        ))
        .into());
    }
    let devices = Devices::check(&args.devices)?;
    let robot = *devices.robot();
    let viewer = LiveViewer::open(args.rrd.as_deref())?;
    let cloud = match (&args.out, format) {
        (Some(path), Some(format)) => {
            let staged = Staged::new(path.clone());
            let writer = CloudWriter::create(format, staged.staging())?;
            Some((staged, writer))
        }
        _ => None,
    };
    let mut recorder = Recorder::create(&args.recording, &robot)?;
    let config = live_mapper_config(&robot);
    let mut online = Online {
        mapper: Mapper::new(&robot, config),
        sinks: Sinks {
            cloud,
            viewer,
            points: 0,
            newest_point_ns: None,
            error: None,
        },
        scans: 0,
        lags_ns: Vec::new(),
    };
    tracing::info!(
        "recording to {} and mapping online ({})",
        args.recording.display(),
        devices.stop_hint()
    );
    let mut session = devices.start()?;
    let bar = progress::spinner("waiting for the devices");
    let mut next_tick_ns = 0;
    loop {
        match session.poll() {
            Poll::Message(message) => {
                recorder.write(&message)?;
                online.push(message, session.now_ns());
            }
            Poll::Idle => {}
            Poll::End => break,
        }
        let now = session.now_ns();
        recorder.tick(now)?;
        if now >= next_tick_ns {
            next_tick_ns = now + TICK_NS;
            online.tick(now, &bar);
        }
        online.check()?;
    }
    bar.finish_and_clear();
    let closing = session.stop(|message| {
        recorder.write(&message)?;
        online.push(message, None);
        Ok(())
    })?;
    let summary = recorder.finish()?;
    closing.print(&summary, &args.recording);
    let outputs = online.finish()?;
    let report = &outputs.report;
    let late = report.collator.dropped_late;
    let window_s = config.reorder_window_ns as f64 * 1e-9;
    let mut lags_ns = outputs.lags_ns;
    lags_ns.sort_unstable();
    let lag = match (lags_ns.get(lags_ns.len() / 2), lags_ns.last()) {
        (Some(median), Some(max)) => format!(
            "points appeared {:.2} s after their beams (median; max {:.2} s; reorder window {window_s:.2} s)",
            *median as f64 * 1e-9,
            *max as f64 * 1e-9
        ),
        _ => format!("reorder window {window_s:.2} s"),
    };
    let written = match (&outputs.cloud, &args.rrd) {
        (Some(path), Some(rrd)) => format!(" to {} and {}", path.display(), rrd.display()),
        (Some(path), None) if cfg!(feature = "viewer") => {
            format!(" to {} and the viewer", path.display())
        }
        (Some(path), None) => format!(" to {}", path.display()),
        (None, Some(rrd)) => format!(" to {}", rrd.display()),
        (None, None) => " to the viewer".to_owned(),
    };
    println!(
        "mapped {} points of {} scans online{written}; {lag}; {} messages too late for the window ({} scans)",
        outputs.points,
        report.assembler.scans,
        late.total(),
        late.get(Topic::Scan),
    );
    Ok(())
}

/// The online half: the mapper and where its points go.
struct Online {
    mapper: Mapper,
    sinks: Sinks,
    scans: u64,
    /// For each push that released points while the devices ran: the clock then less
    /// the newest point's beam time, ns.
    lags_ns: Vec<i64>,
}

/// Where the mapper's points go: the cloud file and the viewer.
struct Sinks {
    cloud: Option<(Staged, CloudWriter)>,
    viewer: Option<LiveViewer>,
    points: u64,
    newest_point_ns: Option<i64>,
    /// The first failure of an output; the run stops at the next [`Online::check`].
    error: Option<anyhow::Error>,
}

impl Sinks {
    /// Writes one point to each output; after the first failure, nothing more.
    fn emit(&mut self, point: &CloudPoint) {
        if self.error.is_some() {
            return;
        }
        let result = self
            .cloud
            .as_mut()
            .map_or(Ok(()), |(_, writer)| writer.push_point(point))
            .and_then(|()| self.viewer.as_mut().map_or(Ok(()), |v| v.point(point)));
        match result {
            Ok(()) => {
                self.points += 1;
                self.newest_point_ns = Some(
                    self.newest_point_ns
                        .map_or(point.stamp_ns, |n| n.max(point.stamp_ns)),
                );
            }
            Err(e) => self.error = Some(e),
        }
    }
}

/// What [`Online::finish`] wrote.
struct Outputs {
    report: MapReport,
    points: u64,
    cloud: Option<PathBuf>,
    lags_ns: Vec<i64>,
}

impl Online {
    /// One message, pushed at `now_ns` on the session's clock (`None` once the devices
    /// are stopped: no lag is sampled).
    fn push(&mut self, message: Message, now_ns: impl Into<Option<i64>>) {
        if matches!(message, Message::Scan(_)) {
            self.scans += 1;
        }
        let before = self.sinks.newest_point_ns;
        self.mapper
            .push(message, &mut |point: CloudPoint| self.sinks.emit(&point));
        if let (Some(now_ns), Some(newest)) = (now_ns.into(), self.sinks.newest_point_ns)
            && before != Some(newest)
        {
            self.lags_ns.push(now_ns - newest);
        }
    }

    /// Updates the progress line and logs the newest pose.
    fn tick(&mut self, now_ns: i64, bar: &ProgressBar) {
        let trajectory = self.mapper.trajectory();
        let pose = trajectory
            .end_stamp_ns()
            .and_then(|stamp_ns| Some(StampedPose::exact(stamp_ns, trajectory.pose_at(stamp_ns)?)));
        let at = pose.map_or(String::new(), |p| {
            format!(
                ", at ({:.2}, {:.2}) m, {:.1}°",
                p.pose.x_m,
                p.pose.y_m,
                p.pose.yaw_rad.to_degrees()
            )
        });
        let lag = self.sinks.newest_point_ns.map_or(String::new(), |newest| {
            format!(", {:.2} s behind", (now_ns - newest) as f64 * 1e-9)
        });
        bar.set_message(format!(
            "live {:.1} s: {} scans, {} points{lag}{at}",
            now_ns as f64 * 1e-9,
            self.scans,
            self.sinks.points
        ));
        bar.tick();
        if let (Some(viewer), Some(pose)) = (self.sinks.viewer.as_mut(), pose)
            && self.sinks.error.is_none()
            && let Err(e) = viewer.pose(&pose)
        {
            self.sinks.error = Some(e);
        }
    }

    /// The first output failure, if any.
    fn check(&mut self) -> anyhow::Result<()> {
        match self.sinks.error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Flushes the pipeline and completes the outputs.
    fn finish(mut self) -> anyhow::Result<Outputs> {
        let report = self
            .mapper
            .finish(&mut |point: CloudPoint| self.sinks.emit(&point));
        self.check()?;
        let mut path = None;
        if let Some((staged, writer)) = self.sinks.cloud.take() {
            if writer.is_empty() {
                bail!(
                    "no point could be placed ({} scans, {} poses): did the lidar and the base board send anything?",
                    report.assembler.scans,
                    report.ekf.poses
                );
            }
            writer.finish()?;
            path = Some(staged.commit().context("completing the cloud")?);
        }
        if let Some(viewer) = self.sinks.viewer.take() {
            viewer.finish()?;
        }
        Ok(Outputs {
            report,
            points: self.sinks.points,
            cloud: path,
            lags_ns: std::mem::take(&mut self.lags_ns),
        })
    }
}
