//! `scantwin sweep`: a sweep's rows equal single runs of the same settings through
//! `simulate`, `calibrate`, `map` and `measure` (over generated rooms too, each
//! calibrated on its room's calibration drive); a worse setting against a stored
//! baseline names what got worse and exits 1; bad parameters exit 2 and write nothing.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::{json, run_ok, s, scantwin};
use serde_json::Value;

/// Seconds simulated by the short sweeps: part of the calibration circle, enough for a
/// trajectory, a cloud and two of the room's dimensions.
const SHORT_S: &str = "4";

/// The rows of a CSV as column → cell (RFC 4180 quotes).
fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut records = Vec::new();
    let (mut record, mut cell, mut quoted) = (Vec::new(), String::new(), false);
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
                records.push(std::mem::take(&mut record));
            }
            _ => cell.push(c),
        }
    }
    assert!(cell.is_empty() && record.is_empty(), "CSV ends mid-row");
    let header = records.remove(0);
    records
        .into_iter()
        .map(|r| {
            assert_eq!(r.len(), header.len(), "ragged row {r:?}");
            header.iter().cloned().zip(r).collect()
        })
        .collect()
}

/// A CSV cell as a number (`None`: empty).
fn number(row: &BTreeMap<String, String>, column: &str) -> Option<f64> {
    let cell = row
        .get(column)
        .unwrap_or_else(|| panic!("no column {column}"));
    (!cell.is_empty()).then(|| cell.parse().unwrap())
}

/// What a single run calibrates on.
#[derive(Clone, Copy)]
enum Calibrate<'a> {
    /// Nothing: the nominal mount.
    No,
    /// Its own drive's recording.
    OnTheDrive,
    /// This scene's drive, simulated whole with the same settings.
    On(&'a str),
}

/// Runs `simulate` (+ `calibrate` as `calibration` says) + `map` + `measure` in `dir`
/// with one row's settings (its scene among them); returns the metrics as the sweep
/// names them.
fn single_run(
    dir: &Path,
    row: &BTreeMap<String, String>,
    extra: &[&str],
    calibration: Calibrate<'_>,
) -> BTreeMap<String, Option<f64>> {
    let mount = format!(
        "--mount-error={},{},{}",
        row["alpha"], row["beta"], row["gamma"]
    );
    let simulate = |scene: &str, out: &Path, extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--scene",
            scene,
            "--out",
            s(out),
            "--seed",
            &row["seed"],
            "--slip",
            &row["slip"],
            &mount,
        ];
        args.extend_from_slice(extra);
        run_ok(&args);
    };
    simulate(&row["scene"], dir, extra);
    let recording = dir.join("recording.mcap");
    let calibration_recording = match calibration {
        Calibrate::No => None,
        Calibrate::OnTheDrive => Some(recording.clone()),
        Calibrate::On(scene) => {
            let out = dir.join("calibration");
            simulate(scene, &out, &[]);
            Some(out.join("recording.mcap"))
        }
    };
    let cloud = dir.join("cloud.ply");
    let map_report = dir.join("map.json");
    let mut metrics = BTreeMap::new();
    // The sweep maps as `map` does by default: with the refinement (`--refine`, the
    // default, still accepted).
    let mut map_args = vec![
        s(&recording),
        "--refine",
        "--out",
        s(&cloud),
        "--report",
        s(&map_report),
    ];
    let cal_toml = dir.join("cal.toml");
    let cal_json = dir.join("cal.json");
    if let Some(calibration_recording) = &calibration_recording {
        run_ok(&[
            "calibrate",
            s(calibration_recording),
            "--out",
            s(&cal_toml),
            "--report",
            s(&cal_json),
        ]);
        let cal = json(&cal_json);
        // `calibrate` scores against the injected mount relative to the floor-levelled
        // base (its `truth.expected_rad`), and so does the sweep.
        for (k, name) in ["alpha", "beta", "gamma"].iter().enumerate() {
            let truth = cal["truth"]["expected_rad"][k].as_f64().unwrap();
            let estimated = cal[format!("{name}_rad")].as_f64().unwrap();
            metrics.insert(format!("{name}_err_rad"), Some(estimated - truth));
        }
        map_args.extend(["--calibration", s(&cal_toml)]);
    } else {
        for name in ["alpha", "beta", "gamma"] {
            metrics.insert(format!("{name}_err_rad"), None);
        }
    }
    let mut full = vec!["map"];
    full.extend(map_args);
    run_ok(&full);
    let map = json(&map_report);
    let f = |v: &Value| v.as_f64();
    metrics.insert(
        "traj_rms_m".into(),
        f(&map["trajectory_error"]["rms_position_m"]),
    );
    metrics.insert(
        "traj_final_m".into(),
        f(&map["trajectory_error"]["final_position_m"]),
    );
    metrics.insert(
        "traj_ekf_rms_m".into(),
        f(&map["refine"]["trajectory_error_before"]["rms_position_m"]),
    );
    let cloud_rms = f(&map["cloud_error"]["rms_m"]);
    metrics.insert("cloud_rms_m".into(), cloud_rms);
    let noise = f(&map["refine"]["cloud_error_true_trajectory"]["rms_m"]);
    metrics.insert(
        "cloud_noise_ratio".into(),
        cloud_rms.zip(noise).map(|(cloud, noise)| cloud / noise),
    );
    let measure_report = dir.join("measure.json");
    run_ok(&[
        "measure",
        s(&cloud),
        "--truth",
        s(&dir.join("truth.json")),
        "--report",
        s(&measure_report),
    ]);
    let measure = json(&measure_report);
    for name in ["L1", "L2", "L3"] {
        let error = measure["dimensions"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["name"] == name)
            .and_then(|d| d["error_m"].as_f64());
        metrics.insert(format!("dim_{name}_err_m"), error);
    }
    metrics
}

