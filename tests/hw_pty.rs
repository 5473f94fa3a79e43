//! `scantwin emulate` → ptys → `scantwin record` / `scantwin live` through the real
//! serial drivers, in real time: the recording matches the simulation within the X4's
//! quantisation, the robot obeys the base board's commands, an unplugged lidar is
//! reported and comes back, a killed `record` leaves a readable file, `live` maps the
//! cloud `map` makes from its recording, and a recording made through the drivers maps
//! within twice the cloud error of the simulation's own; the library under the commands
//! (`scantwin::twin`) does the same in one process. Each test takes a few seconds of wall
//! time; they run one at a time (a lock here, the `serial` group in nextest) so that the
//! real-time simulations do not starve each other.

// Helpers outside #[test] functions: a panic is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]
// Real-time tests wait for the emulator and pace the unplug on the wall clock.
#![allow(clippy::disallowed_methods)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use scantwin::error::UsageError;
use scantwin::twin::{
    self, DeviceRequest, EmulateRequest, Emulation, LiveRequest, RecordRequest, StopFlag,
};
use scantwin_core::recording::RecordingReader;
use scantwin_core::sensor::{ImuSample, LidarScan, Message, Topic};
use scantwin_hw::x4::{AngleCorrection, EncodeConfig, ScanConfig, encode_scan};
use scantwin_scenes::Scene;
use scantwin_sim::{SimConfig, Simulation};

static SERIAL: Mutex<()> = Mutex::new(());

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_scantwin")
}

/// Starts `scantwin emulate` and waits until its links exist.
fn emulate(scene: &str, links: &[(&str, &Path)]) -> Child {
    emulate_with(scene, &[], links)
}

