//! The joint least-squares problem of the planar-constraint cost: the three mount angles
//! and, per plane, a local normal update `(a, b)` and the offset `d`.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::PosedBeam;
use super::segment::Assigned;
use crate::frames::MountAngles;
use crate::lsq::{self, BlockedNormal, Damping, Problem, SchurNormal, SchurSystem};
use crate::planar_constraint::{LocalPlane, MountFrame, PointOnPlane};
use crate::planes::Plane;

/// Weighted least squares over `x = (α, β, γ, a₀, b₀, d₀, a₁, …)`; residual `i` is
/// `√w_i · e_i`, with `e_i` the range-space form (`range_space`, the unbiased one) or the
/// point-to-plane distance.
pub(crate) struct JointProblem<'a> {
    /// Range-space residuals `ρ − ρ̂` instead of distances.
    pub(crate) range_space: bool,
    pub(crate) beams: &'a [PosedBeam],
    pub(crate) assigned: &'a [Assigned],
    /// One weight per assigned beam.
    pub(crate) weights: &'a [f64],
    pub(crate) lever: Vector3<f64>,
    pub(crate) local: Vec<LocalPlane>,
    pub(crate) x: DVector<f64>,
}

impl<'a> JointProblem<'a> {
    /// The problem at `angles` and `planes` (each plane's update starts at zero).
    pub(crate) fn new(
        beams: &'a [PosedBeam],
        assigned: &'a [Assigned],
        weights: &'a [f64],
        lever: Vector3<f64>,
        angles: MountAngles,
        planes: &[Plane],
    ) -> Self {
        let local = planes
            .iter()
            .map(|p| LocalPlane::new(&p.normal_vector()))
            .collect();
        let mut x = DVector::zeros(3 + 3 * planes.len());
        x.fixed_rows_mut::<3>(0)
            .copy_from(&Vector3::from(angles.to_array()));
        for (s, p) in planes.iter().enumerate() {
            x[3 + 3 * s + 2] = p.offset_m;
        }
        Self {
            range_space: true,
            beams,
            assigned,
            weights,
            lever,
            local,
            x,
        }
    }

    pub(crate) fn angles(&self) -> MountAngles {
        MountAngles::from_array([self.x[0], self.x[1], self.x[2]])
    }

    /// The planes at the current parameters.
    pub(crate) fn planes(&self) -> Vec<Plane> {
        self.local
            .iter()
            .enumerate()
            .map(|(s, l)| Plane {
                normal: l.normal(self.x[3 + 3 * s], self.x[3 + 3 * s + 1]).into(),
                offset_m: self.x[3 + 3 * s + 2],
            })
            .collect()
    }

    fn term(&self, a: &Assigned) -> PointOnPlane {
        PointOnPlane {
            beam: self.beams[a.beam],
            plane: a.plane,
        }
    }

    /// Unweighted residuals, one per assigned beam.
    pub(crate) fn raw_residuals(&self) -> Vec<f64> {
        let rotation: Matrix3<f64> = *self.angles().rotation().matrix();
        // Each plane's normal as a vector once, not once per beam.
        let planes: Vec<(Vector3<f64>, f64)> = self
            .planes()
            .iter()
            .map(|p| (p.normal_vector(), p.offset_m))
            .collect();
        self.assigned
            .iter()
            .map(|a| {
                let (normal, offset_m) = &planes[a.plane];
                let term = self.term(a);
                if self.range_space {
                    term.range_residual(&rotation, &self.lever, normal, *offset_m)
                } else {
                    term.residual(&rotation, &self.lever, normal, *offset_m)
                }
            })
            .collect()
    }

    /// Unweighted Jacobian rows: the 3 angle entries and the 3 of the beam's plane.
    pub(crate) fn raw_rows(&self) -> Vec<[f64; 6]> {
        let frame = MountFrame::new(&self.angles());
        self.assigned
            .iter()
            .map(|a| {
                let s = a.plane;
                let ab = [self.x[3 + 3 * s], self.x[3 + 3 * s + 1]];
                let term = self.term(a);
                if self.range_space {
                    term.range_jacobian_with(
                        &frame,
                        &self.lever,
                        &self.local[s],
                        ab,
                        self.x[3 + 3 * s + 2],
                    )
                } else {
                    term.jacobian_with(&frame, &self.lever, &self.local[s], ab)
                }
            })
            .collect()
    }
}