fn assert_row_is(row: &BTreeMap<String, String>, single: &BTreeMap<String, Option<f64>>) {
    for (metric, expected) in single {
        assert_eq!(
            number(row, metric),
            *expected,
            "{metric} of sweep run {} differs from the single run",
            row["run"]
        );
    }
}

#[test]
fn sweep_rows_equal_single_runs_of_the_same_settings() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("results.csv");
    run_ok(&[
        "sweep",
        "--scene",
        "calibration",
        "--param",
        "slip=0,0.03",
        "--param",
        "alpha=-0.01",
        "--seeds",
        "2",
        "--duration",
        SHORT_S,
        "--jobs",
        "2",
        "--out",
        s(&csv),
    ]);
    let rows = read_csv(&csv);
    assert_eq!(rows.len(), 4, "2 slips × 2 seeds");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "the runs' directories are removed, only the CSV stays"
    );
    // The last run (slip 0.03, seed 1) by hand: same numbers, bit for bit.
    let row = &rows[3];
    assert_eq!((row["slip"].as_str(), row["seed"].as_str()), ("0.03", "1"));
    let single = single_run(
        &dir.path().join("single"),
        row,
        &["--duration", SHORT_S],
        Calibrate::No,
    );
    assert!(single["traj_rms_m"].is_some() && single["cloud_rms_m"].is_some());
    assert!(
        single["dim_L3_err_m"].is_some(),
        "the short drive measures L3"
    );
    assert_row_is(row, &single);
    assert!(
        row["notes"].contains("calibration"),
        "a part circle refuses calibration, and the row says so: {}",
        row["notes"]
    );
    // Slip worsens the trajectory of the same seed.
    assert!(number(&rows[3], "traj_rms_m") > number(&rows[1], "traj_rms_m"));
}

#[test]
fn a_calibrating_sweep_row_equals_simulate_calibrate_map_measure() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("results.csv");
    run_ok(&[
        "sweep",
        "--scene",
        "calibration",
        "--param",
        "gamma=0.02",
        "--out",
        s(&csv),
    ]);
    let rows = read_csv(&csv);
    assert_eq!(rows.len(), 1);
    let single = single_run(
        &dir.path().join("single"),
        &rows[0],
        &[],
        Calibrate::OnTheDrive,
    );
    assert!(single["gamma_err_rad"].is_some());
    assert_row_is(&rows[0], &single);
}

/// Seconds of each generated room's loop in the room sweeps (its calibration drive runs
/// whole): enough for a trajectory, a cloud and the room's width and height.
const ROOM_S: &str = "6";

