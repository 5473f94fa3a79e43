//! `scantwin demo`: the paper's experiment end to end on the twin. Simulate the
//! calibration circle with the paper's mount error and wheel slip, calibrate, simulate
//! the lab's closed loop, map it with the nominal and the calibrated mount (odometry
//! only and EKF), measure the room, and write `DIR/report.md` with its figures
//! (`DIR/fig*.png`, drawn by [`crate::figures`]) and, with the `viewer` feature,
//! `DIR/demo.rrd`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use scantwin_core::calibrate::CalibrationReport;
use scantwin_core::cloud_io::read_ply;
use scantwin_core::frames::MountAngles;
use scantwin_core::planes::{MeasureConfig, Plane, PointSet, inlier_deviations};
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::Message;
use scantwin_core::trajectory::StampedPose;
use scantwin_core::truth::SimulationTruth;
use scantwin_scenes::Scene;
use scantwin_sim::SimConfig;

use scantwin_core::planes::Measurement;

use crate::calibration::calibrate_recording;
use crate::figures::{
    self, DeviationPanel, DeviationSeries, DimensionPanel, LmHistory, TopView, Track,
};
use crate::mapping::{Fusion, MapSettings, MapSummary, map_recording};
use crate::measure::{MeasureRequest, measure};
use crate::output::write_file;
use crate::simulate::simulate_into;

/// The paper's calibrated angles, injected as the true mount error (rad).
pub const PAPER_MOUNT: MountAngles = MountAngles {
    alpha_rad: -0.0058,
    beta_rad: 0.0126,
    gamma_rad: 0.0355,
};
/// Wheel slip of the demo drives.
const SLIP: f64 = 0.02;
/// The paper's measured and actual lab dimensions (Table 3), m.
const PAPER_MEASURED: [(&str, f64, f64); 3] = [
    ("L1", 10.354, 10.330),
    ("L2", 5.859, 5.850),
    ("L3", 2.358, 2.350),
];

/// Most poses drawn per trajectory.
const TRACK_POINTS: usize = 5_000;

/// One map of the lab, as the demo reports it.
#[derive(Debug)]
pub struct MapRun {
    /// What it was mapped with.
    pub label: &'static str,
    /// Its report.
    pub summary: MapSummary,
    /// The cloud.
    pub cloud: PathBuf,
    /// The trajectory it was assembled with.
    pub trajectory: Vec<StampedPose>,
}

/// What the demo did: the calibration, the maps, and the files it wrote.
#[derive(Debug)]
pub struct DemoOutcome {
    /// The mount calibration of the circle.
    pub calibration: CalibrationReport,
    /// The mount the calibration should find (the injected one relative to the
    /// floor-levelled base), rad.
    pub truth_mount: [f64; 3],
    /// The lab's maps: nominal mount with odometry, with the EKF, calibrated with the EKF.
    pub maps: Vec<MapRun>,
    /// The output directory.
    pub out: PathBuf,
    /// `DIR/report.md`.
    pub report: PathBuf,
    /// The figures' files, in DIR.
    pub figures: Vec<&'static str>,
}

/// One measured cloud.
struct Measured {
    label: &'static str,
    /// Which mount: `nominal` or `calibrated`.
    mount: &'static str,
    cloud: PathBuf,
    config: MeasureConfig,
    measurement: Measurement,
}

/// A figure of the report: its file in DIR and the sentence saying what it shows.
struct Figure {
    file: &'static str,
    title: &'static str,
    caption: String,
}

