//! `scantwin robot show`: a robot description resolved, each value with its unit and
//! source.

use scantwin_scenes::robot::{RobotSpec, Value};
use serde_json::{Map, json};

use crate::cmd::cli::{RobotCommand, RobotShowArgs};
use scantwin::robot_file::load_robot;

pub fn run(command: RobotCommand) -> anyhow::Result<()> {
    match command {
        RobotCommand::Show(args) => show(&args),
    }
}

fn show(args: &RobotShowArgs) -> anyhow::Result<()> {
    let spec = load_robot(&args.file, args.lidar_link.as_deref())?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&to_json(&spec))?);
    } else {
        println!(
            "# {}: every key's value, with its unit and where it came from",
            args.file.display()
        );
        print!("{}", spec.to_toml());
    }
    Ok(())
}

/// `{"format": 1, "drive": {"wheel_radius_m": {"value": …, "unit": "m", "source": "…"}}}`.
pub fn to_json(spec: &RobotSpec) -> serde_json::Value {
    let mut out = Map::new();
    out.insert(
        "format".to_owned(),
        json!(scantwin_scenes::robot::ROBOT_FORMAT),
    );
    for entry in spec.entries() {
        let value = match &entry.value {
            Value::Number(v) => json!(v),
            Value::Count(v) => json!(v),
            Value::Text(v) => json!(v),
            Value::Vec3(v) => json!(v),
            Value::Vec2(v) => json!(v),
        };
        let section = out
            .entry(entry.section.to_owned())
            .or_insert_with(|| json!({}));
        if let Some(section) = section.as_object_mut() {
            section.insert(
                entry.key.to_owned(),
                json!({
                    "value": value,
                    "unit": entry.unit,
                    "source": entry.source.to_string(),
                }),
            );
        }
    }
    serde_json::Value::Object(out)
}
