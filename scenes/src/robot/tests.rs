use scantwin_core::robot::RobotDescription;

use super::*;

const MINIMAL: &str = "format = 1\n\n[drive]\nwheel_radius_m = 0.035\nwheel_separation_m = 0.2\n\n[lidar]\nxyz_m = [0.15, 0.0, 0.30]\n";

const TURTLEBOT: &str = include_str!("../../../tests/fixtures/robots/turtlebot3-like.urdf");
const TURTLEBOT_TOML: &str = include_str!("../../../tests/fixtures/robots/turtlebot3-like.toml");

#[test]
fn no_file_is_the_reference_robot_bit_for_bit() {
    let spec = RobotSpec::default();
    assert_eq!(spec.description(), RobotDescription::default());
    assert_eq!(
        spec.body(),
        TrueRobot::nominal(&RobotDescription::default())
    );
    assert!(
        spec.entries()
            .iter()
            .all(|e| matches!(e.source, Source::Default | Source::Nominal(_)))
    );
    assert_eq!(spec.entries().len(), schema::KEYS.len());
}

#[test]
fn the_three_keys_alone_are_a_valid_file() {
    let spec = RobotSpec::from_toml_str(MINIMAL, "robot.toml").unwrap();
    assert_eq!(spec.description(), RobotDescription::default());
    let radius = spec.entry("drive", "wheel_radius_m").unwrap();
    assert_eq!(
        radius.source,
        Source::File {
            origin: "robot.toml".into(),
            line: Some(4)
        }
    );
    assert_eq!(radius.source.to_string(), "robot.toml line 4");
}

#[test]
fn separation_is_the_full_distance_and_the_multipliers_apply() {
    let text = format!(
        "{MINIMAL}\n[truth]\nwheel_radius_left_m = 0.0357\n"
    )
    .replace(
        "wheel_separation_m = 0.2\n",
        "wheel_separation_m = 0.3\nwheel_separation_multiplier = 1.1\nleft_wheel_radius_multiplier = 1.01\n",
    );
    let spec = RobotSpec::from_toml_str(&text, "robot.toml").unwrap();
    let robot = spec.description();
    assert!((robot.drive.half_track_m - 0.165).abs() < 1e-15);
    assert!((robot.drive.left_radius_m() - 0.03535).abs() < 1e-15);
    assert_eq!(robot.drive.right_radius_m(), 0.035);
    let body = spec.body();
    assert_eq!(body.wheel_radius_m, [0.0357, 0.035]);
    assert!((body.wheel_separation_m - 0.33).abs() < 1e-15);
}

#[test]
fn the_printed_toml_reads_back_to_the_same_values() {
    let spec = RobotSpec::from_urdf_str(
        TURTLEBOT,
        "turtlebot3-like.urdf",
        None,
        Some((TURTLEBOT_TOML, "turtlebot3-like.toml")),
    )
    .unwrap();
    let printed = spec.to_toml();
    let again = RobotSpec::from_toml_str(&printed, "printed.toml").unwrap();
    for (a, b) in spec.entries().iter().zip(again.entries()) {
        assert_eq!((a.section, a.key, &a.value), (b.section, b.key, &b.value));
    }
    assert_eq!(spec.entries().len(), again.entries().len());
    assert_eq!(spec.description(), again.description());
    assert_eq!(spec.body(), again.body());
}

