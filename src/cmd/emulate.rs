//! `scantwin emulate`: the simulated robot's devices on pseudo-terminals, in real time.
//!
//! The simulation runs paced to the wall clock; each device's emulator (hw's sans-IO
//! device side) turns its messages into the device's bytes on a pty whose slave is
//! linked at the given path, and answers the host's commands there. The simulation runs
//! one lidar revolution (plus a margin) ahead of the wall clock, because a scan leaves
//! the simulator only once complete while the X4 sends each packet as soon as its last
//! sample is measured; every byte still leaves at its own device time. With a base-board
//! pty the simulated robot obeys the `m l r` commands arriving there (so wheel commands
//! act a revolution and the margin late, ≈ 0.19 s) and stays still until the first;
//! without one it follows the scene's plan, as in `simulate`. SIGINT or SIGTERM stop it
//! and remove the links.
//!
//! `--truth-out SIM.mcap` also writes every message the simulation made, truth included,
//! as `simulate` would, on the simulation's clock (a chunk closed every simulated second,
//! so a killed `emulate` leaves it readable): the truth a recording made through the
//! devices is scored against (`map --truth-from`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::Context;
use scantwin_core::recording::RecordingWriter;
use scantwin_core::sensor::Message;
use scantwin_hw::port::Clock;
use scantwin_hw::pty::Pty;
use scantwin_hw::{base, hipnuc, x4};
use scantwin_scenes::Scene;
use scantwin_sim::{SimConfig, Simulation};

use crate::cli::EmulateArgs;
use scantwin::robot_file::{resolve_robot, with_robot};

/// Longest sleep of the loop: host commands are answered within this.
const TICK: Duration = Duration::from_millis(2);

/// One emulated device on its pty.
struct Served<E> {
    pty: Pty,
    emulator: E,
}

pub fn run(args: EmulateArgs) -> anyhow::Result<()> {
    let scene = Scene::resolve(&args.scene)?;
    let spec = resolve_robot(
        args.robot.robot.as_deref(),
        args.robot.lidar_link.as_deref(),
        Some(&scene),
    )?;
    let config = with_robot(SimConfig::default(), &spec, Default::default());
    let mut sim = Simulation::new(&scene, &config)?;
    let robot = config.robot;
    let open = |path: &std::path::Path| {
        Pty::create(path).with_context(|| format!("{}: cannot create the pty link", path.display()))
    };
    let scan_config = x4::ScanConfig::for_lidar_spec(&robot.lidar);
    let mut lidar = Served {
        pty: open(&args.lidar_pty)?,
        emulator: x4::X4Emulator::new(x4::EmulatorConfig {
            encode: x4::EncodeConfig {
                scan: scan_config,
                ..Default::default()
            },
            ..Default::default()
        }),
    };
    let mut imu = match &args.imu_pty {
        Some(path) => Some(Served {
            pty: open(path)?,
            emulator: hipnuc::ImuEmulator::new(
                hipnuc::ImuConfig::from_spec(&robot.imu),
                hipnuc::DEFAULT_BAUD,
            ),
        }),
        None => None,
    };
    let mut board = match &args.base_pty {
        Some(path) => {
            sim.set_wheel_command(0.0, 0.0);
            Some(Served {
                pty: open(path)?,
                emulator: base::BaseEmulator::new(base::BaseConfig::from_spec(&robot.encoder)),
            })
        }
        None => None,
    };
    let mut truth_out = match &args.truth_out {
        Some(path) => Some(RecordingWriter::create(path, &robot, Some(&sim.truth()))?),
        None => None,
    };
    let mut truth_flushed_s = 0.0;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    let mut links = format!(
        "lidar {} → {}",
        lidar.pty.link().display(),
        lidar.pty.slave_path()
    );
    if let Some(d) = &imu {
        links += &format!(", imu {} → {}", d.pty.link().display(), d.pty.slave_path());
    }
    if let Some(d) = &board {
        links += &format!(", base {} → {}", d.pty.link().display(), d.pty.slave_path());
    }
    println!("emulating `{}` in real time: {links}", scene.name);

    let clock = Clock::start();
    let lead_ns = (1e9 / robot.lidar.scan_rate_hz).round() as i64 + 50_000_000;
    let mut messages = Vec::new();
    let mut buf = [0u8; 1024];
    let mut out = Vec::new();
    let mut sim_over = false;
    let mut late_steps = 0u64;
    while !stop.load(Ordering::SeqCst) {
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
                if let Some(writer) = &mut truth_out {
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
        if let Some(writer) = &mut truth_out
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
            println!(
                "the simulation is over at {:.1} s: the devices fall silent",
                sim.time_s()
            );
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
    if let (Some(writer), Some(path)) = (truth_out, &args.truth_out) {
        let summary = writer.finish()?;
        println!(
            "wrote the simulation's recording ({} messages, truth included) to {}",
            summary.total_messages(),
            path.display()
        );
    }
    let c = lidar.emulator.counters();
    println!(
        "emulated {:.1} s: lidar {} scans sent ({} dropped before a scan command), {} packets, {} bytes{}{}{}",
        sim.time_s(),
        c.scans_sent,
        c.scans_dropped,
        c.packets_sent,
        c.bytes_sent,
        imu.as_ref()
            .map(|d| format!("; imu {} frames", d.emulator.frames_sent()))
            .unwrap_or_default(),
        board
            .as_ref()
            .map(|d| format!("; base {} commands", d.emulator.commands_seen()))
            .unwrap_or_default(),
        if late_steps > 0 {
            format!("; the simulation fell behind real time {late_steps} times")
        } else {
            String::new()
        },
    );
    Ok(())
}
