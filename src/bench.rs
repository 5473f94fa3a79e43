//! The benchmarks of `scantwin bench sim|mapping|rays`: the simulator's throughput,
//! mapping's throughput and peak memory on a long recording, and ray casts against a
//! mesh, on this machine (benchmarks are figures to read, never timed assertions).

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};
use scantwin_core::recording::RecordingWriter;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::{ImuSample, LidarScan, Message, WheelState};
use scantwin_scenes::Scene;

use crate::error::{InputError, UsageError};
use crate::mapping::{Fusion, MapSettings, map_recording};

/// Rays cast per figure: enough for a stable rate, a second or two of work.
const BENCH_RAYS: usize = 4_000_000;

/// `bench sim`'s figures of one scene.
pub fn sim_bench(scene: &str) -> anyhow::Result<scantwin_sim::BenchReport> {
    let scene = Scene::resolve(scene)?;
    Ok(scantwin_sim::bench(&scene, BENCH_RAYS, 60.0)?)
}

/// What `bench rays` casts and where.
#[derive(Debug, Clone)]
pub struct RaysRequest {
    /// The mesh: OBJ, STL or PLY.
    pub mesh: Option<PathBuf>,
    /// The rays (little-endian float32, six per ray: origin xyz, direction xyz).
    pub rays: Option<PathBuf>,
    /// The simulator's scan fans instead.
    pub fan: bool,
    /// Rays of the fans.
    pub count: usize,
    /// Where to write the fans' rays.
    pub write_rays: Option<PathBuf>,
}

/// `bench rays`'s figures.
#[derive(Debug)]
pub struct RaysBench {
    mesh: PathBuf,
    triangles: usize,
    what: String,
    rays: usize,
    rays_per_s: f64,
    hits: usize,
    wrote: Option<PathBuf>,
}

/// `bench rays --mesh MESH (--rays RAYS.bin | --fan)`: the given rays, or the
/// simulator's scan fans, cast against the mesh on this thread; the best of three.
pub fn rays_bench(args: &RaysRequest) -> anyhow::Result<RaysBench> {
    let usage = |m: &str| anyhow::Error::from(UsageError(m.to_owned()));
    let input = |m: String| anyhow::Error::from(InputError(m));
    let mesh_path = args
        .mesh
        .as_deref()
        .ok_or_else(|| usage("bench rays: give --mesh MESH"))?;
    let mesh = scantwin_scenes::read_mesh_file(mesh_path).map_err(input)?;
    let bench = scantwin_sim::RayBench::of_mesh(mesh)?;
    let mut wrote = None;
    let (what, rays) = match (&args.rays, args.fan) {
        (Some(path), _) => (
            format!("rays of {}", path.display()),
            read_rays(path).map_err(input)?,
        ),
        (None, true) => {
            let rays = bench.fans(args.count);
            if let Some(path) = &args.write_rays {
                write_rays(path, &rays)?;
                wrote = Some(path.clone());
            }
            ("scan-fan rays".to_owned(), rays)
        }
        (None, false) => return Err(usage("bench rays: give --rays RAYS.bin or --fan")),
    };
    anyhow::ensure!(!rays.is_empty(), "bench rays: no rays to cast");
    let (rays_per_s, hits) = bench.time_rays(&rays, 3);
    Ok(RaysBench {
        mesh: mesh_path.to_owned(),
        triangles: bench.triangles(),
        what,
        rays: rays.len(),
        rays_per_s,
        hits,
        wrote,
    })
}

impl fmt::Display for RaysBench {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: {} triangles; {} {}: {:.2} M rays/s, hit fraction {:.4} (one thread, best of 3, reach 10 m)",
            self.mesh.display(),
            self.triangles,
            self.rays,
            self.what,
            self.rays_per_s / 1e6,
            self.hits as f64 / self.rays as f64
        )?;
        if let Some(path) = &self.wrote {
            writeln!(f, "wrote the rays to {}", path.display())?;
        }
        Ok(())
    }
}