#[test]
fn a_sweep_over_generated_rooms_calibrates_each_in_its_own_room() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let grid = ["--param", "room=2..4", "--duration", ROOM_S, "--jobs", "2"];
    let csv = d.join("rooms.csv");
    let base = d.join("base.json");
    let mut args = vec!["sweep"];
    args.extend(grid);
    args.extend(["--out", s(&csv), "--write-baseline", s(&base)]);
    run_ok(&args);
    let rows = read_csv(&csv);
    assert_eq!(rows.len(), 2, "rooms 2 and 3: the range's end excluded");
    for (row, room) in rows.iter().zip(["2", "3"]) {
        assert_eq!(row["room"], room);
        assert_eq!(row["scene"], format!("generated:{room}"));
        for metric in [
            "alpha_err_rad",
            "beta_err_rad",
            "gamma_err_rad",
            "traj_rms_m",
            "traj_ekf_rms_m",
            "cloud_noise_ratio",
        ] {
            assert!(number(row, metric).is_some(), "room {room}: no {metric}");
        }
        assert!(
            !row["notes"].contains("calibration"),
            "room {room}: {}",
            row["notes"]
        );
    }
    // Room 3 by hand: its calibration drive simulated and calibrated, the loop mapped
    // with that calibration and measured; the same numbers, bit for bit.
    let single = single_run(
        &d.join("single"),
        &rows[1],
        &["--duration", ROOM_S],
        Calibrate::On("generated-circle:3"),
    );
    assert_row_is(&rows[1], &single);
    let stored = json(&base);
    assert_eq!(stored["scene"], "generated");
    assert_eq!(stored["varied"], serde_json::json!(["room", "seed"]));

    // Its shards merge back into the same rows, matched with the baseline by room.
    let shards: Vec<_> = (0..2).map(|k| d.join(format!("shard-{k}.csv"))).collect();
    for (k, shard) in shards.iter().enumerate() {
        let spec = format!("{k}/2");
        let mut args = vec!["sweep"];
        args.extend(grid);
        args.extend(["--shard", &spec, "--out", s(shard)]);
        run_ok(&args);
    }
    let merged = d.join("merged.csv");
    let out = run_ok(&[
        "sweep",
        "merge",
        s(&shards[0]),
        s(&shards[1]),
        "--out",
        s(&merged),
        "--baseline",
        s(&base),
    ]);
    assert_eq!(without_wall(&merged), without_wall(&csv));
    let verdict = String::from_utf8(out.stdout).unwrap();
    assert!(
        verdict.contains("2 runs compared, 0 metrics worse"),
        "{verdict}"
    );

    // Its Slurm job runs the rooms, with no scene of its own.
    let jobs = d.join("jobs");
    let mut args = vec!["sweep"];
    args.extend(grid);
    args.extend([
        "--out",
        s(&merged),
        "--emit",
        "slurm",
        s(&jobs),
        "--shards",
        "2",
    ]);
    run_ok(&args);
    let script = std::fs::read_to_string(jobs.join("sweep.sbatch")).unwrap();
    assert!(
        script.contains("room=2,3") && !script.contains("--scene"),
        "{script}"
    );
}

#[test]
fn a_room_without_a_calibration_circle_is_mapped_with_the_nominal_mount_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cramped.csv");
    // Room 94: no circle of 0.5 m keeps its clearance.
    run_ok(&[
        "sweep",
        "--param",
        "room=94",
        "--duration",
        "2",
        "--out",
        s(&csv),
    ]);
    let rows = read_csv(&csv);
    assert_eq!(rows.len(), 1);
    assert_eq!(number(&rows[0], "alpha_err_rad"), None);
    assert!(number(&rows[0], "traj_rms_m").is_some());
    assert!(
        rows[0]["notes"].contains("no calibration drive")
            && rows[0]["notes"].contains("nominal mount"),
        "{}",
        rows[0]["notes"]
    );
}