/// Runs the demo into `out`, telling `step` what it starts on.
pub fn run_demo(out: &Path, mut step: impl FnMut(&str)) -> anyhow::Result<DemoOutcome> {
    #[allow(clippy::disallowed_methods)] // the demo reports its own wall time
    let started = Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let config = |seed| SimConfig {
        seed,
        mount_error: PAPER_MOUNT,
        slip_fraction: SLIP,
        ..SimConfig::default()
    };

    step("1/4 simulating the calibration circle …");
    let circle = Scene::resolve("calibration")?;
    simulate_into(&circle, &config(1), &out.join("calibration"))?;
    step("2/4 calibrating the mount …");
    let circle_recording = out.join("calibration/recording.mcap");
    let circle_calibration = calibrate_recording(&circle_recording)?;
    let truth_mount = circle_calibration
        .truth
        .as_ref()
        .map_or(PAPER_MOUNT.to_array(), |t| t.expected_rad);
    let calibration_file = circle_calibration.file();
    let calibration = circle_calibration.report;
    write_file(
        &out.join("calibration/calibration.json"),
        serde_json::to_string_pretty(&calibration)? + "\n",
    )?;

    step("3/4 simulating the lab's closed loop …");
    let lab = Scene::resolve("lab")?;
    let lab_summary = simulate_into(&lab, &config(2), &out.join("lab"))?;
    let lab_recording = out.join("lab/recording.mcap");

    step("4/4 mapping the lab and measuring the room …");
    let mut maps = Vec::new();
    // The estimator's own trajectories first (no refinement), then the default map
    // with the calibration, as `map --calibration CAL.toml` makes it.
    let calibrated = MapSettings::with_calibration(Some(&calibration_file));
    let estimator = |fusion| MapSettings {
        fusion,
        refine: false,
        ..MapSettings::default()
    };
    for (label, file, settings) in [
        (
            "nominal mount, odometry",
            "nominal_odometry",
            estimator(Fusion::Odometry),
        ),
        ("nominal mount, EKF", "nominal_ekf", estimator(Fusion::Ekf)),
        ("calibrated, default map", "calibrated_ekf", calibrated),
    ] {
        let cloud = out.join(format!("lab/{file}.ply"));
        let map = map_recording(&lab_recording, &settings, &cloud)?;
        let (summary, trajectory) = (map.summary, map.trajectory);
        write_file(
            &out.join(format!("lab/{file}.json")),
            serde_json::to_string_pretty(&summary)? + "\n",
        )?;
        maps.push(MapRun {
            label,
            summary,
            cloud,
            trajectory,
        });
    }

    let truth_path = out.join("lab/truth.json");
    let mut measured = Vec::new();
    for (run, mount) in maps[1..].iter().zip(["nominal", "calibrated"]) {
        let report = run.cloud.with_extension("measure.json");
        let outcome = measure(&MeasureRequest {
            cloud: run.cloud.clone(),
            truth: Some(truth_path.clone()),
            report,
        })?;
        let (config, measurement) = (outcome.config, outcome.measurement);
        measured.push(Measured {
            label: run.label,
            mount,
            cloud: run.cloud.clone(),
            config,
            measurement,
        });
    }
    // The same map with the exact mount: what the dimensions would be with a perfect
    // calibration, which separates the calibration's share of their error from the
    // trajectory's.
    let exact_cloud = out.join("lab/exact_mount_ekf.ply");
    let exact = MapSettings {
        mount_angles: Some(MountAngles::from_array(truth_mount)),
        ..calibrated
    };
    map_recording(&lab_recording, &exact, &exact_cloud)?;
    let exact_measurement = measure(&MeasureRequest {
        cloud: exact_cloud.clone(),
        truth: Some(truth_path.clone()),
        report: exact_cloud.with_extension("measure.json"),
    })?
    .measurement;

    step("drawing the figures …");
    let figures = write_figures(
        out,
        &calibration,
        truth_mount,
        &lab_recording,
        &lab_summary.truth,
        &maps,
        &measured,
    )?;
    let rrd = write_rrd(out, &lab_recording, &maps[2], &mut step)?;

    let report = report_markdown(
        &calibration,
        truth_mount,
        &lab_summary.truth,
        &maps,
        &measured,
        &exact_measurement,
        &figures,
        rrd.as_deref(),
        started.elapsed().as_secs_f64(),
    );
    let report_path = out.join("report.md");
    write_file(&report_path, &report)?;
    Ok(DemoOutcome {
        calibration,
        truth_mount,
        maps,
        out: out.to_owned(),
        report: report_path,
        figures: figures.iter().map(|f| f.file).collect(),
    })
}

