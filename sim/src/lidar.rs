//! The 2D lidar (YDLIDAR X4 figures): beams at their own instants, revolutions as scans.
//!
//! A revolution has `N = round(sample_rate / scan_rate)` beams (714 at 5 kHz / 7 Hz)
//! over 360°; beam `i`'s angle and time are [`LidarScan::beam_angle_rad`] and
//! [`LidarScan::beam_stamp_ns`] of the scan being built, the very methods the
//! estimator uses, so both agree bit for bit. Each beam is cast from the lidar pose at
//! its instant: the base pose interpolated (lerp + slerp, [`TruthPose::interpolate`])
//! between the two recorded truth poses around it, times the *true* mount
//! `R(α, β, γ)` and lever arm. A scan is therefore distorted by the motion, as on the
//! device.
//!
//! Per beam: no hit, or a hit outside `[range_min, range_max]` → `NaN`; otherwise the
//! range is `ρ·(1 + σ·n) + bias` (n ~ N(0, 1), σ = `range_sigma_fraction`), dropped
//! with probability `floor + (1 − floor)·exp(−reflectivity·cos(incidence)/q0)`, and
//! quantised to `range_step_m`. The true hit (before noise, also for dropped beams) goes
//! to [`BeamHits`]. One random number of each stream is drawn per beam whatever
//! happens, so the streams stay aligned.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use scantwin_core::frames::LidarMount;
use scantwin_core::robot::LidarSpec;
use scantwin_core::sensor::{LidarScan, Message};
use scantwin_core::truth::{BeamHits, TruthPose};

use crate::config::LidarNoise;
use crate::raycast::{LidarScene, Part};

/// The lidar and the scan it is building.
#[derive(Debug)]
pub(crate) struct Lidar {
    scene: LidarScene,
    spec: LidarSpec,
    noise: LidarNoise,
    /// `base_from_lidar` with the true (injected) mount angles.
    base_from_lidar: Isometry3<f64>,
    /// `(cos θ_i, sin θ_i)` of every beam.
    directions: Vec<(f64, f64)>,
    /// The scan being filled (ranges and hits grow beam by beam).
    scan: LidarScan,
    hits: Vec<[f64; 3]>,
    /// Nanoseconds from one scan's stamp to the next.
    revolution_ns: i64,
    range_rng: ChaCha8Rng,
    dropout_rng: ChaCha8Rng,
    beams_cast: u64,
    /// The part the previous beam hit (the fan's next beam tries it first).
    last_part: Option<Part>,
}

impl Lidar {
    /// The lidar with the true mount, its first scan starting at t = 0.
    pub(crate) fn new(
        scene: LidarScene,
        spec: LidarSpec,
        noise: LidarNoise,
        true_mount: &LidarMount,
        range_rng: ChaCha8Rng,
        dropout_rng: ChaCha8Rng,
    ) -> Self {
        let beams = (spec.sample_rate_hz / spec.scan_rate_hz).round().max(1.0) as usize;
        let time_increment_s = (1.0 / spec.sample_rate_hz) as f32;
        let increment = (2.0 * PI / beams as f64) as f32;
        let angle_min = -PI as f32;
        let template = LidarScan {
            stamp_ns: 0,
            angle_min_rad: angle_min,
            angle_max_rad: (f64::from(angle_min) + (beams - 1) as f64 * f64::from(increment))
                as f32,
            angle_increment_rad: increment,
            time_increment_s,
            scan_time_s: (beams as f64 / spec.sample_rate_hz) as f32,
            range_min_m: spec.range_min_m as f32,
            range_max_m: spec.range_max_m as f32,
            ranges_m: Vec::with_capacity(beams),
            intensities: Vec::new(),
            ..Default::default()
        };
        let directions = (0..beams)
            .map(|i| template.beam_angle_rad(i).sin_cos())
            .map(|(s, c)| (c, s))
            .collect();
        // One revolution: the stamp the beam after the last would have, in whole ns of
        // the exact sample period.
        let revolution_ns = (beams as f64 * 1e9 / spec.sample_rate_hz).round() as i64;
        Self {
            scene,
            spec,
            noise,
            base_from_lidar: true_mount.base_from_lidar(),
            directions,
            scan: template,
            hits: Vec::with_capacity(beams),
            revolution_ns,
            range_rng,
            dropout_rng,
            beams_cast: 0,
            last_part: None,
        }
    }

