//! The closed-form solve (the rotation step, then the constrained step), the rounds of
//! outlier rejection and the covariance.

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix5, SMatrix, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::model::{ArcFactors, disagreement, predict};
use super::{Degeneracy, OdometryError, OdometryParameters, OdometryTuple, Parameter, Verdict};
use crate::lsq::{self, LinearSystem, SchurNormal};

/// Settings of [`calibrate_odometry`]; the defaults are the reference implementation's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OdometryConfig {
    /// The rotation step is refused when the condition number of its 2×2 normal
    /// matrix exceeds this.
    pub max_condition: f64,
    /// Rounds of outlier rejection before the final solve.
    pub outlier_rounds: usize,
    /// Each round drops the tuples whose translation or rotation disagreement exceeds
    /// this upper quantile of its own (0.01: the largest 1 % of each), in (0, 0.5].
    pub outlier_fraction: f64,
}

impl Default for OdometryConfig {
    fn default() -> Self {
        Self {
            max_condition: 75.0,
            outlier_rounds: 4,
            outlier_fraction: 0.01,
        }
    }
}

/// The fewest tuples accepted: one per parameter.
pub const MIN_TUPLES: usize = 6;

/// A calibration: the estimate, its covariance and which tuples it used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OdometryCalibration {
    /// The estimate.
    pub parameters: OdometryParameters,
    /// Covariance of `(r_L, r_R, b, ℓx, ℓy, ℓθ)` ([`Parameter::ALL`]'s order), m and rad.
    pub covariance: [[f64; 6]; 6],
    /// σ of the sensor motions' disagreement with the estimate `(x m, y m, θ rad)`: the
    /// noise the covariance assumes.
    pub sensor_noise: [f64; 3],
    /// Condition number of the final rotation step's normal matrix.
    pub rotation_condition: f64,
    /// Indices (into the input) of the tuples of the final solve, ascending.
    pub used: Vec<usize>,
    /// Indices of the tuples rejected as outliers, ascending.
    pub rejected: Vec<usize>,
    /// Tuples the information matrix was summed over.
    pub covariance_tuples: usize,
}

impl OdometryCalibration {
    /// σ of each parameter, [`Parameter::ALL`]'s order.
    pub fn sigma(&self) -> [f64; 6] {
        std::array::from_fn(|k| self.covariance[k][k].max(0.0).sqrt())
    }

    /// The correlation matrix of the estimate.
    pub fn correlation(&self) -> [[f64; 6]; 6] {
        let sigma = self.sigma();
        std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let scale = sigma[i] * sigma[j];
                if scale > 0.0 {
                    self.covariance[i][j] / scale
                } else {
                    0.0
                }
            })
        })
    }
}