#[test]
fn a_sweep_takes_a_scene_or_rooms_not_both_nor_neither() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("results.csv");
    for (args, says) in [
        (vec![], "give --scene, or --param room="),
        (
            vec!["--scene", "calibration", "--param", "room=0..2"],
            "give one",
        ),
        (vec!["--param", "room=3..3"], "room: `3..3` is empty"),
        (vec!["--param", "slip=0..1"], "integer parameters"),
        (
            vec!["--param", "room=0..2", "--recordings", "a.mcap"],
            "cannot be used with",
        ),
    ] {
        assert_usage_error(&["sweep", "--out", s(&csv)], &args, says);
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "files written"
    );
}

#[test]
fn a_worse_setting_against_a_baseline_names_the_metric_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path().join("base.json");
    let sweep = |slip: &str, csv: &str, baseline: &[&str]| {
        let mut args = vec![
            "sweep",
            "--scene",
            "calibration",
            "--param",
            slip,
            "--seeds",
            "2",
            "--duration",
            SHORT_S,
            "--out",
        ];
        let csv = dir.path().join(csv);
        args.push(s(&csv));
        args.extend_from_slice(baseline);
        let out = scantwin().args(&args).output().unwrap();
        (out, csv)
    };
    let (good, _) = sweep("slip=0", "good.csv", &["--write-baseline", s(&base)]);
    assert!(good.status.success(), "{good:?}");
    let stored = json(&base);
    assert_eq!(stored["runs"].as_array().unwrap().len(), 2);
    assert_eq!(stored["varied"], serde_json::json!(["seed"]));

    // The same sweep again: deterministic, nothing worse, exit 0.
    let (same, _) = sweep("slip=0", "same.csv", &["--baseline", s(&base)]);
    assert_eq!(same.status.code(), Some(0), "{same:?}");
    let text = String::from_utf8(same.stdout).unwrap();
    assert!(text.contains("2 runs compared, 0 metrics worse"), "{text}");

    // 5 % wheel slip: the EKF trajectory gets worse; the CSV is still written.
    let (worse, csv) = sweep("slip=0.05", "worse.csv", &["--baseline", s(&base)]);
    assert_eq!(worse.status.code(), Some(1), "{worse:?}");
    let stdout = String::from_utf8(worse.stdout).unwrap();
    let stderr = String::from_utf8(worse.stderr).unwrap();
    assert!(stdout.contains("slip 0 → 0.05"), "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("worse") && l.contains("traj_rms_m got worse"))
        .unwrap_or_else(|| panic!("no traj_rms_m line in:\n{stdout}"));
    assert!(
        line.contains("mm") && line.contains('%'),
        "by how much: {line}"
    );
    assert!(
        stderr.contains("regression against") && stderr.contains("traj_rms_m"),
        "{stderr}"
    );
    assert_eq!(read_csv(&csv).len(), 2);

    // A generous tolerance on the trajectory lets that through, not the rest.
    let (tolerated, _) = sweep(
        "slip=0.05",
        "tolerated.csv",
        &[
            "--baseline",
            s(&base),
            "--tolerance",
            "traj_rms_m=100",
            "--tolerance",
            "traj_final_m=100",
        ],
    );
    let stdout = String::from_utf8(tolerated.stdout).unwrap();
    assert!(!stdout.contains("traj_rms_m got worse"), "{stdout}");
}

#[test]
fn bad_parameters_are_one_line_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("results.csv");
    for (args, says) in [
        (vec!["--param", "slop=0.1"], "unknown parameter `slop`"),
        (vec!["--param", "slip=0,abc"], "`abc` is not a number"),
        (vec!["--param", "slip=1.5"], "slip: `1.5`"),
        (vec!["--param", "seed=-1"], "seed: `-1`"),
        (
            vec!["--param", "slip=0", "--param", "slip=0.1"],
            "given twice",
        ),
        (vec!["--param", "seed=1,2", "--seeds", "3"], "--seeds"),
        (vec!["--seeds", "0"], "--seeds 0"),
        (vec!["--jobs", "0"], "--jobs 0"),
        (vec!["--tolerance", "0.1"], "required"),
        (
            vec!["--recordings", "missing.mcap"],
            "missing.mcap: no such file",
        ),
        (
            vec!["--recordings", "a.mcap", "--param", "slip=0.1"],
            "cannot be used with",
        ),
        (vec!["--calibration", "cal.toml"], "--recordings"),
        (
            vec!["--baseline", "b.json", "--tolerance", "nope=0.1"],
            "unknown metric",
        ),
    ] {
        assert_usage_error(
            &["sweep", "--scene", "calibration", "--out", s(&csv)],
            &args,
            says,
        );
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "files written"
    );
}

