//! The controller closes the plan on its own odometry, and the true pose ends where the
//! injected errors say it must.
//!
//! Expectation for the heading on wheel odometry alone (`imu_heading` off): each wheel
//! truly rolls `(1 + e)/(1 + s)` times what its encoder says, so the true turn is
//! `((1+e_r)·D_r − (1+e_l)·D_l) / ((1+s)·2d)` with `D` the signed encoder distances.
//! With the IMU's heading (the default) the turns are the IMU's, whatever the wheels do.

#![allow(clippy::expect_used)] // A missing scene is a test failure.

mod common;

use scantwin_core::frames::wrap_angle;
use scantwin_sim::{ControllerConfig, SimConfig, SimSummary, SlipEvents};

/// The controller on wheel odometry alone (the model these tests predict from).
fn odometry_heading() -> ControllerConfig {
    ControllerConfig {
        imu_heading: false,
        ..ControllerConfig::default()
    }
}

fn full_plan(config: &SimConfig) -> SimSummary {
    common::simulate(&common::example(), config).1
}

fn assert_closes(summary: &SimSummary) {
    assert!(summary.plan_completed);
    let (odo, plan) = (&summary.odometry_end, &summary.planned_end);
    let gap = (odo.x_m - plan.x_m).hypot(odo.y_m - plan.y_m);
    assert!(gap < 0.005, "odometry {odo:?} vs plan {plan:?}");
    assert!(wrap_angle(odo.yaw_rad - plan.yaw_rad).abs() < 0.005);
}

/// The true heading change the model predicts from the encoder totals.
fn predicted_true_yaw(summary: &SimSummary, slip: f64, start_yaw: f64) -> f64 {
    let [dl, dr] = summary.encoder_distance_m;
    let [el, er] = summary.encoder_scale_errors;
    start_yaw + ((1.0 + er) * dr - (1.0 + el) * dl) / ((1.0 + slip) * 2.0 * 0.1)
}

#[test]
fn noiseless_robot_closes_the_plan_and_stays_on_it() {
    let summary = full_plan(&SimConfig::default().without_noise());
    assert_closes(&summary);
    let (t, plan) = (&summary.true_end, &summary.planned_end);
    // 10 m of straight, turn and circle: physics drift only.
    assert!(
        (t.x_m - plan.x_m).hypot(t.y_m - plan.y_m) < 0.03,
        "true {t:?}"
    );
    assert!(
        wrap_angle(t.yaw_rad - plan.yaw_rad).abs() < 0.03,
        "true {t:?}"
    );
}

#[test]
fn slip_and_scale_errors_turn_the_true_path_as_predicted() {
    for (seed, slip) in [(1, 0.1), (2, 0.0)] {
        let config = SimConfig {
            seed,
            slip_fraction: slip,
            slip_events: SlipEvents {
                enabled: false,
                ..Default::default()
            },
            controller: odometry_heading(),
            ..SimConfig::default()
        };
        let summary = full_plan(&config);
        assert_closes(&summary);
        let predicted = predicted_true_yaw(&summary, slip, 0.0);
        let error = wrap_angle(summary.true_end.yaw_rad - predicted);
        assert!(
            error.abs() < 0.03,
            "seed {seed}: true yaw {} vs predicted {predicted}",
            summary.true_end.yaw_rad
        );
    }
}

#[test]
fn slip_alone_shortens_every_turn_by_s_over_one_plus_s() {
    let slip = 0.1;
    let config = SimConfig {
        slip_fraction: slip,
        controller: odometry_heading(),
        ..SimConfig::default()
    }
    .without_noise();
    let summary = full_plan(&config);
    assert_closes(&summary);
    // 540° of planned turning (a half turn and a circle), truly 1/1.1 of it.
    let short = wrap_angle(summary.planned_end.yaw_rad - summary.true_end.yaw_rad);
    let expected = 3.0 * std::f64::consts::PI * slip / (1.0 + slip);
    assert!(
        (short - expected).abs() < 0.03,
        "short by {short}, expected {expected}"
    );
}

#[test]
fn with_the_imu_heading_slip_no_longer_shortens_the_turns() {
    let config = SimConfig {
        slip_fraction: 0.1,
        ..SimConfig::default()
    }
    .without_noise();
    let summary = full_plan(&config);
    // (The believed pose ends ≈ 5 mm from the plan: on the circle the wheels' 10 %
    // excess distance and the IMU's true turn disagree, and the cross-track term
    // absorbs it.)
    assert!(summary.plan_completed);
    // On wheel odometry alone the 540° of turns come out 0.49 rad short (test above).
    let error = wrap_angle(summary.true_end.yaw_rad - summary.planned_end.yaw_rad);
    assert!(error.abs() < 0.005, "true yaw off the plan by {error} rad");
}

#[test]
fn corridor_with_noise_holds_the_plan_line_on_the_imu_heading() {
    // 56 m at 0.3 m/s, default noise, seed 0. On wheel odometry alone the 0.15 %
    // left/right scale difference curved the true path ≈ 1 m after 16 m into a wall;
    // with the IMU's heading only its yaw drift (0.05°/√s) is left.
    let scene = scantwin_scenes::Scene::resolve("corridor").expect("built-in scene");
    let summary = common::simulate(&scene, &SimConfig::default()).1;
    assert!(summary.plan_completed, "{:?}", summary.true_end);
    let lateral = summary.true_end.y_m - summary.planned_end.y_m;
    assert!(
        lateral.abs() < 0.2,
        "true end {lateral} m off the plan line"
    );
}
