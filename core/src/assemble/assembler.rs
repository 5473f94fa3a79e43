//! Places every valid beam of each scan in the world with the pose at its own time.

use std::collections::VecDeque;

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::CloudPoint;
use crate::frames::{LidarMount, PlanarPose, wrap_angle};
use crate::sensor::LidarScan;
use crate::trajectory::Trajectory;

/// Which pose places a beam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseMode {
    /// The pose at the beam's own time (deskewed).
    #[default]
    PerBeam,
    /// The pose at the scan's stamp for all its beams (no deskew; for comparison).
    PerScan,
}

/// What the assembler did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct AssemblerStats {
    /// Scans assembled.
    pub scans: u64,
    /// Points emitted.
    pub points: u64,
    /// Valid beams dropped because the trajectory did not cover their time.
    pub beams_without_pose: u64,
    /// Beams skipped as invalid (no return, out of the range limits).
    pub invalid_beams: u64,
}

/// The scan angles' sines and cosines, cached for scans of the same grid (a scan of
/// samples at their own angles has a table of its own).
#[derive(Debug, Clone, Default)]
struct AngleTable {
    key: Option<(u32, u32, usize)>,
    sin_cos: Vec<(f64, f64)>,
}

impl AngleTable {
    fn update(&mut self, scan: &LidarScan) {
        let key = (!scan.has_sample_angles()).then(|| {
            (
                scan.angle_min_rad.to_bits(),
                scan.angle_increment_rad.to_bits(),
                scan.len(),
            )
        });
        if key.is_none() || key != self.key || self.sin_cos.len() != scan.len() {
            self.key = key;
            self.sin_cos.clear();
            self.sin_cos
                .extend((0..scan.len()).map(|i| scan.beam_angle_rad(i).sin_cos()));
        }
    }
}

/// Turns scans into world points as the trajectory comes to cover them.
///
/// A scan is held until the trajectory reaches its last beam (per-beam mode) or its
/// stamp (per-scan mode), then each valid beam becomes
/// `p_W = A(t) (R p_L + T1)` ([`PlanarPose::beam_point_in_world`]) with `A(t)` the pose
/// interpolated at the beam's time and `R, T1` the mount (nominal or calibrated).
/// Points go to a sink as they are made, so nothing holds the cloud. Call
/// [`Trajectory::forget_before`] with [`Assembler::oldest_needed_ns`] to keep the
/// trajectory bounded.
#[derive(Debug, Clone)]
pub struct Assembler {
    mount: LidarMount,
    mode: PoseMode,
    lidar_from_rotation: Matrix3<f64>,
    pending: VecDeque<(u64, LidarScan)>,
    next_scan_index: u64,
    angles: AngleTable,
    stats: AssemblerStats,
}

impl Assembler {
    /// An assembler with `mount` placing beams in `mode`.
    pub fn new(mount: LidarMount, mode: PoseMode) -> Self {
        Self {
            mount,
            mode,
            lidar_from_rotation: *mount.angles.rotation().matrix(),
            pending: VecDeque::new(),
            next_scan_index: 0,
            angles: AngleTable::default(),
            stats: AssemblerStats::default(),
        }
    }

    /// The mount in use.
    pub fn mount(&self) -> &LidarMount {
        &self.mount
    }

    /// What the assembler did so far.
    pub fn stats(&self) -> &AssemblerStats {
        &self.stats
    }

    /// Scans held, waiting for the trajectory.
    pub fn held(&self) -> usize {
        self.pending.len()
    }

    /// Holds a scan (scans come in time order) and returns its index.
    pub fn push_scan(&mut self, scan: LidarScan) -> u64 {
        let index = self.next_scan_index;
        self.next_scan_index += 1;
        self.pending.push_back((index, scan));
        index
    }

    /// The oldest stamp a held scan may still ask the trajectory for.
    pub fn oldest_needed_ns(&self) -> Option<i64> {
        self.pending.front().map(|(_, scan)| scan.stamp_ns)
    }

    fn needs_until_ns(&self, scan: &LidarScan) -> i64 {
        match self.mode {
            PoseMode::PerBeam => scan.end_stamp_ns(),
            PoseMode::PerScan => scan.stamp_ns,
        }
    }