/// `DIR/demo.rrd` (the calibrated EKF map: cloud by height, the three trajectories,
/// the scans over time) when built with the `viewer` feature; `None` without it.
fn write_rrd(
    out: &Path,
    recording: &Path,
    map: &MapRun,
    step: &mut impl FnMut(&str),
) -> anyhow::Result<Option<PathBuf>> {
    let path = out.join("demo.rrd");
    if cfg!(feature = "viewer") {
        crate::viewer::write_map_rrd(&path, recording, &map.cloud, &map.trajectory)?;
        Ok(Some(path))
    } else {
        step(&format!(
            "skipped {}: this scantwin was built without the `viewer` feature",
            path.display()
        ));
        Ok(None)
    }
}

/// Draws Figs. 8, 9, 11 and 12 into `out` from the demo's results; a figure without
/// data (no plane or dimension measured) is skipped with a message.
fn write_figures(
    out: &Path,
    calibration: &CalibrationReport,
    truth_mount: [f64; 3],
    lab_recording: &Path,
    lab_truth: &SimulationTruth,
    maps: &[MapRun],
    measured: &[Measured],
) -> anyhow::Result<Vec<Figure>> {
    let mut written = vec![lm_figure(out, calibration, truth_mount)?];
    // Each measured cloud once: its deviations for Fig. 9, the last one's points for
    // Fig. 11.
    let mut clouds = Vec::new();
    let mut deviations = Vec::new();
    for m in measured {
        let cloud = read_ply(&m.cloud).with_context(|| format!("{}", m.cloud.display()))?;
        let set = PointSet::from_cloud(&cloud)
            .map_err(|e| anyhow::anyhow!("{}: {e}", m.cloud.display()))?;
        let planes: Vec<Plane> = m
            .measurement
            .planes
            .iter()
            .map(|p| Plane {
                normal: p.normal,
                offset_m: p.offset_m,
            })
            .collect();
        let threshold_m = m.config.extraction.ransac.threshold_m;
        deviations.push((
            inlier_deviations(&set, &planes, threshold_m)
                .map_err(|e| anyhow::anyhow!("{}: {e}", m.cloud.display()))?,
            threshold_m,
        ));
        clouds.push(cloud);
    }
    written.extend(deviation_figure(out, measured, &deviations)?);
    let points: Vec<[f32; 3]> = clouds
        .last()
        .map(|cloud| cloud.points.iter().map(|p| p.position_m).collect())
        .unwrap_or_default();
    drop(clouds);
    written.push(top_view_figure(
        out,
        lab_recording,
        lab_truth,
        maps,
        points,
    )?);
    written.extend(dimension_figure(out, lab_truth, measured)?);
    Ok(written)
}

/// Fig. 8 from the calibration's history.
fn lm_figure(
    out: &Path,
    calibration: &CalibrationReport,
    truth_mount: [f64; 3],
) -> anyhow::Result<Figure> {
    let history = LmHistory {
        rmse_m: calibration.history.iter().map(|r| r.rmse_m).collect(),
        angles_rad: calibration.history.iter().map(|r| r.angles_rad).collect(),
        truth_rad: Some(truth_mount),
    };
    figures::lm_history(&out.join("fig8_lm.png"), &history)?;
    Ok(Figure {
        file: "fig8_lm.png",
        title: "LM iterations (the paper's Fig. 8)",
        caption: format!(
            "The calibration's {} outer iterations (association, then LM): the RMS \
             residual between the circle's two passes (top) and the angles α, β, γ \
             (bottom) from the nominal mount (0) on, against the injected angles \
             (dashed).",
            calibration.iterations
        ),
    })
}

