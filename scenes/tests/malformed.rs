//! Malformed scenes: each fails with one line that names the file and the key.

// Test helpers outside #[test] functions panic on purpose too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use scantwin_scenes::{Scene, SceneError};

const EXAMPLE: &str = include_str!("../builtin/example.toml");
const ORIGIN: &str = "scenes/bad.toml";

/// The example with `from` replaced by `to` (which must occur exactly once).
fn mutate(from: &str, to: &str) -> String {
    assert_eq!(
        EXAMPLE.matches(from).count(),
        1,
        "`{from}` must occur once in the example"
    );
    EXAMPLE.replacen(from, to, 1)
}

const MESH: &str = "\n[[mesh]]\nname = \"statue\"\npath = \"missing.obj\"\nmaterial = \"wood\"\n";

/// (what is wrong, the scene text, the key the error must name)
fn cases() -> Vec<(&'static str, String, &'static str)> {
    vec![
        (
            "missing key",
            mutate("material = \"plaster\"\n", ""),
            "room.material",
        ),
        (
            "missing key in a plan segment",
            mutate(", rate_dps = 30.0", ""),
            "robot.plan[1].rate_dps",
        ),
        (
            "wrong type",
            mutate("yaw_deg = 0.0\nmaterial", "yaw_deg = \"north\"\nmaterial"),
            "box[0].yaw_deg",
        ),
        (
            "wrong type in a plan segment",
            mutate("distance_m = 5.0", "distance_m = \"five\""),
            "robot.plan[0].distance_m",
        ),
        (
            "wrong array length",
            mutate("size_m = [1.2, 0.5, 1.2]", "size_m = [1.2, 0.5]"),
            "box[0].size_m",
        ),
        (
            "negative size",
            mutate("size_m = [1.2, 0.5, 1.2]", "size_m = [1.2, -0.5, 1.2]"),
            "box[0].size_m",
        ),
        (
            "unknown material",
            mutate("material = \"wood\"", "material = \"steel\""),
            "box[0].material",
        ),
        (
            "NaN",
            mutate("center_m = [3.0, 2.1, 0.6]", "center_m = [3.0, nan, 0.6]"),
            "box[0].center_m",
        ),
        (
            "infinite speed",
            mutate(
                "distance_m = 5.0, speed_mps = 0.2",
                "distance_m = 5.0, speed_mps = inf",
            ),
            "robot.plan[0].speed_mps",
        ),
        (
            "negative speed",
            mutate(
                "distance_m = 5.0, speed_mps = 0.2",
                "distance_m = 5.0, speed_mps = -0.2",
            ),
            "robot.plan[0].speed_mps",
        ),
        (
            "unknown plan kind",
            mutate("kind = \"arc\"", "kind = \"spiral\""),
            "robot.plan[2].kind",
        ),
        (
            "unknown field in a plan segment",
            mutate("rate_dps = 30.0", "rate = 30.0"),
            "robot.plan[1].rate",
        ),
        (
            "unknown top-level key",
            format!("colour = \"red\"\n{EXAMPLE}"),
            "colour",
        ),
        (
            "start outside the room",
            mutate("x_m = 0.0", "x_m = 20.0"),
            "robot.start",
        ),
        (
            "start inside an obstacle",
            mutate("x_m = 0.0, y_m = 0.0", "x_m = 3.0, y_m = 2.1"),
            "robot.start",
        ),
        (
            "a path that leaves the room",
            mutate("distance_m = 5.0", "distance_m = 9.0"),
            "robot.plan[0]",
        ),
        (
            "empty plan",
            format!(
                "{}plan = []\n",
                &EXAMPLE[..EXAMPLE.find("plan = [").expect("the example has a plan")]
            ),
            "robot.plan",
        ),
        (
            "reflectivity above 1",
            mutate("reflectivity = 0.5", "reflectivity = 1.5"),
            "materials.wood.reflectivity",
        ),
        (
            "room min not below max",
            mutate("max_m = [7.0, 2.5, 2.6]", "max_m = [7.0, -2.5, 2.6]"),
            "room.max_m",
        ),
        (
            "box outside the room",
            mutate("center_m = [3.0, 2.1, 0.6]", "center_m = [6.8, 2.1, 0.6]"),
            "box[0].center_m",
        ),
        (
            "duplicate name",
            format!(
                "{EXAMPLE}\n[[box]]\nname = \"cabinet\"\ncenter_m = [1.0, 1.0, 0.5]\n\
                 size_m = [0.2, 0.2, 1.0]\nmaterial = \"wood\"\n"
            ),
            "box[1].name",
        ),
        (
            "friction zone min not below max",
            mutate("max_m = [6.0, 1.0]", "max_m = [3.0, 1.0]"),
            "friction_zone[0].max_m",
        ),
        (
            "negative friction",
            mutate("friction = 0.2", "friction = -0.2"),
            "friction_zone[0].friction",
        ),
        (
            "a missing mesh file",
            format!("{EXAMPLE}{MESH}"),
            "mesh[0].path",
        ),
        (
            "a mesh of an unknown format",
            format!("{EXAMPLE}{}", MESH.replace("missing.obj", "statue.ply")),
            "mesh[0].path",
        ),
        (
            "a ramp outside the room",
            format!(
                "{EXAMPLE}\n[[ramp]]\nname = \"r\"\nstart_m = [5.0, 0.0]\nlength_m = 3.0\n\
                 width_m = 1.0\nrise_m = 0.2\nmaterial = \"wood\"\n"
            ),
            "ramp[0].start_m",
        ),
        (
            "stairs with no steps",
            format!(
                "{EXAMPLE}\n[[stairs]]\nname = \"s\"\nstart_m = [0.0, -1.5]\nsteps = 0\n\
                 tread_m = 0.3\nriser_m = 0.17\nwidth_m = 1.0\nmaterial = \"wood\"\n"
            ),
            "stairs[0].steps",
        ),
        (
            "negative step count",
            format!(
                "{EXAMPLE}\n[[stairs]]\nname = \"s\"\nstart_m = [0.0, -1.5]\nsteps = -3\n\
                 tread_m = 0.3\nriser_m = 0.17\nwidth_m = 1.0\nmaterial = \"wood\"\n"
            ),
            "stairs[0].steps",
        ),
        (
            "waypoints without points",
            mutate(
                "{ kind = \"turn\", angle_deg = 180.0, rate_dps = 30.0 }",
                "{ kind = \"waypoints\", points_m = [], speed_mps = 0.2 }",
            ),
            "robot.plan[1].points_m",
        ),
        (
            "a plan segment without a kind",
            mutate("kind = \"turn\", ", ""),
            "robot.plan[1].kind",
        ),
        (
            "a plan that is not a list",
            format!(
                "{}plan = 5\n",
                &EXAMPLE[..EXAMPLE.find("plan = [").expect("the example has a plan")]
            ),
            "robot.plan",
        ),
        (
            "wrong type in a [[robot.plan]] table",
            format!(
                "{}\n[[robot.plan]]\nkind = \"wait\"\nduration_s = true\n",
                &EXAMPLE[..EXAMPLE.find("plan = [").expect("the example has a plan")]
            ),
            "robot.plan[0].duration_s",
        ),
        (
            "zero turn angle",
            mutate("angle_deg = 180.0", "angle_deg = 0.0"),
            "robot.plan[1].angle_deg",
        ),
    ]
}

