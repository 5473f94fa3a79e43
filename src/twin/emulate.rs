//! The simulated robot's devices on pseudo-terminals, in real time: [`Emulation`].

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use scantwin_core::recording::RecordingWriter;
use scantwin_core::robot::RobotDescription;
use scantwin_core::sensor::Message;
use scantwin_hw::port::Clock;
use scantwin_hw::pty::Pty;
use scantwin_hw::{base, hipnuc, x4};
use scantwin_scenes::Scene;
use scantwin_sim::{SimConfig, Simulation};

use super::StopFlag;
use crate::robot_file::{resolve_robot, with_robot};

/// Longest sleep of the loop: host commands are answered within this.
const TICK: Duration = Duration::from_millis(2);
/// How far the simulation runs ahead of the wall clock beyond a lidar revolution, ns.
const LEAD_MARGIN_NS: i64 = 50_000_000;

/// What to emulate and where (`scantwin emulate`).
#[derive(Debug, Clone)]
pub struct EmulateRequest {
    /// A built-in scene's name or a scene file: the room, the robot's start and plan
    /// (`--scene`).
    pub scene: String,
    /// Where to link the lidar's pseudo-terminal (`--lidar-pty`).
    pub lidar_pty: PathBuf,
    /// Where to link the IMU's pseudo-terminal, if there is one (`--imu-pty`).
    pub imu_pty: Option<PathBuf>,
    /// Where to link the base board's pseudo-terminal, if there is one (`--base-pty`).
    /// With it the simulated robot obeys the wheel commands arriving there and stays
    /// still until the first; without it the robot follows the scene's plan.
    pub base_pty: Option<PathBuf>,
    /// Also write the simulation's own recording here, with its truth, stamped on the
    /// simulation's clock (`--truth-out`): the truth a recording made through the
    /// devices is scored against.
    pub truth_out: Option<PathBuf>,
    /// The robot: a robot.toml, or a URDF with a robot.toml of the same name beside it
    /// (`--robot`); `None`: the scene's `[robot] description`, else the reference robot.
    pub robot: Option<PathBuf>,
    /// The URDF link of the lidar (`--lidar-link`), with a URDF [`EmulateRequest::robot`].
    pub lidar_link: Option<String>,
    /// Ends the emulation when raised.
    pub stop: StopFlag,
}

impl EmulateRequest {
    /// The lidar alone of `scene` on `lidar_pty`, until `stop` is raised or the plan
    /// ends, for the scene's robot.
    pub fn new(scene: impl Into<String>, lidar_pty: impl Into<PathBuf>, stop: StopFlag) -> Self {
        Self {
            scene: scene.into(),
            lidar_pty: lidar_pty.into(),
            imu_pty: None,
            base_pty: None,
            truth_out: None,
            robot: None,
            lidar_link: None,
            stop,
        }
    }
}

/// One device's pseudo-terminal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PtyLink {
    /// The device: `lidar`, `imu` or `base`.
    pub device: &'static str,
    /// The link the request named, which a host opens as the device's port.
    pub link: PathBuf,
    /// The pseudo-terminal the link points to.
    pub slave: String,
}

/// The simulation's own recording, finished ([`EmulateRequest::truth_out`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TruthWritten {
    /// Where it is.
    pub path: PathBuf,
    /// The messages it holds, truth included.
    pub messages: u64,
}

/// How an emulation ended: the simulated time and what each device sent.
#[derive(Debug, Clone, PartialEq)]
pub struct EmulateOutcome {
    /// Simulated time at the end, s.
    pub sim_time_s: f64,
    /// Whether it ended because the simulation was over (the plan done, every byte
    /// sent) rather than by the stop flag.
    pub simulation_over: bool,
    /// The emulated lidar's counters (scans sent and dropped, packets, bytes).
    pub lidar: x4::EmulatorCounters,
    /// The emulated IMU's frames sent, with an IMU pty.
    pub imu_frames: Option<u64>,
    /// The wheel commands the emulated base board received, with a base-board pty.
    pub base_commands: Option<u64>,
    /// How often a step of the simulation finished behind the wall clock.
    pub late_steps: u64,
    /// The simulation's own recording, with [`EmulateRequest::truth_out`].
    pub truth: Option<TruthWritten>,
}