/// Calibrates the odometry and the sensor's planar pose from `tuples` by the closed-form
/// method of Censi et al. (2013), with the reference implementation's outlier rejection:
/// `config.outlier_rounds` rounds, each solving and dropping the tuples whose
/// translation or rotation disagreement lies above the `1 − outlier_fraction` quantile,
/// then the final solve.
///
/// The covariance is the inverse of the information `Σ Jᵢᵀ Σ⁻¹ Jᵢ` of the predicted
/// sensor motions, with `Σ` the sample variance of each component's disagreement, as
/// the reference computes it: the noise from the tuples kept after the first round, the
/// information summed over the final tuples less those one more round would drop.
pub fn calibrate_odometry(
    tuples: &[OdometryTuple],
    config: &OdometryConfig,
) -> Result<OdometryCalibration, OdometryError> {
    if !(config.outlier_fraction > 0.0 && config.outlier_fraction <= 0.5) {
        return Err(OdometryError::InvalidSetting {
            name: "outlier_fraction",
            what: format!("{} is not in (0, 0.5]", config.outlier_fraction),
        });
    }
    if config.max_condition.is_nan() || config.max_condition < 1.0 {
        return Err(OdometryError::InvalidSetting {
            name: "max_condition",
            what: format!("{} is below 1", config.max_condition),
        });
    }
    if let Some(index) = tuples.iter().position(|t| !t.is_valid()) {
        return Err(OdometryError::InvalidTuple { index });
    }
    let mut kept: Vec<usize> = (0..tuples.len()).collect();
    let mut after_first = Vec::new();
    let mut round = 0;
    let (solution, marked) = loop {
        let subset: Vec<OdometryTuple> = kept.iter().map(|&i| tuples[i]).collect();
        let solution = solve(&subset, config.max_condition)?;
        let outlier = outliers(&subset, &solution.parameters, config.outlier_fraction);
        let next: Vec<usize> = kept
            .iter()
            .zip(&outlier)
            .filter(|(_, out)| !**out)
            .map(|(&i, _)| i)
            .collect();
        if round == 0 {
            after_first.clone_from(&next);
        }
        if round == config.outlier_rounds {
            break (solution, next);
        }
        kept = next;
        round += 1;
    };
    let parameters = solution.parameters;
    let sensor_noise = noise(after_first.iter().map(|&i| &tuples[i]), &parameters);
    let weights = Vector3::from_fn(|k, _| 1.0 / sensor_noise[k].max(NOISE_FLOOR).powi(2));
    // The information of the predicted sensor motions: each tuple's three rows,
    // weighted by their component's noise.
    let mut normal = SchurNormal::new(6, 0);
    for &i in &marked {
        let (_, jacobian) = predict(&parameters, &tuples[i]);
        for k in 0..3 {
            let row: [f64; 6] = std::array::from_fn(|c| jacobian[(k, c)]);
            normal.add_global_residual(weights[k], 0.0, &row);
        }
    }
    normal.mirror();
    let (information, _) = normal.reduce(0);
    if let Some(verdict) = information_verdict(&information, Some(solution.rotation_condition)) {
        return Err(OdometryError::Unobservable(verdict));
    }
    let covariance = lsq::covariance(&information, 1.0).ok_or_else(|| {
        OdometryError::Unobservable(Verdict {
            unobservable: Parameter::ALL.to_vec(),
            degeneracy: Degeneracy::Weak {
                reciprocal_condition: 0.0,
            },
            rotation_condition: Some(solution.rotation_condition),
        })
    })?;
    let mut rejected: Vec<usize> = (0..tuples.len()).filter(|i| !kept.contains(i)).collect();
    rejected.sort_unstable();
    Ok(OdometryCalibration {
        parameters,
        covariance: std::array::from_fn(|i| std::array::from_fn(|j| covariance[(i, j)])),
        sensor_noise,
        rotation_condition: solution.rotation_condition,
        used: kept,
        rejected,
        covariance_tuples: marked.len(),
    })
}

/// σ below this (m or rad) is taken as this: exact tuples have no noise to weigh by.
const NOISE_FLOOR: f64 = 1e-12;

/// A normalised eigenvalue below this (relative to the largest) is a free direction.
const MIN_RECIPROCAL_CONDITION: f64 = 1e-12;

/// A parameter whose share of a free direction exceeds this is named unobservable.
const NAMED_SHARE: f64 = 0.2;

/// One closed-form solve.
#[derive(Debug, Clone, Copy)]
pub(super) struct Solution {
    pub(super) parameters: OdometryParameters,
    pub(super) rotation_condition: f64,
}

/// The rotation step's normal equations over `(J21, J22)`: each tuple's residual
/// `J21 a_L + J22 a_R − θᵢ` at zero, its row the wheel rotations `aᵢ`, so the normal
/// matrix is `Σ aᵢ aᵢᵀ` and the gradient `−Σ aᵢ θᵢ`.
fn rotation_normal(tuples: &[OdometryTuple]) -> SchurNormal {
    let mut normal = SchurNormal::new(2, 0);
    for t in tuples {
        let (a_l, a_r) = t.wheel_angles_rad();
        normal.add_global_residual(1.0, -t.sensor_motion[2], &[a_l, a_r]);
    }
    normal.mirror();
    normal
}

