//! The planar-constraint problem with the trajectory correction of [`super::drift`]:
//! the mount angles, the correction `q = (s, δ₁ … δ_{K−1})` and the planes, solved
//! jointly by Levenberg–Marquardt ([`crate::lsq`]) on the normal equations reduced to
//! the globals (angles and `q`) by eliminating each plane as a landmark (its block is
//! 3×3: every residual sees one plane), with weak priors on the correction that only
//! keep it regular.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::drift::{Step, TrajectoryBasis};
use super::residual::{LocalPlane, MountFrame, PointOnPlane};
use crate::calibrate::PosedBeam;
use crate::calibrate::segment::Assigned;
use crate::frames::MountAngles;
use crate::lsq::{self, BlockedNormal, Damping, Problem, SchurNormal, SchurSystem};
use crate::planes::Plane;

/// Fewest residuals per thread worth a second thread for the normal equations.
const MIN_SPLIT_RESIDUALS: usize = 20_000;

/// The weak priors on the correction, as σ.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DriftPrior {
    /// σ of the distance scale at the first knot.
    pub(crate) scale_sigma: f64,
    /// σ of the scale's change between neighbouring knots.
    pub(crate) scale_step_sigma: f64,
    /// σ of the heading change between neighbouring knots, rad (about the heading
    /// rate's share, when the basis has one).
    pub(crate) step_sigma_rad: f64,
    /// σ of the heading rate, rad/s, when the basis has one.
    pub(crate) rate_sigma_rad_per_s: f64,
    /// Hold the mount angles where they start (mapping with a known mount: only the
    /// trajectory and the planes are solved).
    pub(crate) fix_angles: bool,
}

/// The joint problem with the trajectory correction.
#[derive(Debug)]
pub(crate) struct DriftProblem<'a> {
    pub(crate) beams: &'a [PosedBeam],
    pub(crate) basis: &'a TrajectoryBasis,
    pub(crate) assigned: &'a [Assigned],
    pub(crate) weights: &'a [f64],
    pub(crate) lever: Vector3<f64>,
    pub(crate) local: Vec<LocalPlane>,
    /// `(α, β, γ, q…, a₀, b₀, d₀, a₁, …)`.
    pub(crate) x: DVector<f64>,
    pub(crate) prior: DriftPrior,
    /// The data's variance `s²` the priors are scaled by (so the cost is `Σ w e² + s² Σ r_prior²`).
    pub(crate) s2: f64,
}

impl<'a> DriftProblem<'a> {
    pub(crate) fn new(
        beams: &'a [PosedBeam],
        basis: &'a TrajectoryBasis,
        assigned: &'a [Assigned],
        weights: &'a [f64],
        lever: Vector3<f64>,
        angles: MountAngles,
        q: &[f64],
        planes: &[Plane],
        prior: DriftPrior,
    ) -> Self {
        let globals = 3 + basis.parameters();
        let mut x = DVector::zeros(globals + 3 * planes.len());
        x.fixed_rows_mut::<3>(0)
            .copy_from(&Vector3::from(angles.to_array()));
        x.rows_mut(3, q.len()).copy_from_slice(q);
        for (s, p) in planes.iter().enumerate() {
            x[globals + 3 * s + 2] = p.offset_m;
        }
        let mut problem = Self {
            beams,
            basis,
            assigned,
            weights,
            lever,
            local: planes
                .iter()
                .map(|p| LocalPlane::new(&p.normal_vector()))
                .collect(),
            x,
            prior,
            s2: 1.0,
        };
        let m = assigned.len() as f64;
        let n = (globals + 3 * planes.len()) as f64;
        problem.s2 = problem.data_cost() / (m - n).max(1.0);
        problem
    }

    pub(crate) fn globals(&self) -> usize {
        3 + self.basis.parameters()
    }

    pub(crate) fn angles(&self) -> MountAngles {
        MountAngles::from_array([self.x[0], self.x[1], self.x[2]])
    }

    pub(crate) fn q(&self) -> Vec<f64> {
        self.x
            .rows(3, self.basis.parameters())
            .iter()
            .copied()
            .collect()
    }

    fn plane_params(&self, s: usize) -> [f64; 3] {
        let o = self.globals() + 3 * s;
        [self.x[o], self.x[o + 1], self.x[o + 2]]
    }

    pub(crate) fn planes(&self) -> Vec<Plane> {
        (0..self.local.len())
            .map(|s| {
                let [a, b, d] = self.plane_params(s);
                Plane {
                    normal: self.local[s].normal(a, b).into(),
                    offset_m: d,
                }
            })
            .collect()
    }