/// `base` followed by `args` fails with exit 2 and one line of stderr containing `says`.
fn assert_usage_error(base: &[&str], args: &[&str], says: &str) {
    let mut full = base.to_vec();
    full.extend(args);
    let out = scantwin().args(&full).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.contains(says), "{args:?}: {err}");
}

#[test]
fn a_recording_that_cannot_be_mapped_fails_the_sweep_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    scantwin()
        .args(["simulate", "--scene", "lab", "--duration", "0.05", "--out"])
        .arg(&sim)
        .output()
        .unwrap();
    let before = std::fs::read_dir(dir.path()).unwrap().count();
    let csv = dir.path().join("results.csv");
    // 0.05 s: no lidar revolution is complete, so `map` has nothing to map.
    let out = scantwin()
        .args(["sweep", "--scene", "lab", "--recordings"])
        .arg(sim.join("recording.mcap"))
        .args(["--out", s(&csv)])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("recording.mcap") && err.contains("nothing to map"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        before,
        "files left behind"
    );
}

#[test]
fn a_failed_run_fails_the_sweep_and_leaves_neither_csv_nor_run_directories() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("results.csv");
    // 0.05 s: no lidar revolution is complete, so `map` has nothing to map.
    let out = scantwin()
        .args(["sweep", "--scene", "calibration", "--param", "slip=0,0.1"])
        .args(["--duration", "0.05", "--out", s(&csv)])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("run ") && err.contains("nothing to map"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "files left behind"
    );
}

#[test]
fn sweep_help_documents_the_parameters_metrics_and_tolerance() {
    let out = run_ok(&["sweep", "--help"]);
    let help = String::from_utf8(out.stdout).unwrap();
    for word in [
        "alpha",
        "slip",
        "lidar_noise",
        "imu_noise",
        "seed",
        "room",
        "traj_rms_m",
        "traj_ekf_rms_m",
        "cloud_rms_m",
        "cloud_noise_ratio",
        "dim_<NAME>_err_m",
        "--tolerance",
        "|baseline|·(1 + REL) + ABS",
        "exit",
    ] {
        assert!(help.contains(word), "`{word}` missing from:\n{help}");
    }
}

/// The grid of the shard tests: five runs (slip swept, one seed), short.
const FIVE_RUNS: [&str; 8] = [
    "--scene",
    "calibration",
    "--param",
    "slip=0,0.01,0.02,0.03,0.04",
    "--duration",
    "2",
    "--jobs",
    "1",
];

/// A CSV without its `wall_s` column (the one column that measures the machine).
fn without_wall(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut rows = read_csv(path);
    for row in &mut rows {
        assert!(
            row.remove("wall_s").is_some(),
            "no wall_s in {}",
            path.display()
        );
    }
    rows
}

/// The summary lines of a sweep's output, without the wall-time line and the lines
/// that name files or count time.
fn summary_lines(stdout: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(stdout)
        .lines()
        .filter(|l| l.starts_with(' ') || l.contains("mean / worst") || l.starts_with("note:"))
        .filter(|l| !l.trim_start().starts_with("wall"))
        .map(str::to_owned)
        .collect()
}

/// A baseline without `wall_s` values.
fn baseline_without_wall(path: &Path) -> Value {
    let mut base = json(path);
    for run in base["runs"].as_array_mut().unwrap() {
        run["metrics"].as_object_mut().unwrap().remove("wall_s");
    }
    base
}

/// Runs are independent: the same grid on one thread and on three gives the same rows
/// (all but `wall_s`), in the same order.
#[test]
fn a_sweep_gives_the_same_rows_whatever_its_job_count() {
    let dir = tempfile::tempdir().unwrap();
    let rows = |jobs: &str| {
        let out = dir.path().join(format!("jobs-{jobs}.csv"));
        let mut args = vec!["sweep"];
        // FIVE_RUNS ends with its own `--jobs 1`: the grid without it.
        args.extend(&FIVE_RUNS[..FIVE_RUNS.len() - 2]);
        args.extend(["--jobs", jobs, "--out", s(&out)]);
        run_ok(&args);
        without_wall(&out)
    };
    let one = rows("1");
    assert_eq!(one.len(), 5);
    assert_eq!(rows("3"), one);
}

