//! The entry point of the mount calibration.

use nalgebra::Vector3;

use super::{CalibrationConfig, CalibrationError, CalibrationReport, PosedBeam, View};

/// Estimates the mount angles from the beams of a drive that sees its surfaces from both
/// sides of the scan plane (a circle), each beam posed by the estimated trajectory.
pub fn calibrate_mount(
    beams: &[PosedBeam],
    lever_arm_m: [f64; 3],
    config: &CalibrationConfig,
) -> Result<CalibrationReport, CalibrationError> {
    let lever = Vector3::from(lever_arm_m);
    let (left, right): (Vec<PosedBeam>, Vec<PosedBeam>) =
        beams.iter().partition(|b| b.view() == View::Left);
    let needed = config.min_correspondences;
    if left.len() < needed || right.len() < needed {
        return Err(CalibrationError::TooFewBeams {
            left: left.len(),
            right: right.len(),
            needed,
        });
    }
    super::planar::calibrate_planes(beams, &lever, config).map_err(|err| {
        // Too little shared surface on a drive that never turned round: say that it is
        // the drive, and that no angle is determined.
        let turned_deg = heading_span_rad(beams).to_degrees();
        match err {
            CalibrationError::TooFewCorrespondences { .. } if turned_deg < 180.0 => {
                CalibrationError::Unturned { turned_deg }
            }
            other => other,
        }
    })
}

/// How far the heading ranges over the drive (unwrapped, in time order), rad.
fn heading_span_rad(beams: &[PosedBeam]) -> f64 {
    let mut order: Vec<&PosedBeam> = beams.iter().collect();
    order.sort_by_key(|b| b.stamp_ns);
    let mut previous: Option<f64> = None;
    let (mut heading, mut low, mut high) = (0.0_f64, 0.0_f64, 0.0_f64);
    for beam in order {
        let yaw = beam.world_from_base.rotation.euler_angles().2;
        if let Some(p) = previous {
            let step = (yaw - p + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            heading += step;
            low = low.min(heading);
            high = high.max(heading);
        }
        previous = Some(yaw);
    }
    high - low
}
