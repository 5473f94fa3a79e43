//! Recording and mapping the devices online: [`live`].

use std::path::PathBuf;

use anyhow::{Context, bail};
use indicatif::ProgressBar;
use scantwin_core::assemble::{CloudPoint, MapReport, Mapper, MapperConfig};
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::Message;
use scantwin_core::trajectory::StampedPose;

use super::devices::{DeviceRequest, Devices, Poll, Recorder};
use super::record::RecordOutcome;
use crate::cloud_out::{CloudFormat, CloudWriter};
use crate::error::UsageError;
use crate::output::Staged;
use crate::progress;
use crate::viewer::LiveViewer;

/// The reorder window's margin over a scan period, ns (see [`live`]).
pub const LIVE_WINDOW_MARGIN_NS: i64 = 150_000_000;
/// Wall time between progress updates (and lag samples), ns.
const TICK_NS: i64 = 100_000_000;

/// What to record, and where the online map goes (`scantwin live`).
#[derive(Debug, Clone)]
pub struct LiveRequest {
    /// The devices and how the run ends.
    pub devices: DeviceRequest,
    /// The recording to write, as [`record`](super::record) writes it (`--recording`).
    pub recording: PathBuf,
    /// The cloud, streamed as it grows, in the format its extension names (`.ply`,
    /// `.las`, `.laz`; `--out`). Required without the `viewer` feature.
    pub out: Option<PathBuf>,
    /// With the `viewer` feature: the rerun recording to log the trajectory and the
    /// cloud to (`--rrd`); `None`: a spawned rerun viewer.
    pub rrd: Option<PathBuf>,
}

/// A run of [`live`]: the recording, finished, and the online map.
#[derive(Debug)]
pub struct LiveOutcome {
    /// The recording, as [`record`](super::record) makes it.
    pub recording: RecordOutcome,
    /// The map made online, or why it could not be completed (no point placed, an
    /// output failing at the end); the recording is complete either way.
    pub mapping: anyhow::Result<LiveMapping>,
}

/// The map [`live`] made online.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveMapping {
    /// The pipeline's counters (collator, estimator, assembler).
    pub report: MapReport,
    /// The points sent to the outputs.
    pub points: u64,
    /// The cloud written, complete ([`LiveRequest::out`]).
    pub cloud: Option<PathBuf>,
    /// The rerun recording written ([`LiveRequest::rrd`]).
    pub rrd: Option<PathBuf>,
    /// Whether the points also went to a spawned rerun viewer.
    pub spawned_viewer: bool,
    /// The collator's reorder window, ns ([`live_mapper_config`]).
    pub reorder_window_ns: i64,
    /// The median delay of the points behind their beams, ns: at each push that released
    /// points while the devices ran, the clock less the newest point's beam time. `None`
    /// when no push released points.
    pub lag_median_ns: Option<i64>,
    /// The largest of those delays, ns.
    pub lag_max_ns: Option<i64>,
}

/// `map`'s pipeline for `robot` with [`live`]'s reorder window (a scan period plus
/// [`LIVE_WINDOW_MARGIN_NS`], if longer than `map`'s); no truth to keep or score.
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

/// Records the devices of `request` as [`record`](super::record) does and maps them
/// online: the same messages, in arrival order, go through the pipeline `map` runs
/// ([`Mapper`]: collator → EKF → per-beam assembly), and each point leaves as soon as the
/// trajectory covers its beam: to [`LiveRequest::out`] (streamed, renamed from
/// `NAME.partial` when complete) and, with the `viewer` feature, to rerun.
///
/// # Same cloud as `map`
/// `map` reads the recording in stamp order (ties in file order); `live` pushes the
/// messages as they arrive, and its collator releases them in stamp order (ties in
/// arrival order, which is the file order). So the estimator sees the same sequence and
/// the cloud is the same, point for point, as long as no message reaches the collator
/// later than its reorder window allows. A scan leaves the lidar's driver only once its
/// revolution is complete, about a scan period after its stamp, so the window is a scan
/// period plus [`LIVE_WINDOW_MARGIN_NS`] (0.29 s at 7 Hz; `map`'s default, 0.2 s, would
/// drop scans of a slower lidar). A message later than that is dropped and counted
/// ([`MapReport::collator`]): the one way the two clouds can differ.
///
/// # Latency
/// The collator holds a window of messages, so the poses, and with them the points,
/// trail the devices by about the window: a scan's points appear together once the
/// poses pass its last beam, about a window after that beam was measured
/// ([`LiveMapping::lag_median_ns`]).
///
/// # Errors
/// A request that does not fit together ([`UsageError`]: an `out` of no known format,
/// no output for the cloud, the recording the same file as an output) or bad devices, before
/// anything is written; a failing output while the devices run. Failures once the
/// recording is finished are in [`LiveOutcome::mapping`].
pub fn live(request: &LiveRequest) -> anyhow::Result<LiveOutcome> {
    let format = request
        .out
        .as_deref()
        .map(CloudFormat::from_path)
        .transpose()
        .map_err(|e| UsageError(format!("--out {e}")))?;
    if request.out.is_none() && !cfg!(feature = "viewer") {
        return Err(UsageError(
            "--out CLOUD.ply is needed: this scantwin was built without the `viewer` feature, so the cloud has nowhere else to go".to_owned(),
        )
        .into());
    }
    if request.out.as_ref() == Some(&request.recording)
        || request.rrd.as_ref() == Some(&request.recording)
    {
        return Err(UsageError(format!(
            "--recording {}: the same file as another output",
            request.recording.display()
        ))
        .into());
    }
    let devices = Devices::check(&request.devices)?;
    let robot = *devices.robot();
    let viewer = LiveViewer::open(request.rrd.as_deref())?;
    let spawned_viewer = viewer.is_some() && request.rrd.is_none();
    let cloud = match (&request.out, format) {
        (Some(path), Some(format)) => {
            let staged = Staged::new(path.clone());
            let writer = CloudWriter::create(format, staged.staging())?;
            Some((staged, writer))
        }
        _ => None,
    };
    let mut recorder = Recorder::create(&request.recording, &robot)?;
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
        request.recording.display(),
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
    let (counters, tally) = session.stop(|message| {
        recorder.write(&message)?;
        online.push(message, None);
        Ok(())
    })?;
    let summary = recorder.finish()?;
    let recording = RecordOutcome {
        path: request.recording.clone(),
        summary,
        devices: counters,
        tally,
    };
    let mapping = online.finish().map(|mut outputs| {
        outputs.lags_ns.sort_unstable();
        LiveMapping {
            report: outputs.report,
            points: outputs.points,
            cloud: outputs.cloud,
            rrd: request.rrd.clone(),
            spawned_viewer,
            reorder_window_ns: config.reorder_window_ns,
            lag_median_ns: outputs.lags_ns.get(outputs.lags_ns.len() / 2).copied(),
            lag_max_ns: outputs.lags_ns.last().copied(),
        }
    });
    Ok(LiveOutcome { recording, mapping })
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
