//! The trajectory fitted to the room's planes: the last stage of the refinement that
//! `map` runs by default.
//!
//! Submap registration corrects positions where the drive revisits a place, but a
//! push-broom scan of a wall parallel to the path says little about the heading at any
//! one instant, and the heading error the IMU's drifting yaw leaves in the filter
//! (several mrad) turns into centimetres at the far wall. Over a whole drive, though,
//! every beam that hits one of the room's large planes must land on it. This stage
//! solves the calibration's joint problem ([`crate::calibrate`]'s trajectory
//! correction) with the mount held: the planes, and a heading and distance-scale
//! correction piecewise linear in time, the path re-integrated along the corrected
//! heading, so a heading error shows up as the sideways drift it causes against a
//! wall.
//!
//! The distance scale is free within the physics' prior. Along a loop the side walls
//! keep their offset from the path whatever its length, but each end wall is seen
//! densely from the short leg beside it and again, sparsely, from the far end of the
//! room: those far views tie the two short legs together through the walls, so the
//! along-track distance between them, and with it the scale, is observed. Where no far
//! wall is in view (a corridor longer than the lidar's range) it is not; the fit then
//! says so ([`ScaleEstimate::observed`]) and holds the scale at the estimator's, since a
//! weakly observed scale is moved by whatever small bias the planes carry.
//!
//! Each round segments the planes (RANSAC) in the cloud placed with the current
//! trajectory, assigns beams to them, solves, and starts the next round from the
//! corrected trajectory with a gate narrowed to the residuals' robust spread.
//!
//! [`plane_consistency`] measures how well any trajectory's cloud agrees with its own
//! large planes, so that `map` can keep the estimator's trajectory when a refinement
//! would make the cloud less consistent.

use nalgebra::{Matrix3, Point3, Vector2, Vector3};
use serde::Serialize;

use crate::calibrate::PosedBeam;
use crate::calibrate::segment::{
    AssignSettings, RansacSettings, assign, ransac, robust_range_weights,
};
use crate::frames::{LidarMount, wrap_angle};
use crate::lsq::mad_sigma;
use crate::planar_constraint::{DriftPrior, DriftProblem, TrajectoryBasis};
use crate::planes::{Plane, fit_plane};
use crate::rng::SplitMix64;
use crate::trajectory::{StampedPoint, StampedPose, Trajectory};

/// Settings of [`fit_to_planes`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFitConfig {
    /// Heading and scale knots this far apart, s...
    pub knot_s: f64,
    /// ...or, on a drive longer than `max_knots` spacings, evenly spaced `max_knots`:
    /// every beam's row of the normal equations is dense in the knots before it (the
    /// path integrates the heading), so the fit costs the square of the knots per beam.
    /// A long drive's loop closures (the pose graph before this stage) hold its heading
    /// between the wider knots.
    pub max_knots: usize,
    /// Beams used in the fit (an even subsample of the cloud).
    pub max_beams: usize,
    /// Points the RANSAC segmentation runs on.
    pub ransac_points: usize,
    /// RANSAC hypotheses per plane.
    pub ransac_hypotheses: usize,
    /// RANSAC inlier distance, m.
    pub ransac_threshold_m: f64,
    /// A plane needs this fraction of the RANSAC points.
    pub min_plane_fraction: f64,
    /// Most planes.
    pub max_planes: usize,
    /// First round's assignment gate, as a fraction of the predicted range.
    pub initial_gate: f64,
    /// The gate never narrows below this fraction.
    pub min_gate: f64,
    /// Later gates: this many robust σ of the relative range residual.
    pub gate_sigmas: f64,
    /// Rays meeting their plane at a smaller |cos(incidence)| are not used.
    pub min_incidence_cos: f64,
    /// Huber threshold, in robust σ of the relative range residual.
    pub huber_threshold: f64,
    /// Prior σ of the heading correction's random walk, rad/√s: the rate the
    /// estimator's heading error wanders at, which is the IMU's yaw drift (the HI219
    /// has no magnetometer fix indoors: 0.05°/√s).
    pub heading_walk_rad_per_sqrt_s: f64,
    /// Prior σ of the distance scale correction at the start: what the estimator's
    /// odometry scale may be off by, 2 % (the EKF learns k from the turns only to
    /// ≈ 1.7 % a turn; calibrated wheels are closer, but the floor's slip is not the
    /// calibration floor's).
    pub scale_sigma: f64,
    /// Prior σ of the scale correction's random walk, 1/√s: the EKF's own figure for
    /// how the floor and the load move the scale, 10⁻³ per √m, at the 0.1 m/s a drive
    /// averages with its turns and stops.
    pub scale_walk_per_sqrt_s: f64,
    /// The scale counts as observed when the walls bring its σ (the drive's mean
    /// correction) below this fraction of [`Self::scale_sigma`]; otherwise it is held.
    pub scale_observed_fraction: f64,
    /// Whether the scale is free at all. The correction's scale (a constant with a
    /// slow walk) is the error of an estimator whose odometry scale is fixed (the
    /// calibrated wheels). An EKF that learns k at each turn jumps by up to its σ there
    /// (≈ 1.7 % a turn), which no slow walk follows: one leg's scale, seen by the walls,
    /// says nothing of the next, and is better left to the filter.
    pub free_scale: bool,
    /// Rounds of (segment, assign, solve).
    pub rounds: usize,
    /// Most Levenberg–Marquardt steps per round.
    pub steps: usize,
    /// A round whose correction moves no pose more than this (m, and rad at 1 m)
    /// ends the fit.
    pub tolerance: f64,
    /// Fewest assigned beams for a fit.
    pub min_assigned: usize,
    /// RANSAC seed.
    pub seed: u64,
}