fn assert_one_line_naming(error: &SceneError, key: &str, what: &str) {
    let line = error.to_string();
    assert!(!line.contains('\n'), "{what}: more than one line: {line:?}");
    assert!(
        line.starts_with(ORIGIN),
        "{what}: does not start with the file: {line}"
    );
    assert!(
        line.contains(&format!("`{key}`")),
        "{what}: does not name `{key}`: {line}"
    );
    assert_eq!(error.key(), Some(key), "{what}: {line}");
}

#[test]
fn every_malformed_scene_fails_with_one_line_naming_file_and_key() {
    let cases = cases();
    assert!(
        cases.len() >= 12,
        "too few malformed cases: {}",
        cases.len()
    );
    for (what, text, key) in &cases {
        match Scene::from_toml_str(text, ORIGIN, None) {
            Ok(_) => panic!("{what}: loaded"),
            Err(error) => {
                println!("{what}: {error}");
                assert_one_line_naming(&error, key, what);
            }
        }
    }
}

#[test]
fn parse_errors_give_line_and_column() {
    let text = mutate("kind = \"arc\"", "kind = \"spiral\"");
    let error = Scene::from_toml_str(&text, ORIGIN, None).unwrap_err();
    let line = text
        .lines()
        .position(|l| l.contains("spiral"))
        .map(|i| i + 1)
        .unwrap();
    let column = text
        .lines()
        .nth(line - 1)
        .unwrap()
        .find("\"spiral\"")
        .unwrap()
        + 1;
    assert_eq!(
        error.to_string(),
        format!(
            "{ORIGIN}: line {line}, column {column}: unknown variant `spiral`, expected one of \
             `straight`, `turn`, `arc`, `circle`, `waypoints`, `wait` (key `robot.plan[2].kind`)"
        )
    );
}

#[test]
fn a_syntax_error_is_one_line_with_its_position() {
    let text = mutate("max_m = [7.0, 2.5, 2.6]", "max_m = [7.0, 2.5, 2.6");
    let error = Scene::from_toml_str(&text, ORIGIN, None).unwrap_err();
    let line = error.to_string();
    assert!(
        !line.contains('\n') && line.starts_with(&format!("{ORIGIN}: line ")),
        "{line}"
    );
}

#[test]
fn a_missing_file_and_an_unknown_name_are_one_line() {
    let error = Scene::load(std::path::Path::new("/nonexistent/scene.toml")).unwrap_err();
    assert!(matches!(error, SceneError::Read { .. }));
    let line = error.to_string();
    assert!(line.starts_with("/nonexistent/scene.toml: ") && !line.contains('\n'));
    let error = Scene::resolve("no-such-scene").unwrap_err();
    assert!(matches!(error, SceneError::Unknown { .. }));
    assert!(error.to_string().contains("lab"));
}

#[test]
fn a_mesh_file_that_is_not_a_mesh_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("statue.obj"), "f 1 2 3\n").unwrap();
    let scene_path = dir.path().join("bad.toml");
    std::fs::write(
        &scene_path,
        format!("{EXAMPLE}{}", MESH.replace("missing", "statue")),
    )
    .unwrap();
    let error = Scene::load(&scene_path).unwrap_err();
    let line = error.to_string();
    assert_eq!(error.key(), Some("mesh[0].path"), "{line}");
    assert!(
        line.contains("statue.obj") && !line.contains('\n'),
        "{line}"
    );
}