/// `emulate` with more arguments (`--robot FILE`).
fn emulate_with(scene: &str, extra: &[&str], links: &[(&str, &Path)]) -> Child {
    let mut cmd = Command::new(bin());
    cmd.args(["emulate", "--scene", scene]).args(extra);
    for (flag, path) in links {
        cmd.arg(flag).arg(path);
    }
    let child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("emulate starts");
    let t0 = Instant::now();
    while !links.iter().all(|(_, p)| p.exists()) {
        assert!(t0.elapsed() < Duration::from_secs(20), "no pty links");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

fn record(args: &[&str]) -> Command {
    let mut cmd = Command::new(bin());
    cmd.arg("record").args(args);
    cmd
}

fn stop(mut child: Child) {
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let _ = child.wait();
}

fn read(path: &Path) -> (Vec<Message>, bool) {
    let mut reader = RecordingReader::open(path).expect("recording opens");
    let messages: Vec<Message> = reader.by_ref().map(|m| m.expect("message reads")).collect();
    (messages, reader.truncated())
}

fn scans(messages: &[Message]) -> Vec<&LidarScan> {
    messages
        .iter()
        .filter_map(|m| match m {
            Message::Scan(s) => Some(s),
            _ => None,
        })
        .collect()
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn output_text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// The simulation `emulate` runs without a base pty: the scene's plan, default config.
fn simulated(scene: &str, seconds: f64) -> (Vec<LidarScan>, Vec<ImuSample>) {
    let scene = Scene::resolve(scene).unwrap();
    let config = SimConfig {
        duration_s: Some(seconds),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(&scene, &config).unwrap();
    let (mut scans, mut imu) = (Vec::new(), Vec::new());
    let mut messages = Vec::new();
    while sim.step(&mut messages).unwrap() {
        for m in messages.drain(..) {
            match m {
                Message::Scan(s) => scans.push(s),
                Message::Imu(i) => imu.push(*i),
                _ => {}
            }
        }
    }
    (scans, imu)
}

/// Largest range difference over beams valid in both, and how many beams disagree on
/// having a return.
fn compare(a: &LidarScan, b: &LidarScan) -> (f32, usize) {
    let mut worst: f32 = 0.0;
    let mut mismatched = 0;
    for (ra, rb) in a.ranges_m.iter().zip(&b.ranges_m) {
        match (ra.is_nan(), rb.is_nan()) {
            (false, false) => worst = worst.max((ra - rb).abs()),
            (true, true) => {}
            _ => mismatched += 1,
        }
    }
    (worst, mismatched)
}

#[test]
fn emulated_lidar_and_imu_record_as_the_simulation_made_them() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let (lidar, imu) = (dir.path().join("lidar"), dir.path().join("imu"));
    let out = dir.path().join("rec.mcap");
    let emu = emulate("lab", &[("--lidar-pty", &lidar), ("--imu-pty", &imu)]);
    let result = record(&[
        "--lidar",
        lidar.to_str().unwrap(),
        "--imu",
        imu.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "3",
    ])
    .output()
    .unwrap();
    stop(emu);
    assert!(result.status.success(), "{}", output_text(&result));
    let (messages, truncated) = read(&out);
    assert!(!truncated);
    let recorded = scans(&messages);
    let recorded_imu: Vec<&ImuSample> = messages
        .iter()
        .filter_map(|m| match m {
            Message::Imu(i) => Some(&**i),
            _ => None,
        })
        .collect();
    let imu_samples = recorded_imu.len();
    // 3 s at 7 Hz and 100 Hz.
    assert!(recorded.len() >= 18, "{} scans", recorded.len());
    assert!(
        (270..=310).contains(&imu_samples),
        "{imu_samples} IMU samples"
    );

    let (simulated, simulated_imu) = simulated("lab", 10.0);
    // The first recorded revolution is one of the simulated ones; the rest follow.
    let first = simulated
        .iter()
        .position(|s| {
            let (worst, mismatched) = compare(s, recorded[0]);
            worst < 0.001 && mismatched == 0
        })
        .expect("the first recorded scan is a simulated one");
    let mut max_range_m: f32 = 0.0;
    let mut max_period_error: f32 = 0.0;
    let mut offsets_ns = Vec::new();
    for (k, scan) in recorded.iter().enumerate() {
        let sim = &simulated[first + k];
        assert_eq!(scan.len(), sim.len(), "revolution {k}");
        let encode = EncodeConfig {
            scan: ScanConfig::for_lidar_spec(&SimConfig::default().robot.lidar),
            ..Default::default()
        };
        let worst_deg = common::worst_wire_angle_error_deg(sim, scan, &encode);
        assert!(
            worst_deg <= 1.0 / 64.0,
            "revolution {k}: a sample {worst_deg}° off the wire's angle"
        );
        let (worst, mismatched) = compare(scan, sim);
        assert_eq!(mismatched, 0, "revolution {k}");
        max_range_m = max_range_m.max(worst);
        // Beam times: the sample period and the stamps, recovered from arrival times.
        let period_error = (scan.time_increment_s / sim.time_increment_s - 1.0).abs();
        max_period_error = max_period_error.max(period_error);
        offsets_ns.push(scan.stamp_ns - sim.stamp_ns);
    }
    let mean_offset = offsets_ns.iter().sum::<i64>() / offsets_ns.len() as i64;
    let max_jitter_ns = offsets_ns
        .iter()
        .map(|o| (o - mean_offset).abs())
        .max()
        .unwrap();
    println!(
        "sample period within {:.2} %, scan stamps within {:.2} ms of a constant offset",
        max_period_error * 100.0,
        max_jitter_ns as f64 * 1e-6
    );
    // Arrival jitter on a loaded machine (load 8 on 2 cores here): 2.8 %, 1.9 ms.
    assert!(max_period_error < 0.05, "{max_period_error}");
    assert!(max_jitter_ns < 5_000_000, "{offsets_ns:?}");

    // The IMU frames carry the simulated samples (f32 on the wire), and their stamps
    // have the scans' clock offset: the devices stay aligned through the twin.
    let same = |a: &ImuSample, b: &ImuSample| {
        (a.linear_acceleration_mps2 - b.linear_acceleration_mps2).norm() < 1e-4
            && (a.angular_velocity_rps - b.angular_velocity_rps).norm() < 1e-5
    };
    let j0 = simulated_imu
        .iter()
        .position(|s| same(s, recorded_imu[0]))
        .expect("the first recorded IMU sample is a simulated one");
    let mut imu_offsets: Vec<i64> = recorded_imu
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let s = &simulated_imu[j0 + k];
            assert!(same(s, r), "IMU sample {k}");
            assert!(s.orientation.angle_to(&r.orientation) < 1e-5);
            r.stamp_ns - s.stamp_ns
        })
        .collect();
    imu_offsets.sort_unstable();
    let imu_offset = imu_offsets[imu_offsets.len() / 2];
    let skew_ms = (imu_offset - mean_offset) as f64 * 1e-6;
    println!(
        "{imu_samples} IMU samples matched; IMU stamps {skew_ms:+.2} ms from the scans' offset"
    );
    assert!(skew_ms.abs() < 3.0, "{skew_ms} ms");
    println!(
        "{} revolutions matched simulated ones {}..; max range difference {max_range_m} m",
        recorded.len(),
        first
    );
    assert!(max_range_m <= 0.000_125, "{max_range_m}");
}

#[test]
fn record_drive_moves_the_emulated_robot_along_the_plan() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let (lidar, base) = (dir.path().join("lidar"), dir.path().join("base"));
    let imu = dir.path().join("imu");
    let out = dir.path().join("rec.mcap");
    let emu = emulate(
        "lab",
        &[
            ("--lidar-pty", &lidar),
            ("--imu-pty", &imu),
            ("--base-pty", &base),
        ],
    );
    // The follower holds its heading with the IMU, as the simulated robot does.
    let result = record(&[
        "--lidar",
        lidar.to_str().unwrap(),
        "--imu",
        imu.to_str().unwrap(),
        "--base",
        base.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "4",
        "--drive",
        "lab",
    ])
    .output()
    .unwrap();
    stop(emu);
    assert!(result.status.success(), "{}", output_text(&result));
    let (messages, _) = read(&out);
    let wheels: Vec<_> = messages
        .iter()
        .filter_map(|m| match m {
            Message::Wheels(w) => Some(*w),
            _ => None,
        })
        .collect();
    assert!(wheels.len() >= 180, "{} wheel readings", wheels.len());
    let last = wheels.last().unwrap();
    // The lab's plan starts straight at 0.2 m/s (0.4 m/s² ramp): ≈ 0.7 m in 4 s.
    let distance_m = 0.035 * (last.left_angle_rad + last.right_angle_rad) / 2.0;
    println!("drove {distance_m:.3} m in 4 s");
    assert!((0.5..0.85).contains(&distance_m), "{distance_m} m");
    assert!((last.left_angle_rad - last.right_angle_rad).abs() < 0.2);
    assert!(scans(&messages).len() >= 24);
}

