//! The 2D lidar (YDLIDAR X4 figures): beams at their own instants, revolutions as scans.
//!
//! With [`LidarSampling::Device`] the lidar samples as the X4 does ([`crate::x4_head`]):
//! a scan of samples at their own angles and times ([`LidarScan::from_samples`]), cast
//! from the lidar pose at each sample's instant as below, with the same noise.
//!
//! With [`LidarSampling::Grid`] (the default) a revolution has
//! `N = round(sample_rate / scan_rate)` beams (714 at 5 kHz / 7 Hz) over 360°; beam
//! `i`'s angle and time are [`LidarScan::beam_angle_rad`] and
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
use scantwin_core::robot::{LidarSampling, LidarSpec};
use scantwin_core::sensor::{LidarScan, Message};
use scantwin_core::truth::{BeamHits, TruthPose};

use crate::config::LidarNoise;
use crate::raycast::{Hit, LidarScene, Part};
use crate::x4_head::{DeviceReturns, Head, Return, corrected_angle_rad};

/// A device-sampled lidar's head and the revolution it is measuring.
#[derive(Debug)]
struct Device {
    head: Head,
    returns: DeviceReturns,
    /// `(angle, range, time offset)` of the revolution's samples so far.
    samples: Vec<(f32, f32, f32)>,
    /// The stamp of the revolution's first sample, ns.
    stamp_ns: i64,
}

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
    /// The head of a device-sampled lidar (`None`: the grid).
    device: Option<Device>,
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
        device_rng: [ChaCha8Rng; 2],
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
        let [head_rng, returns_rng] = device_rng;
        let device = (spec.sampling == LidarSampling::Device).then(|| Device {
            head: Head::new(&spec, head_rng),
            returns: DeviceReturns::new(&spec, returns_rng),
            samples: Vec::with_capacity(2 * beams),
            stamp_ns: 0,
        });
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
            device,
        }
    }

    /// Beams cast so far.
    pub(crate) fn beams_cast(&self) -> u64 {
        self.beams_cast
    }

    /// Casts every beam with a stamp in `[from.stamp, to.stamp)`; pushes a scan and its
    /// hits to `out` whenever a revolution completes.
    pub(crate) fn advance(&mut self, from: &TruthPose, to: &TruthPose, out: &mut Vec<Message>) {
        if self.device.is_some() {
            return self.advance_device(from, to, out);
        }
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

    /// Measures every sample of the device's clock with a stamp in
    /// `[from.stamp, to.stamp)`; pushes a scan of samples and its hits to `out` at each
    /// ring start.
    fn advance_device(&mut self, from: &TruthPose, to: &TruthPose, out: &mut Vec<Message>) {
        let span = (to.stamp_ns - from.stamp_ns) as f64;
        if span <= 0.0 {
            return;
        }
        loop {
            let Some(device) = self.device.as_ref() else {
                return;
            };
            let (stamp, head_rad) = device.head.next();
            if stamp >= to.stamp_ns {
                break;
            }
            let t = (stamp - from.stamp_ns) as f64 / span;
            let world_from_lidar = from.interpolate(to, t) * self.base_from_lidar;
            let (angle, range, hit) = self.device_sample(&world_from_lidar, head_rad);
            self.beams_cast += 1;
            self.hits.push(hit);
            let Some(device) = self.device.as_mut() else {
                return;
            };
            if device.samples.is_empty() {
                device.stamp_ns = stamp;
            }
            let offset_s = (stamp - device.stamp_ns) as f64 * 1e-9;
            device.samples.push((angle as f32, range, offset_s as f32));
            if device.head.step() {
                let next_stamp = device.head.next().0;
                self.finish_device_scan(next_stamp, out);
            }
        }
    }

    /// The recorded angle and range and the true hit of the sample at head angle
    /// `head_rad` from this lidar pose (see [`crate::x4_head`]).
    fn device_sample(
        &mut self,
        world_from_lidar: &Isometry3<f64>,
        head_rad: f64,
    ) -> (f64, f32, [f64; 3]) {
        let origin = world_from_lidar.translation.vector;
        let direction =
            |angle: f64| world_from_lidar.rotation * Vector3::new(0.0, angle.cos(), angle.sin());
        let n: f64 = self.range_rng.sample(StandardNormal);
        let u: f64 = self.dropout_rng.random();
        // The beam along θ = u + c(d(θ)), d(θ) the range a cast at θ meets: the root of
        // g(θ) = u + c(d(θ)) − θ by the secant method from the previous sample's range
        // (two casts mostly; grazing surfaces near the lidar, where d moves fast with θ,
        // take a few more).
        let guess = self
            .device
            .as_ref()
            .and_then(|d| d.returns.previous_distance_m())
            .unwrap_or(2.0);
        let mut angle = corrected_angle_rad(head_rad, guess);
        let mut hit = self.cast(&origin, &direction(angle));
        let mut settled = false;
        let mut previous: Option<(f64, f64)> = None;
        for _ in 0..8 {
            let Some(h) = hit else {
                settled = true;
                break;
            };
            let g = corrected_angle_rad(head_rad, h.distance_m) - angle;
            if g.abs() < 1e-7 {
                settled = true;
                break;
            }
            let step = match previous {
                Some((angle_0, g_0)) if (g - g_0).abs() > 1e-12 => {
                    -g * (angle - angle_0) / (g - g_0)
                }
                _ => g,
            };
            previous = Some((angle, g));
            angle += step.clamp(-0.2, 0.2);
            hit = self.cast(&origin, &direction(angle));
        }
        let hit = hit.filter(|h| h.distance_m >= self.spec.range_min_m);
        // Judged whether dropout is on or not, so the previous range (the next cast's
        // guess) and the draws stay the same.
        let judged = self.device.as_mut().map_or(Return::Measured, |d| {
            d.returns.judge(hit.map(|h| h.distance_m))
        });
        let verdict = if self.noise.dropout {
            judged
        } else {
            Return::Measured
        };
        // No angle with its own range at this head angle: the beam falls on a depth
        // edge, where a nearer and a farther surface each bend it onto the other. The
        // device sees both in its footprint: no return, and no one true hit.
        if !settled {
            return (head_rad, f32::NAN, [f64::NAN; 3]);
        }
        let Some(hit) = hit else {
            return (head_rad, f32::NAN, [f64::NAN; 3]);
        };
        let point = origin + direction(angle) * hit.distance_m;
        let true_hit = [point.x, point.y, point.z];
        let range = match verdict {
            Return::Zero => return (head_rad, f32::NAN, true_hit),
            Return::Mixed(range) => range,
            Return::Measured => hit.distance_m,
        };
        let range = self.measured_range(&hit, range, n, u);
        if range.is_nan() {
            return (head_rad, range, true_hit);
        }
        // The host's angle: the head's, bent by the correction of the range measured.
        (
            corrected_angle_rad(head_rad, f64::from(range)),
            range,
            true_hit,
        )
    }

    fn cast(&mut self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<Hit> {
        let hit = self
            .scene
            .cast(origin, dir, self.spec.range_max_m, self.last_part);
        self.last_part = hit.map(|h| h.part).or(self.last_part);
        hit
    }

    /// Emits the revolution measured so far, its next one starting at `next_stamp`.
    fn finish_device_scan(&mut self, next_stamp: i64, out: &mut Vec<Message>) {
        let Some(device) = self.device.as_mut() else {
            return;
        };
        let samples = std::mem::take(&mut device.samples);
        let count = samples.len();
        let scan_time_s = (next_stamp - device.stamp_ns) as f64 * 1e-9;
        let scan = LidarScan::from_samples(
            device.stamp_ns,
            samples,
            (1.0 / self.spec.sample_rate_hz) as f32,
            scan_time_s as f32,
            (self.spec.range_min_m as f32, self.spec.range_max_m as f32),
        );
        device.samples.reserve(count + count / 8);
        let hits = std::mem::replace(&mut self.hits, Vec::with_capacity(count + count / 8));
        let stamp_ns = scan.stamp_ns;
        out.push(Message::Scan(scan));
        out.push(Message::TruthHits(BeamHits {
            stamp_ns,
            hits_m: hits,
        }));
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
        (self.measured_range(&hit, distance, n, u), true_hit)
    }

    /// The range the device reports for a beam whose true range is `distance` on `hit`'s
    /// surface, `n ~ N(0, 1)` and `u ~ U(0, 1)` its draws: noise, dropout, quantisation
    /// and the limits (`NaN`: no return).
    fn measured_range(&self, hit: &Hit, distance: f64, n: f64, u: f64) -> f32 {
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
                return f32::NAN;
            }
        }
        let step = self.spec.range_step_m;
        if step > 0.0 {
            range = (range / step).round() * step;
        }
        if !(self.spec.range_min_m..=self.spec.range_max_m).contains(&range) {
            return f32::NAN;
        }
        range as f32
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
