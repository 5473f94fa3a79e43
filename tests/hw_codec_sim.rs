//! The simulator's scans through the X4 emulator's encoder and the host's decode path
//! (decoder, revolution assembler, converter), with no pty in between: every revolution
//! comes back, beam for beam, within the wire's quantisation.

#![allow(clippy::unwrap_used)]

mod common;

use scantwin_core::sensor::{LidarScan, Message};
use scantwin_hw::port::{Device, Event, Transmit};
use scantwin_hw::x4::{
    AngleCorrection, AssemblerConfig, EmulatorConfig, EncodeConfig, ScanConfig, X4Emulator, X4Host,
    encode_scan,
};
use scantwin_scenes::Scene;
use scantwin_sim::{SimConfig, Simulation};

#[test]
fn simulated_lab_scans_survive_the_x4_wire() {
    let scene = Scene::resolve("lab").unwrap();
    let config = SimConfig {
        duration_s: Some(2.0),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(&scene, &config).unwrap();
    let scan_config = ScanConfig::for_lidar_spec(&config.robot.lidar);
    let mut emu = X4Emulator::new(EmulatorConfig {
        encode: EncodeConfig {
            scan: scan_config,
            ..Default::default()
        },
        ..Default::default()
    });
    let mut host = X4Host::new(scan_config, AssemblerConfig::default());
    host.on_connect(0);
    let mut sent: Vec<LidarScan> = Vec::new();
    let mut got: Vec<LidarScan> = Vec::new();
    let mut messages = Vec::new();
    let mut bytes = Vec::new();
    let mut now = 0i64;
    let mut running = true;
    while running || emu.poll_timeout().is_some() {
        if running {
            running = sim.step(&mut messages).unwrap();
        }
        for m in messages.drain(..) {
            if let Message::Scan(s) = m {
                if emu.is_scanning() {
                    sent.push(s.clone());
                }
                emu.push_scan(&s).unwrap();
            }
        }
        // Wall time follows one revolution behind the simulation, as in `emulate`.
        now = if running {
            (sim.time_s() * 1e9) as i64 - 200_000_000
        } else {
            now + 1_000_000
        };
        while let Some(Transmit::Bytes(b)) = host.poll_transmit() {
            emu.handle_bytes(now, &b);
        }
        if host.poll_timeout().is_some_and(|t| t <= now) {
            host.handle_timeout(now);
        }
        emu.poll_transmit(now, &mut bytes);
        host.handle_bytes(now, &bytes);
        bytes.clear();
        while let Some(e) = host.poll_event() {
            if let Event::Message(Message::Scan(s)) = e {
                got.push(s);
            }
        }
    }
    let c = emu.counters();
    println!(
        "{} scans sent, {} decoded, {} packets, {} bytes",
        sent.len(),
        got.len(),
        c.packets_sent,
        c.bytes_sent
    );
    assert!(c.bytes_sent * 7 < 12_800 * c.scans_sent, "{c:?}");
    assert!(
        got.len() + 1 >= sent.len() && sent.len() >= 10,
        "{} of {}",
        got.len(),
        sent.len()
    );
    let mut max_range_m: f32 = 0.0;
    let mut max_wire_angle_error: f64 = 0.0;
    let encode = EncodeConfig {
        scan: scan_config,
        ..Default::default()
    };
    for (a, b) in sent.iter().zip(&got) {
        // Every sample, at the angle the wire gives it: the host moves none of them.
        assert_eq!(a.len(), b.len());
        max_wire_angle_error =
            max_wire_angle_error.max(common::worst_wire_angle_error_deg(a, b, &encode));
        for (ra, rb) in a.ranges_m.iter().zip(&b.ranges_m) {
            assert_eq!(ra.is_nan(), rb.is_nan());
            if !ra.is_nan() {
                max_range_m = max_range_m.max((ra - rb).abs());
            }
        }
    }
    println!(
        "max range difference {max_range_m} m; max angle off the wire's {max_wire_angle_error:.2e}°"
    );
    assert!(max_range_m <= 0.000_125);
    assert!(
        max_wire_angle_error <= 1.0 / 64.0,
        "{max_wire_angle_error}°"
    );

    // On the wire: how far each sample's decoded angle is from its beam.
    let bin_deg = 360.0 / scan_config.bins_per_rev as f64;
    let (mut worst_deg, mut within_64th, mut returns) = (0.0_f64, 0, 0);
    for scan in &sent {
        let mut k = 0;
        for p in encode_scan(scan, &encode).unwrap() {
            for i in 0..p.packet.len() {
                if scan.is_valid(k) {
                    let got = p.packet.sample_angle_deg(i, AngleCorrection::Triangulation);
                    let want = scan_config.device_angle_deg(scan.beam_angle_rad(k));
                    let e = ((got - want + 180.0).rem_euclid(360.0) - 180.0).abs();
                    worst_deg = worst_deg.max(e);
                    within_64th += usize::from(e <= 1.0 / 64.0);
                    returns += 1;
                }
                k += 1;
            }
        }
    }
    println!(
        "sample angles: worst {worst_deg:.4}°, {:.1} % within 1/64°",
        100.0 * within_64th as f64 / returns as f64
    );
    assert!(worst_deg <= 0.25 * bin_deg + 1e-9, "{worst_deg}");
}