#[test]
fn an_unplugged_lidar_is_reported_and_recorded_again_when_it_returns() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let lidar = dir.path().join("lidar");
    let out = dir.path().join("rec.mcap");
    let emu = emulate("corridor", &[("--lidar-pty", &lidar)]);
    let rec = record(&[
        "--lidar",
        lidar.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "7",
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    // Unplug: the emulator dies, its pty closes, the host sees a hang-up.
    let mut emu = emu;
    emu.kill().unwrap();
    emu.wait().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let emu = emulate("corridor", &[("--lidar-pty", &lidar)]);
    let result = rec.wait_with_output().unwrap();
    stop(emu);
    let text = output_text(&result);
    assert!(result.status.success(), "{text}");
    assert!(text.contains("lost"), "{text}");
    assert!(text.contains("1 disconnects"), "{text}");
    let (messages, truncated) = read(&out);
    assert!(!truncated);
    let recorded = scans(&messages);
    let gaps: Vec<i64> = recorded
        .windows(2)
        .map(|w| w[1].stamp_ns - w[0].stamp_ns)
        .collect();
    let (at, longest) = gaps
        .iter()
        .enumerate()
        .max_by_key(|(_, g)| **g)
        .map(|(i, g)| (i, *g))
        .unwrap();
    println!(
        "{} scans, {} before and {} after a gap of {:.2} s",
        recorded.len(),
        at + 1,
        recorded.len() - at - 1,
        longest as f64 * 1e-9
    );
    assert!(longest > 1_000_000_000, "no gap: {gaps:?}");
    assert!(at >= 7, "{} scans before the unplug", at + 1);
    let after = recorded.len() - at - 1;
    assert!(after >= 8, "{after} scans after the replug");
}

#[test]
fn a_killed_record_leaves_a_recording_readable_to_its_last_chunk() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let lidar = dir.path().join("lidar");
    let out: PathBuf = dir.path().join("rec.mcap");
    let emu = emulate("corridor", &[("--lidar-pty", &lidar)]);
    let mut rec = record(&[
        "--lidar",
        lidar.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_millis(3500));
    rec.kill().unwrap();
    rec.wait().unwrap();
    stop(emu);
    let (messages, truncated) = read(&out);
    assert!(truncated, "a killed recording has no footer");
    let n = scans(&messages).len();
    println!("{n} scans readable after SIGKILL at 3.5 s");
    // At most about the last second is lost.
    assert!(n >= 12, "{n} scans");
}

#[test]
fn record_refuses_a_missing_port_in_one_line_and_writes_nothing() {
    let dir = tempdir();
    let out = dir.path().join("rec.mcap");
    let result = record(&[
        "--lidar",
        "/dev/no_such_lidar",
        "--out",
        out.to_str().unwrap(),
    ])
    .output()
    .unwrap();
    assert_eq!(result.status.code(), Some(1));
    let err = String::from_utf8_lossy(&result.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--lidar /dev/no_such_lidar"), "{err}");
    assert!(!out.exists());
}

/// The library under `emulate` and `record`, in one process: the emulation served from
/// a thread, recorded for 3 s through `scantwin::twin::record`, then ended by its stop
/// flag. The outcomes agree with the recording and with each other, and the link is gone.
#[test]
fn the_twin_library_records_an_emulation_in_process_and_ends_it_by_its_stop_flag() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let lidar = dir.path().join("lidar");
    let out = dir.path().join("rec.mcap");
    let stop = StopFlag::new();
    let emulation = Emulation::open(&EmulateRequest::new("lab", &lidar, stop.clone())).unwrap();
    let links = emulation.links();
    assert_eq!(links.len(), 1, "{links:?}");
    assert_eq!(
        (links[0].device, links[0].link.as_path()),
        ("lidar", lidar.as_path())
    );
    let served = std::thread::spawn(move || emulation.run());
    let mut devices = DeviceRequest::new(lidar.to_str().unwrap(), StopFlag::new());
    devices.duration_s = Some(3.0);
    let recorded = twin::record(&RecordRequest {
        devices,
        out: out.clone(),
    });
    stop.raise();
    let emulated = served.join().unwrap().unwrap();
    let recorded = recorded.unwrap();

    let (messages, truncated) = read(&out);
    assert!(!truncated);
    let n = scans(&messages).len() as u64;
    // 3 s of a 7 Hz lidar, less the start-up (motor spin-up, health query, scan command).
    assert!(n >= 12, "{n} scans");
    assert_eq!(recorded.summary.count(Topic::Scan), n);
    assert_eq!(recorded.path, out);
    let host = recorded.devices.lidar.expect("the lidar driver's counters");
    assert!(host.revolutions >= n, "{host:?}");
    assert_eq!(host.connections, 1);
    assert!(recorded.devices.imu.is_none() && recorded.devices.base.is_none());
    assert!(recorded.tally.disconnects.is_empty());
    // Ended by the flag, long before the lab's plan is over.
    assert!(!emulated.simulation_over);
    assert!(emulated.lidar.scans_sent >= n, "{emulated:?}");
    assert_eq!((emulated.imu_frames, emulated.base_commands), (None, None));
    assert!(!lidar.exists(), "the emulation removes its link");
}

/// `scantwin::twin::live` refuses a request whose recording is its cloud as a
/// [`UsageError`], before it looks at the devices or writes anything.
#[test]
fn the_twin_library_refuses_a_live_request_that_writes_one_file_twice() {
    let dir = tempdir();
    let rec = dir.path().join("same.ply");
    let request = LiveRequest {
        devices: DeviceRequest::new("/dev/no_such_lidar", StopFlag::new()),
        recording: rec.clone(),
        out: Some(rec),
        rrd: None,
    };
    let err = twin::live(&request).unwrap_err();
    let usage = err.downcast_ref::<UsageError>().expect("a usage error");
    assert!(usage.0.starts_with("--recording "), "{usage}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn an_interrupted_record_stops_the_devices_and_finishes_its_recording() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let (lidar, base) = (dir.path().join("lidar"), dir.path().join("base"));
    let out = dir.path().join("rec.mcap");
    let emu = emulate("lab", &[("--lidar-pty", &lidar), ("--base-pty", &base)]);
    let rec = record(&[
        "--lidar",
        lidar.to_str().unwrap(),
        "--base",
        base.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--drive",
        "lab",
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    let _ = Command::new("kill")
        .args(["-INT", &rec.id().to_string()])
        .status();
    let result = rec.wait_with_output().unwrap();
    stop(emu);
    assert!(result.status.success(), "{}", output_text(&result));
    let (messages, truncated) = read(&out);
    assert!(!truncated, "SIGINT finishes the recording");
    assert!(scans(&messages).len() >= 12);
    assert!(output_text(&result).contains("interrupted"));
}

fn scantwin(sub: &str, args: &[&str]) -> Command {
    let mut cmd = Command::new(bin());
    cmd.arg(sub).args(args);
    cmd
}

fn run_ok(mut cmd: Command) -> String {
    let out = cmd.output().unwrap();
    let text = output_text(&out);
    assert!(out.status.success(), "{cmd:?}: {text}");
    text
}

/// `map`'s report as JSON.
fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Whether `dir` holds a file named `*.partial`.
fn partial_files(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "partial"))
        .collect()
}

/// `live` through the emulated devices, the lab's plan driven, stopped by SIGINT:
/// its PLY is complete, its recording readable and finished, and `map` of that
/// recording gives the same points (the online collator releases the messages in the
/// order the stamp-sorted reader yields them; see `scantwin::twin::live`).
#[test]
fn live_maps_online_the_cloud_map_makes_from_its_recording_and_stops_cleanly_on_sigint() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let (lidar, imu, base) = (
        dir.path().join("lidar"),
        dir.path().join("imu"),
        dir.path().join("base"),
    );
    let emu = emulate(
        "lab",
        &[
            ("--lidar-pty", &lidar),
            ("--imu-pty", &imu),
            ("--base-pty", &base),
        ],
    );
    let (rec, cloud, rrd) = (
        dir.path().join("live.mcap"),
        dir.path().join("live.ply"),
        dir.path().join("live.rrd"),
    );
    let live = scantwin(
        "live",
        &[
            "--lidar",
            lidar.to_str().unwrap(),
            "--imu",
            imu.to_str().unwrap(),
            "--base",
            base.to_str().unwrap(),
            "--drive",
            "lab",
            "--recording",
            rec.to_str().unwrap(),
            "--out",
            cloud.to_str().unwrap(),
            "--rrd",
            rrd.to_str().unwrap(),
        ],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_millis(4500));
    let _ = Command::new("kill")
        .args(["-INT", &live.id().to_string()])
        .status();
    let result = live.wait_with_output().unwrap();
    stop(emu);
    let text = output_text(&result);
    assert!(result.status.success(), "{text}");
    assert!(text.contains("interrupted"), "{text}");
    println!("{text}");
    assert!(partial_files(dir.path()).is_empty(), "{text}");
    let (messages, truncated) = read(&rec);
    assert!(!truncated, "SIGINT finishes the recording");
    assert!(scans(&messages).len() >= 20, "{text}");
    assert!(
        std::fs::metadata(&rrd).unwrap().len() > 10_000,
        "the rerun recording is empty"
    );
    assert!(text.contains(" 0 messages too late"), "{text}");

    // `live` maps with the estimator's trajectory as it comes: `map --no-refine`.
    let mapped = dir.path().join("map.ply");
    run_ok(scantwin(
        "map",
        &[
            rec.to_str().unwrap(),
            "--no-refine",
            "--out",
            mapped.to_str().unwrap(),
        ],
    ));
    let online = scantwin_core::cloud_io::read_ply(&cloud).unwrap().points;
    let offline = scantwin_core::cloud_io::read_ply(&mapped).unwrap().points;
    println!(
        "live: {} points, map: {} points",
        online.len(),
        offline.len()
    );
    // ≈ 700 valid beams a revolution.
    assert!(online.len() > 15_000, "{} points", online.len());
    assert_eq!(online.len(), offline.len());
    // Same computation on the same inputs: equal to the bit (f32 positions, f64 times).
    let differing = online.iter().zip(&offline).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "{differing} points differ");

    // A scan's points appear about a reorder window after its last beam
    // (`scantwin::twin::live`).
    let median_lag_s: f64 = text
        .split("points appeared ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .expect("a lag figure");
    let window_s: f64 = text
        .split("reorder window ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .expect("a window figure");
    assert!(median_lag_s <= window_s + 0.1, "{text}");
}

/// emulate (writing the simulation's own recording, truth included) → ptys →
/// `record --drive` through the real drivers → `map --truth-from`. Every recorded
/// revolution is a simulated one: the same beam grid (angles equal), ranges within
/// half the X4's ¼ mm word. On the wire, a sample's angle is within 1/64° of its beam
/// only where the X4's format can carry it (see below); every sample lands in its
/// own bin. The cloud's error against truth is within 2× that of `map` on the
/// simulation's recording: host-clock stamping is the difference.
#[test]
fn a_pty_recording_maps_within_twice_the_cloud_error_of_the_simulations_own() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempdir();
    let (lidar, imu, base) = (
        dir.path().join("lidar"),
        dir.path().join("imu"),
        dir.path().join("base"),
    );
    let sim_rec = dir.path().join("sim.mcap");
    let emu = emulate(
        "lab",
        &[
            ("--lidar-pty", &lidar),
            ("--imu-pty", &imu),
            ("--base-pty", &base),
            ("--truth-out", &sim_rec),
        ],
    );
    let hw_rec = dir.path().join("hw.mcap");
    let recorded = record(&[
        "--lidar",
        lidar.to_str().unwrap(),
        "--imu",
        imu.to_str().unwrap(),
        "--base",
        base.to_str().unwrap(),
        "--out",
        hw_rec.to_str().unwrap(),
        "--duration",
        "5",
        "--drive",
        "lab",
    ])
    .output()
    .unwrap();
    stop(emu);
    assert!(recorded.status.success(), "{}", output_text(&recorded));

    // Revolutions: the recorded ones against the simulation's own.
    let (hw_messages, _) = read(&hw_rec);
    let (sim_messages, sim_truncated) = read(&sim_rec);
    assert!(!sim_truncated, "SIGINT finishes the simulation's recording");
    let hw_scans = scans(&hw_messages);
    let sim_scans = scans(&sim_messages);
    assert!(hw_scans.len() >= 30, "{} scans", hw_scans.len());
    let first = sim_scans
        .iter()
        .position(|s| {
            let (worst, mismatched) = compare(s, hw_scans[0]);
            s.len() == hw_scans[0].len() && worst <= 0.000_125 && mismatched == 0
        })
        .expect("the first recorded scan is a simulated one");
    let mut max_range_m: f32 = 0.0;
    for (k, scan) in hw_scans.iter().enumerate() {
        let sim = sim_scans[first + k];
        assert_eq!(scan.len(), sim.len(), "revolution {k}");
        let (worst, mismatched) = compare(scan, sim);
        assert_eq!(mismatched, 0, "revolution {k}");
        max_range_m = max_range_m.max(worst);
    }
    assert!(max_range_m <= 0.000_125, "{max_range_m}");

    // The samples on the wire: the emulator's packets of these revolutions (its encoder
    // is deterministic), decoded as the host decodes them; the recorded samples are at
    // exactly those angles.
    let robot = scantwin_core::robot::RobotDescription::default();
    let scan_config = ScanConfig::for_lidar_spec(&robot.lidar);
    let encode = EncodeConfig {
        scan: scan_config,
        ..Default::default()
    };
    let mut worst_recorded_deg: f64 = 0.0;
    for (k, scan) in hw_scans.iter().enumerate() {
        let sim = sim_scans[first + k];
        worst_recorded_deg =
            worst_recorded_deg.max(common::worst_wire_angle_error_deg(sim, scan, &encode));
    }
    assert!(worst_recorded_deg <= 1.0 / 64.0, "{worst_recorded_deg}°");
    let bin_deg = 360.0 / scan_config.bins_per_rev as f64;
    // Samples within 1/64°, 1/32°, 1/16°, 1/8° of their beam.
    let limits_deg = [1.0 / 64.0, 1.0 / 32.0, 1.0 / 16.0, 1.0 / 8.0];
    let (mut worst_deg, mut within, mut returns) = (0.0_f64, [0_usize; 4], 0_usize);
    for sim in &sim_scans[first..first + hw_scans.len()] {
        let mut k = 0;
        for p in encode_scan(sim, &encode).unwrap() {
            for i in 0..p.packet.len() {
                if sim.is_valid(k) {
                    let got = p.packet.sample_angle_deg(i, AngleCorrection::Triangulation);
                    let want = scan_config.device_angle_deg(sim.beam_angle_rad(k));
                    let e = ((got - want + 180.0).rem_euclid(360.0) - 180.0).abs();
                    worst_deg = worst_deg.max(e);
                    for (count, limit) in within.iter_mut().zip(limits_deg) {
                        *count += usize::from(e <= limit + 1e-9);
                    }
                    returns += 1;
                }
                k += 1;
            }
        }
    }
    let share = within.map(|n| format!("{:.1} %", 100.0 * n as f64 / returns as f64));
    println!(
        "{} revolutions: every sample at its wire angle (within {worst_recorded_deg:.1e}°), ranges within {:.4} mm; \
         on the wire, of {returns} samples, within 1/64°, 1/32°, 1/16°, 1/8° of their beam: \
         {}; worst {worst_deg:.4}° (a bin is {bin_deg:.4}°)",
        hw_scans.len(),
        max_range_m * 1000.0,
        share.join(", "),
    );
    // Not all within 1/64°: a packet carries its angles as one line, FSA + k·step
    // (1/64° words), and the host adds each sample's triangulation correction c(d) of
    // its own range. The simulator casts its beams on a uniform grid of *corrected*
    // angles, so a packet would have to carry φ_k − c(d_k), which bends with every
    // range; at 1/128° that needs packets of ~3 samples, more header bytes than 128000
    // baud leaves for 5 kHz of samples, so the emulator cuts at a tolerance doubled up to
    // a quarter of a bin until the revolution fits the wire. A real X4 measures at
    // uniform uncorrected angles, which the line carries within 1/128°.
    assert!(worst_deg <= 0.25 * bin_deg + 1e-9, "{worst_deg}°");

    // The clouds against truth. The simulation's recording also holds the seconds before
    // `record` started scanning and after it stopped (the robot still): points easier to
    // place, so its figure is if anything the lower one.
    let (hw_cloud, hw_report) = (dir.path().join("hw.ply"), dir.path().join("hw.json"));
    let (sim_cloud, sim_report) = (dir.path().join("sim.ply"), dir.path().join("sim.json"));
    let hw_text = run_ok(scantwin(
        "map",
        &[
            hw_rec.to_str().unwrap(),
            "--truth-from",
            sim_rec.to_str().unwrap(),
            "--out",
            hw_cloud.to_str().unwrap(),
            "--report",
            hw_report.to_str().unwrap(),
        ],
    ));
    run_ok(scantwin(
        "map",
        &[
            sim_rec.to_str().unwrap(),
            "--out",
            sim_cloud.to_str().unwrap(),
            "--report",
            sim_report.to_str().unwrap(),
        ],
    ));
    assert!(partial_files(dir.path()).is_empty());
    let (hw, sim) = (report(&hw_report), report(&sim_report));
    let alignment = &hw["truth_alignment"];
    assert_eq!(
        alignment["matched_scans"], alignment["scans"],
        "every recorded scan is paired: {hw_text}"
    );
    let rms = |r: &serde_json::Value| r["cloud_error"]["rms_m"].as_f64().unwrap();
    let count = |r: &serde_json::Value| r["cloud_error"]["count"].as_u64().unwrap();
    let traj = |r: &serde_json::Value| r["trajectory_error"]["rms_position_m"].as_f64().unwrap();
    let (hw_rms, sim_rms) = (rms(&hw), rms(&sim));
    println!(
        "cloud RMS against truth: {hw_rms:.4} m through the drivers ({} points; trajectory RMS \
         {:.4} m; clock offset spread ±{:.1} ms) vs {sim_rms:.4} m from the simulation's \
         recording ({} points; trajectory RMS {:.4} m): ratio {:.2}",
        count(&hw),
        traj(&hw),
        alignment["clock_offset_spread_ns"].as_f64().unwrap() * 1e-6,
        count(&sim),
        traj(&sim),
        hw_rms / sim_rms
    );
    assert!(count(&hw) as f64 > 0.9 * hw["points"].as_f64().unwrap());
    assert!(hw_rms <= 2.0 * sim_rms, "{hw_rms} vs {sim_rms}");
}

/// The large base of `tests/fixtures/robots/large-base.toml` (0.10 m wheels 0.50 m
/// apart, the lidar 1.2 m up and 0.3 m ahead) through the emulated devices:
/// `record --robot` and `live --robot` write its description into their recordings,
/// and `map --truth-from` of the recording scores within 1.2× the cloud RMS of the
/// simulation's own (the reference robot's ratio is 1.12–1.14, see the test above).
/// It runs in real time: about 15 s of wall time.
#[test]
fn the_large_base_records_and_maps_live_with_its_description() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let robot_file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/robots/large-base.toml");
    let robot = robot_file.to_str().unwrap();
    let described = |path: &Path| {
        let description = RecordingReader::open(path)
            .unwrap()
            .robot_description()
            .unwrap();
        assert_eq!(description.drive.wheel_radius_m, 0.10);
        assert_eq!(description.drive.half_track_m, 0.25);
        assert_eq!(description.lidar_mount.lever_arm_m, [0.3, 0.0, 1.2]);
    };
    let dir = tempdir();
    let (lidar, imu, base) = (
        dir.path().join("lidar"),
        dir.path().join("imu"),
        dir.path().join("base"),
    );
    let links = [
        ("--lidar-pty", lidar.as_path()),
        ("--imu-pty", imu.as_path()),
        ("--base-pty", base.as_path()),
    ];
    let sim_rec = dir.path().join("sim.mcap");
    let mut with_truth = links.to_vec();
    with_truth.push(("--truth-out", sim_rec.as_path()));
    let emu = emulate_with("lab", &["--robot", robot], &with_truth);
    let hw_rec = dir.path().join("hw.mcap");
    let ports = [
        "--lidar",
        lidar.to_str().unwrap(),
        "--imu",
        imu.to_str().unwrap(),
        "--base",
        base.to_str().unwrap(),
        "--drive",
        "lab",
        "--robot",
        robot,
    ];
    let recorded = record(&ports)
        .args(["--out", hw_rec.to_str().unwrap(), "--duration", "5"])
        .output()
        .unwrap();
    stop(emu);
    assert!(recorded.status.success(), "{}", output_text(&recorded));
    described(&hw_rec);
    described(&sim_rec);
    let (hw_report, sim_report) = (dir.path().join("hw.json"), dir.path().join("sim.json"));
    for (recording, report, extra) in [
        (
            &hw_rec,
            &hw_report,
            vec!["--truth-from", sim_rec.to_str().unwrap()],
        ),
        (&sim_rec, &sim_report, vec![]),
    ] {
        let cloud = report.with_extension("ply");
        let mut args = vec![recording.to_str().unwrap()];
        args.extend(extra);
        args.extend([
            "--out",
            cloud.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ]);
        run_ok(scantwin("map", &args));
    }
    let rms = |path: &Path| report(path)["cloud_error"]["rms_m"].as_f64().unwrap();
    let (hw_rms, sim_rms) = (rms(&hw_report), rms(&sim_report));
    println!(
        "large base: cloud RMS {hw_rms:.4} m through the drivers vs {sim_rms:.4} m from the \
         simulation's recording: ratio {:.2}",
        hw_rms / sim_rms
    );
    assert!(hw_rms <= 1.2 * sim_rms, "{hw_rms} vs {sim_rms}");

    // `live --robot` on the same devices.
    let emu = emulate_with("lab", &["--robot", robot], &links);
    let (live_rec, live_cloud, live_rrd) = (
        dir.path().join("live.mcap"),
        dir.path().join("live.ply"),
        dir.path().join("live.rrd"),
    );
    let live = scantwin("live", &ports)
        .args([
            "--recording",
            live_rec.to_str().unwrap(),
            "--out",
            live_cloud.to_str().unwrap(),
            "--rrd",
            live_rrd.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(4500));
    let _ = Command::new("kill")
        .args(["-INT", &live.id().to_string()])
        .status();
    let result = live.wait_with_output().unwrap();
    stop(emu);
    assert!(result.status.success(), "{}", output_text(&result));
    described(&live_rec);
}
