//! `scantwin bench sim|mapping`: the simulator's throughput, and mapping's throughput
//! and peak memory on a long recording, on this machine, printed (benchmarks are figures
//! to read, never timed assertions).

use scantwin_core::recording::RecordingWriter;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{LidarScan, Message, WheelState};
use scantwin_scenes::Scene;

use crate::cli::{BenchArgs, BenchTarget, Fusion};
use crate::cmd::map::map_recording;

/// Rays cast per figure: enough for a stable rate, a second or two of work.
const BENCH_RAYS: usize = 4_000_000;

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.what {
        BenchTarget::Sim => {
            println!("scene        rays/s (scene)   rays/s (mesh, triangles)   real-time factor");
            for name in ["lab", "example"] {
                let scene = Scene::resolve(name)?;
                let report = scantwin_sim::bench(&scene, BENCH_RAYS, 60.0)?;
                println!(
                    "{:<12} {:>11.2} M   {:>9.2} M ({:>7})      {:>8.0}× ({:.0} s simulated)",
                    report.scene,
                    report.scene_rays_per_s / 1e6,
                    report.mesh_rays_per_s / 1e6,
                    report.mesh_triangles,
                    report.real_time_factor,
                    report.simulated_s
                );
            }
            println!("(one thread; release build for meaningful figures)");
        }
        BenchTarget::Mapping => mapping(args.duration_s)?,
    }
    Ok(())
}

/// The X4's rates: 7 scans/s of 720 beams (5 kHz), wheels at 50 Hz.
const SCAN_HZ: f64 = 7.0;
const BEAMS_PER_SCAN: usize = 720;
const WHEEL_HZ: f64 = 50.0;

/// Writes a synthetic recording of `duration_s` (the robot circling at 0.2 m/s, every
/// beam returning at 3 m), maps it with the EKF, and prints points/s and the peak
/// resident memory of the mapping alone.
fn mapping(duration_s: f64) -> anyhow::Result<()> {
    anyhow::ensure!(
        duration_s.is_finite() && duration_s > 0.0,
        "--duration-s must be positive"
    );
    let dir = tempfile::tempdir()?;
    let recording = dir.path().join("long.mcap");
    let robot = RobotDescription::default();
    let mut writer = RecordingWriter::create(&recording, &robot, None)?;
    let (radius_m, speed_mps) = (2.0, 0.2);
    let half_track = robot.drive.half_track_m;
    let wheel_radius = robot.drive.wheel_radius_m;
    let omega = speed_mps / radius_m;
    let left_rate = (speed_mps - omega * half_track) / wheel_radius;
    let right_rate = (speed_mps + omega * half_track) / wheel_radius;
    let scans = (duration_s * SCAN_HZ) as usize;
    let wheels = (duration_s * WHEEL_HZ) as usize;
    let scan_time_s = 1.0 / SCAN_HZ;
    let increment = std::f64::consts::TAU / BEAMS_PER_SCAN as f64;
    let (mut next_scan, mut next_wheel) = (0, 0);
    while next_scan < scans || next_wheel < wheels {
        let scan_t = next_scan as f64 / SCAN_HZ;
        let wheel_t = next_wheel as f64 / WHEEL_HZ;
        if next_wheel < wheels && (wheel_t <= scan_t || next_scan >= scans) {
            writer.write(&Message::Wheels(WheelState {
                stamp_ns: (wheel_t * 1e9) as i64,
                left_angle_rad: left_rate * wheel_t,
                right_angle_rad: right_rate * wheel_t,
                left_rate_rps: left_rate,
                right_rate_rps: right_rate,
            }))?;
            next_wheel += 1;
        } else {
            writer.write(&Message::Scan(LidarScan {
                stamp_ns: (scan_t * 1e9) as i64,
                angle_min_rad: -std::f32::consts::PI,
                angle_max_rad: (-std::f64::consts::PI + increment * (BEAMS_PER_SCAN - 1) as f64)
                    as f32,
                angle_increment_rad: increment as f32,
                time_increment_s: (scan_time_s / BEAMS_PER_SCAN as f64) as f32,
                scan_time_s: scan_time_s as f32,
                range_min_m: 0.12,
                range_max_m: 10.0,
                ranges_m: vec![3.0; BEAMS_PER_SCAN],
                intensities: Vec::new(),
            }))?;
            next_scan += 1;
        }
    }
    writer.finish()?;
    let bytes = std::fs::metadata(&recording)?.len();
    println!(
        "recording: {duration_s:.0} s, {} scans, {:.1} M beams, {:.1} MB",
        scans,
        (scans * BEAMS_PER_SCAN) as f64 / 1e6,
        bytes as f64 / 1e6
    );
    // Peak RSS of the mapping alone: reset the high-water mark first (Linux).
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let before_kib = resident_kib("VmRSS");
    #[allow(clippy::disallowed_methods)] // a benchmark reports its own wall time
    let started = std::time::Instant::now();
    let (summary, _) = map_recording(
        &recording,
        None,
        Fusion::Ekf,
        None,
        &dir.path().join("cloud.ply"),
    )?;
    let wall_s = started.elapsed().as_secs_f64();
    let peak_kib = resident_kib("VmHWM");
    println!(
        "mapping: {} points in {wall_s:.1} s ({:.2} M points/s)",
        summary.points,
        summary.points as f64 / wall_s / 1e6
    );
    match (before_kib, peak_kib) {
        (Some(before), Some(peak)) => println!(
            "resident memory: {:.0} MB before mapping, peak {:.0} MB while mapping{}",
            before as f64 / 1024.0,
            peak as f64 / 1024.0,
            if reset {
                ""
            } else {
                " (peak since process start: /proc/self/clear_refs not writable)"
            }
        ),
        _ => println!("resident memory: not available (/proc/self/status)"),
    }
    Ok(())
}

/// A `kB` field of `/proc/self/status`.
fn resident_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}
