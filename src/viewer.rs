//! rerun recordings (`.rrd`) of a map: the truth, odometry and EKF trajectories, the
//! cloud coloured by height, and the scans over time; and `live`'s stream of the same
//! as it grows ([`LiveViewer`]). Behind the default `viewer` feature; without it,
//! `--rrd` is refused with a one-line error.

#[cfg(feature = "viewer")]
pub use enabled::{LiveViewer, write_calibration_rrd, write_map_rrd};

/// `live`'s rerun stream; without the `viewer` feature there is none.
#[cfg(not(feature = "viewer"))]
#[derive(Debug)]
pub enum LiveViewer {}

#[cfg(not(feature = "viewer"))]
impl LiveViewer {
    /// Without the viewer: `None`, and `--rrd` is refused.
    pub fn open(rrd: Option<&std::path::Path>) -> anyhow::Result<Option<Self>> {
        match rrd {
            Some(path) => anyhow::bail!(
                "--rrd {}: this scantwin was built without the `viewer` feature",
                path.display()
            ),
            None => Ok(None),
        }
    }

    /// Never called: there is no value.
    pub fn point(&mut self, _point: &scantwin_core::assemble::CloudPoint) -> anyhow::Result<()> {
        match *self {}
    }

    /// Never called: there is no value.
    pub fn pose(&mut self, _pose: &scantwin_core::trajectory::StampedPose) -> anyhow::Result<()> {
        match *self {}
    }

    /// Never called: there is no value.
    pub fn finish(self) -> anyhow::Result<()> {
        match self {}
    }
}

#[cfg(not(feature = "viewer"))]
pub fn write_calibration_rrd(
    path: &std::path::Path,
    _nominal: &[[f32; 3]],
    _calibrated: &[[f32; 3]],
) -> anyhow::Result<()> {
    anyhow::bail!(
        "--rrd {}: this scantwin was built without the `viewer` feature",
        path.display()
    )
}

#[cfg(not(feature = "viewer"))]
pub fn write_map_rrd(
    path: &std::path::Path,
    _recording: &std::path::Path,
    _cloud: &std::path::Path,
    _estimated: &[scantwin_core::trajectory::StampedPose],
) -> anyhow::Result<()> {
    anyhow::bail!(
        "--rrd {}: this scantwin was built without the `viewer` feature",
        path.display()
    )
}

#[cfg(feature = "viewer")]
mod enabled {
    use std::collections::BTreeMap;
    use std::path::Path;

    use anyhow::Context;
    use scantwin_core::assemble::CloudPoint;
    use scantwin_core::ekf::{Ekf, EkfConfig, FusionMode};
    use scantwin_core::recording::RecordingReader;
    use scantwin_core::sensor::Message;
    use scantwin_core::trajectory::StampedPose;

    use crate::output::Staged;

    /// Most cloud points logged as the static map.
    const MAX_MAP_POINTS: usize = 2_000_000;
    /// `live` logs the map in static blocks of this much beam time, ns.
    const LIVE_BLOCK_NS: i64 = 5_000_000_000;
    /// `live` logs a pose at most this often (of stamp time), ns.
    const LIVE_POSE_EVERY_NS: i64 = 100_000_000;
    /// `live` colours heights over this range (the whole cloud is not known yet), m.
    const LIVE_HEIGHT_RANGE_M: (f32, f32) = (0.0, 2.5);

    /// `live`'s rerun stream, to a spawned viewer or an `.rrd` file, on the `time`
    /// timeline (the session's clock, s):
    /// - `world/scan`: each scan's points at its time, as they are assembled;
    /// - `world/robot`: the estimated pose (a transform, and an arrow along the heading);
    /// - `world/cloud/NNNN` and `world/trajectory/NNNN`: the map and the trajectory in
    ///   static blocks of 5 s of beam time, so the whole map stays in view as it grows
    ///   (the newest block appears when complete; until then `world/scan` shows it).
    #[derive(Debug)]
    pub struct LiveViewer {
        rec: rerun::RecordingStream,
        staged: Option<Staged>,
        scan: Option<(u64, i64)>,
        scan_points: Vec<[f32; 3]>,
        block_start_ns: Option<i64>,
        block_points: Vec<[f32; 3]>,
        blocks: u32,
        last_pose_ns: Option<i64>,
        track: Vec<[f32; 3]>,
        track_blocks: u32,
    }