/// Whether `tuples` can determine every parameter as far as the rotation step tells:
/// enough of them, and their wheel rotations in more than one ratio. `Ok` holds the
/// rotation step's condition number. The constrained step and the information matrix
/// are checked when solving.
pub fn check_observability(
    tuples: &[OdometryTuple],
    config: &OdometryConfig,
) -> Result<f64, Verdict> {
    if tuples.len() < MIN_TUPLES {
        return Err(Verdict {
            unobservable: Parameter::ALL.to_vec(),
            degeneracy: Degeneracy::TooFewTuples {
                found: tuples.len(),
                needed: MIN_TUPLES,
            },
            rotation_condition: None,
        });
    }
    let (normal, _) = rotation_normal(tuples).reduce(0);
    let eigen = SymmetricEigen::new(Matrix2::from_iterator(normal.iter().copied()));
    let (small, large) = if eigen.eigenvalues[0] <= eigen.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let condition = if eigen.eigenvalues[small] > 0.0 {
        eigen.eigenvalues[large] / eigen.eigenvalues[small]
    } else {
        f64::INFINITY
    };
    if condition <= config.max_condition {
        return Ok(condition);
    }
    // The ratio the wheels (nearly) always turned in: the dominant direction.
    let direction = eigen.eigenvectors.column(large);
    let (a_l, a_r) = (direction[0], direction[1]);
    // Straights turn the wheels equally, turns in place oppositely, up to the radii's
    // difference (a few %): within 1/16 of the sum or the difference.
    let (sum, difference) = ((a_r + a_l).abs(), (a_r - a_l).abs());
    let straight = difference < sum / 16.0;
    let in_place = sum < difference / 16.0;
    let (degeneracy, unobservable) = if straight {
        (
            Degeneracy::StraightLinesOnly,
            vec![
                Parameter::WheelSeparation,
                Parameter::SensorX,
                Parameter::SensorY,
            ],
        )
    } else if in_place {
        (
            Degeneracy::TurnsInPlaceOnly,
            vec![
                Parameter::LeftWheelRadius,
                Parameter::RightWheelRadius,
                Parameter::WheelSeparation,
            ],
        )
    } else {
        (
            Degeneracy::OneCurvature {
                radius_over_separation: (a_r + a_l) / (2.0 * (a_r - a_l)),
            },
            vec![
                Parameter::LeftWheelRadius,
                Parameter::RightWheelRadius,
                Parameter::WheelSeparation,
            ],
        )
    };
    Err(Verdict {
        unobservable,
        degeneracy,
        rotation_condition: Some(condition),
    })
}