impl JointProblem<'_> {
    /// `Σ wᵢ eᵢ²` at the current parameters.
    fn weighted_cost(&self) -> f64 {
        self.raw_residuals()
            .iter()
            .zip(self.weights)
            .map(|(e, w)| w * e * e)
            .sum()
    }

    /// The weighted residuals `√wᵢ eᵢ`.
    #[cfg(test)]
    fn residual_vector(&self) -> DVector<f64> {
        let r = self.raw_residuals();
        DVector::from_iterator(
            r.len(),
            r.iter().zip(self.weights).map(|(r, w)| r * w.sqrt()),
        )
    }

    /// The weighted Jacobian of [`Self::residual_vector`] over all the parameters.
    #[cfg(test)]
    fn jacobian_matrix(&self) -> DMatrix<f64> {
        let rows = self.raw_rows();
        let mut j = DMatrix::<f64>::zeros(rows.len(), self.x.len());
        for (i, ((row, w), a)) in rows.iter().zip(self.weights).zip(self.assigned).enumerate() {
            let s = w.sqrt();
            for k in 0..3 {
                j[(i, k)] = row[k] * s;
                j[(i, 3 + 3 * a.plane + k)] = row[3 + k] * s;
            }
        }
        j
    }
}

/// Gauss–Newton on the problem's own cost (the range form, the planes eliminated).
impl Problem for JointProblem<'_> {
    type System = SchurSystem;

    fn parameters(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn set_parameters(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn cost(&self) -> f64 {
        self.weighted_cost()
    }

    fn linearize(&self) -> SchurSystem {
        Information::new(self, 1, |_| 0).normal.totals().system(1)
    }

    /// The angles' step only: the planes follow them.
    fn step_size(&self, step: &DVector<f64>) -> f64 {
        step.rows(0, 3).amax()
    }
}

/// The angles' information after eliminating the planes (the Schur complement; its
/// inverse is the angle block of the joint inverse) and the reduced gradient. A plane
/// with fewer than `min_count` residuals or a singular block is left out.
pub(crate) fn reduce(normal: &SchurNormal, min_count: usize) -> (Matrix3<f64>, Vector3<f64>) {
    let (s, g) = normal.reduce(min_count);
    (
        Matrix3::from_iterator(s.iter().copied()),
        Vector3::from_iterator(g.iter().copied()),
    )
}

/// Normal equations per time block (planes as landmarks) and the weighted squared
/// residual sum.
pub(crate) struct Information {
    /// One [`SchurNormal`] per time block.
    pub(crate) normal: BlockedNormal,
    pub(crate) weighted_sq: f64,
    pub(crate) residuals: usize,
    pub(crate) parameters: usize,
}

impl Information {
    /// Accumulates `problem` at its parameters, residual `i` in time block `block_of(i)`.
    pub(crate) fn new(
        problem: &JointProblem<'_>,
        time_blocks: usize,
        block_of: impl Fn(usize) -> usize,
    ) -> Self {
        let planes = problem.local.len();
        let time_blocks = time_blocks.max(1);
        let mut blocks = vec![SchurNormal::new(3, planes); time_blocks];
        let residuals = problem.raw_residuals();
        let rows = problem.raw_rows();
        let mut weighted_sq = 0.0;
        for (i, ((row, r), (w, a))) in rows
            .iter()
            .zip(&residuals)
            .zip(problem.weights.iter().zip(problem.assigned))
            .enumerate()
        {
            let landmark = Vector3::new(row[3], row[4], row[5]);
            blocks[block_of(i).min(time_blocks - 1)].add_residual(
                a.plane,
                *w,
                *r,
                &row[..3],
                &landmark,
            );
            weighted_sq += w * r * r;
        }
        for block in &mut blocks {
            block.mirror();
        }
        Self {
            normal: BlockedNormal { blocks },
            weighted_sq,
            residuals: residuals.len(),
            parameters: 3 + 3 * planes,
        }
    }

    /// Per-plane totals over all time blocks.
    pub(crate) fn totals(&self) -> SchurNormal {
        self.normal.totals()
    }

    /// Per-plane totals without time block `b`.
    pub(crate) fn without(&self, b: usize) -> SchurNormal {
        self.normal.without(b)
    }

    /// `s² = Σ w r² / (m − n)`.
    pub(crate) fn variance(&self) -> f64 {
        self.weighted_sq / (self.residuals as f64 - self.parameters as f64).max(1.0)
    }
}

/// Gauss–Newton steps on `problem`'s own cost from its parameters, solved through the
/// planes' block structure (the angles by the Schur complement, then each plane), a step
/// halved until the cost does not grow. Returns whether the last step was accepted.
pub(crate) fn polish(problem: &mut JointProblem<'_>, steps: usize) -> bool {
    let config = lsq::Config {
        max_iterations: steps,
        damping: Damping::LineSearch { halvings: 6 },
        relative_tolerance: None,
        step_tolerance: 1e-10,
    };
    lsq::minimize(problem, &config).stop != lsq::Stop::NoProgress
}

/// Entries of `z = (R e_y, R e_z, 1)`: a beam's point `p_L = (0, p_y, p_z)` only sees the
/// rotation through its last two columns.
const Z: usize = 7;
/// Entries of `ξ = vec(n' zᵀ)` with `n' = (n, d)`.
const XI: usize = 4 * Z;

/// The joint problem compressed exactly to sufficient statistics.
///
/// With `q = A R p_L + o` (`o` the lidar origin in the world), `r = nᵀq − d` is bilinear:
/// `r = n'ᵀ G z` with `G = [p_y A | p_z A | o ; 0 0 −1]` (4×7). So for plane `s`,
/// `Σ wᵢ rᵢ² = ξᵀ Q_s ξ` with `Q_s = Σ wᵢ gᵢ gᵢᵀ`, `gᵢ = vec(Gᵢ)`: the same cost as
/// [`JointProblem`], whatever the number of beams, with 28 residuals a plane
/// (`F_s ξ`, `F_sᵀ F_s = Q_s`). LM then costs microseconds an iteration; the statistics
/// are gathered once per association.
pub(crate) struct CompressedProblem {
    factors: Vec<DMatrix<f64>>,
    local: Vec<LocalPlane>,
    x: DVector<f64>,
}

/// `z` and `∂z/∂(α, β, γ)` at `angles`.
fn z_and_derivatives(angles: &MountAngles) -> ([f64; Z], [[f64; Z]; 3]) {
    let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), angles.alpha_rad);
    let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), angles.beta_rad);
    let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), angles.gamma_rad);
    let r = (rz * ry * rx).into_inner();
    let cross = |v: Vector3<f64>| v.cross_matrix();
    // ∂R/∂α = [e_z]× R, ∂R/∂β = Rz [e_y]× Ry Rx, ∂R/∂γ = R [e_x]×.
    let d = [
        cross(Vector3::z()) * r,
        rz.into_inner() * cross(Vector3::y()) * ry.into_inner() * rx.into_inner(),
        r * cross(Vector3::x()),
    ];
    let pack = |m: &Matrix3<f64>, one: f64| {
        let mut z = [0.0; Z];
        for row in 0..3 {
            z[row] = m[(row, 1)];
            z[3 + row] = m[(row, 2)];
        }
        z[6] = one;
        z
    };
    (pack(&r, 1.0), d.map(|m| pack(&m, 0.0)))
}

