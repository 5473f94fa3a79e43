//! `scantwin demo`: the paper's experiment end to end on the twin. Simulate the
//! calibration circle with the paper's mount error and wheel slip, calibrate, simulate
//! the lab's closed loop, map it with the nominal and the calibrated mount (odometry
//! only and EKF), measure the room, and write `DIR/report.md`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use scantwin_core::frames::MountAngles;
use scantwin_scenes::Scene;
use scantwin_sim::SimConfig;

use crate::cli::{DemoArgs, Fusion};
use crate::cmd::map::{MapSummary, map_recording};
use crate::cmd::{calibrate, measure, simulate};
use scantwin_core::planes::Measurement;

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

/// One map of the lab, as the demo reports it.
struct MapRun {
    label: &'static str,
    summary: MapSummary,
    cloud: PathBuf,
}

pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    #[allow(clippy::disallowed_methods)] // the demo reports its own wall time
    let started = Instant::now();
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let config = |seed| SimConfig {
        seed,
        mount_error: PAPER_MOUNT,
        slip_fraction: SLIP,
        ..SimConfig::default()
    };

    println!("1/4 simulating the calibration circle …");
    let circle = Scene::resolve("calibration")?;
    simulate::simulate_into(&circle, &config(1), &out.join("calibration"))?;
    println!("2/4 calibrating the mount …");
    let circle_recording = out.join("calibration/recording.mcap");
    let (calibration, _) = calibrate::calibrate_recording(&circle_recording)?;
    std::fs::write(
        out.join("calibration/calibration.json"),
        serde_json::to_string_pretty(&calibration)? + "\n",
    )?;

    println!("3/4 simulating the lab's closed loop …");
    let lab = Scene::resolve("lab")?;
    let lab_summary = simulate::simulate_into(&lab, &config(2), &out.join("lab"))?;
    let lab_recording = out.join("lab/recording.mcap");

    println!("4/4 mapping the lab and measuring the room …");
    let mut maps = Vec::new();
    for (label, file, mount, fusion) in [
        (
            "nominal mount, odometry",
            "nominal_odometry",
            None,
            Fusion::Odometry,
        ),
        ("nominal mount, EKF", "nominal_ekf", None, Fusion::Ekf),
        (
            "calibrated mount, EKF",
            "calibrated_ekf",
            Some(calibration.angles()),
            Fusion::Ekf,
        ),
    ] {
        let cloud = out.join(format!("lab/{file}.ply"));
        let (summary, _) = map_recording(&lab_recording, mount, fusion, None, &cloud)?;
        std::fs::write(
            out.join(format!("lab/{file}.json")),
            serde_json::to_string_pretty(&summary)? + "\n",
        )?;
        maps.push(MapRun {
            label,
            summary,
            cloud,
        });
    }

    let truth_path = out.join("lab/truth.json");
    let mut measured = Vec::new();
    for run in &maps[1..] {
        let report = run.cloud.with_extension("measure.json");
        let (_, measurement) = measure::measure_into(&run.cloud, Some(&truth_path), &report)?;
        measured.push((run.label, measurement));
    }

    let report = report_markdown(
        &calibration,
        &lab_summary.truth,
        &maps,
        &measured,
        started.elapsed().as_secs_f64(),
    );
    let report_path = out.join("report.md");
    std::fs::write(&report_path, &report)
        .with_context(|| format!("{}: cannot write", report_path.display()))?;
    print_summary(&calibration, &maps, out, &report_path);
    Ok(())
}

fn report_markdown(
    calibration: &scantwin_core::calibrate::CalibrationReport,
    lab_truth: &scantwin_core::truth::SimulationTruth,
    maps: &[MapRun],
    measured: &[(&str, Measurement)],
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
        "## Mount calibration (calibration scene, one circle of r = 0.83 m)\n"
    );
    let _ = writeln!(
        md,
        "| angle | injected (rad) | estimated (rad) | σ (rad) | error (mrad) |"
    );
    let _ = writeln!(md, "| --- | --- | --- | --- | --- |");
    let estimated = calibration.angles().to_array();
    for (k, name) in ["α (yaw)", "β (pitch)", "γ (roll)"].iter().enumerate() {
        let injected = PAPER_MOUNT.to_array()[k];
        let _ = writeln!(
            md,
            "| {name} | {injected:+.4} | {:+.5} | {:.1e} | {:+.3} |",
            estimated[k],
            calibration.sigma_rad[k],
            (estimated[k] - injected) * 1e3
        );
    }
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
    for (label, _) in measured {
        let _ = write!(header, " {label} (m) | error (mm) |");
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
        for (_, measurement) in measured {
            let value = measurement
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

fn print_summary(
    calibration: &scantwin_core::calibrate::CalibrationReport,
    maps: &[MapRun],
    out: &Path,
    report: &Path,
) {
    let errors_mrad: Vec<String> = calibration
        .angles()
        .to_array()
        .iter()
        .zip(PAPER_MOUNT.to_array())
        .map(|(e, t)| format!("{:+.2}", (e - t) * 1e3))
        .collect();
    println!(
        "calibration error (mrad): α {}, β {}, γ {}",
        errors_mrad[0], errors_mrad[1], errors_mrad[2]
    );
    for run in maps {
        if let (Some(t), Some(c)) = (
            &run.summary.report.trajectory_error,
            &run.summary.report.cloud_error,
        ) {
            println!(
                "{:<26} trajectory RMS {:.3} m, cloud error RMS {:.3} m",
                run.label, t.rms_position_m, c.rms_m
            );
        }
    }
    println!(
        "report: {}  (clouds and recordings under {})",
        report.display(),
        out.display()
    );
}