#[test]
fn the_turtlebot_urdf_gives_its_wheels_lidar_and_imu() {
    let spec = RobotSpec::from_urdf_str(TURTLEBOT, "tb3.urdf", None, None).unwrap();
    let robot = spec.description();
    assert!((robot.drive.wheel_radius_m - 0.033).abs() < 1e-12);
    assert!((2.0 * robot.drive.half_track_m - 0.160).abs() < 1e-12);
    // base_scan: base_link 0.010 up, the mast at (0.03, 0, 0.1), the scan 0.02 ahead and
    // 0.2 up on it; the axle midpoint on the floor is base_footprint's origin.
    let lever = robot.lidar_mount.lever_arm_m;
    assert!((lever[0] - 0.05).abs() < 1e-12 && lever[1].abs() < 1e-12);
    assert!((lever[2] - 0.31).abs() < 1e-12);
    // rpy="1.5708 0 1.5708" is the vertical mount to within 1.5708 − π/2.
    assert!(
        robot
            .lidar_mount
            .angles
            .to_array()
            .iter()
            .all(|a| a.abs() < 1e-5)
    );
    assert!((robot.imu_mount.xyz_m[0] + 0.032).abs() < 1e-12);
    assert!((robot.imu_mount.xyz_m[2] - 0.078).abs() < 1e-12);
    let radius = spec.entry("drive", "wheel_radius_m").unwrap();
    assert!(radius.source.to_string().contains("wheel_left_link"));
    let xyz = spec.entry("lidar", "xyz_m").unwrap();
    assert!(
        xyz.source
            .to_string()
            .contains("\"base_joint\" → \"mast_joint\" → \"scan_joint\""),
        "{}",
        xyz.source
    );
    // The rest: defaults.
    assert_eq!(
        spec.entry("lidar", "scan_rate_hz").unwrap().source,
        Source::Default
    );
}

#[test]
fn a_named_lidar_link_is_used() {
    let text = TURTLEBOT.replace("\"base_scan\"", "\"x4_scan\"");
    let error = RobotSpec::from_urdf_str(&text, "tb3.urdf", None, None).unwrap_err();
    assert!(error.to_string().contains("no lidar link"), "{error}");
    let spec = RobotSpec::from_urdf_str(&text, "tb3.urdf", Some("x4_scan"), None).unwrap();
    assert!((spec.description().lidar_mount.lever_arm_m[2] - 0.31).abs() < 1e-12);
}

/// Each bad input and what its one-line error must say (file, key or element, line).
fn expect_toml_error(text: &str, expected: &[&str]) {
    let error = RobotSpec::from_toml_str(text, "bad.toml").unwrap_err();
    let message = error.to_string();
    assert!(!message.contains('\n'), "{message}");
    assert!(message.starts_with("bad.toml: "), "{message}");
    for part in expected {
        assert!(message.contains(part), "`{part}` not in: {message}");
    }
}