    impl LiveViewer {
        /// Streams to `rrd` (written under a temporary name, renamed by
        /// [`LiveViewer::finish`]), or to a spawned rerun viewer.
        pub fn open(rrd: Option<&Path>) -> anyhow::Result<Option<Self>> {
            let builder = rerun::RecordingStreamBuilder::new("scantwin_live");
            let (rec, staged) = match rrd {
                Some(path) => {
                    let staged = Staged::new(path.to_owned());
                    let rec = builder
                        .save(staged.staging())
                        .with_context(|| format!("{}: cannot create", path.display()))?;
                    (rec, Some(staged))
                }
                None => {
                    let rec = builder.spawn().map_err(|e| {
                        // rerun's text spans lines (install hints): keep its first.
                        let why = e.to_string();
                        anyhow::anyhow!(
                            "cannot spawn the rerun viewer ({}): `pip install rerun-sdk==0.36.3` puts `rerun` on PATH, or give --rrd FILE",
                            why.lines().next().unwrap_or_default().trim().trim_end_matches('.')
                        )
                    })?;
                    (rec, None)
                }
            };
            rec.log_static(
                "world/robot/heading",
                &rerun::Arrows3D::from_vectors([[0.3_f32, 0.0, 0.0]])
                    .with_colors([0x1F77B4FF_u32])
                    .with_radii([0.01]),
            )?;
            Ok(Some(Self {
                rec,
                staged,
                scan: None,
                scan_points: Vec::new(),
                block_start_ns: None,
                block_points: Vec::new(),
                blocks: 0,
                last_pose_ns: None,
                track: Vec::new(),
                track_blocks: 0,
            }))
        }

        /// One assembled point (they come scan by scan).
        pub fn point(&mut self, point: &CloudPoint) -> anyhow::Result<()> {
            if self
                .scan
                .is_some_and(|(index, _)| index != point.scan_index)
            {
                self.end_scan()?;
            }
            if self.scan.is_none() {
                self.scan = Some((point.scan_index, point.stamp_ns));
            }
            let block_start_ns = *self.block_start_ns.get_or_insert(point.stamp_ns);
            if point.stamp_ns - block_start_ns >= LIVE_BLOCK_NS {
                self.end_block()?;
                self.block_start_ns = Some(point.stamp_ns);
            }
            let p = point.position_m.map(|v| v as f32);
            self.scan_points.push(p);
            self.block_points.push(p);
            Ok(())
        }

        /// One estimated pose (logged at most every 0.1 s of its stamps).
        pub fn pose(&mut self, pose: &StampedPose) -> anyhow::Result<()> {
            if self
                .last_pose_ns
                .is_some_and(|last| pose.stamp_ns - last < LIVE_POSE_EVERY_NS)
            {
                return Ok(());
            }
            self.last_pose_ns = Some(pose.stamp_ns);
            let p = &pose.pose;
            self.rec
                .set_duration_secs("time", pose.stamp_ns as f64 * 1e-9);
            self.rec.log(
                "world/robot",
                &rerun::Transform3D::from_translation_rotation(
                    [p.x_m as f32, p.y_m as f32, 0.0],
                    rerun::RotationAxisAngle::new(
                        [0.0, 0.0, 1.0],
                        rerun::Angle::from_radians(p.yaw_rad as f32),
                    ),
                ),
            )?;
            self.track.push([p.x_m as f32, p.y_m as f32, 0.0]);
            if self.track.len() >= (LIVE_BLOCK_NS / LIVE_POSE_EVERY_NS) as usize {
                self.end_track()?;
            }
            Ok(())
        }