/// Rays as `bench rays --rays` reads them: little-endian float32, six per ray (origin
/// xyz, direction xyz of unit length). The error names the file and the ray.
fn read_rays(path: &Path) -> Result<Vec<[f32; 6]>, String> {
    let name = path.display();
    let bytes = std::fs::read(path).map_err(|e| format!("{name}: cannot read: {e}"))?;
    if bytes.len() % 24 != 0 {
        return Err(format!(
            "{name}: {} bytes is not a whole number of rays (24 bytes each: six little-endian float32)",
            bytes.len()
        ));
    }
    bytes
        .chunks_exact(24)
        .enumerate()
        .map(|(i, chunk)| {
            let mut ray = [0f32; 6];
            for (k, v) in ray.iter_mut().enumerate() {
                let mut le = [0u8; 4];
                le.copy_from_slice(&chunk[4 * k..4 * k + 4]);
                *v = f32::from_le_bytes(le);
            }
            let norm = (ray[3] * ray[3] + ray[4] * ray[4] + ray[5] * ray[5]).sqrt();
            if ray.iter().any(|v| !v.is_finite()) {
                return Err(format!("{name}: ray {i}: a value is not finite: {ray:?}"));
            }
            // float32 rounding of a unit vector is a few 1e-7.
            if (norm - 1.0).abs() > 1e-4 {
                return Err(format!(
                    "{name}: ray {i}: the direction's length is {norm}, not 1"
                ));
            }
            Ok(ray)
        })
        .collect()
}