/// Fig. 9: the ceiling and the wall with the most inliers in the calibrated cloud,
/// each measured cloud's deviations (`deviations[k]`: per plane of `measured[k]`, and
/// the inlier threshold).
fn deviation_figure(
    out: &Path,
    measured: &[Measured],
    deviations: &[(Vec<Vec<f64>>, f64)],
) -> anyhow::Result<Option<Figure>> {
    let wall = measured.last().and_then(|m| {
        m.measurement
            .planes
            .iter()
            .filter(|p| p.name.starts_with("wall_"))
            .max_by_key(|p| p.inliers)
            .map(|p| p.name.clone())
    });
    let range_m = deviations.first().map_or(0.05, |d| d.1);
    let mut panels = Vec::new();
    for surface in std::iter::once("ceiling".to_owned()).chain(wall) {
        let series: Vec<DeviationSeries> = measured
            .iter()
            .zip(deviations)
            .filter_map(|(m, (per_plane, _))| {
                let k = m
                    .measurement
                    .planes
                    .iter()
                    .position(|p| p.name == surface)?;
                Some(DeviationSeries {
                    label: format!("{} mount", m.mount),
                    deviations_m: per_plane[k].clone(),
                })
            })
            .collect();
        if !series.is_empty() {
            panels.push(DeviationPanel {
                surface,
                range_m,
                series,
            });
        }
    }
    if panels.is_empty() {
        tracing::warn!("skipped fig9_deviation.png: neither the ceiling nor a wall was measured");
        return Ok(None);
    }
    figures::deviation_histograms(&out.join("fig9_deviation.png"), &panels)?;
    let surfaces: Vec<&str> = panels.iter().map(|p| p.surface.as_str()).collect();
    Ok(Some(Figure {
        file: "fig9_deviation.png",
        title: "Point deviations (the paper's Fig. 9)",
        caption: format!(
            "Histograms of the signed distances of the EKF lab clouds' points to the fitted \
             {} planes (the points within the measurement's {:.0} mm RANSAC band; the wall \
             is the one with the most inliers), nominal against calibrated mount.",
            surfaces.join(" and "),
            range_m * 1e3
        ),
    }))
}

/// Fig. 11: `points` (the calibrated EKF cloud) between floor and ceiling, with the
/// truth, odometry and EKF trajectories.
fn top_view_figure(
    out: &Path,
    lab_recording: &Path,
    lab_truth: &SimulationTruth,
    maps: &[MapRun],
    points: Vec<[f32; 3]>,
) -> anyhow::Result<Figure> {
    let height = |name: &str| {
        lab_truth
            .planes
            .iter()
            .find(|p| p.name == name && p.normal[2].abs() > 0.9)
            .map(|p| p.offset_m / p.normal[2])
    };
    let heights_m = match (height("floor"), height("ceiling")) {
        (Some(floor), Some(ceiling)) if ceiling > floor + 0.2 => (floor + 0.05, ceiling - 0.05),
        _ => {
            let z = points.iter().map(|p| f64::from(p[2]));
            let lo = z.clone().fold(f64::INFINITY, f64::min);
            let hi = z.fold(f64::NEG_INFINITY, f64::max);
            (lo, hi.max(lo + 0.1))
        }
    };
    let planar =
        |poses: &[StampedPose]| thin(poses.iter().map(|p| [p.pose.x_m, p.pose.y_m]).collect());
    let tracks = vec![
        Track {
            label: "truth".to_owned(),
            points_m: thin(truth_track(lab_recording)?),
        },
        Track {
            label: "odometry".to_owned(),
            points_m: planar(&maps[0].trajectory),
        },
        Track {
            label: "EKF (odometry + IMU)".to_owned(),
            points_m: planar(&maps[1].trajectory),
        },
    ];
    figures::top_view(
        &out.join("fig11_topview.png"),
        &TopView {
            points_m: points,
            heights_m,
            tracks,
        },
    )?;
    Ok(Figure {
        file: "fig11_topview.png",
        title: "Top view of the lab (the paper's Fig. 11)",
        caption: format!(
            "The calibrated EKF cloud seen from above, coloured by height between {:.2} and \
             {:.2} m (floor and ceiling left out), with the true, odometry-only and EKF \
             trajectories of the closed loop.",
            heights_m.0, heights_m.1
        ),
    })
}