impl Default for PlaneFitConfig {
    fn default() -> Self {
        Self {
            knot_s: 4.0,
            max_knots: 64,
            max_beams: 150_000,
            ransac_points: 30_000,
            ransac_hypotheses: 300,
            ransac_threshold_m: 0.05,
            min_plane_fraction: 0.02,
            max_planes: 12,
            initial_gate: 0.08,
            min_gate: 0.02,
            gate_sigmas: 2.5,
            min_incidence_cos: 0.2,
            huber_threshold: 1.345,
            heading_walk_rad_per_sqrt_s: 0.05_f64.to_radians(),
            scale_sigma: 0.02,
            scale_walk_per_sqrt_s: 3e-4,
            scale_observed_fraction: 0.5,
            free_scale: true,
            rounds: 6,
            steps: 10,
            tolerance: 5e-4,
            min_assigned: 1000,
            seed: 0x91a_4e5f,
        }
    }
}

/// What [`fit_to_planes`] did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlaneFitReport {
    /// Rounds run.
    pub rounds: usize,
    /// Planes of the last round.
    pub planes: usize,
    /// Beams assigned to them in the last round.
    pub assigned_beams: usize,
    /// Heading and scale knots.
    pub knots: usize,
    /// RMS range residual of the beams the first round assigned (gate
    /// [`PlaneFitConfig::initial_gate`]), before its solve, m.
    pub rms_before_m: f64,
    /// RMS range residual of the beams the last round assigned (a gate narrowed to the
    /// residuals' spread, so not the same beams), after its solve, m.
    pub rms_after_m: f64,
    /// Largest position correction of a pose, m.
    pub max_position_correction_m: f64,
    /// Largest heading correction of a pose, rad.
    pub max_heading_correction_rad: f64,
    /// Whether the last round moved the trajectory less than the tolerance.
    pub converged: bool,
    /// The distance scale the walls observed, or why it was held.
    pub scale: ScaleEstimate,
}

/// The drive's distance scale correction as the planes determine it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScaleEstimate {
    /// Whether the fit could correct the scale at all ([`PlaneFitConfig::free_scale`]).
    pub free: bool,
    /// The mean correction over the drive (0.001: the estimator's distances were
    /// 0.1 % short); 0 when held.
    pub correction: f64,
    /// Its σ from the fit's covariance (the planes marginalised), when free; with the
    /// scale held, the σ it would have had, which is what made it held.
    pub sigma: f64,
    /// Whether the walls determined it ([`PlaneFitConfig::scale_observed_fraction`])
    /// and their two directions agreed on it ([`ScaleCrossCheck`]): otherwise (no far
    /// wall in any view, a corridor longer than the lidar's range; or surfaces before
    /// the walls that bias one direction's far views) the scale was held at the
    /// estimator's.
    pub observed: bool,
    /// The scale told by each direction of wall alone.
    pub cross_check: Option<ScaleCrossCheck>,
}

