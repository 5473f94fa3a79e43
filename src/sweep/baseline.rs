//! Baselines: a sweep's metrics per grid point (`--write-baseline BASE.json`), and the
//! comparison of a later sweep against them (`--baseline BASE.json`) that names every
//! metric that got worse beyond the tolerance.
//!
//! BASE.json:
//!
//! ```json
//! { "format": "scantwin-sweep-baseline/1", "scene": "calibration", "duration_s": null,
//!   "varied": ["seed", "slip"],
//!   "metrics": ["alpha_err_rad", …, "wall_s"],
//!   "runs": [ { "params": { "room": null, "seed": 0, "alpha": 0.0, …, "imu_noise": 1.0 },
//!               "metrics": { "alpha_err_rad": 0.0003, "dim_L1_err_m": null, … } } ] }
//! ```
//!
//! `varied` names the parameters that tell the runs apart (the seed and every parameter
//! swept over two values or more: the room of a sweep over generated rooms too); a run is
//! compared with the baseline's run of the same values of them. `room` is null (or
//! absent) when the runs drive the sweep's scene, and `scene` is `generated` for a sweep
//! over generated rooms. The other parameters and the duration are the sweep's common
//! settings: they may differ from the baseline's (the report lists each difference), so
//! a baseline also compares one setting against another. Every metric is an error, so
//! the larger magnitude is worse; `wall_s` is stored but never compared (it measures the
//! machine, not the estimator).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, anyhow, bail};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::output::Staged;
use crate::sweep::grid::{Grid, Param, key};
use crate::sweep::table::{Row, display_unit, metrics};

/// The `format` of BASE.json.
const FORMAT: &str = "scantwin-sweep-baseline/1";

/// Default relative tolerance: 5 %.
pub const DEFAULT_RELATIVE: f64 = 0.05;
/// Default absolute slack of angle metrics: 0.1 mrad.
pub const DEFAULT_ABSOLUTE_RAD: f64 = 1e-4;
/// Default absolute slack of length metrics: 1 mm.
pub const DEFAULT_ABSOLUTE_M: f64 = 1e-3;
/// Default absolute slack of ratios (`cloud_noise_ratio`): 0.01.
pub const DEFAULT_ABSOLUTE_RATIO: f64 = 0.01;

/// BASE.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// The file format's name and version (`FORMAT`).
    pub format: String,
    /// The scene swept.
    pub scene: String,
    /// The sweep's `--duration`, s (null: the whole plan).
    pub duration_s: Option<f64>,
    /// The parameters that tell the runs apart ([`Grid::varied`]).
    pub varied: Vec<String>,
    /// The metric names, in the CSV's order.
    pub metrics: Vec<String>,
    /// One entry per run.
    pub runs: Vec<BaselineRun>,
}

/// One run of a baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineRun {
    /// Every parameter's value (`seed` an integer).
    pub params: BTreeMap<String, Value>,
    /// Every metric's value (null: did not apply or was not produced).
    pub metrics: BTreeMap<String, Option<f64>>,
}

impl Baseline {
    /// The baseline of a finished sweep.
    pub fn of(scene: &str, grid: &Grid, rows: &[Row]) -> Self {
        let runs = rows
            .iter()
            .map(|row| BaselineRun {
                params: Param::ALL
                    .iter()
                    .map(|&p| {
                        let settings = &row.point.settings;
                        let json = match p {
                            Param::Seed => Value::from(settings.seed),
                            Param::Room => settings.room.map_or(Value::Null, Value::from),
                            _ => p.value(settings).map_or(Value::Null, Value::from),
                        };
                        (p.name().to_owned(), json)
                    })
                    .collect(),
                metrics: metrics(&row.metrics).into_iter().collect(),
            })
            .collect();
        Self {
            format: FORMAT.to_owned(),
            scene: scene.to_owned(),
            duration_s: rows.first().and_then(|r| r.point.settings.duration_s),
            varied: grid.varied().iter().map(|p| p.name().to_owned()).collect(),
            metrics: rows
                .first()
                .map(|r| metrics(&r.metrics).into_iter().map(|(n, _)| n).collect())
                .unwrap_or_default(),
            runs,
        }
    }