/// Fig. 12: the L1, L2, L3 spreads of each measured cloud against the truth.
fn dimension_figure(
    out: &Path,
    lab_truth: &SimulationTruth,
    measured: &[Measured],
) -> anyhow::Result<Option<Figure>> {
    let mut panels = Vec::new();
    for (name, _, _) in PAPER_MEASURED {
        let boxes: Vec<(String, _)> = measured
            .iter()
            .filter_map(|m| {
                let d = m.measurement.dimensions.iter().find(|d| d.name == name)?;
                Some((m.mount.to_owned(), d.spread))
            })
            .collect();
        if !boxes.is_empty() {
            panels.push(DimensionPanel {
                name: name.to_owned(),
                truth_m: lab_truth
                    .dimensions
                    .iter()
                    .find(|d| d.name == name)
                    .map(|d| d.distance_m),
                boxes,
            });
        }
    }
    if panels.is_empty() {
        tracing::warn!("skipped fig12_dimensions.png: no dimension was measured");
        return Ok(None);
    }
    figures::dimension_boxplots(&out.join("fig12_dimensions.png"), &panels)?;
    Ok(Some(Figure {
        file: "fig12_dimensions.png",
        title: "Room dimensions (the paper's Fig. 12)",
        caption: "Boxplots of the distances between opposite planes (each plane's inliers to \
                  the other plane, both ways, pooled) for L1, L2, L3 from the nominal and the \
                  calibrated EKF clouds, with the truth dashed."
            .to_owned(),
    }))
}

/// The true (x, y) of the base through `recording`'s `/truth/pose`.
fn truth_track(recording: &Path) -> anyhow::Result<Vec<[f64; 2]>> {
    let mut track = Vec::new();
    for message in RecordingReader::open(recording)? {
        if let Message::TruthPose(t) = message? {
            let p = t.world_from_base.translation.vector;
            track.push([p.x, p.y]);
        }
    }
    Ok(track)
}

/// At most [`TRACK_POINTS`] evenly spaced points, the last one kept.
fn thin(points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let stride = points.len().div_ceil(TRACK_POINTS).max(1);
    if stride == 1 {
        return points;
    }
    let last = points.last().copied();
    let mut thinned: Vec<[f64; 2]> = points.into_iter().step_by(stride).collect();
    if let Some(last) = last
        && thinned.last() != Some(&last)
    {
        thinned.push(last);
    }
    thinned
}

