//! The settings of the mount calibration and the name of its cost.

use serde::{Deserialize, Serialize};

use crate::frames::MountAngles;
use crate::robot::ImuSpec;

/// The cost calibration minimises, named in its report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostKind {
    /// Planar constraints (So et al. 2013): both views segmented into large planes,
    /// every beam pulled onto its plane, angles and planes solved jointly.
    #[default]
    Planes,
}

/// Settings of [`super::calibrate_mount`]; the defaults suit the X4 on a room-sized circle.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationConfig {
    /// Starting angles.
    pub initial: MountAngles,
    /// Most outer iterations (re-associations).
    pub max_iterations: usize,
    /// Stop when no angle moves more than this in an iteration, rad.
    pub angle_tolerance_rad: f64,
    /// Huber threshold in robust σ.
    pub huber_threshold: f64,
    /// Time blocks of the jackknife.
    pub jackknife_blocks: usize,
    /// An angle whose σ would exceed this is refused as unobservable, rad.
    pub sigma_limit_rad: f64,
    /// Fewest correspondences to answer.
    pub min_correspondences: usize,
    /// Before solving, a normal matrix whose condition number exceeds this is refused.
    pub max_condition: f64,
    /// Planes: most beams in the fit (an even subsample over the drive).
    pub max_fit_beams: usize,
    /// Planes: points in the RANSAC subsample.
    pub ransac_points: usize,
    /// Planes: hypotheses per RANSAC plane.
    pub ransac_hypotheses: usize,
    /// Planes: RANSAC inlier distance of the first segmentation, m (also the largest).
    pub ransac_threshold_m: f64,
    /// Planes: smallest RANSAC inlier distance of a re-segmentation, m.
    pub min_ransac_threshold_m: f64,
    /// Planes: a plane needs this fraction of the RANSAC subsample.
    pub min_plane_fraction: f64,
    /// Planes: most planes.
    pub max_planes: usize,
    /// Planes: seed of the RANSAC generator (the result is deterministic).
    pub seed: u64,
    /// Planes: first gate of the assignment, as a fraction of the predicted range.
    pub initial_gate: f64,
    /// Planes: smallest gate, fraction of the predicted range.
    pub min_gate: f64,
    /// Planes: the gate shrinks to this many robust σ of the relative range error.
    pub gate_sigmas: f64,
    /// Planes: rays meeting their plane at a smaller |cos(incidence)| are not used.
    pub min_incidence_cos: f64,
    /// Planes: most Gauss–Newton steps on the range form after each LM solve.
    pub polish_steps: usize,
    /// Planes: re-run RANSAC after a solve that moved an angle more than this, rad.
    pub resegment_above_rad: f64,
    /// Planes: solve a correction of the trajectory with the angles (heading knots this
    /// far apart, s, and a distance scale); `None` trusts the trajectory as given.
    pub trajectory_knot_s: Option<f64>,
    /// Planes: prior σ of the heading correction's random walk, rad/√s (for a filtered
    /// trajectory weak: it keeps the correction regular, the lidar determines it; for a
    /// gyro-integrated heading the gyro's noise, see [`Self::for_gyro_odometry`]).
    pub heading_walk_rad_per_sqrt_s: f64,
    /// Planes: with a heading integrated from the gyro, prior σ of the constant rate its
    /// bias leaves, rad/s (the heading walk is then taken about that rate); `None`: no
    /// rate.
    pub heading_rate_sigma_rad_per_s: Option<f64>,
    /// Planes: prior σ of the distance scale correction at the start.
    pub trajectory_scale_sigma: f64,
    /// Planes: prior σ of the scale correction's random walk, 1/√s.
    pub scale_walk_per_sqrt_s: f64,
    /// Planes: with the correction on, the fixed-trajectory loop hands over to it once no
    /// angle moves more than this in an iteration, rad.
    pub trajectory_handover_rad: f64,
    /// Planes: rounds of (joint solve, re-association) with the correction.
    pub trajectory_rounds: usize,
    /// Planes: most LM steps of one joint solve with the correction.
    pub trajectory_steps: usize,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            initial: MountAngles::default(),
            max_iterations: 20,
            angle_tolerance_rad: 5e-6,
            huber_threshold: 1.345,
            jackknife_blocks: 12,
            sigma_limit_rad: 2e-3,
            min_correspondences: 200,
            max_condition: 1e6,
            max_fit_beams: 1_000_000,
            ransac_points: 20_000,
            ransac_hypotheses: 300,
            ransac_threshold_m: 0.12,
            min_ransac_threshold_m: 0.03,
            min_plane_fraction: 0.02,
            max_planes: 12,
            seed: 0x5ca1_ab1e,
            initial_gate: 0.1,
            min_gate: 0.01,
            gate_sigmas: 4.0,
            min_incidence_cos: 0.2,
            resegment_above_rad: 1e-3,
            polish_steps: 2,
            trajectory_knot_s: Some(4.0),
            heading_walk_rad_per_sqrt_s: 0.005,
            heading_rate_sigma_rad_per_s: None,
            trajectory_scale_sigma: 0.05,
            scale_walk_per_sqrt_s: 0.01,
            trajectory_handover_rad: 1e-3,
            trajectory_rounds: 10,
            trajectory_steps: 20,
        }
    }
}

impl CalibrationConfig {
    /// The defaults with the trajectory's priors for [`super::gyro_odometry`] (heading
    /// from the gyro, distance from the wheels) on an IMU with `imu`'s figures:
    /// - the heading walks at the gyro's rate noise integrated, `σ_ω / √rate` per √s;
    /// - about a constant rate, σ 2 mrad/s: the bias the filter's heading slope leaves
    ///   (a few tenths of a mrad/s over a minute), with room;
    /// - the distance scale walks by 0.15 %/√s: on one floor the slip changes only in
    ///   bursts (a wheel over a seam: 0.3 s of up to 30 % extra on one wheel, a few per
    ///   minute, the simulator's figures), each a few mm of distance.
    pub fn for_gyro_odometry(imu: &ImuSpec) -> Self {
        Self {
            heading_walk_rad_per_sqrt_s: imu.gyro_sigma_rps / imu.rate_hz.sqrt(),
            heading_rate_sigma_rad_per_s: Some(2e-3),
            scale_walk_per_sqrt_s: 1.5e-3,
            ..Self::default()
        }
    }
}