/// The closed-form solve of the paper on `tuples`.
///
/// Rotation step: the sensor turns as the base does, `θᵢ = J21 a_L + J22 a_R` with
/// `J21 = −r_L/b`, `J22 = r_R/b`: linear least squares. Constrained step: with the
/// rotations known, each tuple's translation is linear in `x = (b, ℓx, ℓy, cos ℓθ,
/// sin ℓθ)`, `Lᵢ x = 0` (`ℓ_t + R(ℓθ) s_t = o_t(b) + R(θ) ℓ_t`); minimise `xᵀ M x`,
/// `M = Σ LᵢᵀLᵢ`, under `x₄² + x₅² = 1`. Its Lagrange condition `(M + λW) x = 0` with
/// `W = diag(0, 0, 0, 1, 1)` makes `det(M + λW)`, a quadratic in λ, vanish: with `M`
/// split into the blocks `A` (3×3), `B`, `D` (2×2) it is `det A · det(S + λI)`, `S =
/// D − Bᵀ A⁻¹ B`, so the roots are minus the eigenvalues of `S`, the cost at each is
/// that eigenvalue, and the minimum takes `S`'s smallest eigenvalue's unit eigenvector
/// for `(cos ℓθ, sin ℓθ)` and `(b, ℓx, ℓy) = −A⁻¹ B (cos ℓθ, sin ℓθ)`, signed so b > 0.
pub(super) fn solve(
    tuples: &[OdometryTuple],
    max_condition: f64,
) -> Result<Solution, OdometryError> {
    let config = OdometryConfig {
        max_condition,
        ..OdometryConfig::default()
    };
    let rotation_condition =
        check_observability(tuples, &config).map_err(OdometryError::Unobservable)?;
    // Linear: one Gauss–Newton step from zero is the least-squares solution.
    let j = rotation_normal(tuples)
        .system(0)
        .solve_damped(0.0, 0.0)
        .ok_or_else(|| unobservable_rotation(rotation_condition))?;
    let (j21, j22) = (j[0], j[1]);

    let mut m = Matrix5::zeros();
    for t in tuples {
        let (a_l, a_r) = t.wheel_angles_rad();
        let theta = j21 * a_l + j22 * a_r;
        // The arc's length over b.
        let c = 0.5 * (-j21 * a_l + j22 * a_r);
        let arc = ArcFactors::new(theta);
        let (sin, cos_complement) = (theta.sin(), 2.0 * (0.5 * theta).sin().powi(2));
        let [sx, sy, _] = t.sensor_motion;
        let rows = SMatrix::<f64, 2, 5>::new(
            -c * arc.along,
            cos_complement,
            sin,
            sx,
            -sy,
            -c * arc.across,
            -sin,
            cos_complement,
            sy,
            sx,
        );
        m += rows.transpose() * rows;
    }
    let a: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let b = m.fixed_view::<3, 2>(0, 3).into_owned();
    let d = m.fixed_view::<2, 2>(3, 3).into_owned();
    let names = [
        Parameter::WheelSeparation,
        Parameter::SensorX,
        Parameter::SensorY,
    ];
    if let Some(mut verdict) =
        normalised_verdict(DMatrix::from_iterator(3, 3, a.iter().copied()), &names)
    {
        verdict.rotation_condition = Some(rotation_condition);
        return Err(OdometryError::Unobservable(verdict));
    }
    let a_chol = a.cholesky().ok_or_else(|| {
        OdometryError::Unobservable(Verdict {
            unobservable: names.to_vec(),
            degeneracy: Degeneracy::Weak {
                reciprocal_condition: 0.0,
            },
            rotation_condition: Some(rotation_condition),
        })
    })?;
    let a_inv_b = a_chol.solve(&b);
    let schur = d - b.transpose() * a_inv_b;
    let eigen = SymmetricEigen::new(schur);
    let smallest = if eigen.eigenvalues[0] <= eigen.eigenvalues[1] {
        0
    } else {
        1
    };
    let mut heading = eigen.eigenvectors.column(smallest).into_owned();
    heading /= heading.norm();
    let mut rest = -(a_inv_b * heading);
    if rest[0] < 0.0 {
        heading = -heading;
        rest = -rest;
    }
    let separation = rest[0];
    if !(separation > 0.0 && separation.is_finite()) {
        return Err(OdometryError::NoSolution {
            separation_m: separation,
        });
    }
    Ok(Solution {
        parameters: OdometryParameters {
            wheel_radius_left_m: -separation * j21,
            wheel_radius_right_m: separation * j22,
            wheel_separation_m: separation,
            sensor_x_m: rest[1],
            sensor_y_m: rest[2],
            sensor_theta_rad: heading[1].atan2(heading[0]),
        },
        rotation_condition,
    })
}

fn unobservable_rotation(condition: f64) -> OdometryError {
    OdometryError::Unobservable(Verdict {
        unobservable: vec![
            Parameter::LeftWheelRadius,
            Parameter::RightWheelRadius,
            Parameter::WheelSeparation,
        ],
        degeneracy: Degeneracy::Weak {
            reciprocal_condition: 0.0,
        },
        rotation_condition: Some(condition),
    })
}

