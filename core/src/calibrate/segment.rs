//! Segmentation for the planar-constraint cost: large planes by sequential RANSAC on a
//! subsample of the cloud (both views together), then every beam assigned to the plane
//! its ray hits.
//!
//! The assignment is built so that no choice depends on a single noisy range in a
//! one-sided way: for each plane the *predicted* range `ρ̂` (the ray cut with the
//! plane) depends only on the pose, the beam's direction and the model; a ray whose
//! predicted ranges on two planes are close is dropped whatever it measured; and the
//! measured range is kept when `|ρ − ρ̂| < gate · ρ̂`, a window symmetric about the model,
//! so zero-mean range noise stays zero-mean after selection.

use nalgebra::{Matrix3, Vector3};

use super::PosedBeam;
use crate::lsq::{Loss, mad_sigma};
use crate::planes::{
    ExtractionConfig, Iterations, Plane, PointSet, RansacConfig, extract_planes_with,
    fit_least_squares,
};
use crate::rng::SplitMix64;

/// `plane`'s signed distance of `p`, m.
fn distance(plane: &Plane, p: &Vector3<f64>) -> f64 {
    plane.normal_vector().dot(p) - plane.offset_m
}

/// Settings of the calibration's sequential RANSAC ([`ransac`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RansacSettings {
    /// Inlier distance, m.
    pub(crate) threshold_m: f64,
    /// Hypotheses per plane.
    pub(crate) hypotheses: usize,
    /// A plane needs at least this many inliers.
    pub(crate) min_inliers: usize,
    /// Most planes.
    pub(crate) max_planes: usize,
}

/// Large planes of `points` by the sequential RANSAC of [`crate::planes`]
/// ([`crate::planes::extract_planes`], samples from `rng`): per plane `hypotheses`
/// three-point hypotheses, the best refitted twice by least squares, its inliers removed,
/// repeated. Planes that come out twice (the two views of a surface before calibration)
/// are merged and refitted on the union of their inliers. Normals face the centroid of
/// `points`; points with a non-finite coordinate are left out. Empty when no plane has
/// `min_inliers`.
pub(crate) fn ransac(
    points: &[Vector3<f64>],
    settings: &RansacSettings,
    rng: &mut SplitMix64,
) -> Vec<Plane> {
    // Rays that met nothing (an infinite range) place no point.
    let world: Vec<[f64; 3]> = points
        .iter()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .map(|p| (*p).into())
        .collect();
    let Ok(set) = PointSet::from_points(&world) else {
        return Vec::new();
    };
    let config = ExtractionConfig {
        ransac: RansacConfig {
            threshold_m: settings.threshold_m,
            iterations: Iterations::Fixed {
                iterations: settings.hypotheses,
            },
            refits: 2,
            seed: 0,
        },
        min_inliers: settings.min_inliers.max(3),
        max_planes: settings.max_planes,
    };
    let Ok(fits) = extract_planes_with(&set, &config, rng) else {
        return Vec::new();
    };
    let toward = set.centroid_m();
    let t = settings.threshold_m;
    let mut planes: Vec<(Plane, Vec<usize>)> = Vec::new();
    for fit in fits {
        let plane = fit.plane;
        // An earlier plane of (nearly) the same normal and offset.
        let twin = planes.iter().position(|(p, _)| {
            let cos = Vector3::from(p.normal).dot(&Vector3::from(plane.normal));
            let offset = if cos < 0.0 {
                -plane.offset_m
            } else {
                plane.offset_m
            };
            cos.abs() > (5.0_f64).to_radians().cos() && (offset - p.offset_m).abs() < 2.0 * t
        });
        match twin {
            Some(k) => {
                let mut union = std::mem::take(&mut planes[k].1);
                union.extend(fit.inliers);
                union.sort_unstable();
                if let Some(merged) = fit_least_squares(&set, &union) {
                    planes[k].0 = merged.plane.facing(toward);
                }
                planes[k].1 = union;
            }
            None => planes.push((plane, fit.inliers)),
        }
    }
    planes.into_iter().map(|(p, _)| p).collect()
}