    /// Writes it (under `.partial`, renamed when complete).
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let staged = Staged::new(path.to_owned());
        std::fs::write(staged.staging(), serde_json::to_string_pretty(self)? + "\n")
            .with_context(|| format!("{}: cannot write", path.display()))?;
        staged.commit()?;
        Ok(())
    }

    /// Reads and checks one; errors name the file and the key.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let baseline: Self = serde_json::from_str(&text)
            .map_err(|e| anyhow!("{}: not a sweep baseline: {e}", path.display()))?;
        if baseline.format != FORMAT {
            bail!(
                "{}: key `format` = `{}`: expected `{FORMAT}`",
                path.display(),
                baseline.format
            );
        }
        for (i, run) in baseline.runs.iter().enumerate() {
            run.check()
                .map_err(|what| anyhow!("{}: key `runs[{i}].params.{what}", path.display()))?;
        }
        Ok(baseline)
    }

    /// `varied` as parameters.
    fn varied_params(&self) -> Result<Vec<Param>, String> {
        let mut params = Vec::new();
        for p in Param::ALL {
            if self.varied.iter().any(|name| name == p.name()) {
                params.push(p);
            }
        }
        match self
            .varied
            .iter()
            .find(|name| !Param::ALL.iter().any(|p| p.name() == *name))
        {
            Some(unknown) => Err(format!("unknown parameter `{unknown}`")),
            None => Ok(params),
        }
    }
}

impl BaselineRun {
    /// The value of `p`: `None` for a `room` that is null or absent (the sweep's scene);
    /// the error names the parameter.
    fn value(&self, p: Param) -> Result<Option<f64>, String> {
        match self.params.get(p.name()) {
            None | Some(Value::Null) if p == Param::Room => Ok(None),
            Some(value) if value.is_number() => Ok(value.as_f64()),
            _ => Err(format!("{p}`: missing or not a number")),
        }
    }

    /// Whether every parameter has a value as [`BaselineRun::value`] reads it.
    fn check(&self) -> Result<(), String> {
        Param::ALL
            .iter()
            .try_for_each(|&p| self.value(p).map(|_| ()))
    }

    /// The key of its grid point over `params`, as [`key`] makes it; the error names the
    /// parameter.
    fn key(&self, params: &[Param]) -> Result<String, String> {
        let mut parts = Vec::new();
        for &p in params {
            if let Some(value) = self.value(p)? {
                parts.push(format!("{}={}", p.name(), p.format(value)));
            }
        }
        Ok(parts.join(" "))
    }
}

/// How much worse a metric may get: worse when `|new| > |base|·(1 + relative) + absolute`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerance {
    /// The metric it is for (`None`: every metric without its own).
    pub metric: Option<String>,
    /// Relative part.
    pub relative: f64,
    /// Absolute part in the metric's SI unit (`None`: the default for its unit).
    pub absolute: Option<f64>,
}

impl std::fmt::Display for Tolerance {
    /// As `--tolerance` takes it: `[METRIC=]REL[+ABS]`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(metric) = &self.metric {
            write!(f, "{metric}=")?;
        }
        write!(f, "{}", self.relative)?;
        if let Some(absolute) = self.absolute {
            write!(f, "+{absolute}")?;
        }
        Ok(())
    }
}

/// The clap value parser of `--tolerance [METRIC=]REL[+ABS]`.
pub fn parse_tolerance(text: &str) -> Result<Tolerance, String> {
    let (metric, amount) = match text.split_once('=') {
        Some((metric, amount)) => (Some(metric.trim().to_owned()), amount),
        None => (None, text),
    };
    let number = |s: &str| -> Result<f64, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("`{s}` is not a number (expected [METRIC=]REL[+ABS])"))?;
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(format!("`{s}`: expected a finite number ≥ 0"))
        }
    };
    let (relative, absolute) = match amount.split_once('+') {
        Some((rel, abs)) => (number(rel)?, Some(number(abs)?)),
        None => (number(amount)?, None),
    };
    if let Some(m) = &metric
        && m.is_empty()
    {
        return Err(format!("`{text}`: no metric name before `=`"));
    }
    Ok(Tolerance {
        metric,
        relative,
        absolute,
    })
}

/// The tolerances in force, per metric.
#[derive(Debug, Clone)]
pub struct Tolerances(Vec<Tolerance>);