/// The verdict on a normal (or information) matrix scaled to unit diagonal: the
/// parameters with a large share of a direction it leaves (almost) free, if any.
fn normalised_verdict(matrix: DMatrix<f64>, names: &[Parameter]) -> Option<Verdict> {
    let n = names.len();
    let diagonal = matrix.diagonal();
    let zero: Vec<Parameter> = (0..n)
        .filter(|&k| !(diagonal[k] > 0.0 && diagonal[k].is_finite()))
        .map(|k| names[k])
        .collect();
    if !zero.is_empty() {
        return Some(Verdict {
            unobservable: zero,
            degeneracy: Degeneracy::Weak {
                reciprocal_condition: 0.0,
            },
            rotation_condition: None,
        });
    }
    let scale = diagonal.map(|v| 1.0 / v.sqrt());
    let normalised = DMatrix::from_fn(n, n, |i, j| matrix[(i, j)] * scale[i] * scale[j]);
    let eigen = SymmetricEigen::new(normalised);
    let largest = eigen.eigenvalues.max();
    let (weakest, smallest) = eigen.eigenvalues.argmin();
    let reciprocal_condition = smallest.max(0.0) / largest;
    if reciprocal_condition >= MIN_RECIPROCAL_CONDITION {
        return None;
    }
    let direction = eigen.eigenvectors.column(weakest);
    let unobservable = (0..n)
        .filter(|&k| direction[k].abs() > NAMED_SHARE)
        .map(|k| names[k])
        .collect();
    Some(Verdict {
        unobservable,
        degeneracy: Degeneracy::Weak {
            reciprocal_condition,
        },
        rotation_condition: None,
    })
}

fn information_verdict(
    information: &DMatrix<f64>,
    rotation_condition: Option<f64>,
) -> Option<Verdict> {
    normalised_verdict(information.clone(), &Parameter::ALL).map(|mut v| {
        v.rotation_condition = rotation_condition;
        v
    })
}

/// Marks the tuples whose translation disagreement `|(ℓ ⊕ s − o ⊕ ℓ)_t|` or rotation
/// disagreement exceeds its value at the sorted index `round((1 − fraction) n)`.
fn outliers(tuples: &[OdometryTuple], p: &OdometryParameters, fraction: f64) -> Vec<bool> {
    let (translation, rotation): (Vec<f64>, Vec<f64>) = tuples
        .iter()
        .map(|t| {
            let e = disagreement(p, t).closure;
            (e[0].hypot(e[1]), e[2].abs())
        })
        .unzip();
    let n = tuples.len();
    let index = (((1.0 - fraction) * n as f64).round() as usize).min(n.saturating_sub(1));
    let threshold = |values: &[f64]| {
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        sorted.get(index).copied().unwrap_or(f64::INFINITY)
    };
    let (limit_t, limit_r) = (threshold(&translation), threshold(&rotation));
    translation
        .iter()
        .zip(&rotation)
        .map(|(&t, &r)| t > limit_t || r > limit_r)
        .collect()
}

/// Sample σ (n − 1) of each component of the sensor-motion disagreement.
fn noise<'a>(tuples: impl Iterator<Item = &'a OdometryTuple>, p: &OdometryParameters) -> [f64; 3] {
    let residuals: Vec<Vector3<f64>> = tuples
        .map(|t| Vector3::from(disagreement(p, t).sensor))
        .collect();
    let n = residuals.len();
    if n < 2 {
        return [0.0; 3];
    }
    let mean: Vector3<f64> = residuals.iter().sum::<Vector3<f64>>() / n as f64;
    let variance = residuals
        .iter()
        .map(|r| (r - mean).component_mul(&(r - mean)))
        .sum::<Vector3<f64>>()
        / (n - 1) as f64;
    [variance[0].sqrt(), variance[1].sqrt(), variance[2].sqrt()]
}