    /// Assembles every held scan the trajectory now covers, in order; returns the
    /// number of points emitted.
    pub fn poll(&mut self, trajectory: &Trajectory, sink: &mut impl FnMut(CloudPoint)) -> u64 {
        let Some(end_ns) = trajectory.end_stamp_ns() else {
            return 0;
        };
        let mut emitted = 0;
        while let Some((_, scan)) = self.pending.front() {
            if self.needs_until_ns(scan) > end_ns {
                break;
            }
            if let Some((index, scan)) = self.pending.pop_front() {
                emitted += self.assemble_scan(index, &scan, trajectory, sink);
            }
        }
        emitted
    }

    /// Assembles every held scan with what the trajectory covers (at the end of a
    /// stream); beams outside it are counted in
    /// [`AssemblerStats::beams_without_pose`].
    pub fn finish(&mut self, trajectory: &Trajectory, sink: &mut impl FnMut(CloudPoint)) -> u64 {
        let mut emitted = 0;
        while let Some((index, scan)) = self.pending.pop_front() {
            emitted += self.assemble_scan(index, &scan, trajectory, sink);
        }
        emitted
    }

    /// Assembles one scan now, whatever the trajectory covers; returns the number of
    /// points emitted.
    pub fn assemble_scan(
        &mut self,
        scan_index: u64,
        scan: &LidarScan,
        trajectory: &Trajectory,
        sink: &mut impl FnMut(CloudPoint),
    ) -> u64 {
        self.angles.update(scan);
        self.stats.scans += 1;
        // Per scan: one pose, at t = 0 of a segment that does not move.
        let mut placer = match self.mode {
            PoseMode::PerBeam => None,
            PoseMode::PerScan => trajectory
                .pose_at(scan.stamp_ns)
                .map(|pose| SegmentPlacer::new(usize::MAX, &pose, &pose)),
        };
        let mut cursor = trajectory.cursor();
        let r = &self.lidar_from_rotation;
        // Plain arrays: nalgebra's vector arithmetic was not inlined in this loop.
        let (r1, r2): ([f64; 3], [f64; 3]) = (r.column(1).into(), r.column(2).into());
        let lever = self.mount.lever_arm_m;
        // Per beam: the stamps `[start, end)` of the segment the last beam fell in, and
        // its length; the beams after it in that span skip the look-up (a segment holds
        // about 30 beams). The fraction is computed as the trajectory's own.
        let mut span: Option<(i64, i64, f64)> = None;
        let mut emitted = 0;
        for i in 0..scan.len() {
            if !scan.is_valid(i) {
                self.stats.invalid_beams += 1;
                continue;
            }
            let stamp_ns = scan.beam_stamp_ns(i);
            let fraction = match (self.mode, span) {
                (PoseMode::PerBeam, Some((start, end, length)))
                    if stamp_ns >= start && stamp_ns < end =>
                {
                    (stamp_ns - start) as f64 / length
                }
                (PoseMode::PerBeam, _) => {
                    let Some(segment) = cursor.segment_at(stamp_ns) else {
                        self.stats.beams_without_pose += 1;
                        continue;
                    };
                    if placer.as_ref().is_none_or(|p| p.index != segment.index) {
                        let end = segment.end.unwrap_or(segment.start);
                        placer = Some(SegmentPlacer::new(segment.index, segment.start, end));
                    }
                    span = segment.end_stamp_ns.map(|end| {
                        let start = segment.start_stamp_ns;
                        (start, end, (end - start) as f64)
                    });
                    segment.fraction
                }
                (PoseMode::PerScan, _) => 0.0,
            };
            let Some(placer) = placer.as_ref() else {
                self.stats.beams_without_pose += 1;
                continue;
            };
            let range_m = f64::from(scan.ranges_m[i]);
            let (sin, cos) = self.angles.sin_cos[i];
            // R p_L + T1 with p_L = (0, ρ cos, ρ sin).
            let (a, b) = (range_m * cos, range_m * sin);
            let point_in_base: [f64; 3] = std::array::from_fn(|k| a * r1[k] + b * r2[k] + lever[k]);
            sink(CloudPoint {
                position_m: placer.point_in_world(fraction, &point_in_base),
                stamp_ns,
                scan_index,
                beam_index: i as u32,
            });
            emitted += 1;
        }
        self.stats.points += emitted;
        emitted
    }
}