/// A beam assigned to a plane, with its noise scale from the model.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Assigned {
    /// Index into the beams.
    pub(crate) beam: usize,
    /// Index into the planes.
    pub(crate) plane: usize,
    /// The predicted range `ρ̂` (the ray cut with the plane) at the assignment, m: the
    /// scale of the range noise (a fraction of the range).
    pub(crate) range_m: f64,
    /// `|n · b|` at the assignment (cosine of the incidence).
    pub(crate) cos: f64,
}

/// Settings of [`assign`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct AssignSettings {
    /// Keep `|ρ − ρ̂| < gate · ρ̂`.
    pub(crate) gate: f64,
    /// Drop rays that meet their plane at a smaller |cos(incidence)|.
    pub(crate) min_incidence_cos: f64,
}

/// Huber weights on range residuals standardised by the noise model (a fraction of the
/// range): `u = (ρ − ρ̂) / ρ̂`, whose robust scale `s` (1.4826 × the median |u|) sets the
/// threshold `huber_threshold · s`; the weights are `huber(u) / ρ̂²`. Returns the weights
/// and `s`.
pub(crate) fn robust_range_weights(
    residuals: &[f64],
    assigned: &[Assigned],
    huber_threshold: f64,
) -> (Vec<f64>, f64) {
    let standardised: Vec<f64> = residuals
        .iter()
        .zip(assigned)
        .map(|(r, a)| r / a.range_m)
        .collect();
    let relative_sigma = mad_sigma(&standardised).max(1e-12);
    let huber = Loss::Huber {
        threshold: huber_threshold * relative_sigma,
    };
    let weights = standardised
        .iter()
        .zip(assigned)
        .map(|(u, a)| huber.weight(*u) / (a.range_m * a.range_m))
        .collect();
    (weights, relative_sigma)
}

