//! Measuring a room (`scantwin measure`): planes fitted to a cloud, opposite ones paired
//! into the room's dimensions (the paper's Table 3), against the simulation's truth
//! when given.

use std::fmt;
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use scantwin_core::cloud_io::Cloud;
use scantwin_core::planes::{
    MeasureConfig, MeasuredDimension, Measurement, PlaneClass, PointSet, RoomTruth, measure_room,
};
use scantwin_core::truth::{TruthDimension, TruthPlane};
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::cloud_out::read_cloud;
use crate::output::Staged;

/// MEASURE.json: the inputs, the settings, then the measurement's `points`, `planes`,
/// `dimensions`, `missing_dimensions` and `floor` (its tilt, when `L3` was measured).
#[derive(Debug, Serialize)]
struct Report<'a> {
    cloud: &'a Path,
    truth: Option<&'a Path>,
    settings: &'a MeasureConfig,
    #[serde(flatten)]
    measurement: &'a Measurement,
}

/// A cloud to measure, the truth to score it against, and the report to write.
#[derive(Debug, Clone)]
pub struct MeasureRequest {
    /// The cloud: PLY, LAS / LAZ or PCD, told by its content.
    pub cloud: PathBuf,
    /// The scene's `truth.json`.
    pub truth: Option<PathBuf>,
    /// `MEASURE.json`.
    pub report: PathBuf,
}

/// What [`measure`] found.
#[derive(Debug)]
pub struct MeasureOutcome {
    /// The cloud measured.
    pub cloud: PathBuf,
    /// Whether it was scored against truth.
    pub with_truth: bool,
    /// The settings used.
    pub config: MeasureConfig,
    /// The planes, the dimensions, the floor's tilt.
    pub measurement: Measurement,
}

/// Measures a request's cloud (against its truth if given) with the default settings
/// and writes its report (staged, renamed when complete). Errors name the file.
pub fn measure(request: &MeasureRequest) -> anyhow::Result<MeasureOutcome> {
    let (cloud_path, truth_path, report_path) =
        (&request.cloud, request.truth.as_deref(), &request.report);
    check_report_directory(report_path)?;
    let truth = truth_path.map(read_truth).transpose()?;
    // PLY, LAS / LAZ or PCD, told by the content.
    let cloud = Cloud {
        points: read_cloud(cloud_path)?,
    };
    let named = |e| anyhow!("{}: {e}", cloud_path.display());
    let set = PointSet::from_cloud(&cloud).map_err(named)?;
    drop(cloud);
    let config = MeasureConfig::default();
    let measurement = measure_room(&set, &config, truth.as_ref()).map_err(named)?;

    let report = Staged::new(report_path.to_owned());
    let json = serde_json::to_string_pretty(&Report {
        cloud: cloud_path,
        truth: truth_path,
        settings: &config,
        measurement: &measurement,
    })?;
    fs::write(report.staging(), json + "\n")
        .with_context(|| format!("{}: cannot write", report.staging().display()))?;
    report.commit()?;
    Ok(MeasureOutcome {
        cloud: request.cloud.clone(),
        with_truth: request.truth.is_some(),
        config,
        measurement,
    })
}

/// Fails before the work if the report's directory does not exist.
fn check_report_directory(report: &Path) -> anyhow::Result<()> {
    match report.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => bail!(
            "{}: directory {} does not exist",
            report.display(),
            dir.display()
        ),
        _ => Ok(()),
    }
}

/// The scene's named planes and dimensions from `truth.json`; an error names the file
/// and the key (`planes[2].normal`) and what is wrong with it.
fn read_truth(path: &Path) -> anyhow::Result<RoomTruth> {
    let text =
        fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let value: Value = serde_json::from_str(&text)
        .map_err(|e| anyhow!("{}: not valid JSON: {e}", path.display()))?;
    let key_error = |key: &str, what: &dyn std::fmt::Display| {
        anyhow!("{}: key `{key}`: {what}", path.display())
    };
    let top = value
        .as_object()
        .ok_or_else(|| key_error("(top level)", &"expected an object"))?;
    let items = |key: &str| -> anyhow::Result<&Vec<Value>> {
        top.get(key)
            .ok_or_else(|| key_error(key, &"missing"))?
            .as_array()
            .ok_or_else(|| key_error(key, &"expected an array"))
    };
    let mut planes = Vec::new();
    for (i, item) in items("planes")?.iter().enumerate() {
        let at = format!("planes[{i}]");
        let object = object(item, &at, &key_error)?;
        let plane = TruthPlane {
            name: field(object, &at, "name", &key_error)?,
            normal: field(object, &at, "normal", &key_error)?,
            offset_m: field(object, &at, "offset_m", &key_error)?,
        };
        let norm = plane.normal.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !(plane.normal.iter().all(|c| c.is_finite()) && (norm - 1.0).abs() < 1e-6) {
            return Err(key_error(
                &format!("{at}.normal"),
                &"expected a unit vector",
            ));
        }
        planes.push(plane);
    }
    let mut dimensions = Vec::new();
    for (i, item) in items("dimensions")?.iter().enumerate() {
        let at = format!("dimensions[{i}]");
        let object = object(item, &at, &key_error)?;
        let dimension = TruthDimension {
            name: field(object, &at, "name", &key_error)?,
            planes: field(object, &at, "planes", &key_error)?,
            distance_m: field(object, &at, "distance_m", &key_error)?,
        };
        for name in &dimension.planes {
            if !planes.iter().any(|p| &p.name == name) {
                return Err(key_error(
                    &format!("{at}.planes"),
                    &format!("plane `{name}` is not among `planes`"),
                ));
            }
        }
        dimensions.push(dimension);
    }
    Ok(RoomTruth { planes, dimensions })
}