/// One emulated device on its pty.
#[derive(Debug)]
struct Served<E> {
    pty: Pty,
    emulator: E,
}

/// The simulated robot's devices, each on a pseudo-terminal linked where the request
/// says, ready to [`run`](Emulation::run).
///
/// The simulation runs paced to the wall clock; each device's emulator (hw's sans-IO
/// device side) turns its messages into the device's bytes on its pty and answers the
/// host's commands there. The simulation runs one lidar revolution (plus 50 ms) ahead of
/// the wall clock, because a scan leaves the simulator only once complete while the X4
/// sends each packet as soon as its last sample is measured; every byte still leaves at
/// its own device time. With a base-board pty the simulated robot obeys the `m l r`
/// commands arriving there (so wheel commands act a revolution and the margin late,
/// ≈ 0.19 s at 7 Hz). The links are removed when the emulation is dropped.
#[derive(Debug)]
pub struct Emulation {
    scene_name: String,
    sim: Simulation,
    robot: RobotDescription,
    lidar: Served<x4::X4Emulator>,
    imu: Option<Served<hipnuc::ImuEmulator>>,
    board: Option<Served<base::BaseEmulator>>,
    truth_out: Option<(RecordingWriter, PathBuf)>,
    stop: StopFlag,
}

impl Emulation {
    /// Builds the simulation of `request`'s scene and robot, creates the ptys and links
    /// them, and creates the truth recording; the devices are silent until
    /// [`Emulation::run`].
    pub fn open(request: &EmulateRequest) -> anyhow::Result<Self> {
        let scene = Scene::resolve(&request.scene)?;
        let spec = resolve_robot(
            request.robot.as_deref(),
            request.lidar_link.as_deref(),
            Some(&scene),
        )?;
        let config = with_robot(SimConfig::default(), &spec, Default::default());
        let mut sim = Simulation::new(&scene, &config)?;
        let robot = config.robot;
        let open = |path: &Path| {
            Pty::create(path)
                .with_context(|| format!("{}: cannot create the pty link", path.display()))
        };
        let scan_config = x4::ScanConfig::for_lidar_spec(&robot.lidar);
        let lidar = Served {
            pty: open(&request.lidar_pty)?,
            emulator: x4::X4Emulator::new(x4::EmulatorConfig {
                encode: x4::EncodeConfig {
                    scan: scan_config,
                    ..Default::default()
                },
                ..Default::default()
            }),
        };
        let imu = match &request.imu_pty {
            Some(path) => Some(Served {
                pty: open(path)?,
                emulator: hipnuc::ImuEmulator::new(
                    hipnuc::ImuConfig::from_spec(&robot.imu),
                    hipnuc::DEFAULT_BAUD,
                ),
            }),
            None => None,
        };
        let board = match &request.base_pty {
            Some(path) => {
                sim.set_wheel_command(0.0, 0.0);
                Some(Served {
                    pty: open(path)?,
                    emulator: base::BaseEmulator::new(base::BaseConfig::from_spec(&robot.encoder)),
                })
            }
            None => None,
        };
        let truth_out = match &request.truth_out {
            Some(path) => Some((
                RecordingWriter::create(path, &robot, Some(&sim.truth()))?,
                path.clone(),
            )),
            None => None,
        };
        Ok(Self {
            scene_name: scene.name,
            sim,
            robot,
            lidar,
            imu,
            board,
            truth_out,
            stop: request.stop.clone(),
        })
    }

    /// The scene's name.
    pub fn scene_name(&self) -> &str {
        &self.scene_name
    }

    /// The devices' pseudo-terminals: the lidar, then the IMU and the base board if
    /// requested.
    pub fn links(&self) -> Vec<PtyLink> {
        let link = |device, pty: &Pty| PtyLink {
            device,
            link: pty.link().to_path_buf(),
            slave: pty.slave_path().to_owned(),
        };
        let mut links = vec![link("lidar", &self.lidar.pty)];
        links.extend(self.imu.as_ref().map(|d| link("imu", &d.pty)));
        links.extend(self.board.as_ref().map(|d| link("base", &d.pty)));
        links
    }