impl CompressedProblem {
    /// Gathers the statistics of `problem` (its beams and assignment) under the
    /// point-to-plane `weights` and starts at its parameters.
    pub(crate) fn new(problem: &JointProblem<'_>, weights: &[f64]) -> Self {
        let planes = problem.local.len();
        let mut q = vec![DMatrix::<f64>::zeros(XI, XI); planes];
        let mut g = [0.0; XI];
        for (a, w) in problem.assigned.iter().zip(weights) {
            let beam = &problem.beams[a.beam];
            let rot = beam
                .world_from_base
                .rotation
                .to_rotation_matrix()
                .into_inner();
            let o = (beam.world_from_base * nalgebra::Point3::from(problem.lever)).coords;
            let (py, pz) = (beam.point_in_lidar.y, beam.point_in_lidar.z);
            g.fill(0.0);
            for row in 0..3 {
                for col in 0..3 {
                    g[row * Z + col] = py * rot[(row, col)];
                    g[row * Z + 3 + col] = pz * rot[(row, col)];
                }
                g[row * Z + 6] = o[row];
            }
            g[3 * Z + 6] = -1.0;
            let qs = &mut q[a.plane];
            // Upper triangle only; mirrored below. Zero entries of g are skipped.
            for i in 0..XI {
                let gi = w * g[i];
                if gi == 0.0 {
                    continue;
                }
                for j in i..XI {
                    qs[(i, j)] += gi * g[j];
                }
            }
        }
        let factors = q
            .into_iter()
            .map(|mut qs| {
                for i in 0..XI {
                    for j in 0..i {
                        qs[(i, j)] = qs[(j, i)];
                    }
                }
                let eigen = nalgebra::SymmetricEigen::new(qs);
                let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
                let keep: Vec<usize> = (0..XI)
                    .filter(|&k| eigen.eigenvalues[k] > 1e-13 * largest)
                    .collect();
                let mut f = DMatrix::zeros(keep.len(), XI);
                for (row, &k) in keep.iter().enumerate() {
                    let s = eigen.eigenvalues[k].sqrt();
                    for col in 0..XI {
                        f[(row, col)] = s * eigen.eigenvectors[(col, k)];
                    }
                }
                f
            })
            .collect();
        Self {
            factors,
            local: problem.local.clone(),
            x: problem.x.clone(),
        }
    }