type KeyError<'a> = dyn Fn(&str, &dyn std::fmt::Display) -> anyhow::Error + 'a;

fn object<'v>(
    item: &'v Value,
    at: &str,
    key_error: &KeyError<'_>,
) -> anyhow::Result<&'v Map<String, Value>> {
    item.as_object()
        .ok_or_else(|| key_error(at, &"expected an object"))
}

fn field<T: DeserializeOwned>(
    object: &Map<String, Value>,
    at: &str,
    key: &str,
    key_error: &KeyError<'_>,
) -> anyhow::Result<T> {
    let path = format!("{at}.{key}");
    let value = object
        .get(key)
        .ok_or_else(|| key_error(&path, &"missing"))?;
    T::deserialize(value).map_err(|e| key_error(&path, &e))
}

impl fmt::Display for MeasureOutcome {
    /// The console summary `scantwin measure` prints: the planes, then the dimensions.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_summary(f, &self.cloud, &self.config, &self.measurement)?;
        write_table(f, &self.measurement, self.with_truth)
    }
}

fn write_summary(
    f: &mut fmt::Formatter<'_>,
    cloud: &Path,
    config: &MeasureConfig,
    measurement: &Measurement,
) -> fmt::Result {
    let points = measurement.points;
    let count = |class| {
        measurement
            .planes
            .iter()
            .filter(|p| p.class == class)
            .count()
    };
    writeln!(
        f,
        "{}: {} points, {} after {} voxels, {} after outlier removal; {} planes \
         ({} horizontal, {} vertical, {} oblique) hold {} points (RANSAC threshold {:.0} mm)",
        cloud.display(),
        points.input,
        points.after_voxel,
        config
            .voxel_m
            .map_or("no".to_owned(), |v| format!("{:.0} mm", v * 1e3)),
        points.after_outliers,
        measurement.planes.len(),
        count(PlaneClass::Horizontal),
        count(PlaneClass::Vertical),
        count(PlaneClass::Oblique),
        points.in_planes,
        config.extraction.ransac.threshold_m * 1e3,
    )?;
    writeln!(f)?;
    writeln!(
        f,
        "{:<16} {:<10} {:>8}  {:<26} {:>10}",
        "plane", "class", "inliers", "normal", "offset"
    )?;
    for plane in &measurement.planes {
        let [x, y, z] = plane.normal;
        writeln!(
            f,
            "{:<16} {:<10} {:>8}  ({:>7.4}, {:>7.4}, {:>7.4})  {:>8.4} m",
            plane.name,
            class_name(plane.class),
            plane.inliers,
            x,
            y,
            z,
            plane.offset_m
        )?;
    }
    writeln!(f)?;
    Ok(())
}

fn class_name(class: PlaneClass) -> &'static str {
    match class {
        PlaneClass::Horizontal => "horizontal",
        PlaneClass::Vertical => "vertical",
        PlaneClass::Oblique => "oblique",
    }
}

/// The paper's Table 3: one row per dimension.
fn write_table(
    f: &mut fmt::Formatter<'_>,
    measurement: &Measurement,
    with_truth: bool,
) -> fmt::Result {
    if measurement.dimensions.is_empty() {
        writeln!(f, "no pair of opposite planes: no dimension measured")?;
    } else {
        write!(f, "{:<10} {:>12}", "dimension", "experiment")?;
        if with_truth {
            write!(f, " {:>12} {:>11}", "actual", "error")?;
        }
        writeln!(f, " {:>9}  planes", "IQR")?;
        for dimension in &measurement.dimensions {
            write_row(f, dimension, with_truth)?;
        }
    }
    if !measurement.missing_dimensions.is_empty() {
        writeln!(
            f,
            "not measured (their planes were not both found): {}",
            measurement.missing_dimensions.join(", ")
        )?;
    }
    if let Some(floor) = &measurement.floor {
        writeln!(
            f,
            "floor `{}` out of level by {:.2} mrad (rises {:+.2} mrad toward +x, {:+.2} mrad toward +y)",
            floor.plane,
            floor.tilt_rad * 1e3,
            floor.gradient[0] * 1e3,
            floor.gradient[1] * 1e3
        )?;
    }
    Ok(())
}

fn write_row(
    f: &mut fmt::Formatter<'_>,
    dimension: &MeasuredDimension,
    with_truth: bool,
) -> fmt::Result {
    write!(f, "{:<10} {:>10.3} m", dimension.name, dimension.distance_m)?;
    if with_truth {
        let actual = dimension
            .truth_m
            .map_or("-".to_owned(), |t| format!("{t:.3} m"));
        let error = dimension
            .error_m
            .map_or("-".to_owned(), |e| format!("{:+.1} mm", e * 1e3));
        write!(f, " {actual:>12} {error:>11}")?;
    }
    writeln!(
        f,
        " {:>6.1} mm  {} | {}",
        dimension.spread.iqr() * 1e3,
        dimension.planes[0],
        dimension.planes[1]
    )?;
    Ok(())
}
