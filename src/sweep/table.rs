//! A sweep's results: one row per run, its CSV and the summary table (mean and worst of
//! every metric per parameter value).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::output::write_file;
use crate::pipeline::RunMetrics;
use crate::sweep::grid::{Grid, GridPoint, Param, run_scene_name};
use crate::sweep::shard::{GridIdentity, IDENTITY_COLUMNS, Shard, duration_text};

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Its grid point.
    pub point: GridPoint,
    /// Its scores.
    pub metrics: RunMetrics,
}

/// The metric columns, in order, with their values (empty: does not apply or not
/// produced). Names end in their unit: `_rad`, `_m`, `_s`, or `_ratio` (no unit).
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
        ("traj_ekf_rms_m".to_owned(), m.ekf_trajectory_rms_m),
        ("traj_final_m".to_owned(), m.trajectory_final_m),
        ("cloud_rms_m".to_owned(), m.cloud_rms_m),
        ("cloud_noise_ratio".to_owned(), m.cloud_noise_ratio),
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
        ekf_trajectory_rms_m: None,
        trajectory_final_m: None,
        cloud_rms_m: None,
        cloud_noise_ratio: None,
        wall_s: 0.0,
        notes: Vec::new(),
    };
    metrics(&blank).into_iter().map(|(name, _)| name).collect()
}

/// The identity columns of a shard CSV's rows (`sweep --shard`).
#[derive(Debug, Clone, Copy)]
pub struct ShardColumns<'a> {
    /// The grid's identity.
    pub identity: &'a GridIdentity,
    /// The shard the rows are.
    pub shard: Shard,
}

/// Writes the CSV (under `.partial`, renamed when complete): `run`, `scene` (the run's:
/// `generated:N` of its room, else `scene`), every parameter (empty where a run has no
/// value: `room` when the runs drive `scene`), every metric, `notes`; a shard CSV has
/// [`IDENTITY_COLUMNS`] in front. Numbers are printed in their shortest exact form.
pub fn write_csv(
    path: &Path,
    scene: &str,
    rows: &[Row],
    shard: Option<ShardColumns<'_>>,
) -> anyhow::Result<()> {
    let mut text = String::new();
    let mut header: Vec<String> = Vec::new();
    if shard.is_some() {
        header.extend(IDENTITY_COLUMNS.iter().map(|c| (*c).to_owned()));
    }
    header.extend(["run".into(), "scene".into()]);
    header.extend(Param::ALL.iter().map(|p| p.name().to_owned()));
    if let Some(first) = rows.first() {
        header.extend(metrics(&first.metrics).into_iter().map(|(name, _)| name));
    }
    header.push("notes".into());
    let _ = writeln!(text, "{}", header.join(","));
    for row in rows {
        let mut cells = Vec::new();
        if let Some(ShardColumns { identity, shard }) = shard {
            cells.extend([
                identity.fingerprint.clone(),
                shard.to_string(),
                csv_cell(&identity.axes),
                duration_text(identity.duration_s),
            ]);
        }
        cells.extend([
            row.point.index.to_string(),
            csv_cell(&run_scene_name(scene, &row.point.settings)),
        ]);
        cells.extend(Param::ALL.iter().map(|p| p.cell(&row.point.settings)));
        cells.extend(metric_cells(&row.metrics));
        let _ = writeln!(text, "{}", cells.join(","));
    }
    write_file(path, text)
}

/// A row's metric cells and its `notes` cell, as the CSVs print them: numbers in their
/// shortest exact form, empty where there is none.
fn metric_cells(m: &RunMetrics) -> Vec<String> {
    let mut cells: Vec<String> = metrics(m)
        .into_iter()
        .map(|(_, v)| v.map_or_else(String::new, |v| format!("{v}")))
        .collect();
    cells.push(csv_cell(&m.notes.join("; ")));
    cells
}

/// Writes the CSV of `sweep --recordings` (under `.partial`, renamed when complete):
/// `run`, `scene`, `input` (the recording or bag as given), every metric, `notes`.
pub fn write_recordings_csv(
    path: &Path,
    scene: &str,
    runs: &[(String, RunMetrics)],
) -> anyhow::Result<()> {
    let mut text = String::new();
    let mut header: Vec<String> = vec!["run".into(), "scene".into(), "input".into()];
    if let Some((_, first)) = runs.first() {
        header.extend(metrics(first).into_iter().map(|(name, _)| name));
    }
    header.push("notes".into());
    let _ = writeln!(text, "{}", header.join(","));
    for (i, (input, m)) in runs.iter().enumerate() {
        let mut cells = vec![i.to_string(), csv_cell(scene), csv_cell(input)];
        cells.extend(metric_cells(m));
        let _ = writeln!(text, "{}", cells.join(","));
    }
    write_file(path, text)
}

/// The records of a CSV (RFC 4180 quotes) with the line each starts on, from 1.
/// Every record ends with a newline.
pub fn parse_csv(text: &str) -> Result<Vec<(usize, Vec<String>)>, String> {
    let mut records = Vec::new();
    let (mut record, mut cell, mut quoted) = (Vec::new(), String::new(), false);
    let (mut line, mut start) = (1, 1);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                cell.push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => record.push(std::mem::take(&mut cell)),
            ('\n', false) => {
                record.push(std::mem::take(&mut cell));
                records.push((start, std::mem::take(&mut record)));
                line += 1;
                start = line;
            }
            ('\n', true) => {
                line += 1;
                cell.push(c);
            }
            _ => cell.push(c),
        }
    }
    if quoted {
        return Err(format!("line {start}: a quoted cell does not end"));
    }
    if !cell.is_empty() || !record.is_empty() {
        return Err(format!(
            "line {start}: the last row does not end (file cut short?)"
        ));
    }
    Ok(records)
}

