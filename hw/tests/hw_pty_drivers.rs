//! The X4 driver on a real pty (serialport's `TTYPort`, the path a symlink), served by
//! the X4 emulator in-process, in real time: a missing health reply is a warning and the
//! scan starts anyway, a degraded lidar's all-zero revolutions are reported, and after an
//! unplug (the pty closed) the driver reconnects when the device is back.

// Helpers outside #[test] functions: a panic is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use scantwin_core::robot::LidarSpec;
use scantwin_core::sensor::{LidarScan, Message};
use scantwin_hw::port::{Clock, Event, Report};
use scantwin_hw::pty::Pty;
use scantwin_hw::x4::{self, EmulatorConfig, EncodeConfig, ScanConfig, X4Emulator};

/// What the emulator thread should do.
const RUN: u8 = 0;
const UNPLUGGED: u8 = 1;
const DEGRADED: u8 = 2;

fn scan(config: &ScanConfig, stamp_ns: i64) -> LidarScan {
    let n = config.bins_per_rev;
    LidarScan {
        stamp_ns,
        angle_min_rad: -std::f32::consts::PI,
        angle_increment_rad: (std::f64::consts::TAU / n as f64) as f32,
        time_increment_s: 2e-4,
        scan_time_s: (n as f64 * 2e-4) as f32,
        range_min_m: 0.12,
        range_max_m: 10.0,
        ranges_m: (0..n).map(|i| 2.0 + (i as f32 * 0.02).sin()).collect(),
        ..Default::default()
    }
}

/// Serves an X4 on a pty at `link` until `stop`; `mode` unplugs or degrades it.
fn serve(link: std::path::PathBuf, clock: Clock, mode: Arc<AtomicU8>, stop: Arc<AtomicBool>) {
    let config = ScanConfig::for_lidar_spec(&LidarSpec::default());
    let revolution_ns = (config.bins_per_rev as f64 * 2e-4 * 1e9) as i64;
    let mut pty = None;
    let mut emu = None;
    let mut next_scan_ns = 0;
    let mut buf = [0u8; 256];
    let mut out = Vec::new();
    while !stop.load(Ordering::SeqCst) {
        let now = clock.now_ns();
        let m = mode.load(Ordering::SeqCst);
        if m == UNPLUGGED {
            pty = None;
            emu = None;
        } else if pty.is_none() {
            pty = Some(Pty::create(&link).unwrap());
            emu = Some(X4Emulator::new(EmulatorConfig {
                encode: EncodeConfig {
                    scan: config,
                    ..Default::default()
                },
                health: None,
                ..Default::default()
            }));
        }
        if let (Some(p), Some(e)) = (pty.as_mut(), emu.as_mut()) {
            e.set_degraded(m == DEGRADED);
            let n = p.read_host(&mut buf).unwrap();
            e.handle_bytes(now, &buf[..n]);
            // A revolution is handed over once complete.
            while next_scan_ns + revolution_ns <= now {
                e.push_scan(&scan(&config, next_scan_ns)).unwrap();
                next_scan_ns += revolution_ns;
            }
            e.poll_transmit(now, &mut out);
            p.write_device(&out).unwrap();
            out.clear();
        } else {
            next_scan_ns = now;
        }
        clock.sleep_until(now + 1_000_000, Duration::from_millis(1));
    }
}

fn collect(inbox: &mpsc::Receiver<Report>, clock: &Clock, until_ns: i64) -> Vec<Event> {
    let mut events = Vec::new();
    while clock.now_ns() < until_ns {
        if let Ok(r) = inbox.recv_timeout(Duration::from_millis(20)) {
            events.push(r.event);
        }
    }
    events
}

fn count_scans(events: &[Event]) -> usize {
    events
        .iter()
        .filter(|e| matches!(e, Event::Message(Message::Scan(_))))
        .count()
}

#[test]
fn the_x4_driver_warns_reconnects_and_reports_a_degraded_lidar() {
    let dir = std::env::temp_dir().join(format!("scantwin-hw-pty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join("lidar");
    let clock = Clock::start();
    let mode = Arc::new(AtomicU8::new(RUN));
    let stop = Arc::new(AtomicBool::new(false));
    let device = {
        let (link, mode, stop) = (link.clone(), Arc::clone(&mode), Arc::clone(&stop));
        std::thread::spawn(move || serve(link, clock, mode, stop))
    };
    while !link.exists() {
        clock.sleep_until(clock.now_ns() + 10_000_000, Duration::from_millis(10));
    }
    let (reports, inbox) = mpsc::channel();
    let config = ScanConfig::for_lidar_spec(&LidarSpec::default());
    let driver = x4::spawn_driver(link.to_str().unwrap(), config, clock, reports).unwrap();

    let first = collect(&inbox, &clock, 2_000_000_000);
    assert_eq!(first.first(), Some(&Event::Connected));
    assert!(
        first
            .iter()
            .any(|e| matches!(e, Event::Warning(w) if w.contains("no health reply"))),
        "{first:?}"
    );
    let before = count_scans(&first);
    assert!(before >= 8, "{before} scans before the unplug");

    mode.store(UNPLUGGED, Ordering::SeqCst);
    let gone = collect(&inbox, &clock, 3_000_000_000);
    assert!(
        gone.iter().any(|e| matches!(e, Event::Disconnected { .. })),
        "{gone:?}"
    );

    mode.store(DEGRADED, Ordering::SeqCst);
    let degraded = collect(&inbox, &clock, 4_500_000_000);
    assert!(
        degraded.iter().any(|e| matches!(e, Event::Connected)),
        "{degraded:?}"
    );
    assert!(
        degraded
            .iter()
            .any(|e| matches!(e, Event::Warning(w) if w.contains("all-zero"))),
        "{degraded:?}"
    );

    mode.store(RUN, Ordering::SeqCst);
    let back = collect(&inbox, &clock, 5_500_000_000);
    let valid_scans = back
        .iter()
        .filter(
            |e| matches!(e, Event::Message(Message::Scan(s)) if s.valid_beams().count() == s.len()),
        )
        .count();
    assert!(valid_scans >= 4, "{back:?}");
    assert!(
        back.iter()
            .any(|e| matches!(e, Event::Info(i) if i.contains("returns again"))),
        "{back:?}"
    );
    driver.stop();
    stop.store(true, Ordering::SeqCst);
    device.join().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
