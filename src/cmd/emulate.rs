//! `scantwin emulate`: the simulated robot's devices on pseudo-terminals, in real time
//! ([`scantwin::twin::Emulation`]). With a base-board pty the simulated robot obeys the
//! `m l r` commands arriving there and stays still until the first; without one it
//! follows the scene's plan, as in `simulate`. SIGINT or SIGTERM stop it and remove the
//! links.
//!
//! `--truth-out SIM.mcap` also writes every message the simulation made, truth included,
//! as `simulate` would, on the simulation's clock (a chunk closed every simulated second,
//! so a killed `emulate` leaves it readable): the truth a recording made through the
//! devices is scored against (`map --truth-from`).

use scantwin::twin::{EmulateRequest, Emulation, StopFlag};

use crate::cmd::cli::EmulateArgs;

pub fn run(args: EmulateArgs) -> anyhow::Result<()> {
    // Caught from before the ptys exist, so a signal at any point removes their links.
    let stop = StopFlag::on_signals()?;
    let request = EmulateRequest {
        scene: args.scene,
        lidar_pty: args.lidar_pty,
        imu_pty: args.imu_pty,
        base_pty: args.base_pty,
        truth_out: args.truth_out,
        robot: args.robot.robot,
        lidar_link: args.robot.lidar_link,
        stop,
    };
    let emulation = Emulation::open(&request)?;
    let links = emulation
        .links()
        .iter()
        .map(|l| format!("{} {} → {}", l.device, l.link.display(), l.slave))
        .collect::<Vec<_>>()
        .join(", ");
    println!(
        "emulating `{}` in real time: {links}",
        emulation.scene_name()
    );
    let outcome = emulation.run()?;
    if outcome.simulation_over {
        println!(
            "the simulation is over at {:.1} s: the devices fall silent",
            outcome.sim_time_s
        );
    }
    if let Some(truth) = &outcome.truth {
        println!(
            "wrote the simulation's recording ({} messages, truth included) to {}",
            truth.messages,
            truth.path.display()
        );
    }
    let c = outcome.lidar;
    println!(
        "emulated {:.1} s: lidar {} scans sent ({} dropped before a scan command), {} packets, {} bytes{}{}{}",
        outcome.sim_time_s,
        c.scans_sent,
        c.scans_dropped,
        c.packets_sent,
        c.bytes_sent,
        outcome
            .imu_frames
            .map(|n| format!("; imu {n} frames"))
            .unwrap_or_default(),
        outcome
            .base_commands
            .map(|n| format!("; base {n} commands"))
            .unwrap_or_default(),
        if outcome.late_steps > 0 {
            format!(
                "; the simulation fell behind real time {} times",
                outcome.late_steps
            )
        } else {
            String::new()
        },
    );
    Ok(())
}