impl Tolerances {
    /// Checks that every named metric is one of `metric_names` (a usage error names it).
    pub fn new(specs: &[Tolerance], metric_names: &[String]) -> Result<Self, String> {
        for spec in specs {
            if let Some(metric) = &spec.metric
                && !metric_names.iter().any(|n| n == metric && n != "wall_s")
            {
                return Err(format!(
                    "--tolerance {metric}=…: unknown metric (this scene's: {})",
                    metric_names
                        .iter()
                        .filter(|n| *n != "wall_s")
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        }
        Ok(Self(specs.to_vec()))
    }

    /// (relative, absolute) for `metric`: its own spec, else the last general one, else
    /// the defaults.
    pub fn of(&self, metric: &str) -> (f64, f64) {
        let default_absolute = if metric.ends_with("_rad") {
            DEFAULT_ABSOLUTE_RAD
        } else if metric.ends_with("_ratio") {
            DEFAULT_ABSOLUTE_RATIO
        } else {
            DEFAULT_ABSOLUTE_M
        };
        let spec = self
            .0
            .iter()
            .rev()
            .find(|t| t.metric.as_deref() == Some(metric))
            .or_else(|| self.0.iter().rev().find(|t| t.metric.is_none()));
        match spec {
            Some(t) => (t.relative, t.absolute.unwrap_or(default_absolute)),
            None => (DEFAULT_RELATIVE, default_absolute),
        }
    }
}

/// A metric that got worse than its baseline beyond the tolerance.
#[derive(Debug, Clone, PartialEq)]
pub struct Worsening {
    /// The run's grid point, as `name=value` pairs.
    pub run: String,
    /// The metric.
    pub metric: String,
    /// Its baseline value.
    pub baseline: f64,
    /// Its value now (`None`: no longer produced).
    pub now: Option<f64>,
    /// The largest magnitude the tolerance allowed.
    pub allowed: f64,
}

impl Worsening {
    /// One line: the run, the metric, from → to, by how much.
    pub fn describe(&self) -> String {
        let (unit, factor) = display_unit(&self.metric);
        match self.now {
            Some(now) => {
                let by = now.abs() - self.baseline.abs();
                let percent = if self.baseline != 0.0 {
                    format!(", {:+.1} %", by / self.baseline.abs() * 100.0)
                } else {
                    String::new()
                };
                format!(
                    "{}: {} got worse: {:.4} → {:.4} {unit} (magnitude {:+.4} {unit}{percent}; allowed up to {:.4} {unit})",
                    self.run,
                    self.metric,
                    self.baseline * factor,
                    now * factor,
                    by * factor,
                    self.allowed * factor,
                )
            }
            None => format!(
                "{}: {} got worse: {:.4} {unit} in the baseline, not produced now",
                self.run,
                self.metric,
                self.baseline * factor
            ),
        }
    }
}

/// The outcome of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Runs found in the baseline and compared.
    pub compared: usize,
    /// Runs of this sweep the baseline does not have.
    pub not_in_baseline: usize,
    /// Baseline runs this sweep did not run.
    pub not_run: usize,
    /// Common settings that differ from the baseline's (`slip 0 → 0.05`).
    pub setting_changes: Vec<String>,
    /// What got worse.
    pub worse: Vec<Worsening>,
}

/// Compares `rows` (of `grid`) with `baseline` run by run. `label` names a run for
/// people. Errors: another scene, other varied parameters, or no run in common.
pub fn compare(
    baseline: &Baseline,
    path: &Path,
    scene: &str,
    grid: &Grid,
    rows: &[Row],
    tolerances: &Tolerances,
    label: &dyn Fn(&Row) -> String,
) -> anyhow::Result<Comparison> {
    if baseline.scene != scene {
        bail!(
            "{}: key `scene` = `{}`, but this sweep runs `{scene}`",
            path.display(),
            baseline.scene
        );
    }
    let varied = grid.varied();
    let names = |params: &[Param]| {
        params
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let baseline_varied = baseline
        .varied_params()
        .map_err(|what| anyhow!("{}: key `varied`: {what}", path.display()))?;
    if baseline_varied != varied {
        bail!(
            "{}: the baseline's runs differ in {}, this sweep's in {}: write a baseline of this grid",
            path.display(),
            names(&baseline_varied),
            names(&varied)
        );
    }
    let mut comparison = Comparison {
        compared: 0,
        not_in_baseline: 0,
        not_run: 0,
        setting_changes: Vec::new(),
        worse: Vec::new(),
    };
    if let (Some(first), Some(base_first)) = (rows.first(), baseline.runs.first()) {
        for p in Param::ALL.into_iter().filter(|p| !varied.contains(p)) {
            let now = p.value(&first.point.settings);
            let before = base_first.value(p).ok().flatten();
            if before != now {
                let show = |v: Option<f64>| v.map_or("(none)".to_owned(), |v| p.format(v));
                comparison
                    .setting_changes
                    .push(format!("{p} {} → {}", show(before), show(now)));
            }
        }
        let duration_s = first.point.settings.duration_s;
        if baseline.duration_s != duration_s {
            let show = |d: Option<f64>| d.map_or("the whole plan".to_owned(), |d| format!("{d} s"));
            comparison.setting_changes.push(format!(
                "duration {} → {}",
                show(baseline.duration_s),
                show(duration_s)
            ));
        }
    }
    let by_key: BTreeMap<String, &BaselineRun> = baseline
        .runs
        .iter()
        .filter_map(|run| Some((run.key(&varied).ok()?, run)))
        .collect();
    for row in rows {
        let Some(base) = by_key.get(&key(&row.point.settings, &varied)) else {
            comparison.not_in_baseline += 1;
            continue;
        };
        comparison.compared += 1;
        for (metric, now) in metrics(&row.metrics) {
            if metric == "wall_s" {
                continue;
            }
            let Some(Some(base_value)) = base.metrics.get(&metric).copied() else {
                continue;
            };
            let (relative, absolute) = tolerances.of(&metric);
            let allowed = base_value.abs() * (1.0 + relative) + absolute;
            let worse = match now {
                Some(now) => now.abs() > allowed,
                None => true,
            };
            if worse {
                comparison.worse.push(Worsening {
                    run: label(row),
                    metric,
                    baseline: base_value,
                    now,
                    allowed,
                });
            }
        }
    }
    comparison.not_run = baseline.runs.len().saturating_sub(comparison.compared);
    if comparison.compared == 0 {
        bail!(
            "{}: none of this sweep's {} runs is in the baseline (its {} runs have other values of {})",
            path.display(),
            rows.len(),
            baseline.runs.len(),
            names(&varied)
        );
    }
    Ok(comparison)
}

impl Comparison {
    /// The report for people: a line per worsening, then the counts.
    pub fn report(&self, path: &Path) -> String {
        let mut out = String::new();
        if !self.setting_changes.is_empty() {
            let _ = writeln!(
                out,
                "settings differ from the baseline's: {}",
                self.setting_changes.join(", ")
            );
        }
        for w in &self.worse {
            let _ = writeln!(out, "worse  {}", w.describe());
        }
        let _ = write!(
            out,
            "baseline {}: {} runs compared, {} metrics worse beyond tolerance",
            path.display(),
            self.compared,
            self.worse.len()
        );
        if self.not_in_baseline > 0 {
            let _ = write!(out, "; {} runs not in the baseline", self.not_in_baseline);
        }
        if self.not_run > 0 {
            let _ = write!(out, "; {} baseline runs not run", self.not_run);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerances_parse() {
        assert_eq!(
            parse_tolerance("0.1").unwrap(),
            Tolerance {
                metric: None,
                relative: 0.1,
                absolute: None
            }
        );
        assert_eq!(
            parse_tolerance("traj_rms_m=0.2+0.005").unwrap(),
            Tolerance {
                metric: Some("traj_rms_m".into()),
                relative: 0.2,
                absolute: Some(0.005)
            }
        );
        for text in ["0.1", "traj_rms_m=0.2+0.005", "0+0.00001"] {
            assert_eq!(parse_tolerance(text).unwrap().to_string(), text);
        }
        for bad in ["x", "-1", "=0.1", "0.1+", "a=b"] {
            assert!(parse_tolerance(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_metric_takes_its_own_tolerance_then_the_general_then_the_default() {
        let names = vec!["traj_rms_m".to_owned(), "alpha_err_rad".to_owned()];
        let specs = [
            parse_tolerance("0.2").unwrap(),
            parse_tolerance("traj_rms_m=0.5+0.01").unwrap(),
        ];
        let t = Tolerances::new(&specs, &names).unwrap();
        assert_eq!(t.of("traj_rms_m"), (0.5, 0.01));
        assert_eq!(t.of("alpha_err_rad"), (0.2, DEFAULT_ABSOLUTE_RAD));
        let none = Tolerances::new(&[], &names).unwrap();
        assert_eq!(
            none.of("traj_rms_m"),
            (DEFAULT_RELATIVE, DEFAULT_ABSOLUTE_M)
        );
        let unknown = [parse_tolerance("cloud=0.1").unwrap()];
        assert!(Tolerances::new(&unknown, &names).is_err());
    }
}
