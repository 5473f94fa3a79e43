//! Longitudinal slip: a straight drive with slip `s` reads `(1 + s)` times the true
//! distance on the encoders (the shaft model of `slip.rs`); without slip the two agree
//! within the encoder error.
//!
//! Tolerances, from the model: quantisation is one count per wheel (0.14 mm, negligible
//! over 2 m); the physics wheel rolls within 0.2 % of the measured rolling radius
//! (measured: +0.1 % over 5 m); with noise on, each wheel's distance carries its per-run
//! scale error `e` (σ 1 %), which the summary reports, so the expectation is exact:
//! encoder / true = (1 + s) / (1 + ē).

mod common;

use scantwin_scenes::PlanSegment;
use scantwin_sim::{SimConfig, SimSummary};

/// Physics residual of the rolling radius, relative.
const PHYSICS_TOLERANCE: f64 = 0.003;

fn straight_drive(config: &SimConfig) -> SimSummary {
    // 2 m from the start: clear of the example's friction zone (x ≥ 4 m).
    let scene = common::example_with_plan(vec![PlanSegment::Straight {
        distance_m: 2.0,
        speed_mps: 0.2,
    }]);
    common::simulate(&scene, config).1
}

fn encoder_over_true(summary: &SimSummary) -> f64 {
    let [left, right] = summary.encoder_distance_m;
    (left + right) / 2.0 / summary.true_path_length_m
}

#[test]
fn slip_of_ten_percent_reads_ten_percent_more_on_the_encoders() {
    let config = SimConfig {
        slip_fraction: 0.1,
        ..SimConfig::default()
    }
    .without_noise();
    let summary = straight_drive(&config);
    let ratio = encoder_over_true(&summary);
    assert!(
        (ratio - 1.1).abs() < 1.1 * PHYSICS_TOLERANCE,
        "encoder/true = {ratio}"
    );
    // The robot believes it drove the plan; it truly drove 1/1.1 of it.
    assert!(
        (summary.odometry_end.x_m - 2.0).abs() < 0.002,
        "{:?}",
        summary.odometry_end
    );
    assert!(
        (summary.true_end.x_m - 2.0 / 1.1).abs() < 0.01,
        "{:?}",
        summary.true_end
    );
}

#[test]
fn without_slip_encoders_and_truth_agree() {
    let summary = straight_drive(&SimConfig::default().without_noise());
    let ratio = encoder_over_true(&summary);
    assert!(
        (ratio - 1.0).abs() < PHYSICS_TOLERANCE,
        "encoder/true = {ratio}"
    );
}

#[test]
fn noise_off_encoders_read_the_ground_advance_within_two_parts_in_ten_thousand() {
    // The calibrated rolling radius (`rolling.rs`) leaves the solver's creep only:
    // measured −2·10⁻⁵ here (it was −1.1·10⁻³ with the axle height as the radius).
    let summary = straight_drive(&SimConfig::default().without_noise());
    let ratio = encoder_over_true(&summary);
    assert!(
        (ratio - 1.0).abs() < 2e-4,
        "encoder/true − 1 = {:e}",
        ratio - 1.0
    );
    // Each wheel on its own too: the physics' left/right difference is calibrated, so
    // the controller holds the true heading (no 0.4 mrad/m drift).
    let [left, right] = summary.encoder_distance_m;
    assert!((left - right).abs() / summary.true_path_length_m < 2e-4);
    assert!(
        summary.true_end.yaw_rad.abs() < 0.5e-3,
        "{:?}",
        summary.true_end
    );
}

#[test]
fn with_noise_the_excess_is_slip_over_the_drawn_scale_error() {
    for (seed, slip) in [(3, 0.1), (4, 0.0)] {
        let config = SimConfig {
            seed,
            slip_fraction: slip,
            slip_events: scantwin_sim::SlipEvents {
                enabled: false,
                ..Default::default()
            },
            ..SimConfig::default()
        };
        let summary = straight_drive(&config);
        let [el, er] = summary.encoder_scale_errors;
        assert!(
            el != 0.0 && (el - er).abs() < 0.01,
            "scale errors {el}, {er}"
        );
        let expected = (1.0 + slip) / (1.0 + (el + er) / 2.0);
        let ratio = encoder_over_true(&summary);
        assert!(
            (ratio - expected).abs() < expected * PHYSICS_TOLERANCE,
            "seed {seed}: encoder/true = {ratio}, expected {expected}"
        );
        // And against the bare figure: within 3σ of the 1 % scale error.
        assert!((ratio - (1.0 + slip)).abs() < 0.03 * (1.0 + slip) + 0.003);
    }
}
