//! `scantwin record`: the real (or emulated) devices into a recording
//! ([`scantwin::twin::record`]). SIGINT or SIGTERM stops cleanly: the motors are stopped,
//! the lidar is stopped, the recording is finished.

use scantwin::twin::{self, DeviceRequest, RecordOutcome, RecordRequest, StopFlag};
use scantwin_core::sensor::Topic;

use crate::cmd::cli::{DeviceArgs, RecordArgs};

pub fn run(args: RecordArgs) -> anyhow::Result<()> {
    let request = RecordRequest {
        devices: device_request(args.devices, StopFlag::on_signals()?),
        out: args.out,
    };
    print_recorded(&twin::record(&request)?);
    Ok(())
}

/// The devices' flags, shared with `live`; `stop` ends the run.
pub(super) fn device_request(args: DeviceArgs, stop: StopFlag) -> DeviceRequest {
    DeviceRequest {
        lidar: args.lidar,
        imu: args.imu,
        base: args.base,
        duration_s: args.duration,
        drive: args.drive,
        robot: args.robot.robot,
        lidar_link: args.robot.lidar_link,
        stop,
    }
}

/// Prints `recorded … s to PATH: counts; disconnects, warnings` and a line per device,
/// lost port and dropped messages (`record`'s and `live`'s closing summary).
pub(super) fn print_recorded(outcome: &RecordOutcome) {
    let counts = [Topic::Scan, Topic::Imu, Topic::JointStates]
        .map(|t| format!("{} {}", outcome.summary.count(t), t.name()))
        .join(", ");
    println!(
        "recorded {:.1} s to {}: {counts}; {} disconnects, {} warnings",
        outcome.span_s(),
        outcome.path.display(),
        outcome.tally.disconnects.len(),
        outcome.tally.warnings
    );
    let devices = &outcome.devices;
    if let Some(c) = devices.lidar {
        println!(
            "  lidar: {} revolutions ({} all-zero), {} decode errors, health reply missing {}×, {} connections",
            c.revolutions, c.all_zero_revolutions, c.decode_errors, c.health_missing, c.connections
        );
        let a = c.assembly;
        if a.revolutions_dropped + a.revolutions_short + a.packets_backwards > 0 {
            println!(
                "  lidar input: {} revolutions dropped as too long, {} as too short (a ring start inside a turn); {} packets going backwards (kept)",
                a.revolutions_dropped, a.revolutions_short, a.packets_backwards
            );
        }
    }
    if let Some(c) = devices.base {
        println!(
            "  base: {} readings, {} unanswered, {} motor commands, {} connections",
            c.readings, c.unanswered, c.motor_commands, c.connections
        );
    }
    if let Some(c) = devices.imu {
        println!(
            "  imu: {} samples, {} decode errors, {} connections",
            c.samples, c.decode_errors, c.connections
        );
    }
    for lost in &outcome.tally.disconnects {
        println!("  {} was lost: {}", lost.device, lost.reason);
    }
    if outcome.tally.negative_stamps > 0 {
        println!(
            "  {} messages stamped before the start were dropped",
            outcome.tally.negative_stamps
        );
    }
}
