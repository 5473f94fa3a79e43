//! A sweep's results: one row per run, its CSV and the summary table (mean and worst of
//! every metric per parameter value).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;

use crate::output::Staged;
use crate::pipeline::RunMetrics;
use crate::sweep::grid::{Grid, GridPoint, Param};

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Its grid point.
    pub point: GridPoint,
    /// Its scores.
    pub metrics: RunMetrics,
}

/// The metric columns, in order, with their values (empty: does not apply or not
/// produced). Names end in their unit: `_rad`, `_m`, `_s`.
pub fn metrics(m: &RunMetrics) -> Vec<(String, Option<f64>)> {
    let angle = |k: usize| m.angle_error_rad.map(|a| a[k]);
    let mut out = vec![
        ("alpha_err_rad".to_owned(), angle(0)),
        ("beta_err_rad".to_owned(), angle(1)),
        ("gamma_err_rad".to_owned(), angle(2)),
    ];
    for (name, error) in &m.dimension_error_m {
        out.push((format!("dim_{name}_err_m"), *error));
    }
    out.extend([
        ("traj_rms_m".to_owned(), m.trajectory_rms_m),
        ("traj_final_m".to_owned(), m.trajectory_final_m),
        ("cloud_rms_m".to_owned(), m.cloud_rms_m),
        ("wall_s".to_owned(), Some(m.wall_s)),
    ]);
    out
}

/// The metric names a scene's runs have (`dim_<name>_err_m` for each of its truth
/// dimensions).
pub fn metric_names(dimension_names: &[String]) -> Vec<String> {
    let blank = RunMetrics {
        angle_error_rad: None,
        dimension_error_m: dimension_names.iter().map(|n| (n.clone(), None)).collect(),
        trajectory_rms_m: None,
        trajectory_final_m: None,
        cloud_rms_m: None,
        wall_s: 0.0,
        notes: Vec::new(),
    };
    metrics(&blank).into_iter().map(|(name, _)| name).collect()
}

/// Writes the CSV (under `.partial`, renamed when complete): `run`, `scene`, every
/// parameter, every metric, `notes`. Numbers are printed in their shortest exact form.
pub fn write_csv(path: &Path, scene: &str, rows: &[Row]) -> anyhow::Result<()> {
    let mut text = String::new();
    let mut header: Vec<String> = vec!["run".into(), "scene".into()];
    header.extend(Param::ALL.iter().map(|p| p.name().to_owned()));
    if let Some(first) = rows.first() {
        header.extend(metrics(&first.metrics).into_iter().map(|(name, _)| name));
    }
    header.push("notes".into());
    let _ = writeln!(text, "{}", header.join(","));
    for row in rows {
        let mut cells = vec![row.point.index.to_string(), csv_cell(scene)];
        cells.extend(
            Param::ALL
                .iter()
                .map(|p| p.format(p.value(&row.point.settings))),
        );
        cells.extend(
            metrics(&row.metrics)
                .into_iter()
                .map(|(_, v)| v.map_or_else(String::new, |v| format!("{v}"))),
        );
        cells.push(csv_cell(&row.metrics.notes.join("; ")));
        let _ = writeln!(text, "{}", cells.join(","));
    }
    let staged = Staged::new(path.to_owned());
    std::fs::write(staged.staging(), text)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    staged.commit()?;
    Ok(())
}

