//! Tests of registration and the candidate checks on synthetic geometry.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::frames::PlanarPose;
use crate::trajectory::StampedPose;

/// An axis-aligned box's faces as `(centre, half extents, normal axis)`.
struct Room {
    min: [f64; 3],
    max: [f64; 3],
    /// Boxes standing in the room: `(min, max)`.
    boxes: Vec<([f64; 3], [f64; 3])>,
}

impl Room {
    /// Points on the room's inner faces and the boxes' outer faces on a grid of
    /// `spacing_m`, with Gaussian noise `sigma_m` along each face's normal, kept when
    /// within `radius_m` (in the plane) of `centre`. Grid offsets vary with `phase` so
    /// two samplings of the same surfaces do not share points.
    fn sample(
        &self,
        centre: [f64; 2],
        radius_m: f64,
        spacing_m: f64,
        sigma_m: f64,
        phase: f64,
        rng: &mut ChaCha8Rng,
    ) -> Vec<[f64; 3]> {
        let mut faces: Vec<([f64; 3], [f64; 3], usize, f64)> = Vec::new();
        for axis in 0..3 {
            faces.push((self.min, self.max, axis, self.min[axis]));
            faces.push((self.min, self.max, axis, self.max[axis]));
        }
        for (lo, hi) in &self.boxes {
            for axis in 0..3 {
                if axis != 2 {
                    faces.push((*lo, *hi, axis, lo[axis]));
                }
                faces.push((*lo, *hi, axis, hi[axis]));
            }
        }
        let mut points = Vec::new();
        for (lo, hi, axis, level) in faces {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut a = lo[u] + phase * spacing_m;
            while a < hi[u] {
                let mut b = lo[v] + phase * spacing_m;
                while b < hi[v] {
                    let mut p = [0.0; 3];
                    p[axis] = level + sigma_m * gaussian(rng);
                    p[u] = a;
                    p[v] = b;
                    let inside_box = self
                        .boxes
                        .iter()
                        .any(|(l, h)| (0..3).all(|k| p[k] > l[k] + 1e-9 && p[k] < h[k] - 1e-9));
                    if !inside_box && (p[0] - centre[0]).hypot(p[1] - centre[1]) <= radius_m {
                        points.push(p);
                    }
                    b += spacing_m;
                }
                a += spacing_m;
            }
        }
        points
    }
}

/// A standard normal draw (Box–Muller); the crate's unit tests share it.
pub(crate) fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random::<f64>().max(1e-300);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn lab_corner() -> Room {
    Room {
        min: [0.0, 0.0, 0.0],
        max: [5.0, 4.0, 2.5],
        boxes: vec![
            ([1.0, 2.5, 0.0], [2.2, 3.1, 0.9]),
            ([3.5, 0.0, 0.0], [4.3, 0.6, 2.0]),
        ],
    }
}

fn to_frame(points: &[[f64; 3]], world_from_frame: &Pose2) -> Vec<[f64; 3]> {
    let frame_from_world = world_from_frame.inverse();
    points
        .iter()
        .map(|p| frame_from_world.transform_point(p))
        .collect()
}

fn target(points: Vec<[f64; 3]>) -> PlaneCloud {
    let config = RefineConfig::default();
    PlaneCloud::new(points, config.normal_neighbours, config.planarity)
}

#[test]
fn icp_recovers_a_known_transform_within_its_noise() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let room = lab_corner();
    let sigma_m = 0.005;
    let target_pose = Pose2::new(2.5, 2.0, 0.3);
    let truth = Pose2::new(0.12, -0.08, 0.04); // target_from_source
    let source_pose = target_pose.compose(&truth);
    let target_points = to_frame(
        &room.sample([2.5, 2.0], 4.0, 0.05, sigma_m, 0.0, &mut rng),
        &target_pose,
    );
    let source_points = to_frame(
        &room.sample([2.5, 2.0], 4.0, 0.05, sigma_m, 0.5, &mut rng),
        &source_pose,
    );
    let cloud = target(target_points);
    let result = register_planar(
        &source_points,
        &cloud,
        Pose2::default(),
        &IcpConfig::default(),
    );
    assert!(result.is_trusted(), "{result:?}");
    assert_eq!(result.degenerate_directions, 0);
    // Both clouds noisy: residual variance 2σ²; the parameter σ is √(2σ² H⁻¹) with the
    // unweighted Hessian of independent residuals; allow 6 σ plus the normals' bias.
    let covariance =
        result.hessian.try_inverse().unwrap_or_else(Matrix3::zeros) * 2.0 * sigma_m * sigma_m;
    let error = [
        result.target_from_source.x_m - truth.x_m,
        result.target_from_source.y_m - truth.y_m,
        result.target_from_source.yaw_rad - truth.yaw_rad,
    ];
    for k in 0..3 {
        let tolerance = 6.0 * covariance[(k, k)].sqrt() + 5e-4;
        assert!(
            error[k].abs() < tolerance,
            "axis {k}: error {} vs {tolerance}",
            error[k]
        );
    }
    assert!(result.rms_m < 2.0 * sigma_m, "rms {}", result.rms_m);
}