/// One angle along a trajectory segment, `θ(t) = θ₀ + Δ t` with `Δ` the shorter way
/// round ([`PlanarPose::interpolate`]), as the sine and cosine of `θ₀` and `Δ`.
#[derive(Debug, Clone, Copy)]
struct AngleSegment {
    sin: f64,
    cos: f64,
    delta_rad: f64,
}

impl AngleSegment {
    fn new(start_rad: f64, end_rad: f64) -> Self {
        let (sin, cos) = start_rad.sin_cos();
        Self {
            sin,
            cos,
            delta_rad: wrap_angle(end_rad - start_rad),
        }
    }

    /// `(sin θ(t), cos θ(t))` by the angle-addition formulas:
    /// `sin(θ₀ + x) = sin θ₀ cos x + cos θ₀ sin x`, `cos(θ₀ + x) = cos θ₀ cos x − sin θ₀ sin x`.
    #[inline]
    fn sin_cos_at(&self, t: f64) -> (f64, f64) {
        let (sin_x, cos_x) = small_sin_cos(self.delta_rad * t);
        (
            self.sin * cos_x + self.cos * sin_x,
            self.cos * cos_x - self.sin * sin_x,
        )
    }
}

/// `(sin x, cos x)`: for |x| ≤ 1/32 rad (a segment's turn between poses at 150 Hz is
/// ~1e-3) by the Taylor series to x⁷ and x⁸, whose remainders (below 1e-19 of x and
/// 1e-21) are far under an ulp; by the library beyond.
#[inline]
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= 1.0 / 32.0 {
        let x2 = x * x;
        let sin = x + x * x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0)));
        let cos = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 / 40320.0)));
        (sin, cos)
    } else {
        x.sin_cos()
    }
}

/// `A(t) p_B` along one trajectory segment for the ~30 beams that share it (5 kHz of
/// beams, ~150 Hz of poses): the pose interpolated as [`PlanarPose::interpolate`]
/// does, the rotation `Rz(yaw) Ry(pitch) Rx(roll)` from the angles' sines and cosines
/// at the segment's start and the sine and cosine of the small turn since
/// ([`AngleSegment`]), instead of three library `sin_cos` per beam. Equal to
/// [`PlanarPose::beam_point_in_world`] to ~1e-15 m (the last bits differ).
#[derive(Debug, Clone, Copy)]
struct SegmentPlacer {
    /// The segment's start in the trajectory ([`crate::trajectory::PoseSegment::index`]).
    index: usize,
    x_m: f64,
    dx_m: f64,
    y_m: f64,
    dy_m: f64,
    z_m: f64,
    dz_m: f64,
    yaw: AngleSegment,
    roll: AngleSegment,
    pitch: AngleSegment,
    /// Roll and pitch zero at both ends: only the yaw turns.
    level: bool,
}

impl SegmentPlacer {
    fn new(index: usize, start: &PlanarPose, end: &PlanarPose) -> Self {
        Self {
            index,
            x_m: start.x_m,
            dx_m: end.x_m - start.x_m,
            y_m: start.y_m,
            dy_m: end.y_m - start.y_m,
            z_m: start.z_m,
            dz_m: end.z_m - start.z_m,
            yaw: AngleSegment::new(start.yaw_rad, end.yaw_rad),
            roll: AngleSegment::new(start.roll_rad, end.roll_rad),
            pitch: AngleSegment::new(start.pitch_rad, end.pitch_rad),
            level: [start.roll_rad, start.pitch_rad, end.roll_rad, end.pitch_rad] == [0.0; 4],
        }
    }