/// The metrics of a row from its metric cells under `names` (the header's metric
/// columns, as [`metrics`] names them) and its `notes` cell: the inverse of the CSV's
/// writing. The error names the column.
pub fn metrics_from_cells(
    names: &[String],
    cells: &[String],
    notes: &str,
) -> Result<RunMetrics, String> {
    let mut values = BTreeMap::new();
    for (name, cell) in names.iter().zip(cells) {
        let value = if cell.is_empty() {
            None
        } else {
            let v: f64 = cell
                .parse()
                .map_err(|_| format!("column `{name}`: `{cell}` is not a number"))?;
            Some(v)
        };
        values.insert(name.as_str(), value);
    }
    let get = |name: &str| values.get(name).copied().flatten();
    let angles = [
        get("alpha_err_rad"),
        get("beta_err_rad"),
        get("gamma_err_rad"),
    ];
    let angle_error_rad = match angles {
        [Some(a), Some(b), Some(g)] => Some([a, b, g]),
        [None, None, None] => None,
        _ => return Err("columns `*_err_rad`: all three angles or none".to_owned()),
    };
    let dimension_error_m = names
        .iter()
        .filter_map(|n| n.strip_prefix("dim_")?.strip_suffix("_err_m"))
        .map(|d| (d.to_owned(), get(&format!("dim_{d}_err_m"))))
        .collect::<Vec<_>>();
    let dimension_names: Vec<String> = dimension_error_m.iter().map(|(n, _)| n.clone()).collect();
    if metric_names(&dimension_names) != names {
        return Err(format!(
            "metric columns {}: expected {}",
            names.join(","),
            metric_names(&dimension_names).join(",")
        ));
    }
    Ok(RunMetrics {
        angle_error_rad,
        dimension_error_m,
        trajectory_rms_m: get("traj_rms_m"),
        ekf_trajectory_rms_m: get("traj_ekf_rms_m"),
        trajectory_final_m: get("traj_final_m"),
        cloud_rms_m: get("cloud_rms_m"),
        cloud_noise_ratio: get("cloud_noise_ratio"),
        wall_s: get("wall_s").ok_or("column `wall_s`: empty")?,
        notes: if notes.is_empty() {
            Vec::new()
        } else {
            notes.split("; ").map(str::to_owned).collect()
        },
    })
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
    } else if metric.ends_with("_ratio") {
        ("×", 1.0)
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
                    .filter(|&i| axis.param.value(&rows[i].point.settings) == Some(value))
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
                .trim_end_matches("_s")
                .trim_end_matches("_ratio");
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
    fn csv_records_parse_back_with_their_lines() {
        let records = parse_csv("a,b\n\"x, \"\"y\"\"\",\n\"two\nlines\",z\n").unwrap();
        assert_eq!(records.len(), 3);
        assert_eq!(records[1], (2, vec!["x, \"y\"".to_owned(), String::new()]));
        assert_eq!(
            records[2],
            (3, vec!["two\nlines".to_owned(), "z".to_owned()])
        );
        assert!(parse_csv("a,b\n1,2").unwrap_err().contains("line 2"));
        assert!(parse_csv("a\n\"open\n").is_err());
    }

    #[test]
    fn metrics_parse_back_from_their_cells() {
        let names = metric_names(&["L1".to_owned()]);
        let cells: Vec<String> = [
            "0.001", "-0.002", "0.00003", "", "0.01", "0.012", "0.02", "", "1.1", "1.5",
        ]
        .iter()
        .map(|c| (*c).to_owned())
        .collect();
        let m = metrics_from_cells(&names, &cells, "a; b").unwrap();
        assert_eq!(m.angle_error_rad, Some([0.001, -0.002, 0.00003]));
        assert_eq!(m.dimension_error_m, vec![("L1".to_owned(), None)]);
        assert_eq!((m.trajectory_rms_m, m.cloud_rms_m), (Some(0.01), None));
        assert_eq!(
            (m.ekf_trajectory_rms_m, m.cloud_noise_ratio),
            (Some(0.012), Some(1.1))
        );
        assert_eq!(m.notes, ["a", "b"]);
        let printed: Vec<String> = metrics(&m)
            .into_iter()
            .map(|(_, v)| v.map_or_else(String::new, |v| format!("{v}")))
            .collect();
        assert_eq!(printed, cells, "written back cell for cell");
        let mut bad = cells.clone();
        bad[0] = String::new();
        assert!(metrics_from_cells(&names, &bad, "").is_err());
        bad[0] = "x".into();
        assert!(
            metrics_from_cells(&names, &bad, "")
                .unwrap_err()
                .contains("alpha_err_rad")
        );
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
                "traj_ekf_rms_m",
                "traj_final_m",
                "cloud_rms_m",
                "cloud_noise_ratio",
                "wall_s"
            ]
        );
    }
}