#[test]
fn a_corridor_is_flagged_degenerate_and_does_not_slide() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let corridor = Room {
        min: [-20.0, 0.0, 0.0],
        max: [20.0, 2.0, 2.5],
        boxes: Vec::new(),
    };
    let target_pose = Pose2::new(0.0, 1.0, 0.0);
    let truth = Pose2::new(0.3, 0.05, 0.02);
    let source_pose = target_pose.compose(&truth);
    let target_points = to_frame(
        &corridor.sample([0.0, 1.0], 2.5, 0.05, 0.003, 0.0, &mut rng),
        &target_pose,
    );
    let source_points = to_frame(
        &corridor.sample([0.0, 1.0], 2.5, 0.05, 0.003, 0.5, &mut rng),
        &source_pose,
    );
    let initial = Pose2::new(0.0, 0.0, 0.0);
    let result = register_planar(
        &source_points,
        &target(target_points),
        initial,
        &IcpConfig::default(),
    );
    assert_eq!(result.degenerate_directions, 1, "{result:?}");
    assert!(result.constraint[0] < IcpConfig::default().min_constraint);
    // Across the corridor and in heading it is right; along it, it stayed put.
    assert!(
        (result.target_from_source.y_m - truth.y_m).abs() < 0.005,
        "{result:?}"
    );
    assert!((result.target_from_source.yaw_rad - truth.yaw_rad).abs() < 0.002);
    assert!(result.target_from_source.x_m.abs() < 0.01);
    // The information says nothing along the corridor.
    assert!(result.information[(0, 0)] < 1e-6 * result.information[(1, 1)]);
}

/// Two identical rooms 10 m apart along x; the robot's estimate is good. A place
/// recognition that mistakes room B for room A proposes the two submaps as the same
/// place: ICP fits them perfectly, and the check against the estimator rejects it.
#[test]
fn a_wrong_loop_candidate_between_two_identical_rooms_is_rejected() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let room_a = lab_corner();
    let offset = 10.0;
    let room_b = Room {
        min: [room_a.min[0] + offset, room_a.min[1], room_a.min[2]],
        max: [room_a.max[0] + offset, room_a.max[1], room_a.max[2]],
        boxes: room_a
            .boxes
            .iter()
            .map(|(l, h)| ([l[0] + offset, l[1], l[2]], [h[0] + offset, h[1], h[2]]))
            .collect(),
    };
    // A straight drive from A's centre to B's centre, covariance growing along it.
    let poses: Vec<StampedPose> = (0..=100)
        .map(|k| {
            let x = 2.5 + 0.1 * k as f64;
            let mut pose = StampedPose::exact(k * 500_000_000, PlanarPose::new(x, 2.0, 0.0));
            pose.covariance = Matrix3::from_diagonal(&Vector3::new(
                1e-4 * k as f64,
                1e-4 * k as f64,
                1e-6 * k as f64,
            ));
            pose
        })
        .collect();
    let submap = |anchor_pose: usize, room: &Room, rng: &mut ChaCha8Rng| {
        let anchor = &poses[anchor_pose];
        let world_from_anchor = Pose2::from_planar(&anchor.pose);
        let centre = [anchor.pose.x_m, anchor.pose.y_m];
        Submap {
            first_pose: anchor_pose,
            end_pose: anchor_pose + 1,
            start_ns: anchor.stamp_ns,
            end_ns: anchor.stamp_ns + 1,
            anchor_pose,
            anchor_stamp_ns: anchor.stamp_ns,
            world_from_anchor,
            anchor_covariance: anchor.covariance,
            length_m: 0.0,
            turn_rad: 0.0,
            points_in_anchor: to_frame(
                &room.sample(centre, 4.0, 0.05, 0.004, 0.3, rng),
                &world_from_anchor,
            ),
        }
    };
    let submaps = vec![submap(0, &room_a, &mut rng), submap(100, &room_b, &mut rng)];
    let config = RefineConfig::default();
    let targets: Vec<PlaneCloud> = submaps
        .iter()
        .map(|s| target(s.points_in_anchor.clone()))
        .collect();
    // The wrong proposal: "B's submap is where A's is".
    let (record, edge) = evaluate_candidate(
        &poses,
        &submaps,
        &targets,
        0,
        1,
        Pose2::default(),
        1.0,
        &config,
    );
    assert!(edge.is_none(), "{record:?}");
    assert_eq!(
        record.verdict,
        Verdict::InconsistentWithOdometry,
        "{record:?}"
    );
    // ICP itself was fooled: the geometry matches perfectly.
    assert!(
        record.inlier_fraction > 0.8 && record.rms_m < 0.01,
        "{record:?}"
    );
    assert!(record.odometry_chi2 > 100.0 * config.gate_chi2);
    // The estimator's own guess does not make them overlap: no candidate at all.
    let (record, edge) = evaluate_candidate(
        &poses,
        &submaps,
        &targets,
        0,
        1,
        submaps[0]
            .world_from_anchor
            .between(&submaps[1].world_from_anchor),
        0.0,
        &config,
    );
    assert!(edge.is_none());
    assert!(matches!(record.verdict, Verdict::Rejected(_)), "{record:?}");
}