/// The scale solved from the walls facing x alone and from those facing y alone
/// (`[correction, σ]`, `None` where one direction does not observe it). Each end wall
/// observes the scale through its far views; the side walls through the legs across
/// the room, seen from both of the long legs. A surface standing in front of a wall
/// (furniture against it) biases one direction's far views, and then the two disagree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScaleCrossCheck {
    /// From the walls whose normal is nearer the x axis.
    pub x_facing: Option<[f64; 2]>,
    /// From the walls whose normal is nearer the y axis.
    pub y_facing: Option<[f64; 2]>,
}

impl ScaleCrossCheck {
    /// Whether the two agree within three σ of their difference (the two solves share
    /// the heading correction, so this treats them as independent: a lenient test);
    /// true when fewer than two directions observe the scale.
    pub fn agrees(&self) -> bool {
        match (self.x_facing, self.y_facing) {
            (Some([a, sa]), Some([b, sb])) => (a - b).abs() <= 3.0 * sa.hypot(sb),
            _ => true,
        }
    }
}

/// Scale σ of a held scale correction: the estimator's distances as they are.
const HELD_SCALE_SIGMA: f64 = 1e-6;

/// Why [`fit_to_planes`] left the trajectory as it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneFitSkipped {
    /// The drive is shorter than two knot intervals.
    TooShort,
    /// Fewer beams fell on large planes than [`PlaneFitConfig::min_assigned`].
    TooFewOnPlanes,
}

/// The fit's beams from `points` (an even subsample of at most `max_beams`, each in
/// the lidar frame of its pose in `trajectory`).
fn posed_beams(
    trajectory: &Trajectory,
    points: &[StampedPoint],
    mount: &LidarMount,
    max_beams: usize,
) -> Vec<PosedBeam> {
    let rotation: Matrix3<f64> = *mount.angles.rotation().matrix();
    let lever = mount.lever_arm();
    let step = points.len().div_ceil(max_beams.max(1)).max(1);
    let mut cursor = trajectory.cursor();
    points
        .iter()
        .step_by(step)
        .filter_map(|p| {
            let world_from_base = cursor.pose_at(p.stamp_ns)?.world_from_base();
            let in_base = world_from_base.inverse_transform_point(&Point3::from(p.position_m));
            Some(PosedBeam {
                world_from_base,
                point_in_lidar: Point3::from(rotation.transpose() * (in_base.coords - lever)),
                stamp_ns: p.stamp_ns,
            })
        })
        .collect()
}

fn trajectory_of(poses: &[StampedPose]) -> Trajectory {
    let mut trajectory = Trajectory::new();
    for pose in poses {
        trajectory.push(*pose);
    }
    trajectory
}

/// How consistent the cloud of `points` (world positions placed with `poses`) is with
/// its own large planes: the robust σ (MAD) of the beams' range residuals, relative to
/// the range, against the planes segmented from it, each beam assigned within
/// [`PlaneFitConfig::initial_gate`]. A drift smears each wall into a thicker sheet and
/// raises it; `None` when too few beams fall on planes to tell.
pub fn plane_consistency(
    poses: &[StampedPose],
    points: &[StampedPoint],
    mount: &LidarMount,
    config: &PlaneFitConfig,
) -> Option<f64> {
    let trajectory = trajectory_of(poses);
    let beams = posed_beams(&trajectory, points, mount, config.max_beams);
    let rotation: Matrix3<f64> = *mount.angles.rotation().matrix();
    let lever = mount.lever_arm();
    let mut rng = SplitMix64::new(config.seed);
    let planes = segment(&beams, &rotation, &lever, config, &mut rng);
    let settings = AssignSettings {
        gate: config.initial_gate,
        min_incidence_cos: config.min_incidence_cos,
    };
    let assigned = assign(&beams, &rotation, &lever, &planes, &settings);
    if assigned.len() < config.min_assigned {
        return None;
    }
    // Each plane refitted to its beams (least squares), so the measure is the cloud's
    // and not the RANSAC sample's.
    let world: Vec<[f64; 3]> = assigned
        .iter()
        .map(|a| {
            beams[a.beam]
                .point_in_world(&rotation, &lever)
                .coords
                .into()
        })
        .collect();
    let refitted: Vec<Option<Plane>> = (0..planes.len())
        .map(|k| {
            let members = assigned.iter().zip(&world).filter(|(a, _)| a.plane == k);
            fit_plane(members.map(|(_, p)| *p)).map(|fit| fit.plane)
        })
        .collect();
    let relative: Vec<f64> = assigned
        .iter()
        .zip(&world)
        .filter_map(|(a, p)| {
            let plane = refitted[a.plane].as_ref()?;
            Some(plane.signed_distance_m(*p) / (a.cos.max(config.min_incidence_cos) * a.range_m))
        })
        .collect();
    Some(mad_sigma(&relative))
}