    /// Every beam of `beams` under the current correction.
    pub(crate) fn corrected(
        basis: &TrajectoryBasis,
        beams: &[PosedBeam],
        q: &[f64],
    ) -> Vec<PosedBeam> {
        beams
            .iter()
            .enumerate()
            .map(|(i, b)| basis.correct(i, b, q))
            .collect()
    }

    fn term(&self, a: &Assigned, q: &[f64]) -> PointOnPlane {
        PointOnPlane {
            beam: self.basis.correct(a.beam, &self.beams[a.beam], q),
            plane: a.plane,
        }
    }

    /// Unweighted range residuals, one per assigned beam.
    pub(crate) fn raw_residuals(&self) -> Vec<f64> {
        let rotation: Matrix3<f64> = *self.angles().rotation().matrix();
        // Each plane's normal as a vector once, not once per beam.
        let planes: Vec<(Vector3<f64>, f64)> = self
            .planes()
            .iter()
            .map(|p| (p.normal_vector(), p.offset_m))
            .collect();
        let q = self.q();
        self.assigned
            .iter()
            .map(|a| {
                let (normal, offset_m) = &planes[a.plane];
                self.term(a, &q)
                    .range_residual(&rotation, &self.lever, normal, *offset_m)
            })
            .collect()
    }

    fn data_cost(&self) -> f64 {
        self.raw_residuals()
            .iter()
            .zip(self.weights)
            .map(|(e, w)| w * e * e)
            .sum()
    }

    /// The prior residuals, in σ, each with its parameters and their coefficients (in
    /// 1/σ): each random-walk step of the scale (`s₀` itself first) and of the heading
    /// (`δ₁` itself first; about `c · spacing` with a heading rate `c`), and `c` itself.
    fn prior_terms(&self) -> Vec<(f64, Vec<(usize, f64)>)> {
        let q = &self.q();
        let (scales, headings) = self.basis.walks();
        let rate = self.basis.heading_rate_index();
        let spacing = self.basis.spacing_s;
        let steps = |walk: Vec<Step>, first_sigma: f64, step_sigma: f64, rated: bool| {
            walk.into_iter()
                .map(move |(cur, prev)| {
                    let sigma = if prev.is_some() {
                        step_sigma
                    } else {
                        first_sigma
                    };
                    let mut terms = vec![(cur, 1.0 / sigma)];
                    terms.extend(prev.map(|p| (p, -1.0 / sigma)));
                    if let Some(c) = rate.filter(|_| rated) {
                        terms.push((c, -spacing / sigma));
                    }
                    let r = terms.iter().map(|&(k, a)| a * q[k]).sum();
                    (r, terms)
                })
                .collect::<Vec<_>>()
        };
        let mut terms = steps(
            scales,
            self.prior.scale_sigma,
            self.prior.scale_step_sigma,
            false,
        );
        terms.extend(steps(
            headings,
            self.prior.step_sigma_rad,
            self.prior.step_sigma_rad,
            true,
        ));
        if let Some(c) = rate {
            let inv = 1.0 / self.prior.rate_sigma_rad_per_s;
            terms.push((inv * q[c], vec![(c, inv)]));
        }
        terms
    }

    pub(crate) fn cost(&self) -> f64 {
        self.data_cost() + self.s2 * self.prior_terms().iter().map(|(r, _)| r * r).sum::<f64>()
    }

    /// The priors' `s² JᵀJ` and `s² Jᵀr` over the globals.
    fn prior_normal(&self) -> (DMatrix<f64>, DVector<f64>) {
        let g = self.globals();
        let mut h = DMatrix::zeros(g, g);
        let mut grad = DVector::zeros(g);
        for (r, terms) in self.prior_terms() {
            for &(i, a) in &terms {
                grad[3 + i] += self.s2 * a * r;
                for &(j, b) in &terms {
                    h[(3 + i, 3 + j)] += self.s2 * a * b;
                }
            }
        }
        (h, grad)
    }

    /// The normal equations at the current parameters, residual `i` in time block
    /// `block_of(i)`.
    pub(crate) fn normal(
        &self,
        time_blocks: usize,
        block_of: impl Fn(usize) -> usize + Sync,
    ) -> BlockedNormal {
        let time_blocks = time_blocks.max(1);
        // The residuals in two halves, summed in the same order whether the second
        // half runs on its own thread or not, so the result does not depend on the
        // machine's cores.
        let m = self.assigned.len();
        let mut blocks = if m < 2 * MIN_SPLIT_RESIDUALS {
            self.accumulate(0..m, time_blocks, &block_of)
        } else {
            let second = || self.accumulate(m / 2..m, time_blocks, &block_of);
            let (mut first, second) =
                if std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2 {
                    std::thread::scope(|scope| {
                        let handle = scope.spawn(second);
                        let first = self.accumulate(0..m / 2, time_blocks, &block_of);
                        (
                            first,
                            handle
                                .join()
                                .unwrap_or_else(|e| std::panic::resume_unwind(e)),
                        )
                    })
                } else {
                    (self.accumulate(0..m / 2, time_blocks, &block_of), second())
                };
            for (f, l) in first.iter_mut().zip(&second) {
                f.add(l, 1.0);
            }
            first
        };
        for block in &mut blocks {
            block.mirror();
        }
        BlockedNormal { blocks }
    }

