//! Robot descriptions: `robot.toml` (`format = 1`) and URDF, resolved into every value
//! with its source.
//!
//! ```text
//!   robot.toml ──parse──┐                          ┌─▶ description()  RobotDescription
//!                       ├─▶ RobotSpec (each key:  ─┤    (what the estimator knows; the
//!   robot.urdf ──urdf──┘    value, unit, source)   │    recording's `scantwin.robot`)
//!     + robot.toml beside it (what a URDF          └─▶ body()  TrueRobot (the simulator's
//!       cannot say)                                     physical robot: [truth], [chassis])
//! ```
//!
//! The parsers take text (the caller reads the files); every failure is one line naming
//! the file, the key or element and, where known, the line ([`RobotError`]). Keys not
//! set take the reference robot's values, so a file that sets nothing but the drive
//! geometry and the lidar's position describes the reference robot with those changed.

mod schema;
mod toml_file;
mod urdf;

use std::fmt;

use scantwin_core::frames::{LidarMount, MountAngles};
use scantwin_core::odometry::DiffDrive;
use scantwin_core::robot::{
    EncoderSpec, ImuMount, ImuSpec, LidarSampling, LidarSpec, RobotDescription,
};
use thiserror::Error;

pub use schema::Value;
pub use urdf::{DEFAULT_IMU_LINKS, DEFAULT_LIDAR_LINKS};

/// The version of `robot.toml` this crate reads and writes (`format = 1`).
pub const ROBOT_FORMAT: i64 = 1;

/// Why a robot description could not be read.
#[derive(Debug, Error)]
pub enum RobotError {
    /// The file could not be read.
    #[error("{origin}: cannot read: {source}")]
    Read {
        /// The file.
        origin: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not valid for its format, or a value is out of range.
    #[error("{origin}: {}{}{message}", line_prefix(*.line), what_prefix(.what.as_deref()))]
    Invalid {
        /// The file.
        origin: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// The key (`drive.wheel_radius_m`) or element (`joint "left_wheel_joint"`).
        what: Option<String>,
        /// What was expected.
        message: String,
    },
}

fn line_prefix(line: Option<usize>) -> String {
    line.map(|l| format!("line {l}: ")).unwrap_or_default()
}

fn what_prefix(what: Option<&str>) -> String {
    what.map(|w| format!("{w}: ")).unwrap_or_default()
}

impl RobotError {
    pub(crate) fn invalid(
        origin: &str,
        line: Option<usize>,
        what: Option<String>,
        message: impl Into<String>,
    ) -> Self {
        RobotError::Invalid {
            origin: origin.to_owned(),
            line,
            what,
            message: message.into(),
        }
    }

    /// The key or element the error is about, when known.
    pub fn what(&self) -> Option<&str> {
        match self {
            RobotError::Invalid { what, .. } => what.as_deref(),
            RobotError::Read { .. } => None,
        }
    }
}

/// Where a value came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// The reference robot's value.
    Default,
    /// A `[truth]` key not set: the nominal value it names.
    Nominal(&'static str),
    /// A `robot.toml` key.
    File {
        /// The file.
        origin: String,
        /// 1-based line of the key, when known.
        line: Option<usize>,
    },
    /// A URDF element.
    Urdf {
        /// The file.
        origin: String,
        /// The elements read, e.g. `link "wheel_left_link" collision cylinder radius`.
        element: String,
    },
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Default => write!(f, "default"),
            Source::Nominal(of) => write!(f, "default: the nominal {of}"),
            Source::File { origin, line } => match line {
                Some(line) => write!(f, "{origin} line {line}"),
                None => write!(f, "{origin}"),
            },
            Source::Urdf { origin, element } => write!(f, "{origin}: {element}"),
        }
    }
}

/// One resolved key.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Its section (`drive`, `lidar`, `imu`, `chassis`, `truth`).
    pub section: &'static str,
    /// Its name within the section.
    pub key: &'static str,
    /// Its unit (`m`, `rad`, `Hz`, `1` for ratios; empty for names).
    pub unit: &'static str,
    /// The value.
    pub value: Value,
    /// Where it came from.
    pub source: Source,
}

