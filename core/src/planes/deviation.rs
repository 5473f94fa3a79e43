//! [`inlier_deviations`]: how far each plane's inliers lie from it (paper Fig. 9).

use super::error::require_positive;
use super::{Plane, PlaneError, PointSet};

/// The signed distances `normal · p − offset_m` of the inliers of each of `planes`,
/// m: entry `k` holds those of `planes[k]`, in the order of the points of `set`.
///
/// A point is an inlier of the first plane in `planes` within `threshold_m` of it and of
/// no other, the way [`super::extract_planes`] assigns inliers: with the fitted planes
/// in extraction order and the set they were fitted on, entry `k` holds exactly the
/// deviations of fit `k`'s inliers. On another set (the cloud before downsampling, say)
/// it gives the deviations of that set's points from the same planes. The deviations
/// are computed in `f64` relative to the set's origin.
///
/// Errors: [`PlaneError::InvalidSetting`] for a threshold that is not positive.
///
/// ```
/// use scantwin_core::planes::{Plane, PointSet, inlier_deviations};
/// let floor = Plane::from_normal_and_point([0.0, 0.0, 1.0], [0.0; 3]).unwrap();
/// let low = Plane::from_normal_and_point([0.0, 0.0, 1.0], [0.0, 0.0, -0.4]).unwrap();
/// let set = PointSet::from_points(&[[0.0, 0.0, 0.25], [1.0, 0.0, -0.25], [0.0, 1.0, -0.5]])?;
/// // Within 0.3 m: the first two points belong to `floor` (the second is near `low`
/// // too, but `floor` comes first), the third to `low`.
/// let deviations = inlier_deviations(&set, &[floor, low], 0.3)?;
/// let mm: Vec<Vec<i64>> = deviations
///     .iter()
///     .map(|d| d.iter().map(|d| (d * 1e3).round() as i64).collect())
///     .collect();
/// assert_eq!(mm, vec![vec![250, -250], vec![-100]]);
/// # Ok::<(), scantwin_core::planes::PlaneError>(())
/// ```
pub fn inlier_deviations(
    set: &PointSet,
    planes: &[Plane],
    threshold_m: f64,
) -> Result<Vec<Vec<f64>>, PlaneError> {
    require_positive("threshold_m", threshold_m)?;
    let local: Vec<Plane> = planes
        .iter()
        .map(|p| p.relative_to(set.origin_m()))
        .collect();
    let mut deviations = vec![Vec::new(); planes.len()];
    for i in 0..set.len() {
        let p = set.local_point(i);
        let first = local.iter().enumerate().find_map(|(k, plane)| {
            let d = plane.signed_distance_m(p);
            (d.abs() <= threshold_m).then_some((k, d))
        });
        if let Some((k, d)) = first {
            deviations[k].push(d);
        }
    }
    Ok(deviations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planes::{ExtractionConfig, extract_planes};

    /// A floor and a wall, each with deterministic deviations of ±1 cm.
    fn corner() -> Vec<[f64; 3]> {
        let mut points = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let wobble = if (i + j) % 2 == 0 { 0.01 } else { -0.01 };
                let (a, b) = (f64::from(i) * 0.05, f64::from(j) * 0.05);
                points.push([a + 0.1, b, wobble]);
                points.push([wobble, b, a + 0.1]);
            }
        }
        points
    }

    #[test]
    fn with_the_extracted_planes_it_gives_each_fits_inliers() {
        let set = PointSet::from_points(&corner()).unwrap();
        let config = ExtractionConfig {
            min_inliers: 100,
            ..ExtractionConfig::default()
        };
        let fits = extract_planes(&set, &config).unwrap();
        assert_eq!(fits.len(), 2);
        let planes: Vec<Plane> = fits.iter().map(|f| f.plane).collect();
        let deviations = inlier_deviations(&set, &planes, config.ransac.threshold_m).unwrap();
        for (fit, deviations) in fits.iter().zip(&deviations) {
            assert_eq!(deviations.len(), fit.inliers.len());
            let rms =
                (deviations.iter().map(|d| d * d).sum::<f64>() / deviations.len() as f64).sqrt();
            assert!((rms - fit.rms_m).abs() < 1e-6, "{rms} vs {}", fit.rms_m);
            assert!(deviations.iter().all(|d| d.abs() <= 0.02));
        }
    }

    #[test]
    fn points_far_from_every_plane_are_left_out_and_the_threshold_is_checked() {
        let floor = Plane::from_normal_and_point([0.0, 0.0, 1.0], [0.0; 3]).unwrap();
        let set = PointSet::from_points(&[[0.0, 0.0, 0.01], [0.0, 0.0, 1.0]]).unwrap();
        let deviations = inlier_deviations(&set, &[floor], 0.05).unwrap();
        assert_eq!(deviations.len(), 1);
        assert_eq!(deviations[0].len(), 1);
        assert!((deviations[0][0] - 0.01).abs() < 1e-6); // f32 local coordinates
        assert!(inlier_deviations(&set, &[], 0.05).unwrap().is_empty());
        assert!(matches!(
            inlier_deviations(&set, &[floor], 0.0),
            Err(PlaneError::InvalidSetting { .. })
        ));
    }
}