    /// The normal equations' upper triangles over the residuals `range`, per time
    /// block and plane.
    fn accumulate(
        &self,
        range: std::ops::Range<usize>,
        time_blocks: usize,
        block_of: &(impl Fn(usize) -> usize + Sync),
    ) -> Vec<SchurNormal> {
        let g = self.globals();
        let planes = self.local.len();
        let mut blocks = vec![SchurNormal::new(g, planes); time_blocks];
        let angles = self.angles();
        let frame = MountFrame::new(&angles);
        let rotation = frame.rotation;
        let q = self.q();
        let mut row = vec![0.0; g];
        for i in range {
            let (a, w) = (&self.assigned[i], self.weights[i]);
            let s = a.plane;
            let [pa, pb, d] = self.plane_params(s);
            let n = self.local[s].normal(pa, pb);
            let term = self.term(a, &q);
            let e = term.range_residual(&rotation, &self.lever, &n, d);
            let six = term.range_jacobian_with(&frame, &self.lever, &self.local[s], [pa, pb], d);
            let pose = term.range_pose_jacobian(&rotation, &self.lever, &n, d);
            row[..3].copy_from_slice(&six[..3]);
            let active = 3 + self.basis.row(a.beam, pose, &mut row[3..]);
            let p = Vector3::new(six[3], six[4], six[5]);
            blocks[block_of(i).min(time_blocks - 1)].add_residual(s, w, e, &row[..active], &p);
        }
        blocks
    }

    /// The globals' information with the planes eliminated and the priors added, and the
    /// reduced gradient: `S = Σ_s (G_s − B_s C_s⁻¹ B_sᵀ) + H_prior`. Planes with fewer than
    /// `min_count` residuals, or a singular block, are left out.
    pub(crate) fn reduce(
        &self,
        planes: &SchurNormal,
        min_count: usize,
    ) -> (DMatrix<f64>, DVector<f64>) {
        let mut reduced = planes.reduce_onto(self.prior_normal(), min_count);
        if self.prior.fix_angles {
            lsq::hold(&mut reduced, 0..3);
        }
        reduced
    }

    /// Levenberg–Marquardt on the reduced system, at most `steps` accepted steps,
    /// converged once the angles (with the angles held: the correction) move less than
    /// `tolerance_rad` in a step or the cost falls by less than a part in 10⁶ (a step
    /// then moves the angles by far less than their σ). Returns whether it converged.
    pub(crate) fn solve(&mut self, steps: usize, tolerance_rad: f64) -> bool {
        let config = lsq::Config {
            max_iterations: steps,
            damping: Damping::MARQUARDT,
            relative_tolerance: Some(1e-6),
            step_tolerance: tolerance_rad,
        };
        lsq::minimize(self, &config).converged()
    }

    /// The covariance of the correction `q`, the planes marginalised and the angles as
    /// held or free as solved: `s² S⁻¹` of the reduced system. `None` when it is
    /// singular.
    pub(crate) fn correction_covariance(&self) -> Option<DMatrix<f64>> {
        let totals = self.normal(1, |_| 0).totals();
        let (reduced, _) = self.reduce(&totals, 1);
        let inverse = reduced.cholesky()?.inverse();
        let n = self.basis.parameters();
        Some(inverse.view((3, 3), (n, n)) * self.s2)
    }

    /// `s²` at the current parameters: `Σ w e² / (m − n)`.
    pub(crate) fn variance(&self) -> f64 {
        let n = self.x.len() as f64;
        self.data_cost() / (self.assigned.len() as f64 - n).max(1.0)
    }
}

impl Problem for DriftProblem<'_> {
    type System = SchurSystem;

    fn parameters(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn set_parameters(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn cost(&self) -> f64 {
        DriftProblem::cost(self)
    }

    fn linearize(&self) -> SchurSystem {
        let totals = self.normal(1, |_| 0).totals();
        let reduced = self.reduce(&totals, 1);
        totals.system_from(reduced, 1)
    }

    /// The angles' step; with the angles held, the correction's.
    fn step_size(&self, step: &DVector<f64>) -> f64 {
        if self.prior.fix_angles {
            step.rows(0, self.globals()).amax()
        } else {
            step.rows(0, 3).amax()
        }
    }
}