/// The simulator's chassis: a box, a caster ball, masses. Positions are relative to the
/// midpoint of the wheels' axle (x forward, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chassis {
    /// Full size of the chassis box (x, y, z), m.
    pub size_m: [f64; 3],
    /// Centre of the box relative to the axle midpoint, m.
    pub center_m: [f64; 3],
    /// Mass of the chassis, kg.
    pub mass_kg: f64,
    /// Mass of each wheel, kg.
    pub wheel_mass_kg: f64,
    /// Where the caster touches the floor relative to the axle midpoint (x, y), m.
    pub caster_xy_m: [f64; 2],
    /// Radius of the caster ball, m.
    pub caster_radius_m: f64,
}

impl Default for Chassis {
    /// The reference robot's: a 0.30 × 0.14 × 0.06 m, 5 kg box centred 5 cm behind and
    /// 4 cm above the axle (the caster carries a share of the weight), 0.15 kg wheels,
    /// a 15 mm caster 0.17 m behind the axle.
    fn default() -> Self {
        Self {
            size_m: [0.30, 0.14, 0.06],
            center_m: [-0.05, 0.0, 0.04],
            mass_kg: 5.0,
            wheel_mass_kg: 0.15,
            caster_xy_m: [-0.17, 0.0],
            caster_radius_m: 0.015,
        }
    }
}

/// The physical robot the simulator builds: how it differs from its nominal description
/// (`[truth]`) and its body (`[chassis]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueRobot {
    /// The true radius of the left and right wheel, m.
    pub wheel_radius_m: [f64; 2],
    /// The true distance between the wheels' contact points, m.
    pub wheel_separation_m: f64,
    /// The true mount angles (α, β, γ) on top of the vertical mounting, rad.
    pub mount: MountAngles,
    /// The chassis.
    pub chassis: Chassis,
}

impl TrueRobot {
    /// The physical robot that is exactly its nominal description.
    pub fn nominal(robot: &RobotDescription) -> Self {
        Self {
            wheel_radius_m: [robot.drive.left_radius_m(), robot.drive.right_radius_m()],
            wheel_separation_m: 2.0 * robot.drive.half_track_m,
            mount: robot.lidar_mount.angles,
            chassis: Chassis::default(),
        }
    }
}

/// A resolved robot description: every key of the schema with its value and source.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    entries: Vec<Entry>,
}

impl Default for RobotSpec {
    /// The reference robot, every value a default.
    fn default() -> Self {
        let set = Vec::new();
        // The defaults are valid by construction: resolving them cannot fail.
        Self::resolve(set, "defaults").unwrap_or(Self {
            entries: Vec::new(),
        })
    }
}

impl RobotSpec {
    /// Parses and validates a `robot.toml`; `origin` names it in errors and sources.
    ///
    /// ```
    /// use scantwin_scenes::robot::{RobotSpec, Value};
    /// let text = "format = 1\n[drive]\nwheel_radius_m = 0.1\nwheel_separation_m = 0.5\n\
    ///             [lidar]\nxyz_m = [0.3, 0.0, 1.2]\n";
    /// let spec = RobotSpec::from_toml_str(text, "big.toml").unwrap();
    /// assert_eq!(spec.description().drive.half_track_m, 0.25);
    /// assert_eq!(spec.get("truth", "wheel_radius_left_m"), Some(&Value::Number(0.1)));
    ///
    /// let broken = text.replace("0.1\n", "-0.1\n");
    /// let error = RobotSpec::from_toml_str(&broken, "big.toml").unwrap_err();
    /// assert_eq!(
    ///     error.to_string(),
    ///     "big.toml: line 3: drive.wheel_radius_m: expected a number > 0 (m), got -0.1"
    /// );
    /// ```
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, RobotError> {
        let set = toml_file::parse(text, origin, &toml_file::REQUIRED)?;
        Self::resolve(set, origin)
    }

    /// Reads a URDF's drive geometry and sensor poses, the rest from `beside` (the text
    /// and name of a `robot.toml` next to it, which may not set what the URDF gives) or
    /// the defaults. `lidar_link` picks the lidar's link (default: the first of
    /// [`DEFAULT_LIDAR_LINKS`] the URDF has).
    pub fn from_urdf_str(
        text: &str,
        origin: &str,
        lidar_link: Option<&str>,
        beside: Option<(&str, &str)>,
    ) -> Result<Self, RobotError> {
        let from_urdf = urdf::read(text, origin, lidar_link)?;
        let mut set = Vec::new();
        if let Some((beside_text, beside_origin)) = beside {
            let extra = toml_file::parse(beside_text, beside_origin, &[])?;
            for entry in &extra {
                if let Some(urdf_entry) = from_urdf
                    .iter()
                    .find(|e| e.section == entry.section && e.key == entry.key)
                {
                    let line = match &entry.source {
                        Source::File { line, .. } => *line,
                        _ => None,
                    };
                    return Err(RobotError::invalid(
                        beside_origin,
                        line,
                        Some(format!("{}.{}", entry.section, entry.key)),
                        format!(
                            "the URDF gives this ({}); remove it here",
                            urdf_entry.source
                        ),
                    ));
                }
            }
            set.extend(extra);
        }
        set.extend(from_urdf);
        Self::resolve(set, origin)
    }