    /// The angles and planes at the current parameters, into `problem`.
    pub(crate) fn write_into(&self, problem: &mut JointProblem<'_>) {
        problem.x.copy_from(&self.x);
    }

    fn plane_vector(&self, s: usize) -> ([f64; 4], [[f64; 4]; 3]) {
        let (a, b, d) = (
            self.x[3 + 3 * s],
            self.x[3 + 3 * s + 1],
            self.x[3 + 3 * s + 2],
        );
        let n = self.local[s].normal(a, b);
        let [da, db] = self.local[s].normal_derivatives(a, b);
        (
            [n.x, n.y, n.z, d],
            [
                [da.x, da.y, da.z, 0.0],
                [db.x, db.y, db.z, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
        )
    }

    fn angles(&self) -> MountAngles {
        MountAngles::from_array([self.x[0], self.x[1], self.x[2]])
    }

    #[cfg(test)]
    fn rows(&self) -> usize {
        self.factors.iter().map(|f| f.nrows()).sum()
    }
}

/// `vec(n' zᵀ)`.
fn outer(n: &[f64; 4], z: &[f64; Z]) -> DVector<f64> {
    DVector::from_fn(XI, |k, _| n[k / Z] * z[k % Z])
}

impl CompressedProblem {
    /// Plane `s`'s residuals `F_s ξ` and their Jacobians over the angles and over the
    /// plane's `(a, b, d)`.
    fn plane_rows(
        &self,
        s: usize,
        z: &[f64; Z],
        dz: &[[f64; Z]; 3],
    ) -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
        let f = &self.factors[s];
        let (n, dn) = self.plane_vector(s);
        let rows = f.nrows();
        let mut angles = DMatrix::zeros(rows, 3);
        let mut plane = DMatrix::zeros(rows, 3);
        for k in 0..3 {
            angles.column_mut(k).copy_from(&(f * outer(&n, &dz[k])));
            plane.column_mut(k).copy_from(&(f * outer(&dn[k], z)));
        }
        (f * outer(&n, z), angles, plane)
    }

    /// All residuals, plane by plane.
    #[cfg(test)]
    fn residual_vector(&self) -> DVector<f64> {
        let (z, dz) = z_and_derivatives(&self.angles());
        let mut out = DVector::zeros(self.rows());
        let mut row = 0;
        for s in 0..self.factors.len() {
            let (r, _, _) = self.plane_rows(s, &z, &dz);
            out.rows_mut(row, r.len()).copy_from(&r);
            row += r.len();
        }
        out
    }

    /// The Jacobian of [`Self::residual_vector`].
    #[cfg(test)]
    fn jacobian_matrix(&self) -> DMatrix<f64> {
        let (z, dz) = z_and_derivatives(&self.angles());
        let mut j = DMatrix::zeros(self.rows(), self.x.len());
        let mut row = 0;
        for s in 0..self.factors.len() {
            let (r, angles, plane) = self.plane_rows(s, &z, &dz);
            let rows = r.len();
            j.view_mut((row, 0), (rows, 3)).copy_from(&angles);
            j.view_mut((row, 3 + 3 * s), (rows, 3)).copy_from(&plane);
            row += rows;
        }
        j
    }

    /// Levenberg–Marquardt from the current parameters until the cost stops falling
    /// (a part in 10¹⁰) or the angles stop moving (10⁻¹² rad); whether it converged.
    pub(crate) fn solve(&mut self) -> bool {
        let config = lsq::Config {
            max_iterations: 100,
            damping: Damping::MARQUARDT,
            relative_tolerance: Some(1e-10),
            step_tolerance: 1e-12,
        };
        lsq::minimize(self, &config).converged()
    }
}

/// Levenberg–Marquardt on the compressed statistics, the planes eliminated.
impl Problem for CompressedProblem {
    type System = SchurSystem;

