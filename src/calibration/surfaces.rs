//! The large planes of a calibration drive's cloud with the nominal and with the
//! calibrated mount: their normals against the scene's and their scatter.

use scantwin_core::calibrate::{CalibrationReport, PosedBeam};
use scantwin_core::frames::MountAngles;
use scantwin_core::planes::{
    ExtractionConfig, Plane, PointSet, RansacConfig, extract_planes, match_truth_planes,
};
use scantwin_core::truth::TruthPlane;

/// Half-width of the deviation histograms, m, and their bin width.
const HISTOGRAM_HALF_WIDTH_M: f64 = 0.05;
const HISTOGRAM_BIN_M: f64 = 0.005;
/// Most points of the circle's cloud the surface check fits planes to.
const SURFACE_POINTS: usize = 200_000;

/// A large plane of the circle's cloud with one mount: how it lies against the scene's
/// plane of the same name (when the recording carries truth) and how its inliers
/// scatter about it (the paper's Fig. 9).
#[derive(Debug, Clone, serde::Serialize)]
pub struct SurfaceFit {
    /// The scene plane it is (`ceiling`, `wall_x_min`, …), if the recording has truth.
    pub name: Option<String>,
    /// Unit normal of the fitted plane.
    pub normal: [f64; 3],
    /// Angle between the fitted and the true normal, rad.
    pub normal_deviation_rad: Option<f64>,
    /// Inliers (within the RANSAC threshold).
    pub inliers: usize,
    /// RMS of the inliers' distances to the fitted plane, m.
    pub rms_m: f64,
    /// Counts of the signed inlier distances in bins of `bin_m` from `-half_width_m`.
    pub histogram: Vec<usize>,
}

/// RANSAC planes of the circle's cloud with the nominal and with the calibrated mount.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SurfacesBeforeAfter {
    /// Histogram bin width, m.
    pub bin_m: f64,
    /// The histograms span `[-half_width_m, half_width_m)`.
    pub half_width_m: f64,
    /// With the nominal mount.
    pub nominal: Vec<SurfaceFit>,
    /// With the calibrated mount.
    pub calibrated: Vec<SurfaceFit>,
}

/// The large planes of the circle's cloud before and after calibration: how the
/// ceiling and the walls lie and scatter with the nominal and the calibrated mount.
pub(super) fn surfaces_before_after(
    truth_planes: &[TruthPlane],
    beams: &[PosedBeam],
    lever_arm_m: [f64; 3],
    report: &CalibrationReport,
) -> anyhow::Result<SurfacesBeforeAfter> {
    let fits = |angles: MountAngles| -> anyhow::Result<Vec<SurfaceFit>> {
        let rotation = *angles.rotation().matrix();
        let lever = nalgebra::Vector3::from(lever_arm_m);
        let stride = beams.len().div_ceil(SURFACE_POINTS).max(1);
        let points: Vec<[f64; 3]> = beams
            .iter()
            .step_by(stride)
            .map(|b| {
                let p = b.point_in_world(&rotation, &lever);
                [p.x, p.y, p.z]
            })
            .collect();
        let set = PointSet::from_points(&points)?;
        let config = ExtractionConfig {
            ransac: RansacConfig {
                threshold_m: HISTOGRAM_HALF_WIDTH_M,
                ..RansacConfig::default()
            },
            min_inliers: (points.len() / 50).max(100),
            max_planes: 8,
        };
        let planes = extract_planes(&set, &config)?;
        let names = match_truth_planes(&planes, truth_planes, 0.2, 0.3);
        let bins = (2.0 * HISTOGRAM_HALF_WIDTH_M / HISTOGRAM_BIN_M).round() as usize;
        Ok(planes
            .iter()
            .zip(names)
            .map(|(fit, name)| {
                let truth = name.map(|t| &truth_planes[t]);
                let mut histogram = vec![0; bins];
                for &i in &fit.inliers {
                    let d = fit.plane.signed_distance_m(set.point_m(i));
                    let bin = ((d + HISTOGRAM_HALF_WIDTH_M) / HISTOGRAM_BIN_M).floor();
                    if (0.0..bins as f64).contains(&bin) {
                        histogram[bin as usize] += 1;
                    }
                }
                SurfaceFit {
                    name: truth.map(|t| t.name.clone()),
                    normal: fit.plane.normal,
                    normal_deviation_rad: truth.and_then(|t| {
                        let named = Plane::from_normal_and_point(t.normal, [0.0; 3])?;
                        let angle = fit.plane.angle_to_rad(&named);
                        Some(angle.min(std::f64::consts::PI - angle))
                    }),
                    inliers: fit.inliers.len(),
                    rms_m: fit.rms_m,
                    histogram,
                }
            })
            .collect())
    };
    Ok(SurfacesBeforeAfter {
        bin_m: HISTOGRAM_BIN_M,
        half_width_m: HISTOGRAM_HALF_WIDTH_M,
        nominal: fits(MountAngles::default())?,
        calibrated: fits(report.angles())?,
    })
}