    /// Every key in file order.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// A key's value.
    pub fn get(&self, section: &str, key: &str) -> Option<&Value> {
        self.entry(section, key).map(|e| &e.value)
    }

    fn entry(&self, section: &str, key: &str) -> Option<&Entry> {
        self.entries
            .iter()
            .find(|e| e.section == section && e.key == key)
    }

    fn number(&self, section: &str, key: &str) -> f64 {
        match self.get(section, key) {
            Some(Value::Number(v)) => *v,
            Some(Value::Count(v)) => f64::from(*v),
            _ => f64::NAN,
        }
    }

    fn vec3(&self, section: &str, key: &str) -> [f64; 3] {
        match self.get(section, key) {
            Some(Value::Vec3(v)) => *v,
            _ => [f64::NAN; 3],
        }
    }

    fn vec2(&self, section: &str, key: &str) -> [f64; 2] {
        match self.get(section, key) {
            Some(Value::Vec2(v)) => *v,
            _ => [f64::NAN; 2],
        }
    }

    /// The robot as the estimator knows it (what a recording stores): the nominal
    /// drive with `diff_drive_controller`'s multipliers applied, the lidar and IMU.
    pub fn description(&self) -> RobotDescription {
        let d = |key| self.number("drive", key);
        let l = |key| self.number("lidar", key);
        let i = |key| self.number("imu", key);
        let counts = match self.get("drive", "encoder_counts_per_rev") {
            Some(Value::Count(c)) => *c,
            _ => 0,
        };
        RobotDescription {
            drive: DiffDrive {
                wheel_radius_m: d("wheel_radius_m"),
                half_track_m: d("wheel_separation_m") * d("wheel_separation_multiplier") / 2.0,
                left_radius_multiplier: d("left_wheel_radius_multiplier"),
                right_radius_multiplier: d("right_wheel_radius_multiplier"),
            },
            lidar_mount: LidarMount::new(
                MountAngles::from_array(self.vec3("lidar", "mount_rad")),
                self.vec3("lidar", "xyz_m"),
            ),
            lidar: LidarSpec {
                sampling: match self.get("lidar", "sampling") {
                    Some(Value::Text(name)) => LidarSampling::from_name(name).unwrap_or_default(),
                    _ => LidarSampling::default(),
                },
                sample_rate_hz: l("sample_rate_hz"),
                scan_rate_hz: l("scan_rate_hz"),
                rate_jitter_fraction: l("rate_jitter_fraction"),
                rate_drift_fraction: l("rate_drift_fraction"),
                missed_ring_start_fraction: l("missed_ring_start_fraction"),
                zero_fraction: l("zero_fraction"),
                zero_run_length: l("zero_run_length"),
                edge_jump_fraction: l("edge_jump_fraction"),
                mixed_pixel_fraction: l("mixed_pixel_fraction"),
                range_min_m: l("range_min_m"),
                range_max_m: l("range_max_m"),
                range_sigma_fraction: l("range_sigma_fraction"),
                range_step_m: l("range_step_m"),
            },
            imu: ImuSpec {
                rate_hz: i("rate_hz"),
                roll_pitch_sigma_rad: i("roll_pitch_sigma_rad"),
                yaw_sigma_rad: i("yaw_sigma_rad"),
                gyro_sigma_rps: i("gyro_sigma_rps"),
                accel_sigma_mps2: i("accel_sigma_mps2"),
            },
            encoder: EncoderSpec {
                rate_hz: d("encoder_rate_hz"),
                counts_per_rev: counts,
                distance_sigma_fraction: d("encoder_distance_sigma_fraction"),
            },
            imu_mount: ImuMount {
                xyz_m: self.vec3("imu", "xyz_m"),
                rpy_rad: self.vec3("imu", "rpy_rad"),
            },
        }
    }