#[test]
fn shards_of_one_to_five_merge_to_the_sweep_in_one_piece() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = d.join("whole.csv");
    let base = d.join("base.json");
    let mut args = vec!["sweep"];
    args.extend(FIVE_RUNS);
    args.extend(["--out", s(&whole), "--write-baseline", s(&base)]);
    let one_piece = run_ok(&args);
    let expected = without_wall(&whole);
    assert_eq!(expected.len(), 5);
    let expected_summary = summary_lines(&one_piece.stdout);
    assert!(expected_summary.len() > 4, "{expected_summary:?}");

    for n in 1..=5 {
        let shards: Vec<_> = (0..n)
            .map(|k| d.join(format!("n{n}-shard-{k}.csv")))
            .collect();
        for (k, shard) in shards.iter().enumerate() {
            let spec = format!("{k}/{n}");
            let mut args = vec!["sweep"];
            args.extend(FIVE_RUNS);
            args.extend(["--shard", &spec, "--out", s(shard)]);
            run_ok(&args);
            let rows = read_csv(shard);
            assert_eq!(rows.len(), (5 - k).div_ceil(n), "shard {spec}");
            assert!(rows.iter().all(|r| r["shard"] == spec));
            assert!(
                rows.iter()
                    .all(|r| r["run"].parse::<usize>().unwrap() % n == k)
            );
        }
        // In any order; with the baseline written and compared.
        let merged = d.join(format!("n{n}.csv"));
        let merged_base = d.join(format!("n{n}-base.json"));
        let mut merge = vec!["sweep", "merge"];
        merge.extend(shards.iter().rev().map(|p| s(p)));
        merge.extend(["--out", s(&merged), "--write-baseline", s(&merged_base)]);
        let out = run_ok(&merge);
        assert_eq!(without_wall(&merged), expected, "{n} shards");
        assert_eq!(summary_lines(&out.stdout), expected_summary, "{n} shards");
        assert_eq!(
            baseline_without_wall(&merged_base),
            baseline_without_wall(&base),
            "{n} shards"
        );
        let mut compare = vec!["sweep", "merge"];
        compare.extend(shards.iter().map(|p| s(p)));
        compare.extend(["--out", s(&merged), "--baseline", s(&base)]);
        let verdict = String::from_utf8(run_ok(&compare).stdout).unwrap();
        assert!(
            verdict.contains("5 runs compared, 0 metrics worse"),
            "{verdict}"
        );
    }

    // What merge refuses, in one line naming the runs, the shards and the files.
    let merge_err = |shards: &[&Path]| {
        let mut args = vec!["sweep", "merge"];
        args.extend(shards.iter().map(|p| s(p)));
        let out_csv = d.join("refused.csv");
        args.extend(["--out", s(&out_csv)]);
        let out = scantwin().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}: {out:?}");
        assert!(!out_csv.exists(), "{args:?} wrote the CSV");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        err
    };
    let shard = |n: usize, k: usize| d.join(format!("n{n}-shard-{k}.csv"));
    let missing = d.join("n3-shard-1.csv.gone");
    std::fs::rename(shard(3, 1), &missing).unwrap();
    std::fs::write(d.join("n3-shard-1.csv.partial"), "grid,shard\n").unwrap();
    let err = merge_err(&[&shard(3, 0), &shard(3, 1), &shard(3, 2)]);
    for says in [
        "2 of 5 runs missing",
        "shard 1/3 (all its 2 runs)",
        "n3-shard-1.csv.partial is an unfinished write",
        "--shard K/3",
        "K = 1",
    ] {
        assert!(err.contains(says), "`{says}` not in: {err}");
    }
    let err = merge_err(&[&shard(3, 0), &shard(3, 2)]);
    assert!(err.contains("shard 1/3"), "{err}");
    std::fs::copy(shard(2, 0), d.join("copy.csv")).unwrap();
    let err = merge_err(&[&shard(2, 0), &shard(2, 1), &d.join("copy.csv")]);
    for says in [
        "3 runs more than once",
        "run 0 (seed=0 slip=0; shard 0/2)",
        "copy.csv line 2",
    ] {
        assert!(err.contains(says), "`{says}` not in: {err}");
    }
    let err = merge_err(&[&shard(2, 0), &shard(3, 2)]);
    assert!(err.contains("one cut"), "{err}");

    // A shard of another grid (another duration) is refused by its fingerprint.
    let other = d.join("other.csv");
    run_ok(&[
        "sweep",
        "--scene",
        "calibration",
        "--param",
        "slip=0,0.01,0.02,0.03,0.04",
        "--duration",
        "1.5",
        "--jobs",
        "1",
        "--shard",
        "4/5",
        "--out",
        s(&other),
    ]);
    let err = merge_err(&[
        &shard(5, 0),
        &shard(5, 1),
        &shard(5, 2),
        &shard(5, 3),
        &other,
    ]);
    assert!(
        err.contains("other.csv: a shard of grid") && err.contains("one sweep"),
        "{err}"
    );

    // Bad cuts are usage errors.
    for (spec, says) in [("5/5", "0 ≤ K < N"), ("0/6", "1 to 5 shards")] {
        let mut args = vec!["sweep"];
        args.extend(FIVE_RUNS);
        let out_csv = d.join("bad.csv");
        args.extend(["--shard", spec, "--out", s(&out_csv)]);
        let out = scantwin().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{spec}: {out:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.contains(says), "{spec}: {err}");
    }
}