/// Fits `poses` (time order) to the large planes of `points` (world positions placed
/// with `poses`, with their beam times) under `mount`; returns the corrected poses
/// (same stamps, roll and pitch kept) and the report.
pub fn fit_to_planes(
    poses: &[StampedPose],
    points: &[StampedPoint],
    mount: &LidarMount,
    config: &PlaneFitConfig,
) -> Result<(Vec<StampedPose>, PlaneFitReport), PlaneFitSkipped> {
    let trajectory = trajectory_of(poses);
    let rotation: Matrix3<f64> = *mount.angles.rotation().matrix();
    let lever = mount.lever_arm();
    // The fit's beams first, then one zero-range beam per pose: the basis integrates
    // the path through all of them and corrects the poses as it corrects the beams.
    let mut beams = posed_beams(&trajectory, points, mount, config.max_beams);
    let fit_beams = beams.len();
    beams.extend(poses.iter().map(|p| PosedBeam {
        world_from_base: p.pose.world_from_base(),
        point_in_lidar: Point3::origin(),
        stamp_ns: p.stamp_ns,
    }));

    let mut rng = SplitMix64::new(config.seed);
    let mut gate = config.initial_gate;
    let mut report = PlaneFitReport {
        rounds: 0,
        planes: 0,
        assigned_beams: 0,
        knots: 0,
        rms_before_m: f64::NAN,
        rms_after_m: f64::NAN,
        max_position_correction_m: 0.0,
        max_heading_correction_rad: 0.0,
        converged: false,
        scale: ScaleEstimate {
            free: config.free_scale,
            correction: 0.0,
            sigma: config.scale_sigma,
            observed: false,
            cross_check: None,
        },
    };
    // One basis over the input trajectory and one correction `q` that every round
    // refines, so the priors hold the total correction, not each round's increment.
    let (t0, t1) = beams.iter().fold((i64::MAX, i64::MIN), |(lo, hi), b| {
        (lo.min(b.stamp_ns), hi.max(b.stamp_ns))
    });
    let span_s = t1.saturating_sub(t0) as f64 * 1e-9;
    let spacing_s = config
        .knot_s
        .max(span_s / config.max_knots.saturating_sub(2).max(1) as f64);
    let basis =
        TrajectoryBasis::with_path(&beams, spacing_s, false).ok_or(PlaneFitSkipped::TooShort)?;
    let scale_indices = basis.scale_indices();
    let mut q = vec![0.0; basis.parameters()];
    let mut previous: Vec<(Vector2<f64>, f64)> = (fit_beams..beams.len())
        .map(|i| basis.corrected_position(i, &q))
        .collect();
    // Whether the walls were found not to observe the scale: held from then on.
    let mut scale_held = !config.free_scale;
    let mut scale_check = None;
    for round in 0..config.rounds.max(1) {
        let current = DriftProblem::corrected(&basis, &beams[..fit_beams], &q);
        let planes = segment(&current, &rotation, &lever, config, &mut rng);
        let settings = AssignSettings {
            gate,
            min_incidence_cos: config.min_incidence_cos,
        };
        let assigned = assign(&current, &rotation, &lever, &planes, &settings);
        if assigned.len() < config.min_assigned {
            if round == 0 {
                return Err(PlaneFitSkipped::TooFewOnPlanes);
            }
            break;
        }
        let prior = |held: bool| DriftPrior {
            scale_sigma: if held {
                HELD_SCALE_SIGMA
            } else {
                config.scale_sigma
            },
            scale_step_sigma: if held {
                HELD_SCALE_SIGMA
            } else {
                config.scale_walk_per_sqrt_s * basis.spacing_s.sqrt()
            },
            step_sigma_rad: config.heading_walk_rad_per_sqrt_s * basis.spacing_s.sqrt(),
            rate_sigma_rad_per_s: f64::INFINITY,
            fix_angles: true,
        };
        let ones = vec![1.0; assigned.len()];
        let unweighted = DriftProblem::new(
            &beams,
            &basis,
            &assigned,
            &ones,
            lever,
            mount.angles,
            &q,
            &planes,
            prior(scale_held),
        );
        let residuals = unweighted.raw_residuals();
        let (weights, sigma) = robust_range_weights(&residuals, &assigned, config.huber_threshold);
        if round == 0 {
            report.rms_before_m = rms(&residuals);
        }
        let solve = |q: &[f64], held: bool| {
            let mut problem = DriftProblem::new(
                &beams,
                &basis,
                &assigned,
                &weights,
                lever,
                mount.angles,
                q,
                &planes,
                prior(held),
            );
            problem.solve(config.steps, 0.0);
            let scale = (!held).then(|| mean_scale(&problem, &scale_indices));
            (problem.q(), rms(&problem.raw_residuals()), scale)
        };
        let (mut solved, mut rms_after, scale) = solve(&q, scale_held);
        if let Some(Some(scale)) = scale {
            report.scale = scale;
            let observed = scale.sigma <= config.scale_observed_fraction * config.scale_sigma;
            // Once, on the second round's narrower gate: do the two directions of wall
            // tell the same scale?
            let cross_check = (observed && round == 1.min(config.rounds.max(1) - 1)).then(|| {
                let group = |x_facing: bool| -> Vec<usize> {
                    (0..assigned.len())
                        .filter(|&i| {
                            let n = planes[assigned[i].plane].normal_vector();
                            n.z.abs() < 0.5 && (n.x.abs() >= n.y.abs()) == x_facing
                        })
                        .collect()
                };
                let part = |members: Vec<usize>| {
                    let subset: Vec<_> = members.iter().map(|&i| assigned[i]).collect();
                    let subset_weights: Vec<f64> = members.iter().map(|&i| weights[i]).collect();
                    let mut problem = DriftProblem::new(
                        &beams,
                        &basis,
                        &subset,
                        &subset_weights,
                        lever,
                        mount.angles,
                        &solved,
                        &planes,
                        prior(false),
                    );
                    problem.solve(config.steps, 0.0);
                    mean_scale(&problem, &scale_indices)
                        .map(|s| [s.correction, s.sigma])
                        .filter(|[_, sigma]| {
                            *sigma <= config.scale_observed_fraction * config.scale_sigma
                        })
                };
                ScaleCrossCheck {
                    x_facing: part(group(true)),
                    y_facing: part(group(false)),
                }
            });
            if cross_check.is_some() {
                scale_check = cross_check;
            }
            report.scale.cross_check = scale_check;
            let disagree = report.scale.cross_check.is_some_and(|c| !c.agrees());
            if !observed || disagree {
                // Not observed: solve again from the scale as the estimator had it.
                report.scale = ScaleEstimate {
                    correction: 0.0,
                    observed: false,
                    ..report.scale
                };
                scale_held = true;
                let mut restart = q.clone();
                for &k in &scale_indices {
                    restart[k] = 0.0;
                }
                (solved, rms_after, _) = solve(&restart, true);
            } else {
                report.scale.observed = true;
            }
        }
        q = solved;
        report.rms_after_m = rms_after;
        report.rounds = round + 1;
        report.planes = planes.len();
        report.assigned_beams = assigned.len();
        report.knots = basis.knot_headings(&q).len();
        // How far this round moved the poses (m, and the heading in rad at 1 m).
        let mut moved: f64 = 0.0;
        for (slot, i) in (fit_beams..beams.len()).enumerate() {
            let now = basis.corrected_position(i, &q);
            let (was, was_heading) = previous[slot];
            moved = moved.max((now.0 - was).norm().max((now.1 - was_heading).abs()));
            previous[slot] = now;
        }
        gate = (config.gate_sigmas * sigma).clamp(config.min_gate, config.initial_gate);
        if moved < config.tolerance {
            report.converged = true;
            break;
        }
    }
    let corrected_beams = DriftProblem::corrected(&basis, &beams, &q);
    let corrected: Vec<StampedPose> = poses
        .iter()
        .zip(&corrected_beams[fit_beams..])
        .map(|(p, b)| {
            let t = b.world_from_base.translation.vector;
            let yaw = b.world_from_base.rotation.euler_angles().2;
            let heading_change = wrap_angle(yaw - p.pose.yaw_rad);
            report.max_heading_correction_rad =
                report.max_heading_correction_rad.max(heading_change.abs());
            report.max_position_correction_m = report
                .max_position_correction_m
                .max((t.x - p.pose.x_m).hypot(t.y - p.pose.y_m));
            StampedPose {
                pose: crate::frames::PlanarPose {
                    x_m: t.x,
                    y_m: t.y,
                    yaw_rad: wrap_angle(p.pose.yaw_rad + heading_change),
                    ..p.pose
                },
                ..*p
            }
        })
        .collect();
    Ok((corrected, report))
}