    /// The physical robot the simulator builds (`[truth]`, `[chassis]`).
    pub fn body(&self) -> TrueRobot {
        let c = |key| self.number("chassis", key);
        TrueRobot {
            wheel_radius_m: [
                self.number("truth", "wheel_radius_left_m"),
                self.number("truth", "wheel_radius_right_m"),
            ],
            wheel_separation_m: self.number("truth", "wheel_separation_m"),
            mount: MountAngles::from_array(self.vec3("truth", "mount_rad")),
            chassis: Chassis {
                size_m: self.vec3("chassis", "size_m"),
                center_m: self.vec3("chassis", "center_m"),
                mass_kg: c("mass_kg"),
                wheel_mass_kg: c("wheel_mass_kg"),
                caster_xy_m: self.vec2("chassis", "caster_xy_m"),
                caster_radius_m: c("caster_radius_m"),
            },
        }
    }

    /// The description as a complete `robot.toml` (`format = 1`, every key), each
    /// value's unit and source in a comment after it: reading it back gives the same
    /// values.
    pub fn to_toml(&self) -> String {
        let mut out = String::from("format = 1\n");
        for section in schema::SECTIONS {
            out.push_str(&format!("\n[{section}]\n"));
            for entry in self.entries.iter().filter(|e| e.section == *section) {
                let unit = if entry.unit.is_empty() {
                    String::new()
                } else {
                    format!("{}; ", entry.unit)
                };
                out.push_str(&format!(
                    "{} = {}  # {unit}{}\n",
                    entry.key,
                    toml_value(&entry.value),
                    entry.source
                ));
            }
        }
        out
    }

    /// Resolves the keys set over the defaults, fills `[truth]` from the nominal, and
    /// checks what one key alone cannot (range limits against each other, the drive's
    /// proportions).
    fn resolve(set: Vec<Entry>, origin: &str) -> Result<Self, RobotError> {
        let mut entries = Vec::with_capacity(schema::KEYS.len());
        for spec in schema::KEYS {
            let given = set
                .iter()
                .find(|e| e.section == spec.section && e.key == spec.key);
            let entry = match (given, schema::default_value(spec.section, spec.key)) {
                (Some(e), _) => e.clone(),
                (None, Some(value)) => Entry {
                    section: spec.section,
                    key: spec.key,
                    unit: spec.unit,
                    value,
                    source: Source::Default,
                },
                (None, None) => continue,
            };
            entries.push(entry);
        }
        let mut spec = Self { entries };
        spec.fill_truth();
        spec.check(origin)?;
        Ok(spec)
    }

    /// `[truth]` keys not set: the nominal values (with the multipliers applied).
    fn fill_truth(&mut self) {
        let r = self.number("drive", "wheel_radius_m");
        let nominal = [
            (
                "wheel_radius_left_m",
                Value::Number(r * self.number("drive", "left_wheel_radius_multiplier")),
                "drive.wheel_radius_m × drive.left_wheel_radius_multiplier",
            ),
            (
                "wheel_radius_right_m",
                Value::Number(r * self.number("drive", "right_wheel_radius_multiplier")),
                "drive.wheel_radius_m × drive.right_wheel_radius_multiplier",
            ),
            (
                "wheel_separation_m",
                Value::Number(
                    self.number("drive", "wheel_separation_m")
                        * self.number("drive", "wheel_separation_multiplier"),
                ),
                "drive.wheel_separation_m × drive.wheel_separation_multiplier",
            ),
            (
                "mount_rad",
                Value::Vec3(self.vec3("lidar", "mount_rad")),
                "lidar.mount_rad",
            ),
        ];
        for (key, value, of) in nominal {
            if self.entry("truth", key).is_none() {
                let unit = schema::find("truth", key).map_or("", |k| k.unit);
                self.entries.push(Entry {
                    section: "truth",
                    key: schema::find("truth", key).map_or("", |k| k.key),
                    unit,
                    value,
                    source: Source::Nominal(of),
                });
            }
        }
        // Back into file order.
        let order = |e: &Entry| {
            schema::KEYS
                .iter()
                .position(|k| k.section == e.section && k.key == e.key)
                .unwrap_or(usize::MAX)
        };
        self.entries.sort_by_key(order);
    }