#[test]
fn emit_slurm_writes_the_array_job_and_merge_names_the_sbatch_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let jobs = d.join("jobs");
    let results = d.join("results.csv");
    let grid = [
        "--scene",
        "calibration",
        "--param",
        "seed=0,1,2",
        "--duration",
        "1.5",
    ];
    let mut args = vec!["sweep"];
    args.extend(grid);
    args.extend([
        "--out",
        s(&results),
        "--emit",
        "slurm",
        s(&jobs),
        "--shards",
        "3",
    ]);
    let base = d.join("base.json");
    args.extend(["--write-baseline", s(&base)]);
    let out = run_ok(&args);
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains("sbatch "), "{stdout}");
    assert!(!results.exists(), "--emit runs nothing but the timing run");
    let jobs = jobs.canonicalize().unwrap();
    let script = std::fs::read_to_string(jobs.join("sweep.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-2",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --time=",
        "#SBATCH --requeue",
        "--dependency=afterok:",
        "--shard \"$k/3\"",
        env!("CARGO_BIN_EXE_scantwin"),
    ] {
        assert!(script.contains(line), "`{line}` not in\n{script}");
    }
    let merge = std::fs::read_to_string(jobs.join("merge.sbatch")).unwrap();
    assert!(merge.contains("--write-baseline"), "{merge}");
    assert!(jobs.join("logs").is_dir());
    assert_eq!(
        std::fs::read_dir(&jobs).unwrap().count(),
        3,
        "the scripts and the log directory, no run left behind"
    );

    // Shard 1 as its task would run it; shards 0 and 2 never finished.
    let shard1 = jobs.join("shard-1.csv");
    let mut shard = vec!["sweep"];
    shard.extend(grid);
    shard.extend(["--shard", "1/3", "--out", s(&shard1)]);
    run_ok(&shard);
    let shards: Vec<_> = (0..3)
        .map(|k| jobs.join(format!("shard-{k}.csv")))
        .collect();
    let mut merge = vec!["sweep", "merge"];
    merge.extend(shards.iter().map(|p| s(p)));
    merge.extend(["--out", s(&results)]);
    let out = scantwin().args(&merge).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    let line = format!(
        "`sbatch --array=0,2 {}`",
        jobs.join("sweep.sbatch").display()
    );
    assert!(err.contains(&line), "`{line}` not in: {err}");
    assert!(
        err.contains("shard 0/3") && err.contains("shard 2/3"),
        "{err}"
    );
    assert!(!results.exists());
}
