//! The lidar's recorded ranges, true hits and beam geometry agree exactly with the
//! recorded truth poses, the scene and the injected mount.

mod common;

use nalgebra::Vector3;
use scantwin_core::frames::MountAngles;
use scantwin_sim::SimConfig;

fn noiseless(mount_error: MountAngles) -> SimConfig {
    SimConfig {
        duration_s: Some(3.0),
        mount_error,
        ..SimConfig::default()
    }
    .without_noise()
}

#[test]
fn ranges_equal_the_distance_from_the_interpolated_origin_to_the_true_hit() {
    let scene = common::example();
    let config = noiseless(MountAngles::default());
    let (messages, _) = common::simulate(&scene, &config);
    let poses = common::truth_poses(&messages);
    let mount = config.robot.lidar_mount;
    let step = config.robot.lidar.range_step_m;
    let mut checked = 0;
    let mut moving = false;
    for (scan, hits) in common::scans_with_hits(&messages) {
        assert_eq!(hits.hits_m.len(), scan.len());
        for (i, _angle, range, stamp) in scan.valid_beams() {
            let world_from_lidar = common::base_at(&poses, stamp) * mount.base_from_lidar();
            let origin = world_from_lidar.translation.vector;
            let hit = Vector3::from(hits.hits_m[i]);
            let distance = (hit - origin).norm();
            // Half a quantisation step, plus the f32 the range travels in.
            let tolerance = step / 2.0 + distance * f64::from(f32::EPSILON);
            assert!(
                (range - distance).abs() <= tolerance,
                "beam {i} of scan {}: range {range} vs distance {distance}",
                scan.stamp_ns
            );
            assert!(
                common::distance_to_scene(&scene, &hit) < 1e-4,
                "hit {hit:?} is on no surface"
            );
            checked += 1;
        }
        moving |= poses.iter().any(|p| p.world_from_base.translation.x > 0.05);
    }
    assert!(checked > 10_000, "only {checked} beams checked");
    assert!(moving, "the robot should have moved during the scans");
}

#[test]
fn every_beam_without_noise_returns_within_reach() {
    // Noise and dropout off: a beam is NaN only where no surface lies within 0.12–10 m.
    let scene = common::example();
    let (messages, _) = common::simulate(&scene, &noiseless(MountAngles::default()));
    for (scan, hits) in common::scans_with_hits(&messages) {
        for i in 0..scan.len() {
            assert_eq!(
                scan.is_valid(i),
                hits.is_hit(i),
                "beam {i} of {}",
                scan.stamp_ns
            );
        }
    }
}

#[test]
fn true_beam_directions_differ_from_nominal_by_the_mount_rotation() {
    let scene = common::example();
    let mount_error = MountAngles {
        alpha_rad: -0.0174,
        beta_rad: 0.0378,
        gamma_rad: 0.1065,
    };
    let config = noiseless(mount_error);
    let (messages, _) = common::simulate(&scene, &config);
    let poses = common::truth_poses(&messages);
    let nominal = config.robot.lidar_mount;
    let rotation = mount_error.rotation();
    let mut checked = 0;
    for (scan, hits) in common::scans_with_hits(&messages) {
        for i in (0..scan.len()).filter(|&i| hits.is_hit(i)) {
            let world_from_base = common::base_at(&poses, scan.beam_stamp_ns(i));
            // The mount angles do not move the lidar's origin, only its axes.
            let origin = world_from_base * nalgebra::Point3::from(nominal.lever_arm());
            let true_dir = (nalgebra::Point3::from(hits.hits_m[i]) - origin).normalize();
            let angle = scan.beam_angle_rad(i);
            let beam = Vector3::new(0.0, angle.cos(), angle.sin());
            let nominal_dir = world_from_base.rotation * nominal.base_from_lidar().rotation * beam;
            // Back in the base frame: true = R · nominal.
            let true_in_base = world_from_base.rotation.inverse() * true_dir;
            let nominal_in_base = world_from_base.rotation.inverse() * nominal_dir;
            assert!(
                (true_in_base - rotation * nominal_in_base).norm() < 1e-9,
                "beam {i}: {true_in_base:?} vs {:?}",
                rotation * nominal_in_base
            );
            assert!((true_dir - nominal_dir).norm() > 0.05);
            checked += 1;
        }
    }
    assert!(checked > 10_000);
}