#[test]
fn bad_toml_files_are_one_line_errors_naming_key_and_line() {
    let with = |from: &str, to: &str| {
        assert!(MINIMAL.contains(from), "{from}");
        MINIMAL.replacen(from, to, 1)
    };
    let append = |extra: &str| format!("{MINIMAL}{extra}");
    let cases: Vec<(String, Vec<&str>)> = vec![
        // Not TOML.
        ("format = 1\n[drive\n".to_owned(), vec!["line 2"]),
        // No format, a wrong format.
        (with("format = 1\n", ""), vec!["format", "missing key"]),
        (
            with("format = 1", "format = 2"),
            vec!["line 1", "format", "expected 1"],
        ),
        (
            with("format = 1", "format = \"1\""),
            vec!["format", "expected 1"],
        ),
        // Missing keys.
        (
            with("wheel_radius_m = 0.035\n", ""),
            vec!["drive.wheel_radius_m", "missing key"],
        ),
        (
            with("wheel_separation_m = 0.2\n", ""),
            vec!["drive.wheel_separation_m", "missing"],
        ),
        (
            with("xyz_m = [0.15, 0.0, 0.30]\n", ""),
            vec!["lidar.xyz_m", "missing"],
        ),
        // Mistyped keys and sections.
        (
            with("wheel_radius_m", "wheel_radius"),
            vec!["line 4", "drive.wheel_radius", "unknown key"],
        ),
        (
            append("[imu]\nrate = 100.0\n"),
            vec!["line 10", "imu.rate", "unknown key"],
        ),
        (
            append("[drives]\nx = 1\n"),
            vec!["line 9", "drives", "unknown section"],
        ),
        (
            with("format = 1\n", "format = 1\nchassis = 3\n"),
            vec!["line 2", "chassis", "expected a table"],
        ),
        // Wrong types.
        (
            with("0.035", "\"0.035\""),
            vec!["line 4", "drive.wheel_radius_m", "expected a number"],
        ),
        (
            with("[0.15, 0.0, 0.30]", "[0.15, 0.30]"),
            vec!["line 8", "lidar.xyz_m", "got 2 values"],
        ),
        (
            with("[0.15, 0.0, 0.30]", "0.15"),
            vec!["lidar.xyz_m", "expected [x, x, x]"],
        ),
        (append("[drive]\n"), vec!["line 9"]),
        // NaN and infinite values.
        (
            with("0.035", "nan"),
            vec!["line 4", "drive.wheel_radius_m", "got nan"],
        ),
        (
            with("0.2", "inf"),
            vec!["line 5", "drive.wheel_separation_m", "got inf"],
        ),
        (
            with("[0.15, 0.0, 0.30]", "[0.15, -inf, 0.30]"),
            vec!["lidar.xyz_m", "finite"],
        ),
        // Non-positive radius or separation.
        (
            with("0.035", "0.0"),
            vec!["line 4", "drive.wheel_radius_m", "> 0"],
        ),
        (
            with("0.2", "-0.2"),
            vec!["line 5", "drive.wheel_separation_m", "> 0"],
        ),
        (
            with("0.2", "0.02"),
            vec![
                "line 5",
                "drive.wheel_separation_m",
                "more than the wheel radius",
            ],
        ),
        (
            with("0.035", "0.9"),
            vec!["line 4", "drive.wheel_radius_m", "0.5 m"],
        ),
        // The device sampling's fractions.
        (
            append("zero_fraction = 1.0\n"),
            vec!["line 9", "lidar.zero_fraction", "below 1"],
        ),
        (
            append("rate_jitter_fraction = 0.2\n"),
            vec!["line 9", "lidar.rate_jitter_fraction", "at most 0.1"],
        ),
        // Unknown models.
        (
            append("model = \"x2\"\n"),
            vec!["line 9", "lidar.model", "unknown model", "\"x4\""],
        ),
        (
            append("[imu]\nmodel = \"bno055\"\n"),
            vec!["line 10", "imu.model", "\"hi219\""],
        ),
        // Counts, angles, ranges.
        (
            with(
                "wheel_separation_m = 0.2",
                "wheel_separation_m = 0.2\nencoder_counts_per_rev = 1600.5",
            ),
            vec!["line 6", "encoder_counts_per_rev", "whole number"],
        ),
        (
            with(
                "wheel_separation_m = 0.2",
                "wheel_separation_m = 0.2\nencoder_counts_per_rev = 0",
            ),
            vec!["encoder_counts_per_rev", "whole number > 0"],
        ),
        (
            append("mount_rad = [0.0, 0.7, 0.0]\n"),
            vec!["line 9", "lidar.mount_rad", "±0.5"],
        ),
        (
            append("range_min_m = 12.0\n"),
            vec!["line 9", "lidar.range_min_m", "range_max_m"],
        ),
        (
            append("scan_rate_hz = 800.0\n"),
            vec!["line 9", "lidar.scan_rate_hz", "10 samples"],
        ),
        (
            append("[truth]\nwheel_radius_left_m = 0.06\n"),
            vec!["line 10", "truth.wheel_radius_left_m", "20 %"],
        ),
        (
            append("[chassis]\nsize_m = [0.3, 0.0, 0.1]\n"),
            vec!["line 10", "chassis.size_m", "> 0"],
        ),
        (
            append("[imu]\nyaw_sigma_rad = -0.1\n"),
            vec!["line 10", "imu.yaw_sigma_rad", "≥ 0"],
        ),
    ];
    for (text, expected) in &cases {
        expect_toml_error(text, expected);
    }
    assert!(cases.len() >= 25);
}