    /// The checks across keys; the error names the first of `keys` a file set (and its
    /// file and line), else the first.
    fn check(&self, origin: &str) -> Result<(), RobotError> {
        let fail = |keys: &[(&str, &str)], message: String| {
            let set = keys.iter().find_map(|(section, key)| {
                let entry = self.entry(section, key)?;
                match &entry.source {
                    Source::File { origin, line } => Some((section, key, origin.clone(), *line)),
                    Source::Urdf { origin, .. } => Some((section, key, origin.clone(), None)),
                    _ => None,
                }
            });
            let (section, key, origin, line) =
                set.unwrap_or((&keys[0].0, &keys[0].1, origin.to_owned(), None));
            Err(RobotError::invalid(
                &origin,
                line,
                Some(format!("{section}.{key}")),
                message,
            ))
        };
        let r = self.number("drive", "wheel_radius_m");
        if !(0.005..=0.5).contains(&r) {
            return fail(
                &[("drive", "wheel_radius_m")],
                format!("expected 5 mm – 0.5 m, got {r}"),
            );
        }
        let separation = self.number("drive", "wheel_separation_m")
            * self.number("drive", "wheel_separation_multiplier");
        if !(separation > r && separation <= 4.0) {
            return fail(
                &[
                    ("drive", "wheel_separation_m"),
                    ("drive", "wheel_separation_multiplier"),
                ],
                format!(
                    "expected more than the wheel radius ({r} m) and at most 4 m, got {separation}"
                ),
            );
        }
        for (key, nominal) in [
            ("wheel_radius_left_m", r),
            ("wheel_radius_right_m", r),
            ("wheel_separation_m", separation),
        ] {
            let value = self.number("truth", key);
            if (value / nominal - 1.0).abs() > 0.2 {
                return fail(
                    &[("truth", key)],
                    format!("expected within 20 % of the nominal {nominal} m, got {value}"),
                );
            }
        }
        let (min, max) = (
            self.number("lidar", "range_min_m"),
            self.number("lidar", "range_max_m"),
        );
        if max <= min {
            return fail(
                &[("lidar", "range_max_m"), ("lidar", "range_min_m")],
                format!("expected lidar.range_max_m ({max} m) > lidar.range_min_m ({min} m)"),
            );
        }
        // (key, largest value, whether the largest itself is allowed): a share of every
        // sample without a return would leave no scan.
        for (key, most, inclusive) in [
            ("rate_jitter_fraction", 0.1, true),
            ("rate_drift_fraction", 0.1, true),
            ("missed_ring_start_fraction", 1.0, true),
            ("zero_fraction", 1.0, false),
            ("mixed_pixel_fraction", 1.0, true),
        ] {
            let value = self.number("lidar", key);
            if value > most || !inclusive && value == most {
                let bound = if inclusive { "at most" } else { "below" };
                return fail(
                    &[("lidar", key)],
                    format!("expected {bound} {most}, got {value}"),
                );
            }
        }
        if self.number("lidar", "zero_run_length") < 1.0 {
            return fail(
                &[("lidar", "zero_run_length")],
                format!(
                    "expected at least 1 sample, got {}",
                    self.number("lidar", "zero_run_length")
                ),
            );
        }
        let (samples, scans) = (
            self.number("lidar", "sample_rate_hz"),
            self.number("lidar", "scan_rate_hz"),
        );
        if !(100.0..=100_000.0).contains(&samples) {
            return fail(
                &[("lidar", "sample_rate_hz")],
                format!("expected 100 Hz – 100 kHz, got {samples}"),
            );
        }
        if !(scans > 0.5 && scans * 10.0 <= samples) {
            return fail(
                &[("lidar", "scan_rate_hz"), ("lidar", "sample_rate_hz")],
                format!(
                    "expected lidar.scan_rate_hz > 0.5 Hz and at least 10 samples per revolution (sample rate {samples} Hz), got {scans}"
                ),
            );
        }
        Ok(())
    }
}

/// A value as TOML text; numbers in their shortest exact form.
fn toml_value(value: &Value) -> String {
    let number = |v: f64| format!("{v:?}");
    match value {
        Value::Number(v) => number(*v),
        Value::Count(v) => v.to_string(),
        Value::Text(s) => format!("{s:?}"),
        Value::Vec3(v) => format!("[{}, {}, {}]", number(v[0]), number(v[1]), number(v[2])),
        Value::Vec2(v) => format!("[{}, {}]", number(v[0]), number(v[1])),
    }
}

#[cfg(test)]
mod tests;
