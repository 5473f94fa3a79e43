//! rerun recordings (`.rrd`) of a map: the truth, odometry and EKF trajectories, the
//! cloud coloured by height, and the scans over time. Behind the default `viewer`
//! feature; without it, `--rrd` is refused with a one-line error.

#[cfg(feature = "viewer")]
pub use enabled::{write_calibration_rrd, write_map_rrd};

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
    use scantwin_core::ekf::{Ekf, EkfConfig, FusionMode};
    use scantwin_core::recording::RecordingReader;
    use scantwin_core::sensor::Message;
    use scantwin_core::trajectory::StampedPose;

    use crate::output::Staged;

    /// Most cloud points logged as the static map.
    const MAX_MAP_POINTS: usize = 2_000_000;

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
