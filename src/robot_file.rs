//! Robot description files: `--robot FILE` and a scene's `[robot] description`.
//!
//! [`load_robot`] is the one loader every command calls: it reads a `robot.toml`, or a
//! URDF together with the `robot.toml` of the same name beside it, and returns the
//! resolved [`RobotSpec`] (each value with its source). Parsing and validation are
//! `scantwin_scenes::robot`'s; this module only reads the files and builds the
//! simulator's configuration from a description.

use std::path::{Path, PathBuf};

use scantwin_core::frames::MountAngles;
use scantwin_scenes::Scene;
use scantwin_scenes::robot::{RobotError, RobotSpec};
use scantwin_sim::SimConfig;

/// Reads the robot description at `path`: a URDF (its text starts with `<`, or the
/// file ends in `.urdf`) with what it cannot say from `<stem>.toml` beside it, else a
/// `robot.toml`. `lidar_link` names the URDF's lidar link (default: the first of
/// `laser`, `base_scan`, `lidar`, `laser_frame`). Errors are one line naming the file,
/// the key or element and the line.
pub fn load_robot(path: &Path, lidar_link: Option<&str>) -> Result<RobotSpec, RobotError> {
    let origin = path.display().to_string();
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|source| RobotError::Read {
            origin: p.display().to_string(),
            source,
        })
    };
    let text = read(path)?;
    let is_urdf = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
        || text.trim_start().starts_with('<');
    if is_urdf {
        let beside = path.with_extension("toml");
        let beside_text = if beside.is_file() {
            Some(read(&beside)?)
        } else {
            None
        };
        let beside_origin = beside.display().to_string();
        RobotSpec::from_urdf_str(
            &text,
            &origin,
            lidar_link,
            beside_text.as_deref().map(|t| (t, beside_origin.as_str())),
        )
    } else if let Some(link) = lidar_link {
        Err(RobotError::Invalid {
            origin,
            line: None,
            what: Some("--lidar-link".to_owned()),
            message: format!("`{link}`: a robot.toml has no links; --lidar-link is for a URDF"),
        })
    } else {
        RobotSpec::from_toml_str(&text, &origin)
    }
}

/// The robot a command runs with: `--robot FILE` if given, else the scene's
/// `[robot] description`, else the reference robot.
pub fn resolve_robot(
    robot: Option<&Path>,
    lidar_link: Option<&str>,
    scene: Option<&Scene>,
) -> Result<RobotSpec, RobotError> {
    let path: Option<PathBuf> = robot
        .map(Path::to_path_buf)
        .or_else(|| scene.and_then(Scene::robot_description_path));
    match path {
        Some(path) => load_robot(&path, lidar_link),
        None => Ok(RobotSpec::default()),
    }
}

/// `config` with the described robot: the nominal description (what the recording
/// carries), the physical robot of `[truth]` and `[chassis]`, and the true mount angles
/// `[truth] mount_rad` + `mount_error` (`--mount-error`).
pub fn with_robot(config: SimConfig, spec: &RobotSpec, mount_error: MountAngles) -> SimConfig {
    let body = spec.body();
    let truth = body.mount.to_array();
    let added = mount_error.to_array();
    let robot = spec.description();
    // The nominal robot on the reference chassis is the configuration's default.
    let nominal = scantwin_scenes::robot::TrueRobot::nominal(&robot);
    SimConfig {
        robot,
        body: (body != nominal).then_some(body),
        mount_error: MountAngles::from_array([
            truth[0] + added[0],
            truth[1] + added[1],
            truth[2] + added[2],
        ]),
        ..config
    }
}