        /// Logs what is still buffered and closes the stream (renaming the file).
        pub fn finish(mut self) -> anyhow::Result<()> {
            self.end_scan()?;
            self.end_block()?;
            self.end_track()?;
            self.rec
                .flush_blocking()
                .context("flushing the rerun recording")?;
            let Self { rec, staged, .. } = self;
            drop(rec);
            if let Some(staged) = staged {
                staged.commit()?;
            }
            Ok(())
        }

        fn end_scan(&mut self) -> anyhow::Result<()> {
            if let Some((_, stamp_ns)) = self.scan.take() {
                self.rec.set_duration_secs("time", stamp_ns as f64 * 1e-9);
                self.rec.log(
                    "world/scan",
                    &rerun::Points3D::new(self.scan_points.drain(..))
                        .with_colors([0xFF7F0EFF_u32])
                        .with_radii([0.015]),
                )?;
            }
            Ok(())
        }

        fn end_block(&mut self) -> anyhow::Result<()> {
            if self.block_points.is_empty() {
                return Ok(());
            }
            let (z_min, z_max) = LIVE_HEIGHT_RANGE_M;
            let colors: Vec<rerun::Color> = self
                .block_points
                .iter()
                .map(|p| height_color(p[2], z_min, z_max))
                .collect();
            self.rec.log_static(
                format!("world/cloud/{:04}", self.blocks),
                &rerun::Points3D::new(self.block_points.drain(..))
                    .with_colors(colors)
                    .with_radii([0.01]),
            )?;
            self.blocks += 1;
            Ok(())
        }

        fn end_track(&mut self) -> anyhow::Result<()> {
            if self.track.len() < 2 {
                return Ok(());
            }
            self.rec.log_static(
                format!("world/trajectory/{:04}", self.track_blocks),
                &rerun::LineStrips3D::new([self.track.clone()])
                    .with_colors([0x1F77B4FF_u32])
                    .with_radii([0.01]),
            )?;
            self.track_blocks += 1;
            // The next block starts where this one ends: the strip stays continuous.
            let last = self.track[self.track.len() - 1];
            self.track.clear();
            self.track.push(last);
            Ok(())
        }
    }

