//! The IMU without noise reads the true attitude at its own instants, gravity at rest,
//! and the chassis' turn rate; with noise its errors have the nominal spread.

mod common;

use scantwin_core::sensor::Message;
use scantwin_scenes::PlanSegment;
use scantwin_sim::SimConfig;

fn samples(messages: &[Message]) -> Vec<scantwin_core::sensor::ImuSample> {
    messages
        .iter()
        .filter_map(|m| match m {
            Message::Imu(s) => Some((**s).clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn noiseless_imu_reads_the_interpolated_truth() {
    let scene = common::example_with_plan(vec![
        PlanSegment::Wait { duration_s: 1.0 },
        PlanSegment::Turn {
            angle_deg: 90.0,
            rate_dps: 30.0,
        },
    ]);
    let config = SimConfig::default().without_noise();
    let (messages, _) = common::simulate(&scene, &config);
    let poses = common::truth_poses(&messages);
    let imu = samples(&messages);
    assert!(imu.len() > 300);
    for s in &imu {
        if s.stamp_ns >= poses[poses.len() - 1].stamp_ns {
            continue;
        }
        let truth = common::base_at(&poses, s.stamp_ns).rotation;
        assert!(s.orientation.angle_to(&truth) < 1e-9, "at {}", s.stamp_ns);
    }
    // Standing still (the first second): gravity up, no rotation.
    for s in imu
        .iter()
        .filter(|s| s.stamp_ns > 100_000_000 && s.stamp_ns < 900_000_000)
    {
        assert!(
            (s.linear_acceleration_mps2.z - 9.81).abs() < 0.05,
            "{:?}",
            s.linear_acceleration_mps2
        );
        assert!(s.angular_velocity_rps.norm() < 1e-3);
    }
    // Mid-turn: the gyro's z reads the commanded 30°/s.
    let mid: Vec<f64> = imu
        .iter()
        .filter(|s| s.stamp_ns > 2_500_000_000 && s.stamp_ns < 3_500_000_000)
        .map(|s| s.angular_velocity_rps.z)
        .collect();
    let mean = mid.iter().sum::<f64>() / mid.len() as f64;
    assert!(
        (mean - 30_f64.to_radians()).abs() < 0.01,
        "mean rate {mean}"
    );
}

#[test]
fn noisy_imu_errs_by_its_nominal_figures() {
    let scene = common::example_with_plan(vec![PlanSegment::Wait { duration_s: 20.0 }]);
    let config = SimConfig::default();
    let (messages, _) = common::simulate(&scene, &config);
    let poses = common::truth_poses(&messages);
    let imu = samples(&messages);
    let last = poses[poses.len() - 1].stamp_ns;
    let roll_errors: Vec<f64> = imu
        .iter()
        .filter(|s| s.stamp_ns < last)
        .map(|s| {
            let truth = common::base_at(&poses, s.stamp_ns)
                .rotation
                .euler_angles()
                .0;
            s.roll_pitch_yaw_rad().0 - truth
        })
        .collect();
    let n = roll_errors.len() as f64;
    let rms = (roll_errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    let sigma = config.robot.imu.roll_pitch_sigma_rad;
    assert!(
        (rms - sigma).abs() < 0.1 * sigma,
        "roll rms {rms} vs σ {sigma}"
    );
    assert_eq!(imu[0].orientation_covariance[0], sigma * sigma);
}
