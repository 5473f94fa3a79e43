//! The console summary of a map.

use std::fmt;

use scantwin_core::refine::PlaneFitConfig;

use super::{MapSummary, PlaneFitOutcome};

impl fmt::Display for MapSummary {
    /// The console summary `scantwin map` prints.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let summary = self;
        if let Some(a) = &summary.truth_alignment {
            writeln!(
                f,
                "truth from {}: {} of {} scans paired by content ({} ambiguous, {} off the clock), clock offset {:.4} s (±{:.1} ms)",
                a.truth_from,
                a.matched_scans,
                a.scans,
                a.ambiguous_scans,
                a.rejected_scans,
                a.clock_offset_ns as f64 * 1e-9,
                a.clock_offset_spread_ns as f64 * 1e-6
            )?;
        }
        if let Some(o) = &summary.odometry {
            writeln!(
                f,
                "odometry: calibrated r_L {:.6} m, r_R {:.6} m, b {:.6} m",
                o.wheel_radius_left_m, o.wheel_radius_right_m, o.wheel_separation_m
            )?;
        }
        writeln!(
            f,
            "{} points ({} fusion, {}), density d̄ = {}",
            summary.points,
            summary.fusion,
            summary.fusion_choice,
            summary
                .density_m
                .map_or("n/a".to_owned(), |d| format!("{d:.4} m"))
        )?;
        if let Some(t) = &summary.report.trajectory_error {
            writeln!(
                f,
                "trajectory vs truth: RMS {:.4} m, final drift {:.4} m, RMS yaw {:.3}°, height RMS {:.4} m (max {:.4} m)",
                t.rms_position_m,
                t.final_position_m,
                t.rms_yaw_rad.to_degrees(),
                t.rms_z_m,
                t.max_z_m
            )?;
        }
        if let Some(c) = &summary.report.cloud_error {
            writeln!(
                f,
                "cloud vs true hits: RMS {:.4} m, p95 {:.4} m, max {:.4} m ({} points)",
                c.rms_m, c.p95_m, c.max_m, c.count
            )?;
        }
        if let Some(r) = &summary.refine {
            writeln!(
                f,
                "refine: {} submaps, {} candidates: {} accepted, {} partial (degenerate), {} rejected; {}; corrections RMS {:.4} m, max {:.4} m; {:.2} s",
                r.report.submaps,
                r.report.candidates,
                r.report.accepted,
                r.report.accepted_partial,
                r.report.rejected,
                r.report.loop_note,
                r.report.correction_rms_m,
                r.report.correction_max_m,
                r.time_s
            )?;
            if let (Some(before), Some(after)) =
                (&r.trajectory_error_before, &r.trajectory_error_after)
            {
                writeln!(
                    f,
                    "refine: trajectory RMS {:.4} m before, {:.4} m smoothed, {:.4} m registered, {:.4} m after the plane fit",
                    before.rms_position_m,
                    r.trajectory_error_smoothed
                        .map_or(f64::NAN, |e| e.rms_position_m),
                    r.trajectory_error_registered
                        .map_or(f64::NAN, |e| e.rms_position_m),
                    after.rms_position_m
                )?;
            }
            match &r.plane_fit {
                PlaneFitOutcome::Fitted(fit) => writeln!(
                    f,
                    "refine: plane fit: {} planes, {} beams, range RMS {:.4} m (first round) → {:.4} m (last round, narrower gate), corrections up to {:.4} m and {:.2} mrad ({} rounds{})",
                    fit.planes,
                    fit.assigned_beams,
                    fit.rms_before_m,
                    fit.rms_after_m,
                    fit.max_position_correction_m,
                    fit.max_heading_correction_rad * 1e3,
                    fit.rounds,
                    if fit.converged { "" } else { ", not converged" }
                )
                .and_then(|()| {
                    if !fit.scale.free {
                        writeln!(
                            f,
                            "refine: distance scale held: the EKF learns its own at the turns (--fusion ekf-fixed-scale or calibrated wheels free it)"
                        )
                    } else if fit.scale.observed {
                        writeln!(
                            f,
                            "refine: distance scale from the walls {:+.3} % ± {:.3} %",
                            fit.scale.correction * 100.0,
                            fit.scale.sigma * 100.0
                        )
                    } else {
                        writeln!(
                            f,
                            "refine: distance scale held: {} (σ {:.3} % against the prior's {:.1} %)",
                            if fit.scale.cross_check.is_some_and(|c| !c.agrees()) {
                                "the walls facing x and those facing y disagree on it"
                            } else {
                                "the walls do not observe it (no far wall in view)"
                            },
                            fit.scale.sigma * 100.0,
                            PlaneFitConfig::default().scale_sigma * 100.0
                        )
                    }
                })?,
                PlaneFitOutcome::Skipped(why) => writeln!(f, "refine: plane fit skipped: {why:?}")?,
            }
            let c = &r.consistency;
            let show = |v: Option<f64>| v.map_or_else(|| "–".to_owned(), |v| format!("{v:.5}"));
            writeln!(
                f,
                "refine: consistency with the planes (robust σ of range residuals / range): EKF {}, refined {} (the fit from the {} trajectory)",
                show(c.ekf),
                show(c.refined),
                c.start
            )?;
            if let Some(why) = &c.first_start_declined {
                writeln!(
                    f,
                    "refine: the fit from the first start was not kept: {why}"
                )?;
            }
            if let Some(why) = &r.declined {
                writeln!(f, "refine: declined: {why}; the map is the estimator's")?;
            }
        }
        Ok(())
    }
}
