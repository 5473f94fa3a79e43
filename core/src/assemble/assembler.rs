//! Places every valid beam of each scan in the world with the pose at its own time.

use std::collections::VecDeque;

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::CloudPoint;
use crate::frames::{LidarMount, PlanarPose};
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

/// The scan angles' sines and cosines, cached for scans of the same layout.
#[derive(Debug, Clone, Default)]
struct AngleTable {
    key: (u32, u32, usize),
    sin_cos: Vec<(f64, f64)>,
}

impl AngleTable {
    fn update(&mut self, scan: &LidarScan) {
        let key = (
            scan.angle_min_rad.to_bits(),
            scan.angle_increment_rad.to_bits(),
            scan.len(),
        );
        if key != self.key || self.sin_cos.len() != scan.len() {
            self.key = key;
            self.sin_cos = (0..scan.len())
                .map(|i| scan.beam_angle_rad(i).sin_cos())
                .collect();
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
        let scan_pose = match self.mode {
            PoseMode::PerBeam => None,
            PoseMode::PerScan => trajectory.pose_at(scan.stamp_ns),
        };
        let mut cursor = trajectory.cursor();
        let r = &self.lidar_from_rotation;
        let (r1, r2) = (r.column(1).into_owned(), r.column(2).into_owned());
        let lever = self.mount.lever_arm();
        let mut emitted = 0;
        for i in 0..scan.len() {
            if !scan.is_valid(i) {
                self.stats.invalid_beams += 1;
                continue;
            }
            let stamp_ns = scan.beam_stamp_ns(i);
            let pose = match self.mode {
                PoseMode::PerBeam => cursor.pose_at(stamp_ns),
                PoseMode::PerScan => scan_pose,
            };
            let Some(pose) = pose else {
                self.stats.beams_without_pose += 1;
                continue;
            };
            let range_m = f64::from(scan.ranges_m[i]);
            let (sin, cos) = self.angles.sin_cos[i];
            // R p_L + T1 with p_L = (0, ρ cos, ρ sin).
            let point_in_base = (range_m * cos) * r1 + (range_m * sin) * r2 + lever;
            sink(CloudPoint {
                position_m: world_point(&pose, &point_in_base),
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

/// `A p_B` for a pose, with a fast path for level poses.
fn world_point(pose: &PlanarPose, point_in_base: &Vector3<f64>) -> [f64; 3] {
    if pose.roll_rad == 0.0 && pose.pitch_rad == 0.0 {
        let (sin, cos) = pose.yaw_rad.sin_cos();
        [
            pose.x_m + cos * point_in_base.x - sin * point_in_base.y,
            pose.y_m + sin * point_in_base.x + cos * point_in_base.y,
            point_in_base.z,
        ]
    } else {
        let rotation = Rotation3::from_euler_angles(pose.roll_rad, pose.pitch_rad, pose.yaw_rad);
        let p = rotation * point_in_base;
        [pose.x_m + p.x, pose.y_m + p.y, p.z]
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
                roll_rad: 0.01,
                pitch_rad: -0.02,
            },
        ));
        t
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
        for p in &points {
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