/// Writes rays in the format [`read_rays`] reads, staged.
fn write_rays(path: &Path, rays: &[[f32; 6]]) -> anyhow::Result<()> {
    let bytes: Vec<u8> = rays
        .iter()
        .flat_map(|r| r.iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    crate::output::write_file(path, bytes)
}

/// The X4's rates: 7 scans/s of 720 beams (5 kHz); wheels at 50 Hz, the IMU at 100 Hz.
const SCAN_HZ: f64 = 7.0;
const BEAMS_PER_SCAN: usize = 720;
const WHEEL_HZ: f64 = 50.0;
const IMU_HZ: f64 = 100.0;
/// The room the synthetic drive circles in (the lab's size), centred on the circle.
const ROOM_M: [f64; 3] = [10.33, 5.85, 2.35];

/// Writes a synthetic recording of `duration_s` (the robot circling at 0.2 m/s in a
/// lab-sized room: every beam's range is the wall, floor or ceiling it meets, with 1 %
/// noise, quantised like the X4; a noisy IMU, so roll and pitch are not exactly zero),
/// maps it with the EKF exactly as `scantwin map` does (read + decode, collate, EKF,
/// per-beam assembly, PLY write and sync, density), first with the estimator's
/// trajectory (`--no-refine`), then with the refinement (the default), and prints for
/// each points/s (wall and per CPU-second), the CPU time and the peak resident memory
/// of the mapping alone, and the refinement's wall-time ratio. Then the same drive with
/// every revolution's samples at their own angles (as the X4 driver records them, on
/// `/scan/points`) mapped with `--no-refine`, and its points per CPU-second against the
/// grid's.
pub fn mapping_bench(duration_s: f64, out: &mut dyn Write) -> anyhow::Result<()> {
    anyhow::ensure!(
        duration_s.is_finite() && duration_s > 0.0,
        "--duration-s must be positive"
    );
    let dir = tempfile::tempdir()?;
    let recording = dir.path().join("long.mcap");
    write_drive(&recording, duration_s, false, out)?;
    // The estimator's map (`map --no-refine`) and the default one (the refinement),
    // side by side on the same recording, each with its own peak memory.
    let mut walls = Vec::new();
    let mut per_core = Vec::new();
    for (label, refine) in [("--no-refine", false), ("default (refined)", true)] {
        let settings = MapSettings {
            fusion: Fusion::Ekf,
            refine,
            ..MapSettings::default()
        };
        let (wall_s, rate) = map_measured(&recording, &settings, dir.path(), label, out)?;
        walls.push(wall_s);
        per_core.push(rate);
    }
    writeln!(
        out,
        "refinement: {:.2}× the wall time of --no-refine",
        walls[1] / walls[0]
    )?;
    let samples = dir.path().join("samples.mcap");
    write_drive(&samples, duration_s, true, out)?;
    let settings = MapSettings {
        fusion: Fusion::Ekf,
        refine: false,
        ..MapSettings::default()
    };
    let (_, rate) = map_measured(
        &samples,
        &settings,
        dir.path(),
        "--no-refine, samples at their own angles",
        out,
    )?;
    if let (Some(samples), Some(grid)) = (rate, per_core[0]) {
        writeln!(
            out,
            "samples at their own angles: {:.2}× the points per CPU-second of the grid",
            samples / grid
        )?;
    }
    Ok(())
}

/// Writes the bench's drive of `duration_s` to `recording`: its scans on the grid, or
/// (`sample_angles`) of samples at their own angles.
fn write_drive(
    recording: &std::path::Path,
    duration_s: f64,
    sample_angles: bool,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let robot = RobotDescription::default();
    let drive = CircleDrive::new(&robot);
    let mut writer = RecordingWriter::create(recording, &robot, None)?;
    let mut noise = Noise(0x5eed_cafe);
    let scans = (duration_s * SCAN_HZ) as usize;
    let wheels = (duration_s * WHEEL_HZ) as usize;
    let imus = (duration_s * IMU_HZ) as usize;
    let (mut next_scan, mut next_wheel, mut next_imu) = (0, 0, 0);
    loop {
        let scan_t = (next_scan < scans).then(|| next_scan as f64 / SCAN_HZ);
        let wheel_t = (next_wheel < wheels).then(|| next_wheel as f64 / WHEEL_HZ);
        let imu_t = (next_imu < imus).then(|| next_imu as f64 / IMU_HZ);
        let earliest = [wheel_t, imu_t, scan_t]
            .into_iter()
            .flatten()
            .fold(f64::INFINITY, f64::min);
        if wheel_t == Some(earliest) {
            writer.write(&Message::Wheels(drive.wheels(earliest)))?;
            next_wheel += 1;
        } else if imu_t == Some(earliest) {
            writer.write(&Message::Imu(Box::new(
                drive.imu(earliest, &robot, &mut noise),
            )))?;
            next_imu += 1;
        } else if scan_t == Some(earliest) {
            let scan = drive.scan(earliest, &robot, &mut noise, sample_angles);
            writer.write(&Message::Scan(scan))?;
            next_scan += 1;
        } else {
            break;
        }
    }
    writer.finish()?;
    let bytes = std::fs::metadata(recording)?.len();
    writeln!(
        out,
        "recording{}: {duration_s:.0} s, {} scans, {:.1} M beams, {} IMU samples, {:.1} MB",
        if sample_angles {
            " (samples at their own angles)"
        } else {
            ""
        },
        scans,
        (scans * BEAMS_PER_SCAN) as f64 / 1e6,
        imus,
        bytes as f64 / 1e6
    )?;
    Ok(())
}

/// Maps `recording` with `settings` into `dir` and prints, under `label`, points/s (wall
/// and per CPU-second), the CPU time and the peak resident memory of the mapping alone;
/// returns the wall time, s, and the points per CPU-second.
fn map_measured(
    recording: &std::path::Path,
    settings: &MapSettings,
    dir: &std::path::Path,
    label: &str,
    out: &mut dyn Write,
) -> anyhow::Result<(f64, Option<f64>)> {
    // Peak RSS of the mapping alone: reset the high-water mark first (Linux).
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let before_kib = resident_kib("VmRSS");
    let cpu_before_ns = cpu_time_ns();
    #[allow(clippy::disallowed_methods)] // a benchmark reports its own wall time
    let started = std::time::Instant::now();
    let summary = map_recording(recording, settings, &dir.join("cloud.ply"))?.summary;
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = match (cpu_before_ns, cpu_time_ns()) {
        (Some(before), Some(after)) => Some(after.saturating_sub(before) as f64 * 1e-9),
        _ => None,
    };
    let peak_kib = resident_kib("VmHWM");
    writeln!(
        out,
        "mapping {label}: {} points in {wall_s:.2} s wall ({:.2} M points/s); density on {} points",
        summary.points,
        summary.points as f64 / wall_s / 1e6,
        summary.density_points
    )?;
    match cpu_s {
        // Mapping runs on one thread (the refinement's normal equations on two): points
        // per CPU-second is points/s per core, and stays meaningful when other work
        // shares the machine.
        Some(cpu_s) => writeln!(
            out,
            "  cpu: {cpu_s:.2} s ({:.2} M points/s per core)",
            summary.points as f64 / cpu_s / 1e6
        )?,
        None => writeln!(out, "  cpu: not available (/proc/self/stat)")?,
    }
    match (before_kib, peak_kib) {
        (Some(before), Some(peak)) => writeln!(
            out,
            "  resident memory: {:.0} MB before mapping, peak {:.0} MB while mapping{}",
            before as f64 / 1024.0,
            peak as f64 / 1024.0,
            if reset {
                ""
            } else {
                " (peak since process start: /proc/self/clear_refs not writable)"
            }
        )?,
        _ => writeln!(out, "  resident memory: not available (/proc/self/status)")?,
    }
    if let Some(refine) = &summary.refine {
        writeln!(
            out,
            "  refinement: {:.2} s, {} submaps, {} registrations ({} accepted){}",
            refine.time_s,
            refine.report.submaps,
            refine.report.candidates,
            refine.report.accepted + refine.report.accepted_partial,
            refine
                .declined
                .as_ref()
                .map_or_else(String::new, |why| format!(", declined: {why}"))
        )?;
    }
    Ok((wall_s, cpu_s.map(|cpu_s| summary.points as f64 / cpu_s)))
}

/// The bench's drive: a circle of 2 m radius at 0.2 m/s, turning left from the origin,
/// in a room of [`ROOM_M`] centred on the circle.
struct CircleDrive {
    radius_m: f64,
    omega_rps: f64,
    left_rate_rps: f64,
    right_rate_rps: f64,
    /// The room's low and high corners, m.
    room_m: [[f64; 3]; 2],
}

impl CircleDrive {
    fn new(robot: &RobotDescription) -> Self {
        let (radius_m, speed_mps) = (2.0, 0.2);
        let omega_rps = speed_mps / radius_m;
        let half_track = robot.drive.half_track_m;
        let wheel_radius = robot.drive.wheel_radius_m;
        let centre = [0.0, radius_m, 0.0];
        let low = std::array::from_fn(|k| centre[k] - if k == 2 { 0.0 } else { ROOM_M[k] / 2.0 });
        let high = std::array::from_fn(|k| low[k] + ROOM_M[k]);
        Self {
            radius_m,
            omega_rps,
            left_rate_rps: (speed_mps - omega_rps * half_track) / wheel_radius,
            right_rate_rps: (speed_mps + omega_rps * half_track) / wheel_radius,
            room_m: [low, high],
        }
    }

    /// `(x, y, yaw)` at `t_s`.
    fn pose(&self, t_s: f64) -> (f64, f64, f64) {
        let yaw = self.omega_rps * t_s;
        (
            self.radius_m * yaw.sin(),
            self.radius_m * (1.0 - yaw.cos()),
            yaw,
        )
    }

    fn wheels(&self, t_s: f64) -> WheelState {
        WheelState {
            stamp_ns: (t_s * 1e9) as i64,
            left_angle_rad: self.left_rate_rps * t_s,
            right_angle_rad: self.right_rate_rps * t_s,
            left_rate_rps: self.left_rate_rps,
            right_rate_rps: self.right_rate_rps,
        }
    }

    fn imu(&self, t_s: f64, robot: &RobotDescription, noise: &mut Noise) -> ImuSample {
        let spec = &robot.imu;
        let (_, _, yaw) = self.pose(t_s);
        let rp = spec.roll_pitch_sigma_rad;
        // The IMU's yaw zero is not the map's.
        let orientation = UnitQuaternion::from_euler_angles(
            rp * noise.normal(),
            rp * noise.normal(),
            0.7 + yaw + spec.yaw_sigma_rad * noise.normal(),
        );
        ImuSample {
            stamp_ns: (t_s * 1e9) as i64,
            orientation,
            orientation_covariance: ImuSample::diagonal_covariance([
                rp * rp,
                rp * rp,
                spec.yaw_sigma_rad.powi(2),
            ]),
            angular_velocity_rps: Vector3::new(
                0.0,
                0.0,
                self.omega_rps + spec.gyro_sigma_rps * noise.normal(),
            ),
            angular_velocity_covariance: ImuSample::diagonal_covariance(
                [spec.gyro_sigma_rps.powi(2); 3],
            ),
            linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
            linear_acceleration_covariance: ImuSample::diagonal_covariance(
                [spec.accel_sigma_mps2.powi(2); 3],
            ),
        }
    }

    /// One revolution from `t_s`: each beam's range to the room's surfaces from the
    /// pose at its own time (nominal mount), 1 % noise, quantised; 0 (no return) beyond
    /// the range limit. With `sample_angles` the scan holds every sample's angle and time
    /// (the same beams: what differs is only how the scan carries them, so the two maps
    /// cost the same but for that).
    fn scan(
        &self,
        t_s: f64,
        robot: &RobotDescription,
        noise: &mut Noise,
        sample_angles: bool,
    ) -> LidarScan {
        let scan_time_s = 1.0 / SCAN_HZ;
        let increment = std::f64::consts::TAU / BEAMS_PER_SCAN as f64;
        let time_increment_s = scan_time_s / BEAMS_PER_SCAN as f64;
        let lever = robot.lidar_mount.lever_arm_m;
        let (range_min_m, range_max_m) = (0.12_f32, 10.0_f32);
        let step_m = robot.lidar.range_step_m;
        let angle = |i: usize| -std::f64::consts::PI + i as f64 * increment;
        let ranges_m: Vec<f32> = (0..BEAMS_PER_SCAN)
            .map(|i| {
                let (x, y, yaw) = self.pose(t_s + i as f64 * time_increment_s);
                let (sin_yaw, cos_yaw) = yaw.sin_cos();
                let (sin, cos) = angle(i).sin_cos();
                // Lidar +y is the base's left, +z up; the scan plane is the base's y-z.
                let origin = [
                    x + cos_yaw * lever[0] - sin_yaw * lever[1],
                    y + sin_yaw * lever[0] + cos_yaw * lever[1],
                    lever[2],
                ];
                let direction = [-sin_yaw * cos, cos_yaw * cos, sin];
                let range = (0..3)
                    .filter(|&k| direction[k].abs() > 1e-12)
                    .map(|k| {
                        let wall = self.room_m[usize::from(direction[k] > 0.0)][k];
                        (wall - origin[k]) / direction[k]
                    })
                    .fold(f64::INFINITY, f64::min);
                let measured = range * (1.0 + robot.lidar.range_sigma_fraction * noise.normal());
                let quantised = ((measured / step_m).round() * step_m) as f32;
                if (range_min_m..=range_max_m).contains(&quantised) {
                    quantised
                } else {
                    0.0
                }
            })
            .collect();
        if sample_angles {
            let samples = ranges_m
                .iter()
                .enumerate()
                .map(|(i, &r)| (angle(i) as f32, r, (i as f64 * time_increment_s) as f32));
            return LidarScan::from_samples(
                (t_s * 1e9) as i64,
                samples,
                time_increment_s as f32,
                scan_time_s as f32,
                (range_min_m, range_max_m),
            );
        }
        LidarScan {
            stamp_ns: (t_s * 1e9) as i64,
            angle_min_rad: -std::f32::consts::PI,
            angle_max_rad: (-std::f64::consts::PI + increment * (BEAMS_PER_SCAN - 1) as f64) as f32,
            angle_increment_rad: increment as f32,
            time_increment_s: time_increment_s as f32,
            scan_time_s: scan_time_s as f32,
            range_min_m,
            range_max_m,
            ranges_m,
            intensities: Vec::new(),
            ..Default::default()
        }
    }
}

/// Seeded noise for the synthetic recording (splitmix64, Box–Muller).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1_u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// CPU time of this process so far (user + system, every thread, exited ones too), ns:
/// `utime` and `stime` of `/proc/self/stat`, in Linux's fixed 100 ticks per second.
fn cpu_time_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may hold spaces): state is field 3, utime 14.
    let mut fields = stat.rsplit_once(')')?.1.split_whitespace().skip(11);
    let utime: u64 = fields.next()?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    Some((utime + stime) * 10_000_000)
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