    /// The world point of `point_in_base` at `fraction` ∈ [0, 1) of the segment.
    #[inline]
    fn point_in_world(&self, fraction: f64, point_in_base: &[f64; 3]) -> [f64; 3] {
        let [px, py, pz] = *point_in_base;
        let (sin_yaw, cos_yaw) = self.yaw.sin_cos_at(fraction);
        let (x, y, z) = if self.level {
            (px, py, pz)
        } else {
            // Rx(roll), then Ry(pitch).
            let (sin_roll, cos_roll) = self.roll.sin_cos_at(fraction);
            let (sin_pitch, cos_pitch) = self.pitch.sin_cos_at(fraction);
            let y = cos_roll * py - sin_roll * pz;
            let z = sin_roll * py + cos_roll * pz;
            (
                cos_pitch * px + sin_pitch * z,
                y,
                cos_pitch * z - sin_pitch * px,
            )
        };
        [
            (self.x_m + self.dx_m * fraction) + (cos_yaw * x - sin_yaw * y),
            (self.y_m + self.dy_m * fraction) + (sin_yaw * x + cos_yaw * y),
            (self.z_m + self.dz_m * fraction) + z,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::MountAngles;
    use crate::trajectory::StampedPose;
    use std::f64::consts::FRAC_PI_2;

    fn mount() -> LidarMount {
        LidarMount::new(
            MountAngles {
                alpha_rad: 0.02,
                beta_rad: -0.03,
                gamma_rad: 0.05,
            },
            [0.15, 0.0, 0.3],
        )
    }

    fn scan(stamp_ns: i64, ranges_m: Vec<f32>) -> LidarScan {
        LidarScan {
            stamp_ns,
            angle_min_rad: -1.0,
            angle_max_rad: 1.0,
            angle_increment_rad: 0.25,
            time_increment_s: 1e-6,
            scan_time_s: 0.1,
            range_min_m: 0.12,
            range_max_m: 10.0,
            ranges_m,
            intensities: Vec::new(),
            ..Default::default()
        }
    }

    fn two_pose_trajectory() -> Trajectory {
        let mut t = Trajectory::new();
        t.push(StampedPose::exact(
            1_000_000,
            PlanarPose::new(1.0, 2.0, 0.0),
        ));
        t.push(StampedPose::exact(
            1_010_000,
            PlanarPose {
                x_m: 1.1,
                y_m: 2.0,
                yaw_rad: FRAC_PI_2,
                z_m: 0.03,
                roll_rad: 0.01,
                pitch_rad: -0.02,
            },
        ));
        t
    }

    /// Every point where [`PlanarPose::beam_point_in_world`] puts its beam with the pose
    /// at the beam's own time (within 1e-12 m), and stamped with that time.
    fn assert_each_beam_placed_as_the_reference(
        points: &[CloudPoint],
        t: &Trajectory,
        s: &LidarScan,
    ) {
        for p in points {
            let i = p.beam_index as usize;
            let pose = t.pose_at(s.beam_stamp_ns(i)).unwrap();
            let expected =
                pose.beam_point_in_world(&mount(), f64::from(s.ranges_m[i]), s.beam_angle_rad(i));
            let got = nalgebra::Point3::from(p.position_m);
            assert!((got - expected).norm() < 1e-12, "beam {i}");
            assert_eq!(p.stamp_ns, s.beam_stamp_ns(i));
        }
    }

    #[test]
    fn a_known_beam_at_a_known_pose() {
        // Identity pose, nominal mount: the beam at θ = 0 (lidar +y, the base's left)
        // with range 2 lands at (l1, 2, h).
        let mut t = Trajectory::new();
        t.push(StampedPose::exact(0, PlanarPose::default()));
        t.push(StampedPose::exact(10_000_000, PlanarPose::default()));
        let nominal = LidarMount::new(MountAngles::default(), [0.15, 0.0, 0.3]);
        let mut assembler = Assembler::new(nominal, PoseMode::PerBeam);
        let mut s = scan(0, vec![2.0; 9]);
        s.angle_min_rad = 0.0;
        let mut points = Vec::new();
        assembler.assemble_scan(0, &s, &t, &mut |p| points.push(p));
        let p = points[0].position_m;
        assert!((p[0] - 0.15).abs() < 1e-15 && (p[1] - 2.0).abs() < 1e-15);
        assert!((p[2] - 0.3).abs() < 1e-15);
    }

    #[test]
    fn each_beam_uses_the_pose_at_its_own_time() {
        let t = two_pose_trajectory();
        let mut assembler = Assembler::new(mount(), PoseMode::PerBeam);
        let s = scan(
            1_001_000,
            vec![1.0, 2.0, f32::NAN, 0.05, 3.0, 4.0, 5.0, 6.0, 7.0],
        );
        let mut points = Vec::new();
        assembler.push_scan(s.clone());
        assert_eq!(assembler.poll(&t, &mut |p| points.push(p)), 7);
        assert_eq!(assembler.stats().invalid_beams, 2);
        assert_each_beam_placed_as_the_reference(&points, &t, &s);
    }

    /// The small-turn path of [`SegmentPlacer`]: poses at 150 Hz turning 0.5 rad/s,
    /// with roll and pitch, the heading crossing ±π; every beam as the reference places
    /// it.
    #[test]
    fn beams_between_close_poses_match_the_reference_across_the_heading_wrap() {
        let mut t = Trajectory::new();
        let period_ns = 6_666_667;
        for k in 0..40_i64 {
            let s = k as f64 * period_ns as f64 * 1e-9;
            t.push(StampedPose::exact(
                k * period_ns,
                PlanarPose {
                    x_m: 1.0 + 0.2 * s,
                    y_m: -2.0 + 0.05 * s,
                    yaw_rad: wrap_angle(3.1 + 0.5 * s),
                    z_m: 0.04 * s,
                    roll_rad: 0.01 * (7.0 * s).sin(),
                    pitch_rad: -0.02 + 0.003 * (k % 3) as f64,
                },
            ));
        }
        let mut assembler = Assembler::new(mount(), PoseMode::PerBeam);
        let mut s = scan(0, (0..720).map(|i| 0.5 + (i % 50) as f32 * 0.15).collect());
        s.angle_min_rad = -std::f32::consts::PI;
        s.angle_increment_rad = std::f32::consts::TAU / 720.0;
        s.time_increment_s = 2e-4;
        let mut points = Vec::new();
        assembler.assemble_scan(0, &s, &t, &mut |p| points.push(p));
        assert_eq!(points.len(), 720);
        assert_each_beam_placed_as_the_reference(&points, &t, &s);
    }

    #[test]
    fn small_sin_cos_matches_the_library_within_an_ulp_or_two() {
        for k in -1000..=1000 {
            let x = f64::from(k) / 1000.0 / 32.0;
            let (sin, cos) = small_sin_cos(x);
            assert!((sin - x.sin()).abs() <= 2.0 * f64::EPSILON * x.abs(), "{x}");
            assert!((cos - x.cos()).abs() <= 2.0 * f64::EPSILON, "{x}");
        }
    }

    #[test]
    fn per_scan_mode_uses_the_scan_stamp_for_all_beams() {
        let t = two_pose_trajectory();
        let mut assembler = Assembler::new(mount(), PoseMode::PerScan);
        let s = scan(1_002_000, vec![1.5; 9]);
        let mut points = Vec::new();
        assembler.assemble_scan(3, &s, &t, &mut |p| points.push(p));
        let pose = t.pose_at(s.stamp_ns).unwrap();
        for p in &points {
            let i = p.beam_index as usize;
            let expected = pose.beam_point_in_world(&mount(), 1.5, s.beam_angle_rad(i));
            assert!((nalgebra::Point3::from(p.position_m) - expected).norm() < 1e-12);
            assert_eq!(p.scan_index, 3);
        }
    }

    #[test]
    fn scans_wait_for_the_trajectory_and_finish_counts_what_is_left() {
        let mut t = Trajectory::new();
        t.push(StampedPose::exact(0, PlanarPose::default()));
        t.push(StampedPose::exact(5_000_000, PlanarPose::default()));
        let mut assembler = Assembler::new(mount(), PoseMode::PerBeam);
        // Beams at 4..12 ms: the last seven are past the trajectory.
        let mut s = scan(4_000_000, vec![1.0; 9]);
        s.time_increment_s = 1e-3;
        assembler.push_scan(s);
        let mut n = 0;
        assert_eq!(assembler.poll(&t, &mut |_| n += 1), 0);
        assert_eq!(assembler.held(), 1);
        assert_eq!(assembler.oldest_needed_ns(), Some(4_000_000));
        assert_eq!(assembler.finish(&t, &mut |_| n += 1), 2);
        assert_eq!(assembler.stats().beams_without_pose, 7);
        assert_eq!(n, 2);
    }
}