/// The mean of the knots' scale corrections and its σ from the solved problem's
/// covariance; `None` when the covariance is singular.
fn mean_scale(problem: &DriftProblem<'_>, scale_indices: &[usize]) -> Option<ScaleEstimate> {
    let covariance = problem.correction_covariance()?;
    let q = problem.q();
    let n = scale_indices.len() as f64;
    let correction = scale_indices.iter().map(|&k| q[k]).sum::<f64>() / n;
    let variance = scale_indices
        .iter()
        .flat_map(|&a| scale_indices.iter().map(move |&b| (a, b)))
        .map(|(a, b)| covariance[(a, b)])
        .sum::<f64>()
        / (n * n);
    Some(ScaleEstimate {
        free: true,
        correction,
        sigma: variance.max(0.0).sqrt(),
        observed: true,
        cross_check: None,
    })
}

/// Large planes of the cloud of `beams`.
fn segment(
    beams: &[PosedBeam],
    rotation: &Matrix3<f64>,
    lever: &Vector3<f64>,
    config: &PlaneFitConfig,
    rng: &mut SplitMix64,
) -> Vec<Plane> {
    let step = beams.len().div_ceil(config.ransac_points.max(1)).max(1);
    let points: Vec<Vector3<f64>> = beams
        .iter()
        .step_by(step)
        .map(|b| b.point_in_world(rotation, lever).coords)
        .collect();
    let settings = RansacSettings {
        threshold_m: config.ransac_threshold_m,
        hypotheses: config.ransac_hypotheses,
        min_inliers: ((config.min_plane_fraction * points.len() as f64).ceil() as usize).max(3),
        max_planes: config.max_planes,
    };
    ransac(&points, &settings, rng)
}