    /// Beams cast so far.
    pub(crate) fn beams_cast(&self) -> u64 {
        self.beams_cast
    }

    /// Casts every beam with a stamp in `[from.stamp, to.stamp)`; pushes a scan and its
    /// hits to `out` whenever a revolution completes.
    pub(crate) fn advance(&mut self, from: &TruthPose, to: &TruthPose, out: &mut Vec<Message>) {
        let span = (to.stamp_ns - from.stamp_ns) as f64;
        loop {
            let i = self.scan.ranges_m.len();
            let stamp = self.scan.beam_stamp_ns(i);
            if stamp >= to.stamp_ns || span <= 0.0 {
                break;
            }
            let t = (stamp - from.stamp_ns) as f64 / span;
            let world_from_base = from.interpolate(to, t);
            let (range, hit) = self.beam(&(world_from_base * self.base_from_lidar), i);
            self.scan.ranges_m.push(range);
            self.hits.push(hit);
            self.beams_cast += 1;
            if self.scan.ranges_m.len() == self.directions.len() {
                self.finish_scan(out);
            }
        }
    }

    /// The recorded range and the true hit of beam `i` from this lidar pose.
    fn beam(&mut self, world_from_lidar: &Isometry3<f64>, i: usize) -> (f32, [f64; 3]) {
        let (cos, sin) = self.directions[i];
        let origin = world_from_lidar.translation.vector;
        let dir = world_from_lidar.rotation * Vector3::new(0.0, cos, sin);
        let n: f64 = self.range_rng.sample(StandardNormal);
        let u: f64 = self.dropout_rng.random();
        let hit = self
            .scene
            .cast(&origin, &dir, self.spec.range_max_m, self.last_part);
        self.last_part = hit.map(|h| h.part).or(self.last_part);
        let Some(hit) = hit else {
            return (f32::NAN, [f64::NAN; 3]);
        };
        let distance = hit.distance_m;
        if distance < self.spec.range_min_m {
            return (f32::NAN, [f64::NAN; 3]);
        }
        let point = origin + dir * distance;
        let true_hit = [point.x, point.y, point.z];
        let mut range = distance;
        if self.noise.enabled {
            range = distance * (1.0 + self.spec.range_sigma_fraction * n) + self.noise.range_bias_m;
        }
        if self.noise.dropout {
            let signal = hit.reflectivity * hit.cos_incidence;
            let q0 = self.noise.dropout_signal_q0.max(1e-9);
            let p =
                self.noise.dropout_floor + (1.0 - self.noise.dropout_floor) * (-signal / q0).exp();
            if u < p {
                return (f32::NAN, true_hit);
            }
        }
        let step = self.spec.range_step_m;
        if step > 0.0 {
            range = (range / step).round() * step;
        }
        if !(self.spec.range_min_m..=self.spec.range_max_m).contains(&range) {
            return (f32::NAN, true_hit);
        }
        (range as f32, true_hit)
    }

    /// Emits the completed scan and its hits; starts the next revolution.
    fn finish_scan(&mut self, out: &mut Vec<Message>) {
        let next_stamp = self.scan.stamp_ns + self.revolution_ns;
        let beams = self.directions.len();
        let ranges = std::mem::replace(&mut self.scan.ranges_m, Vec::with_capacity(beams));
        let hits = std::mem::replace(&mut self.hits, Vec::with_capacity(beams));
        let scan = LidarScan {
            ranges_m: ranges,
            ..self.scan.clone()
        };
        let stamp_ns = scan.stamp_ns;
        out.push(Message::Scan(scan));
        out.push(Message::TruthHits(BeamHits {
            stamp_ns,
            hits_m: hits,
        }));
        self.scan.stamp_ns = next_stamp;
    }
}