    /// Runs the devices in real time until the stop flag is raised or the simulation is
    /// over and the devices have sent all they had, then finishes the truth recording.
    /// The clock starts now.
    pub fn run(self) -> anyhow::Result<EmulateOutcome> {
        let Self {
            mut sim,
            robot,
            mut lidar,
            mut imu,
            mut board,
            mut truth_out,
            stop,
            ..
        } = self;
        let mut truth_flushed_s = 0.0;
        let clock = Clock::start();
        let lead_ns = (1e9 / robot.lidar.scan_rate_hz).round() as i64 + LEAD_MARGIN_NS;
        let mut messages = Vec::new();
        let mut buf = [0u8; 1024];
        let mut out = Vec::new();
        let mut sim_over = false;
        let mut simulation_over = false;
        let mut late_steps = 0u64;
        while !stop.is_raised() {
            let now = clock.now_ns();
            let n = lidar.pty.read_host(&mut buf)?;
            lidar.emulator.handle_bytes(now, &buf[..n]);
            if let Some(d) = &mut imu {
                // The IMU takes no commands; drain whatever a host sends.
                d.pty.read_host(&mut buf)?;
            }
            if let Some(d) = &mut board {
                let n = d.pty.read_host(&mut buf)?;
                d.emulator.handle_bytes(now, &buf[..n]);
                let (left, right) = d.emulator.wheel_command(now);
                sim.set_wheel_command(left, right);
            }
            let mut stepped = false;
            while !sim_over && ((sim.time_s() * 1e9) as i64) < now + lead_ns {
                stepped = true;
                if !sim.step(&mut messages)? {
                    sim_over = true;
                }
                for message in messages.drain(..) {
                    if let Some((writer, _)) = &mut truth_out {
                        writer.write(&message)?;
                    }
                    match message {
                        Message::Scan(scan) => lidar.emulator.push_scan(&scan)?,
                        Message::Imu(sample) => {
                            if let Some(d) = &mut imu {
                                d.emulator.push_sample(&sample)?;
                            }
                        }
                        Message::Wheels(wheels) => {
                            if let Some(d) = &mut board {
                                d.emulator.push_wheels(&wheels);
                            }
                        }
                        Message::TruthPose(_) | Message::TruthHits(_) => {}
                    }
                }
            }
            if stepped && ((sim.time_s() * 1e9) as i64) < now {
                late_steps += 1;
            }
            // A chunk closed every simulated second, so a killed emulation leaves the
            // truth recording readable.
            if let Some((writer, _)) = &mut truth_out
                && sim.time_s() >= truth_flushed_s + 1.0
            {
                writer.flush()?;
                truth_flushed_s = sim.time_s();
            }
            let now = clock.now_ns();
            lidar.emulator.poll_transmit(now, &mut out);
            lidar.pty.write_device(&out)?;
            out.clear();
            if let Some(d) = &mut imu {
                d.emulator.poll_transmit(now, &mut out);
                d.pty.write_device(&out)?;
                out.clear();
            }
            if let Some(d) = &mut board {
                d.emulator.poll_transmit(&mut out);
                d.pty.write_device(&out)?;
                out.clear();
            }
            let pending = lidar.emulator.poll_timeout().is_some()
                || imu
                    .as_ref()
                    .is_some_and(|d| d.emulator.poll_timeout().is_some());
            if sim_over && !pending {
                simulation_over = true;
                break;
            }
            let mut next = now + TICK.as_nanos() as i64;
            for due in [
                lidar.emulator.poll_timeout(),
                imu.as_ref().and_then(|d| d.emulator.poll_timeout()),
            ]
            .into_iter()
            .flatten()
            {
                next = next.min(due);
            }
            clock.sleep_until(next, TICK);
        }
        let truth = match truth_out {
            Some((writer, path)) => Some(TruthWritten {
                messages: writer.finish()?.total_messages(),
                path,
            }),
            None => None,
        };
        Ok(EmulateOutcome {
            sim_time_s: sim.time_s(),
            simulation_over,
            lidar: lidar.emulator.counters(),
            imu_frames: imu.as_ref().map(|d| d.emulator.frames_sent()),
            base_commands: board.as_ref().map(|d| d.emulator.commands_seen()),
            late_steps,
            truth,
        })
    }
}