/// RFC 4180 quoting when needed.
fn csv_cell(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

/// How a metric is shown: its unit for people, and the factor from its SI value.
pub fn display_unit(metric: &str) -> (&'static str, f64) {
    if metric.ends_with("_rad") {
        ("mrad", 1e3)
    } else if metric.ends_with("_m") {
        ("mm", 1e3)
    } else {
        ("s", 1.0)
    }
}

/// The value of largest magnitude, sign kept: the worst of an error.
pub fn worst(values: &[f64]) -> Option<f64> {
    values
        .iter()
        .copied()
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
}

/// The summary table: one block per swept parameter, a column per value, a line per
/// metric with its mean and worst (largest magnitude) over the runs with that value,
/// in mrad / mm / s. Metrics no run produced are left out.
pub fn summary(grid: &Grid, rows: &[Row]) -> String {
    let Some(first) = rows.first() else {
        return String::new();
    };
    let names: Vec<String> = metrics(&first.metrics)
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    let table: Vec<Vec<Option<f64>>> = rows
        .iter()
        .map(|r| metrics(&r.metrics).into_iter().map(|(_, v)| v).collect())
        .collect();
    let shown: Vec<usize> = (0..names.len())
        .filter(|&k| table.iter().any(|values| values[k].is_some()))
        .collect();
    let mut blocks: Vec<(String, Vec<Column>)> = Vec::new();
    let swept: Vec<_> = grid.swept().collect();
    if swept.is_empty() {
        blocks.push((
            "all runs".into(),
            vec![(String::new(), (0..rows.len()).collect())],
        ));
    }
    for axis in swept {
        let columns = axis
            .values
            .iter()
            .map(|&value| {
                let members = (0..rows.len())
                    .filter(|&i| axis.param.value(&rows[i].point.settings) == value)
                    .collect();
                (axis.param.format(value), members)
            })
            .collect();
        blocks.push((axis.param.name().into(), columns));
    }
    let mut out = String::new();
    for (title, columns) in blocks {
        let _ = write!(out, "{:<22}", format!("{title}: mean / worst"));
        for (value, members) in &columns {
            let _ = write!(
                out,
                " {:>19}",
                format!(
                    "{value} ({} run{})",
                    members.len(),
                    if members.len() == 1 { "" } else { "s" }
                )
            );
        }
        let _ = writeln!(out);
        for &k in &shown {
            let (unit, factor) = display_unit(&names[k]);
            let short_name = names[k]
                .trim_end_matches("_rad")
                .trim_end_matches("_m")
                .trim_end_matches("_s");
            let _ = write!(out, "{:<22}", format!("  {short_name} ({unit})"));
            for (_, members) in &columns {
                let values: Vec<f64> = members.iter().filter_map(|&i| table[i][k]).collect();
                let cell = match worst(&values) {
                    None => "–".to_owned(),
                    Some(worst) => {
                        let mean = values.iter().sum::<f64>() / values.len() as f64;
                        format!("{} / {}", short(mean * factor), short(worst * factor))
                    }
                };
                let _ = write!(out, " {cell:>19}");
            }
            let _ = writeln!(out);
        }
    }
    out
}

/// A column of the summary: a parameter value and the rows that have it.
type Column = (String, Vec<usize>);

/// A number in at most 7 characters.
fn short(value: f64) -> String {
    if value != 0.0 && (value.abs() >= 1e4 || value.abs() < 1e-2) {
        format!("{value:.1e}")
    } else {
        format!("{value:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_quoted_only_when_needed() {
        assert_eq!(csv_cell("plain"), "plain");
        assert_eq!(csv_cell("a, b"), "\"a, b\"");
        assert_eq!(csv_cell("say \"x\""), "\"say \"\"x\"\"\"");
    }

    #[test]
    fn worst_keeps_the_sign_of_the_largest_magnitude() {
        assert_eq!(worst(&[0.1, -0.3, 0.2]), Some(-0.3));
        assert_eq!(worst(&[]), None);
    }

    #[test]
    fn names_follow_the_scene_dimensions() {
        let names = metric_names(&["L1".to_owned(), "L2".to_owned()]);
        assert_eq!(
            names,
            [
                "alpha_err_rad",
                "beta_err_rad",
                "gamma_err_rad",
                "dim_L1_err_m",
                "dim_L2_err_m",
                "traj_rms_m",
                "traj_final_m",
                "cloud_rms_m",
                "wall_s"
            ]
        );
    }
}