fn expect_urdf_error(text: &str, beside: Option<&str>, expected: &[&str]) {
    let error = RobotSpec::from_urdf_str(text, "bad.urdf", None, beside.map(|b| (b, "bad.toml")))
        .unwrap_err();
    let message = error.to_string();
    assert!(!message.contains('\n'), "{message}");
    for part in expected {
        assert!(message.contains(part), "`{part}` not in: {message}");
    }
}

#[test]
fn bad_urdf_files_are_one_line_errors_naming_element_and_line() {
    let with = |from: &str, to: &str| {
        assert!(TURTLEBOT.contains(from), "{from}");
        TURTLEBOT.replacen(from, to, 1)
    };
    let cases: Vec<(String, Option<&str>, Vec<&str>)> = vec![
        (
            "format = 1\n".to_owned(),
            None,
            vec!["bad.urdf: line 1", "not XML"],
        ),
        (
            with("</robot>", ""),
            None,
            vec!["bad.urdf: line", "not XML"],
        ),
        (
            "<?xml version=\"1.0\"?>\n<sdf/>".to_owned(),
            None,
            vec!["line 2", "<sdf>", "<robot>"],
        ),
        (
            with("type=\"continuous\"", "type=\"fixed\""),
            None,
            vec![
                "<robot>",
                "two continuous wheel joints",
                "found 1",
                "wheel_right_joint",
            ],
        ),
        (
            with(
                "<cylinder length=\"0.018\" radius=\"0.033\"/>",
                "<box size=\"0.1 0.1 0.1\"/>",
            ),
            None,
            vec!["two continuous wheel joints", "found 1"],
        ),
        (
            TURTLEBOT.replace("\"base_scan\"", "\"scanner\""),
            None,
            vec!["no lidar link", "--lidar-link"],
        ),
        (
            with(
                "xyz=\"0.02 0 0.2\" rpy=\"1.5708 0 1.5708\"",
                "xyz=\"0.02 0 0.2\" rpy=\"0 0 0\"",
            ),
            None,
            vec![
                "link \"base_scan\"",
                "not a vertical push-broom mount",
                "line",
            ],
        ),
        (
            with("xyz=\"0.0 0.08 0.023\"", "xyz=\"0.0 0.08 nan\""),
            None,
            vec![
                "line 29",
                "joint \"wheel_left_joint\" <origin> xyz",
                "finite",
            ],
        ),
        (
            with("radius=\"0.033\"", "radius=\"-0.033\""),
            None,
            vec!["link \"wheel_left_link\" collision cylinder", "radius > 0"],
        ),
        (
            with(
                "<child link=\"wheel_left_link\"/>",
                "<child link=\"wheel_lft_link\"/>",
            ),
            None,
            vec!["joint \"wheel_left_joint\"", "not a link of this URDF"],
        ),
        (
            with("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"1 0 0\"/>"),
            None,
            vec![
                "joint \"wheel_left_joint\"",
                "axis must lie along the base's y",
            ],
        ),
        (
            with(
                "<link name=\"base_footprint\"/>",
                "<link name=\"footprint\"/>",
            )
            .replace("\"base_footprint\"", "\"footprint\"")
            .replace("\"base_link\"", "\"chassis_link\""),
            None,
            vec!["no base link"],
        ),
        (
            TURTLEBOT.to_owned(),
            Some("format = 1\n[drive]\nwheel_radius_m = 0.034\n"),
            vec![
                "bad.toml: line 3: drive.wheel_radius_m",
                "the URDF gives this",
            ],
        ),
        (
            TURTLEBOT.to_owned(),
            Some("format = 1\n[lidar]\nrange_max = 8.0\n"),
            vec!["bad.toml: line 3: lidar.range_max", "unknown key"],
        ),
    ];
    for (text, beside, expected) in &cases {
        expect_urdf_error(text, *beside, expected);
    }
}