fn rms(values: &[f64]) -> f64 {
    (values.iter().map(|v| v * v).sum::<f64>() / values.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{MountAngles, PlanarPose, wrap_angle};
    use nalgebra::Isometry3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The lidar's range noise, a fraction of the range (the X4's figure).
    const RANGE_SIGMA: f64 = 0.01;

    /// A box room (`max`: its far corner from the origin), a loop 1 m inside its walls,
    /// and the lidar's longest range.
    struct Room {
        max: [f64; 3],
        range_max_m: f64,
    }

    impl Room {
        /// Distance from `origin` (inside the room) along unit `dir` to the room's box;
        /// `None` beyond the lidar's range.
        fn hit_distance(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<f64> {
            let range = (0..3)
                .filter(|&k| dir[k].abs() > 1e-12)
                .map(|k| {
                    let wall = if dir[k] > 0.0 { self.max[k] } else { 0.0 };
                    (wall - origin[k]) / dir[k]
                })
                .fold(f64::INFINITY, f64::min);
            (range <= self.range_max_m).then_some(range)
        }

        /// A loop 1 m inside the walls at 0.3 m/s, turning in place at 0.5 rad/s at the
        /// corners, sampled every 10 ms: `(stamp, x, y, heading)`.
        fn true_loop(&self) -> Vec<(i64, f64, f64, f64)> {
            let (long, short) = (self.max[0] - 2.0, self.max[1] - 2.0);
            drive(
                &[long, short, long, short],
                std::f64::consts::FRAC_PI_2,
                1.0,
            )
        }

        /// Along the room's middle 1 m from one end wall to 1 m from the other, a turn
        /// in place and back, as [`Self::true_loop`] drives.
        fn out_and_back(&self) -> Vec<(i64, f64, f64, f64)> {
            let long = self.max[0] - 2.0;
            drive(&[long, long], std::f64::consts::PI, 0.5 * self.max[1])
        }
    }

    /// Straights of `sides` metres from (1, `y0`) along +x, each followed by a turn in
    /// place of `turn_rad`, at 0.3 m/s and 0.5 rad/s, sampled every 10 ms.
    fn drive(sides: &[f64], turn_rad: f64, y0: f64) -> Vec<(i64, f64, f64, f64)> {
        {
            let (dt, v, w) = (0.01, 0.3, 0.5);
            let mut plan = Vec::new();
            for side in sides {
                plan.push((side / v, v, 0.0));
                plan.push((turn_rad / w, 0.0, w));
            }
            let (mut x, mut y, mut th, mut t) = (1.0, y0, 0.0, 0.0);
            let mut out = vec![(0, x, y, th)];
            for (duration, v, w) in plan {
                for _ in 0..(duration / dt).round() as usize {
                    x += v * dt * (th + 0.5 * w * dt).cos();
                    y += v * dt * (th + 0.5 * w * dt).sin();
                    th += w * dt;
                    t += dt;
                    out.push(((t * 1e9).round() as i64, x, y, th));
                }
            }
            out
        }
    }

    fn stamped(samples: &[(i64, f64, f64, f64)]) -> Vec<StampedPose> {
        samples
            .iter()
            .map(|&(t, x, y, th)| StampedPose::exact(t, PlanarPose::new(x, y, th)))
            .collect()
    }

    /// The estimator's trajectory: the true loop with its heading drifting by
    /// `drift(stamp)` and its distances `1 + scale_error` times the true ones, the path
    /// integrated along them.
    fn estimated(
        truth: &[(i64, f64, f64, f64)],
        drift: impl Fn(i64) -> f64,
        scale_error: f64,
    ) -> Vec<(i64, f64, f64, f64)> {
        let mut estimated = vec![truth[0]];
        for pair in truth.windows(2) {
            let ((t0, x0, y0, _), (t1, x1, y1, th1)) = (pair[0], pair[1]);
            let &(_, ex, ey, _) = estimated.last().unwrap();
            let (sin, cos) = (0.5 * (drift(t0) + drift(t1))).sin_cos();
            let (dx, dy) = (
                (x1 - x0) * (1.0 + scale_error),
                (y1 - y0) * (1.0 + scale_error),
            );
            estimated.push((
                t1,
                ex + cos * dx - sin * dy,
                ey + sin * dx + cos * dy,
                th1 + drift(t1),
            ));
        }
        estimated
    }

    /// A 7 Hz scan of 180 beams over the whole circle, each at its own time, cast from
    /// the true poses and placed with the estimated ones as the mapper places them.
    fn scan_points(
        room: &Room,
        truth: &[StampedPose],
        estimated: &[StampedPose],
        mount: &LidarMount,
    ) -> Vec<StampedPoint> {
        let rotation: Matrix3<f64> = *mount.angles.rotation().matrix();
        let lever = mount.lever_arm();
        let (mut true_trajectory, mut estimated_trajectory) =
            (Trajectory::new(), Trajectory::new());
        for (t, e) in truth.iter().zip(estimated) {
            true_trajectory.push(*t);
            estimated_trajectory.push(*e);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let end_ns = truth.last().unwrap().stamp_ns;
        let mut points = Vec::new();
        let (scan_ns, beams) = (1e9 / 7.0, 180);
        for scan in 0.. {
            let start = (scan as f64 * scan_ns) as i64;
            if start + scan_ns as i64 >= end_ns {
                break;
            }
            for i in 0..beams {
                let stamp_ns = start + (i as f64 * scan_ns / beams as f64) as i64;
                let angle = std::f64::consts::TAU * i as f64 / beams as f64;
                let direction_in_base = rotation * Vector3::new(0.0, angle.cos(), angle.sin());
                let world_from_true: Isometry3<f64> =
                    true_trajectory.pose_at(stamp_ns).unwrap().world_from_base();
                let origin = world_from_true * Point3::from(lever);
                // Box–Muller.
                let (u, v): (f64, f64) = (rng.random(), rng.random());
                let Some(range) = room.hit_distance(
                    &origin.coords,
                    &(world_from_true.rotation * direction_in_base),
                ) else {
                    continue;
                };
                let noise = (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos();
                let range = range * (1.0 + RANGE_SIGMA * noise);
                let in_base = Point3::from(lever + direction_in_base * range);
                let p = estimated_trajectory
                    .pose_at(stamp_ns)
                    .unwrap()
                    .world_from_base()
                    * in_base;
                points.push(StampedPoint {
                    position_m: [p.x, p.y, p.z],
                    stamp_ns,
                });
            }
        }
        points
    }

    /// Position and heading RMS of `poses` against `truth`.
    fn error(poses: &[StampedPose], truth: &[StampedPose]) -> (f64, f64) {
        let n = poses.len() as f64;
        let (mut position, mut heading) = (0.0, 0.0);
        for (p, t) in poses.iter().zip(truth) {
            position += (p.pose.x_m - t.pose.x_m).powi(2) + (p.pose.y_m - t.pose.y_m).powi(2);
            heading += wrap_angle(p.pose.yaw_rad - t.pose.yaw_rad).powi(2);
        }
        ((position / n).sqrt(), (heading / n).sqrt())
    }

    fn mount() -> LidarMount {
        LidarMount::new(MountAngles::default(), [0.15, 0.0, 0.3])
    }

    #[test]
    fn a_drifting_heading_is_pulled_back_onto_the_walls() {
        let room = Room {
            max: [10.0, 6.0, 2.5],
            range_max_m: 12.0,
        };
        let truth = room.true_loop();
        // The estimator's heading drifts by up to 6 mrad (as the IMU's yaw does), and
        // its path is integrated along that heading, so the positions drift too.
        let drift =
            |stamp_ns: i64| 0.006 * (std::f64::consts::TAU * stamp_ns as f64 * 1e-9 / 50.0).sin();
        let (truth, estimated) = (stamped(&truth), stamped(&estimated(&truth, drift, 0.0)));
        let points = scan_points(&room, &truth, &estimated, &mount());
        let (fitted, report) =
            fit_to_planes(&estimated, &points, &mount(), &PlaneFitConfig::default()).unwrap();
        let (before, after) = (error(&estimated, &truth), error(&fitted, &truth));
        println!("{report:?}\nbefore {before:?}, after {after:?}");
        assert_eq!(report.planes, 6, "the room's four walls, floor and ceiling");
        // ~140 k beams at 1 % of a few metres: each knot's heading is known to a
        // fraction of a mrad, far below the 4.2 mrad RMS injected.
        assert!(
            after.1 < before.1 / 4.0,
            "heading RMS {before:?} -> {after:?}"
        );
        assert!(
            after.0 < before.0 / 2.0,
            "position RMS {before:?} -> {after:?}"
        );
    }

    #[test]
    fn the_far_walls_observe_the_distance_scale() {
        let room = Room {
            max: [10.0, 6.0, 2.5],
            range_max_m: 12.0,
        };
        let truth = room.true_loop();
        // Distances 0.4 % long: 32 mm over each 8 m leg.
        let scale_error = 0.004;
        let (truth, estimated) = (
            stamped(&truth),
            stamped(&estimated(&truth, |_| 0.0, scale_error)),
        );
        let points = scan_points(&room, &truth, &estimated, &mount());
        let (fitted, report) =
            fit_to_planes(&estimated, &points, &mount(), &PlaneFitConfig::default()).unwrap();
        let scale = report.scale;
        println!("{scale:?}");
        assert!(scale.observed, "{scale:?}");
        // The correction takes the distances back to the true ones: (1 + e)(1 + s) = 1,
        // within three of its own σ.
        let expected = 1.0 / (1.0 + scale_error) - 1.0;
        assert!(
            (scale.correction - expected).abs() < 3.0 * scale.sigma,
            "{scale:?}, expected {expected}"
        );
        // ~140 k beams: the far end walls at 8–9 m bring the 2 % prior down by far more
        // than the half that counts as observed.
        assert!(scale.sigma < 0.05 * PlaneFitConfig::default().scale_sigma);
        let (before, after) = (error(&estimated, &truth), error(&fitted, &truth));
        assert!(
            after.0 < before.0 / 3.0,
            "position RMS {before:?} -> {after:?}"
        );
    }

    #[test]
    fn a_corridor_longer_than_the_lidars_range_holds_the_scale() {
        // 24 m long, driven out and back along its middle: from each end the other end
        // wall is 22 m away, beyond the lidar's 10 m, and the side walls keep their
        // offset whatever the distance: nothing observes it.
        let room = Room {
            max: [24.0, 3.0, 2.5],
            range_max_m: 10.0,
        };
        let truth = room.out_and_back();
        let (truth, estimated) = (stamped(&truth), stamped(&estimated(&truth, |_| 0.0, 0.004)));
        let points = scan_points(&room, &truth, &estimated, &mount());
        let (fitted, report) =
            fit_to_planes(&estimated, &points, &mount(), &PlaneFitConfig::default()).unwrap();
        let scale = report.scale;
        println!("{scale:?}");
        assert!(!scale.observed, "{scale:?}");
        assert_eq!(scale.correction, 0.0);
        // Held, the fit leaves the distances as the estimator had them: the far turn
        // stays where the estimator put it (88 mm too far along the 22 m leg).
        let far_leg = |poses: &[StampedPose]| {
            poses
                .iter()
                .map(|p| p.pose.x_m)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        assert!(
            (far_leg(&fitted) - far_leg(&estimated)).abs() < 0.01,
            "{} -> {}",
            far_leg(&estimated),
            far_leg(&fitted)
        );
    }
}
