//! `robot.toml` text → the keys it sets, each checked against the schema on its own.
//!
//! Values are read from a [`toml::Table`]; the line of each key from the same text
//! parsed into spanned values ([`DeTable`]).

use toml::de::DeTable;

use super::schema::{self, Kind, MAX_MOUNT_RAD, Value};
use super::{Entry, ROBOT_FORMAT, RobotError, Source};
use crate::parse_error::line_column;

/// The keys a stand-alone `robot.toml` must set: the robot's own dimensions.
pub(crate) const REQUIRED: [(&str, &str); 3] = [
    ("drive", "wheel_radius_m"),
    ("drive", "wheel_separation_m"),
    ("lidar", "xyz_m"),
];

/// The keys `text` sets, validated one by one; `required` must be among them.
pub(crate) fn parse(
    text: &str,
    origin: &str,
    required: &[(&str, &str)],
) -> Result<Vec<Entry>, RobotError> {
    let table: toml::Table = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_column(text, s.start).0);
        RobotError::invalid(origin, line, None, one_line(e.message()))
    })?;
    let document = DeTable::parse(text).ok();
    let line_of = |section: &str, key: Option<&str>| -> Option<usize> {
        let document = document.as_ref()?.get_ref();
        let (name, value) = document.iter().find(|(k, _)| k.get_ref() == section)?;
        let span = match key {
            None => name.span(),
            Some(key) => value
                .get_ref()
                .as_table()?
                .iter()
                .find(|(k, _)| k.get_ref() == key)?
                .0
                .span(),
        };
        Some(line_column(text, span.start).0)
    };
    let error = |line, what: String, message: String| {
        RobotError::invalid(origin, line, Some(what), message)
    };

    match table.get("format") {
        None => {
            return Err(error(
                Some(1),
                "format".to_owned(),
                format!("missing key `format` (expected `format = {ROBOT_FORMAT}` first)"),
            ));
        }
        Some(toml::Value::Integer(ROBOT_FORMAT)) => {}
        Some(other) => {
            return Err(error(
                line_of("format", None),
                "format".to_owned(),
                format!("expected {ROBOT_FORMAT}, got {other}"),
            ));
        }
    }
    let mut entries = Vec::new();
    for (section, body) in &table {
        if section == "format" {
            continue;
        }
        let line = line_of(section, None);
        if !schema::SECTIONS.contains(&section.as_str()) {
            return Err(error(
                line,
                section.clone(),
                format!(
                    "unknown section (expected {})",
                    schema::SECTIONS
                        .iter()
                        .map(|s| format!("[{s}]"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        let Some(body) = body.as_table() else {
            return Err(error(line, section.clone(), "expected a table".to_owned()));
        };
        for (key, value) in body {
            let line = line_of(section, Some(key));
            let what = format!("{section}.{key}");
            let Some(spec) = schema::find(section, key) else {
                return Err(error(
                    line,
                    what,
                    format!("unknown key (expected one of {})", schema::keys_of(section)),
                ));
            };
            let value = convert(value, spec.kind, spec.unit).map_err(|m| error(line, what, m))?;
            entries.push(Entry {
                section: spec.section,
                key: spec.key,
                unit: spec.unit,
                value,
                source: Source::File {
                    origin: origin.to_owned(),
                    line,
                },
            });
        }
    }
    for (section, key) in required {
        if !entries
            .iter()
            .any(|e| e.section == *section && e.key == *key)
        {
            return Err(error(
                line_of(section, None),
                format!("{section}.{key}"),
                format!(
                    "missing key `{key}` in [{section}] (the robot's own dimensions have no default)"
                ),
            ));
        }
    }
    Ok(entries)
}

fn one_line(message: &str) -> String {
    message
        .trim()
        .lines()
        .map(str::trim)
        .collect::<Vec<_>>()
        .join("; ")
}

/// A TOML value as the key's kind, or what was expected.
fn convert(value: &toml::Value, kind: Kind, unit: &str) -> Result<Value, String> {
    let unit = if unit.is_empty() || unit == "1" {
        String::new()
    } else {
        format!(" ({unit})")
    };
    let number = |v: &toml::Value| -> Option<f64> {
        match v {
            toml::Value::Float(f) => Some(*f),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        }
    };
    let shown = |v: &toml::Value| v.to_string();
    let vector = |n: usize, check: &dyn Fn(f64) -> bool, what: &str| -> Result<Vec<f64>, String> {
        let expected = format!("expected [{}] of {what}{unit}", vec!["x"; n].join(", "));
        let items = value
            .as_array()
            .ok_or_else(|| format!("{expected}, got {}", shown(value)))?;
        if items.len() != n {
            return Err(format!("{expected}, got {} values", items.len()));
        }
        items
            .iter()
            .map(|item| {
                number(item)
                    .filter(|v| check(*v))
                    .ok_or_else(|| format!("{expected}, got {}", shown(value)))
            })
            .collect()
    };
    let scalar = |check: &dyn Fn(f64) -> bool, what: &str| -> Result<f64, String> {
        number(value)
            .filter(|v| check(*v))
            .ok_or_else(|| format!("expected {what}{unit}, got {}", shown(value)))
    };
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let finite = |v: f64| v.is_finite();
    let angle = |v: f64| v.is_finite() && v.abs() <= MAX_MOUNT_RAD;
    Ok(match kind {
        Kind::Positive | Kind::NominalPositive => Value::Number(scalar(&positive, "a number > 0")?),
        Kind::NonNegative => {
            Value::Number(scalar(&|v: f64| v.is_finite() && v >= 0.0, "a number ≥ 0")?)
        }
        Kind::Count => match value {
            toml::Value::Integer(i) if *i > 0 && *i <= i64::from(u32::MAX) => {
                Value::Count(*i as u32)
            }
            _ => return Err(format!("expected a whole number > 0, got {}", shown(value))),
        },
        Kind::Model(known) => match value.as_str() {
            Some(name) if known.contains(&name) => Value::Text(name.to_owned()),
            _ => {
                return Err(format!(
                    "unknown model {} (known: {})",
                    shown(value),
                    known
                        .iter()
                        .map(|k| format!("\"{k}\""))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        },
        Kind::Vec3 => Value::Vec3(array3(vector(3, &finite, "finite numbers")?)),
        Kind::PositiveVec3 => Value::Vec3(array3(vector(3, &positive, "numbers > 0")?)),
        Kind::Angles | Kind::NominalAngles => Value::Vec3(array3(vector(
            3,
            &angle,
            &format!("finite angles within ±{MAX_MOUNT_RAD}"),
        )?)),
        Kind::Vec2 => {
            let v = vector(2, &finite, "finite numbers")?;
            Value::Vec2([v[0], v[1]])
        }
    })
}

fn array3(v: Vec<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}