fn report_markdown(
    calibration: &CalibrationReport,
    truth_mount: [f64; 3],
    lab_truth: &SimulationTruth,
    maps: &[MapRun],
    measured: &[Measured],
    exact: &Measurement,
    figures: &[Figure],
    rrd: Option<&Path>,
    wall_s: f64,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# scantwin demo: the paper's experiment on the twin\n");
    let _ = writeln!(
        md,
        "Injected mount error α, β, γ = {:.4}, {:.4}, {:.4} rad (the paper's calibrated angles); \
         wheel slip {SLIP}; default sensor noise. Wall time {wall_s:.1} s.\n",
        PAPER_MOUNT.alpha_rad, PAPER_MOUNT.beta_rad, PAPER_MOUNT.gamma_rad
    );
    let _ = writeln!(
        md,
        "## Mount calibration (calibration scene, one circle of r = 0.83 m)\n\n\
         The chassis rests pitched on its wheels, so what a calibration from planar poses \
         can recover is the mount relative to the floor-levelled base: the injected angles \
         composed with the chassis' resting roll and pitch (column *true*). The beams are \
         posed by the gyro's heading and the wheels' distance, and the angles solved \
         together with a correction of that trajectory (the gyro bias's heading ramp and \
         walk, the slip's distance scale); σ includes what that correction costs. On this \
         small circle yaw is uncertain by about 1 mrad whatever the trajectory; the \
         `calibration-wide` scene (r = 1.8 m) pins it to about 0.4 mrad.\n"
    );
    let _ = writeln!(
        md,
        "| angle | injected (rad) | true (rad) | estimated (rad) | σ (rad) | error (mrad) | error / σ |"
    );
    let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- |");
    let estimated = calibration.angles().to_array();
    let mut worst_mrad = 0.0_f64;
    for (k, name) in ["α (yaw)", "β (pitch)", "γ (roll)"].iter().enumerate() {
        let error = estimated[k] - truth_mount[k];
        worst_mrad = worst_mrad.max(error.abs() * 1e3);
        let _ = writeln!(
            md,
            "| {name} | {:+.4} | {:+.5} | {:+.5} | {:.1e} | {:+.3} | {:+.1} |",
            PAPER_MOUNT.to_array()[k],
            truth_mount[k],
            estimated[k],
            calibration.sigma_rad[k],
            error * 1e3,
            error / calibration.sigma_rad[k]
        );
    }
    let _ = writeln!(
        md,
        "\nGoal: each angle within 0.5 mrad. {}",
        if worst_mrad <= 0.5 {
            format!("Met (largest error {worst_mrad:.2} mrad).")
        } else {
            format!(
                "Missed by {:.2} mrad (largest error {worst_mrad:.2} mrad): one circle of \
                 r = 0.83 m determines yaw only to σ ≈ 1–2 mrad once the trajectory's heading \
                 is left free, and the error is within {:.1} σ.",
                worst_mrad - 0.5,
                (0..3)
                    .map(|k| ((estimated[k] - truth_mount[k]) / calibration.sigma_rad[k]).abs())
                    .fold(0.0, f64::max)
            )
        }
    );
    let _ = writeln!(
        md,
        "\nRMSE between the two views: {:.4} m before, {:.4} m after ({} iterations, {}).\n",
        calibration.rmse_before_m,
        calibration.rmse_after_m,
        calibration.iterations,
        if calibration.converged {
            "converged"
        } else {
            "not converged"
        }
    );
    let _ = writeln!(
        md,
        "## Lab maps (closed loop, {:.0} s)\n",
        lab_truth.duration_s
    );
    let _ = writeln!(
        md,
        "| map | points | density d̄ (m) | trajectory RMS (m) | final drift (m) | cloud error RMS (m) | p95 (m) |"
    );
    let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- |");
    for run in maps {
        let s = &run.summary;
        let t = s.report.trajectory_error.as_ref();
        let c = s.report.cloud_error.as_ref();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            run.label,
            s.points,
            fmt(s.density_m),
            fmt(t.map(|t| t.rms_position_m)),
            fmt(t.map(|t| t.final_position_m)),
            fmt(c.map(|c| c.rms_m)),
            fmt(c.map(|c| c.p95_m)),
        );
    }
    let _ = writeln!(
        md,
        "\nClouds: {}.\n",
        maps.iter()
            .map(|m| format!("`{}`", file_name(&m.cloud)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(md, "## Room dimensions (the paper's Table 3)\n");
    let mut header = "| dimension | truth (m) |".to_owned();
    for m in measured {
        let _ = write!(header, " {} (m) | error (mm) |", m.label);
    }
    let _ = writeln!(md, "{header} paper measured (m) | paper actual (m) |");
    let _ = writeln!(md, "|{}", " --- |".repeat(4 + 2 * measured.len()));
    for (name, paper_measured, paper_actual) in PAPER_MEASURED {
        let truth = lab_truth
            .dimensions
            .iter()
            .find(|d| d.name == name)
            .map(|d| d.distance_m);
        let mut row = format!("| {name} | {} |", fmt(truth));
        for m in measured {
            let value = m
                .measurement
                .dimensions
                .iter()
                .find(|d| d.name == name)
                .map(|d| d.distance_m);
            let error = value
                .zip(truth)
                .map(|(v, t)| format!("{:+.1}", (v - t) * 1e3));
            let _ = write!(
                row,
                " {} | {} |",
                fmt(value),
                error.unwrap_or_else(|| "–".to_owned())
            );
        }
        let _ = writeln!(md, "{row} {paper_measured:.3} | {paper_actual:.3} |");
    }
    if let Some(calibrated) = measured.iter().find(|m| m.mount == "calibrated") {
        let worst_mm = PAPER_MEASURED
            .iter()
            .filter_map(|(name, _, _)| {
                let truth = lab_truth.dimensions.iter().find(|d| d.name == *name)?;
                let value = calibrated
                    .measurement
                    .dimensions
                    .iter()
                    .find(|d| d.name == *name)?;
                Some(((value.distance_m - truth.distance_m) * 1e3).abs())
            })
            .fold(0.0_f64, f64::max);
        let _ = writeln!(
            md,
            "\nGoal: L1, L2, L3 each within 5 mm with the calibrated mount. {}",
            if worst_mm <= 5.0 {
                format!("Met (largest error {worst_mm:.1} mm).")
            } else {
                format!(
                    "Missed by {:.1} mm (largest error {worst_mm:.1} mm). Not for the \
                     calibration: mapped with the exact mount, the same recording measures \
                     {} (`exact_mount_ekf.ply`). What limits it is the EKF trajectory, whose \
                     errors along the room (distance scale and heading, the trajectory RMS \
                     above) move the walls.",
                    worst_mm - 5.0,
                    PAPER_MEASURED
                        .iter()
                        .filter_map(|(name, _, _)| {
                            let truth = lab_truth.dimensions.iter().find(|d| d.name == *name)?;
                            let value = exact.dimensions.iter().find(|d| d.name == *name)?;
                            Some(format!(
                                "{name} {:+.1} mm",
                                (value.distance_m - truth.distance_m) * 1e3
                            ))
                        })
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        );
    }
    if !figures.is_empty() {
        let _ = writeln!(md, "\n## Figures\n");
    }
    for figure in figures {
        let _ = writeln!(
            md,
            "### {}\n\n![{}]({})\n\n{}\n",
            figure.title, figure.title, figure.file, figure.caption
        );
    }
    let _ = writeln!(
        md,
        "{}",
        match rrd {
            Some(path) => format!(
                "The calibrated EKF map for the rerun viewer: `{}` (`rerun {}`).",
                file_name(path),
                file_name(path)
            ),
            None =>
                "No `demo.rrd`: this scantwin was built without the `viewer` feature.".to_owned(),
        }
    );
    md
}

fn fmt(value: Option<f64>) -> String {
    value.map_or_else(|| "–".to_owned(), |v| format!("{v:.4}"))
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

impl std::fmt::Display for DemoOutcome {
    /// The console summary `scantwin demo` ends with.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let errors_mrad: Vec<String> = self
            .calibration
            .angles()
            .to_array()
            .iter()
            .zip(self.truth_mount)
            .map(|(e, t)| format!("{:+.2}", (e - t) * 1e3))
            .collect();
        writeln!(
            f,
            "calibration error against the truth (mrad): α {}, β {}, γ {}",
            errors_mrad[0], errors_mrad[1], errors_mrad[2]
        )?;
        for run in &self.maps {
            if let (Some(t), Some(c)) = (
                &run.summary.report.trajectory_error,
                &run.summary.report.cloud_error,
            ) {
                writeln!(
                    f,
                    "{:<26} trajectory RMS {:.3} m, cloud error RMS {:.3} m",
                    run.label, t.rms_position_m, c.rms_m
                )?;
            }
        }
        writeln!(
            f,
            "report: {}  (clouds and recordings under {})",
            self.report.display(),
            self.out.display()
        )?;
        writeln!(f, "figures: {}", self.figures.join(", "))
    }
}