    fn parameters(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn set_parameters(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn cost(&self) -> f64 {
        let (z, _) = z_and_derivatives(&self.angles());
        (0..self.factors.len())
            .map(|s| {
                let (n, _) = self.plane_vector(s);
                (&self.factors[s] * outer(&n, &z)).norm_squared()
            })
            .sum()
    }

    fn linearize(&self) -> SchurSystem {
        let (z, dz) = z_and_derivatives(&self.angles());
        let mut normal = SchurNormal::new(3, self.factors.len());
        for s in 0..self.factors.len() {
            let (r, angles, plane) = self.plane_rows(s, &z, &dz);
            for i in 0..r.len() {
                let row = [angles[(i, 0)], angles[(i, 1)], angles[(i, 2)]];
                let landmark = Vector3::new(plane[(i, 0)], plane[(i, 1)], plane[(i, 2)]);
                normal.add_residual(s, 1.0, r[i], &row, &landmark);
            }
        }
        normal.mirror();
        normal.system(1)
    }

    /// The angles' step only.
    fn step_size(&self, step: &DVector<f64>) -> f64 {
        step.rows(0, 3).amax()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::beam_point_in_lidar;
    use nalgebra::Isometry3;

    /// Beams on two planes with small residuals, assigned, with uneven weights.
    fn setup() -> (Vec<PosedBeam>, Vec<Assigned>, Vec<f64>, Vec<Plane>) {
        let mut beams = Vec::new();
        let mut assigned = Vec::new();
        let mut weights = Vec::new();
        for i in 0..60 {
            let t = i as f64 * 0.1;
            beams.push(PosedBeam {
                world_from_base: Isometry3::new(
                    Vector3::new(t.cos(), t.sin(), 0.0),
                    Vector3::z() * (0.3 + t),
                ),
                point_in_lidar: beam_point_in_lidar(2.0 + 0.01 * i as f64, 0.1 * i as f64),
                stamp_ns: i,
            });
            assigned.push(Assigned {
                beam: i as usize,
                plane: (i % 2) as usize,
                range_m: 2.0,
                cos: 1.0,
            });
            weights.push(0.5 + 0.01 * i as f64);
        }
        let planes = vec![
            Plane {
                normal: Vector3::new(0.1, 0.2, 1.0).normalize().into(),
                offset_m: 0.3,
            },
            Plane {
                normal: Vector3::new(1.0, -0.3, 0.05).normalize().into(),
                offset_m: -2.0,
            },
        ];
        (beams, assigned, weights, planes)
    }

    #[test]
    fn compressed_cost_equals_the_sum_over_beams() {
        let (beams, assigned, weights, planes) = setup();
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let angles = MountAngles::from_array([-0.0058, 0.0126, 0.0355]);
        let mut joint = JointProblem::new(&beams, &assigned, &weights, lever, angles, &planes);
        joint.range_space = false;
        let mut compressed = CompressedProblem::new(&joint, &weights);
        let x = DVector::from_vec(vec![0.02, -0.01, 0.05, 0.01, -0.02, 0.4, -0.03, 0.01, -1.9]);
        joint.set_parameters(&x);
        compressed.set_parameters(&x);
        let direct = joint.residual_vector().norm_squared();
        let packed = compressed.residual_vector().norm_squared();
        assert!((packed - compressed.cost()).abs() < 1e-12 * packed);
        assert!(
            (direct - packed).abs() < 1e-9 * direct,
            "{direct} vs {packed}"
        );
        // The gradients agree too: Jᵀr of both.
        let gd = joint.jacobian_matrix().transpose() * joint.residual_vector();
        let gp = compressed.jacobian_matrix().transpose() * compressed.residual_vector();
        assert!(
            (&gd - &gp).norm() < 1e-8 * gp.norm().max(1.0),
            "{gd} vs {gp}"
        );
    }

    #[test]
    fn compressed_jacobian_matches_central_differences() {
        let (beams, assigned, weights, planes) = setup();
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let angles = MountAngles::from_array([0.03, -0.02, 0.04]);
        let joint = JointProblem::new(&beams, &assigned, &weights, lever, angles, &planes);
        let mut problem = CompressedProblem::new(&joint, &weights);
        let x0 = DVector::from_vec(vec![0.02, -0.01, 0.05, 0.01, -0.02, 0.4, -0.03, 0.01, -1.9]);
        problem.set_parameters(&x0);
        let j = problem.jacobian_matrix();
        let h = 1e-6;
        for k in 0..x0.len() {
            let (mut plus, mut minus) = (x0.clone(), x0.clone());
            plus[k] += h;
            minus[k] -= h;
            problem.set_parameters(&plus);
            let rp = problem.residual_vector();
            problem.set_parameters(&minus);
            let rm = problem.residual_vector();
            let numeric = (rp - rm) / (2.0 * h);
            let err = (j.column(k) - &numeric).norm();
            assert!(err < 1e-6 * numeric.norm().max(1.0), "{k}: {err}");
        }
    }

    #[test]
    fn joint_jacobian_matches_central_differences() {
        let (beams, assigned, weights, planes) = setup();
        let lever = Vector3::new(0.15, 0.0, 0.3);
        let angles = MountAngles::from_array([0.03, -0.02, 0.04]);
        let mut problem = JointProblem::new(&beams, &assigned, &weights, lever, angles, &planes);
        // The layout of the columns (angles, then each beam's own plane) is what this
        // checks; the range form's derivative is checked beam by beam in `residual`
        // (here some random beams run almost parallel to their plane, where `1/(n·b)`
        // defeats finite differences).
        problem.range_space = false;
        let x0 = DVector::from_vec(vec![0.02, -0.01, 0.05, 0.01, -0.02, 0.4, -0.03, 0.01, -1.9]);
        problem.set_parameters(&x0);
        let j = problem.jacobian_matrix();
        let h = 1e-6;
        for k in 0..x0.len() {
            let (mut plus, mut minus) = (x0.clone(), x0.clone());
            plus[k] += h;
            minus[k] -= h;
            problem.set_parameters(&plus);
            let rp = problem.residual_vector();
            problem.set_parameters(&minus);
            let rm = problem.residual_vector();
            let numeric = (rp - rm) / (2.0 * h);
            let err = (j.column(k) - &numeric).norm();
            assert!(err < 1e-6 * numeric.norm().max(1.0), "{k}: {err}");
        }
    }
}
