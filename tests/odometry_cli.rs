//! `scantwin calibrate-odometry` end to end: a tuple file in the reference
//! implementation's format (two objects sharing a line where files were concatenated)
//! gives the parameters it was made from under the reference's keys; bad lines and
//! degenerate drives fail with one line and exit code 2, and write nothing.

#![allow(clippy::unwrap_used)]

use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Output};

use scantwin_core::calibrate::odometry::{OdometryParameters, OdometryTuple};
use serde_json::Value;

fn scantwin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scantwin"))
}

fn truth() -> OdometryParameters {
    OdometryParameters {
        wheel_radius_left_m: 0.0345,
        wheel_radius_right_m: 0.0353,
        wheel_separation_m: 0.204,
        sensor_x_m: 0.15,
        sensor_y_m: 0.01,
        sensor_theta_rad: 0.02,
    }
}

/// `n` exact tuples over every curvature: speeds and turn rates on incommensurate
/// sinusoids, straights and turns in place among them.
fn exact_tuples(n: usize) -> Vec<OdometryTuple> {
    let p = truth();
    (0..n)
        .map(|k| {
            let k = k as f64;
            let (v, omega) = match k as usize % 4 {
                0 => (0.2 * (0.7 * k).cos(), 0.0),
                1 => (0.0, 1.1 * (1.3 * k).sin()),
                _ => (0.25 * (0.37 * k).sin(), 1.2 * (0.91 * k).cos()),
            };
            let half = 0.5 * omega * p.wheel_separation_m;
            let mut tuple = OdometryTuple {
                interval_s: 0.6 + 0.4 * (0.53 * k).sin().abs(),
                left_rate_rps: (v - half) / p.wheel_radius_left_m,
                right_rate_rps: (v + half) / p.wheel_radius_right_m,
                sensor_motion: [0.0; 3],
            };
            tuple.sensor_motion = p.sensor_motion(&tuple);
            tuple
        })
        .collect()
}

fn object(t: &OdometryTuple) -> String {
    let [x, y, theta] = t.sensor_motion;
    format!(
        "{{ \"T\": {:e}, \"phi_l\": {:e}, \"phi_r\": {:e}, \"sm\": [ {x:e}, {y:e}, {theta:e} ] }}",
        t.interval_s, t.left_rate_rps, t.right_rate_rps
    )
}

/// One object a line, except that the 10th shares the 9th's line.
fn write_tuples(path: &Path, tuples: &[OdometryTuple]) {
    let mut text = String::new();
    for (k, t) in tuples.iter().enumerate() {
        text.push_str(&object(t));
        if k != 8 {
            text.push('\n');
        }
    }
    std::fs::write(path, text).unwrap();
}

fn run(tuples: &Path, report: &Path) -> Output {
    scantwin()
        .arg("calibrate-odometry")
        .arg(tuples)
        .arg("--report")
        .arg(report)
        .output()
        .unwrap()
}

#[test]
fn a_tuple_file_gives_its_parameters_under_the_reference_keys() {
    let dir = tempfile::tempdir().unwrap();
    let (tuples, report) = (dir.path().join("run.tuple"), dir.path().join("odo.json"));
    write_tuples(&tuples, &exact_tuples(40));
    let out = run(&tuples, &report);
    assert!(out.status.success(), "{out:?}");
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let p = truth();
    let expected = [
        ("axle", p.wheel_separation_m),
        ("l_diam", 2.0 * p.wheel_radius_left_m),
        ("r_diam", 2.0 * p.wheel_radius_right_m),
        ("l_x", p.sensor_x_m),
        ("l_y", p.sensor_y_m),
        ("l_theta", p.sensor_theta_rad),
    ];
    for (key, value) in expected {
        let found = json[key].as_f64().unwrap();
        assert!((found - value).abs() < 1e-9, "{key}: {found} vs {value}");
    }
    let covariance = json["covariance"].as_array().unwrap();
    assert_eq!(covariance.len(), 6);
    assert!(
        covariance
            .iter()
            .all(|row| row.as_array().unwrap().len() == 6)
    );
    assert_eq!(json["tuples_read"], 40);
    assert_eq!(json["tuples_used"], 40);
    assert_eq!(json["tuples_rejected"], 0);
    assert!(!dir.path().join("odo.json.partial").exists());
}

fn assert_refused(text: &str, wanted: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let (tuples, report) = (dir.path().join("bad.tuple"), dir.path().join("odo.json"));
    std::fs::write(&tuples, text).unwrap();
    let out = run(&tuples, &report);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("bad.tuple: "), "{stderr}");
    for w in wanted {
        assert!(stderr.contains(w), "{w}: {stderr}");
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn bad_lines_are_refused_with_their_line_number() {
    let good: Vec<String> = exact_tuples(12).iter().map(object).collect();
    let with = |line: usize, bad: &str| {
        let mut text = String::new();
        for (k, g) in good.iter().enumerate() {
            let item = if k + 1 == line { bad } else { g };
            writeln!(text, "{item}").unwrap();
        }
        text
    };
    assert_refused(
        &with(3, "{ \"T\": 0.5, \"phi_r\": 1.0, \"sm\": [0, 0, 0] }"),
        &["line 3", "`phi_l`"],
    );
    assert_refused(
        &with(
            7,
            "{ \"T\": -1, \"phi_l\": 1, \"phi_r\": 1, \"sm\": [0, 0, 0] }",
        ),
        &["line 7", "`T`"],
    );
    assert_refused(
        &with(
            5,
            "{ \"T\": 1, \"phi_l\": 1, \"phi_r\": 1, \"sm\": [0, 0] }",
        ),
        &["line 5", "`sm`"],
    );
    assert_refused(&with(12, "{ \"T\": 1, \"phi_l\": 1,"), &["line 12", "JSON"]);
    assert_refused(&with(2, "0.5 1.0 1.0 0 0 0"), &["line 2"]);
}

#[test]
fn too_few_tuples_and_straights_only_are_refused() {
    let five: String = exact_tuples(5).iter().map(|t| object(t) + "\n").collect();
    assert_refused(&five, &["5 tuples, fewer than the 6 parameters"]);
    assert_refused("", &["0 tuples"]);
    let straight: String = exact_tuples(40)
        .iter()
        .step_by(4)
        .map(|t| object(t) + "\n")
        .collect();
    assert_refused(&straight, &["straight lines only", "axle", "l_x", "l_y"]);
}