    /// Writes `path`: the circle drive's cloud with the nominal mount
    /// (`world/cloud/nominal`, grey) and with the calibrated one
    /// (`world/cloud/calibrated`, coloured by height), so the doubled surfaces of the
    /// first and the single ones of the second can be compared.
    pub fn write_calibration_rrd(
        path: &Path,
        nominal: &[[f32; 3]],
        calibrated: &[[f32; 3]],
    ) -> anyhow::Result<()> {
        let staged = Staged::new(path.to_owned());
        let rec = rerun::RecordingStreamBuilder::new("scantwin_calibrate")
            .save(staged.staging())
            .with_context(|| format!("{}: cannot create", path.display()))?;
        rec.log_static(
            "world/cloud/nominal",
            &rerun::Points3D::new(nominal.iter().copied())
                .with_colors([0x9E9E9EFF_u32])
                .with_radii([0.01]),
        )?;
        let (z_min, z_max) = calibrated
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[2]), hi.max(p[2]))
            });
        rec.log_static(
            "world/cloud/calibrated",
            &rerun::Points3D::new(calibrated.iter().copied())
                .with_colors(calibrated.iter().map(|p| height_color(p[2], z_min, z_max)))
                .with_radii([0.01]),
        )?;
        rec.flush_blocking()
            .context("flushing the rerun recording")?;
        drop(rec);
        staged.commit()?;
        Ok(())
    }

    /// Writes `path`: `world/truth`, `world/odometry`, `world/ekf` trajectories,
    /// `world/cloud` (static, coloured by height) and `world/scan` (each scan at its
    /// time on the `time` timeline).
    pub fn write_map_rrd(
        path: &Path,
        recording: &Path,
        cloud: &Path,
        estimated: &[StampedPose],
    ) -> anyhow::Result<()> {
        let staged = Staged::new(path.to_owned());
        let rec = rerun::RecordingStreamBuilder::new("scantwin_map")
            .save(staged.staging())
            .with_context(|| format!("{}: cannot create", path.display()))?;

        let reader = RecordingReader::open(recording)?;
        let robot = reader.robot_description().unwrap_or_default();
        let mut odometry = Ekf::new(
            &robot,
            EkfConfig::from_robot(&robot).with_mode(FusionMode::Odometry),
        );
        let mut truth = Vec::new();
        let mut odometry_poses = Vec::new();
        let start = estimated.first().map(|p| p.pose);
        if let Some(start) = start {
            odometry = Ekf::new(
                &robot,
                EkfConfig {
                    start_pose: start,
                    ..EkfConfig::from_robot(&robot).with_mode(FusionMode::Odometry)
                },
            );
        }
        for message in reader {
            match message? {
                Message::TruthPose(t) => {
                    let p = t.world_from_base.translation.vector;
                    truth.push([p.x as f32, p.y as f32, p.z as f32]);
                }
                m @ Message::Wheels(_) => {
                    odometry.push(&m);
                    odometry_poses.extend(
                        odometry
                            .poses()
                            .map(|p| [p.pose.x_m as f32, p.pose.y_m as f32, 0.0]),
                    );
                }
                _ => {}
            }
        }
        let ekf: Vec<[f32; 3]> = estimated
            .iter()
            .map(|p| [p.pose.x_m as f32, p.pose.y_m as f32, 0.0])
            .collect();
        for (name, strip, color) in [
            ("world/trajectory/truth", truth, 0x2CA02CFF_u32),
            ("world/trajectory/odometry", odometry_poses, 0xD62728FF),
            ("world/trajectory/ekf", ekf, 0x1F77B4FF),
        ] {
            if !strip.is_empty() {
                rec.log_static(
                    name,
                    &rerun::LineStrips3D::new([strip])
                        .with_colors([color])
                        .with_radii([0.01]),
                )?;
            }
        }

        let points = crate::cloud_out::read_cloud(cloud)?;
        let stride = points.len().div_ceil(MAX_MAP_POINTS).max(1);
        let (z_min, z_max) = points
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.position_m[2]), hi.max(p.position_m[2]))
            });
        let map: Vec<_> = points.iter().step_by(stride).collect();
        rec.log_static(
            "world/cloud",
            &rerun::Points3D::new(map.iter().map(|p| p.position_m))
                .with_colors(
                    map.iter()
                        .map(|p| height_color(p.position_m[2], z_min, z_max)),
                )
                .with_radii([0.01]),
        )?;
        let mut scans: BTreeMap<u32, (f64, Vec<[f32; 3]>)> = BTreeMap::new();
        for p in &points {
            let entry = scans.entry(p.scan).or_insert((p.time_s, Vec::new()));
            entry.1.push(p.position_m);
        }
        for (time_s, scan) in scans.values() {
            rec.set_duration_secs("time", *time_s);
            rec.log(
                "world/scan",
                &rerun::Points3D::new(scan.iter().copied()).with_radii([0.015]),
            )?;
        }
        rec.flush_blocking()
            .context("flushing the rerun recording")?;
        drop(rec);
        staged.commit()?;
        Ok(())
    }

    /// Blue (low) → green → red (high).
    fn height_color(z: f32, z_min: f32, z_max: f32) -> rerun::Color {
        let t = if z_max > z_min {
            ((z - z_min) / (z_max - z_min)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let r = (255.0 * (2.0 * t - 1.0).clamp(0.0, 1.0)) as u8;
        let b = (255.0 * (1.0 - 2.0 * t).clamp(0.0, 1.0)) as u8;
        let g = (255.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8;
        rerun::Color::from_rgb(r, g, b)
    }
}