/// Assigns each beam to the plane its ray hits (see the module's notes).
pub(crate) fn assign(
    beams: &[PosedBeam],
    rotation: &Matrix3<f64>,
    lever: &Vector3<f64>,
    planes: &[Plane],
    settings: &AssignSettings,
) -> Vec<Assigned> {
    let gate = settings.gate;
    let mut predicted = vec![f64::NAN; planes.len()];
    beams
        .iter()
        .enumerate()
        .filter_map(|(index, beam)| {
            let range = beam.point_in_lidar.coords.norm();
            if range <= 0.0 {
                return None;
            }
            let origin = beam.world_from_base * nalgebra::Point3::from(*lever);
            let dir =
                beam.world_from_base.rotation * (rotation * (beam.point_in_lidar.coords / range));
            for (rho, plane) in predicted.iter_mut().zip(planes) {
                let nb = plane.normal_vector().dot(&dir);
                *rho = if nb.abs() > 1e-9 {
                    -distance(plane, &origin.coords) / nb
                } else {
                    f64::NAN
                };
            }
            let (best, rho_hat) = predicted
                .iter()
                .enumerate()
                .filter(|(_, rho)| **rho > 0.0 && (range - **rho).abs() < gate * **rho)
                .min_by(|(_, a), (_, b)| {
                    ((range - **a).abs() / **a).total_cmp(&((range - **b).abs() / **b))
                })
                .map(|(k, rho)| (k, *rho))?;
            let ambiguous = predicted.iter().enumerate().any(|(k, rho)| {
                k != best && *rho > 0.0 && (rho - rho_hat).abs() < 2.5 * gate * rho.max(rho_hat)
            });
            let cos = planes[best].normal_vector().dot(&dir).abs();
            (!ambiguous && cos >= settings.min_incidence_cos).then_some(Assigned {
                beam: index,
                plane: best,
                range_m: rho_hat,
                cos,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    #[test]
    fn ransac_finds_the_floor_and_a_wall() {
        let mut rng = SplitMix64::new(3);
        let mut points = Vec::new();
        for i in 0..400 {
            let (u, v) = ((i % 20) as f64 * 0.1, (i / 20) as f64 * 0.1);
            points.push(Vector3::new(u, v, 0.0));
            points.push(Vector3::new(3.0, u, 0.2 + v));
        }
        let settings = RansacSettings {
            threshold_m: 0.02,
            hypotheses: 100,
            min_inliers: 50,
            max_planes: 5,
        };
        let planes = ransac(&points, &settings, &mut rng);
        assert_eq!(planes.len(), 2, "{planes:?}");
        // The RANSAC holds points as f32 relative to their mean: 0.1 µm at these
        // distances, so the fitted planes are exact to well within 1 µm.
        let floor = planes
            .iter()
            .any(|p| p.normal[2].abs() > 1.0 - 1e-9 && p.offset_m.abs() < 1e-6);
        let wall = planes
            .iter()
            .any(|p| p.normal[0].abs() > 1.0 - 1e-9 && (p.offset_m.abs() - 3.0).abs() < 1e-6);
        assert!(floor && wall, "{planes:?}");
    }

    #[test]
    fn two_views_of_one_surface_are_merged_into_one_plane() {
        // The floor as two views reconstructed under a wrong mount: level, and tilted
        // by 2.9° (rising 0.1 m over 2 m). RANSAC finds them as two planes (no plane
        // within 2 cm holds both); they share normal and offset within the twin
        // criterion, so they come back as one, fitted to both.
        let mut rng = SplitMix64::new(5);
        let mut points = Vec::new();
        for i in 0..400 {
            let (x, y) = ((i % 20) as f64 * 0.1, (i / 20) as f64 * 0.1);
            points.push(Vector3::new(x, y, 0.0));
            points.push(Vector3::new(x + 0.05, y + 0.05, 0.05 * (x + 0.05)));
        }
        let settings = RansacSettings {
            threshold_m: 0.02,
            hypotheses: 200,
            min_inliers: 50,
            max_planes: 5,
        };
        let world: Vec<[f64; 3]> = points.iter().map(|p| (*p).into()).collect();
        let config = ExtractionConfig {
            ransac: RansacConfig {
                threshold_m: 0.02,
                iterations: Iterations::Fixed { iterations: 200 },
                refits: 2,
                seed: 0,
            },
            min_inliers: 50,
            max_planes: 5,
        };
        let before_merge = extract_planes_with(
            &PointSet::from_points(&world).unwrap(),
            &config,
            &mut rng.clone(),
        )
        .unwrap();
        assert_eq!(before_merge.len(), 2, "{before_merge:?}");
        let planes = ransac(&points, &settings, &mut rng);
        assert_eq!(planes.len(), 1, "{planes:?}");
        // The union's least-squares plane lies between the two views.
        let tilt = planes[0].normal[2].abs().acos();
        assert!(tilt > 0.0 && tilt < 0.05, "{planes:?}");
    }

    #[test]
    fn assignment_keeps_a_symmetric_window_and_drops_corner_rays() {
        let floor = Plane {
            normal: [0.0, 0.0, 1.0],
            offset_m: 0.0,
        };
        let wall = Plane {
            normal: [1.0, 0.0, 0.0],
            offset_m: 2.0,
        };
        let lever = Vector3::new(0.0, 0.0, 2.0);
        let rotation = Matrix3::identity();
        // The lidar looks along its +y; a base yawed by −90° turns that to world +x.
        let pose = Isometry3::new(
            Vector3::zeros(),
            Vector3::z() * -std::f64::consts::FRAC_PI_2,
        );
        let beam = |range: f64, theta: f64| PosedBeam {
            world_from_base: pose,
            point_in_lidar: crate::frames::beam_point_in_lidar(range, theta),
            stamp_ns: 0,
        };
        // Horizontal ray: predicted 2 m on the wall; gate 10 %.
        let settings = AssignSettings {
            gate: 0.1,
            min_incidence_cos: 0.2,
        };
        let beams = [
            beam(2.19, 0.0),                          // inside the window
            beam(1.81, 0.0),                          // inside, the other side
            beam(2.21, 0.0),                          // outside
            beam(1.79, 0.0),                          // outside, the other side
            beam(2.83, -std::f64::consts::FRAC_PI_4), // the corner: both planes at 2.83 m
        ];
        let kept = assign(&beams, &rotation, &lever, &[floor, wall], &settings);
        let kept: Vec<usize> = kept.iter().map(|a| a.beam).collect();
        assert_eq!(kept, vec![0, 1]);
    }
}
