//! Normal equations of a global parameter block and many landmark blocks, and the
//! landmarks' elimination (the Schur complement).
//!
//! Each residual sees the globals and at most one landmark of three parameters (a
//! plane: two updates of its normal and its offset), so the landmarks' part of the
//! normal matrix is block diagonal and eliminating it is a sum over landmarks:
//!
//! ```text
//!  [ G   B ] [Δg]     [g_g]        S  = Σ_s (G_s − B_s C_s⁻¹ B_sᵀ)
//!  [ Bᵀ  C ] [Δl] = − [g_l]   ⇒    S Δg = −Σ_s (g_g,s − B_s C_s⁻¹ g_l,s)
//!                                  Δl_s = −C_s⁻¹ (g_l,s + B_sᵀ Δg)
//! ```
//!
//! `G_s` is kept per landmark: a landmark with too few residuals to be determined is
//! left out of the reduction with everything its residuals say about the globals.
//! `S⁻¹` is the globals' block of the joint inverse, so `s² S⁻¹` is their covariance
//! with the landmarks' uncertainty folded in.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::LinearSystem;

/// One landmark's share of the normal equations over (globals, landmark).
#[derive(Debug, Clone)]
pub struct LandmarkBlock {
    /// `G_s = Σ wᵢ jᵢ jᵢᵀ` over the globals' part `jᵢ` of the rows.
    pub gg: DMatrix<f64>,
    /// `B_s = Σ wᵢ jᵢ pᵢᵀ`, `pᵢ` the landmark's part.
    pub gl: DMatrix<f64>,
    /// `C_s = Σ wᵢ pᵢ pᵢᵀ`.
    pub ll: Matrix3<f64>,
    /// `Σ wᵢ eᵢ jᵢ`.
    pub grad_g: DVector<f64>,
    /// `Σ wᵢ eᵢ pᵢ`.
    pub grad_l: Vector3<f64>,
    /// Residuals summed.
    pub count: usize,
}

impl LandmarkBlock {
    /// An empty block over `globals` global parameters.
    pub fn zeros(globals: usize) -> Self {
        Self {
            gg: DMatrix::zeros(globals, globals),
            gl: DMatrix::zeros(globals, 3),
            ll: Matrix3::zeros(),
            grad_g: DVector::zeros(globals),
            grad_l: Vector3::zeros(),
            count: 0,
        }
    }

    /// Adds (`sign` 1) or removes (`sign` −1) `other`'s sums.
    pub fn add(&mut self, other: &Self, sign: f64) {
        self.gg += sign * &other.gg;
        self.gl += sign * &other.gl;
        self.ll += sign * other.ll;
        self.grad_g += sign * &other.grad_g;
        self.grad_l += sign * other.grad_l;
        self.count = if sign > 0.0 {
            self.count + other.count
        } else {
            self.count.saturating_sub(other.count)
        };
    }

    /// Adds the residual `e` of weight `w` with the rows `global_row` (its leading
    /// entries; those past its length are zero) and `landmark_row`. Only the upper
    /// triangle of `G_s` is summed: [`SchurNormal::mirror`] completes it.
    pub fn add_residual(
        &mut self,
        w: f64,
        e: f64,
        global_row: &[f64],
        landmark_row: &Vector3<f64>,
    ) {
        let g = self.gg.nrows();
        let gg = self.gg.as_mut_slice();
        // Column by column (the matrices are column-major): the upper triangle.
        for (c, &jc) in global_row.iter().enumerate() {
            let wc = w * jc;
            if wc == 0.0 {
                continue;
            }
            for (x, r) in gg[c * g..=c * g + c].iter_mut().zip(&global_row[..=c]) {
                *x += wc * r;
            }
            self.grad_g[c] += wc * e;
            for k in 0..3 {
                self.gl[(c, k)] += wc * landmark_row[k];
            }
        }
        self.ll += w * landmark_row * landmark_row.transpose();
        self.grad_l += w * e * landmark_row;
        self.count += 1;
    }
}

/// Normal equations of globals and landmarks, ready to be reduced.
#[derive(Debug, Clone)]
pub struct SchurNormal {
    /// Residuals that see no landmark: `Σ w j jᵀ`.
    own_gg: DMatrix<f64>,
    /// Their `Σ w e j`.
    own_grad: DVector<f64>,
    /// One block per landmark.
    pub landmarks: Vec<LandmarkBlock>,
}

impl SchurNormal {
    /// Empty equations over `globals` globals and `landmarks` landmarks.
    pub fn new(globals: usize, landmarks: usize) -> Self {
        Self {
            own_gg: DMatrix::zeros(globals, globals),
            own_grad: DVector::zeros(globals),
            landmarks: vec![LandmarkBlock::zeros(globals); landmarks],
        }
    }

    /// Global parameters.
    pub fn globals(&self) -> usize {
        self.own_gg.nrows()
    }

    /// Adds a residual that sees landmark `landmark` (see [`LandmarkBlock::add_residual`]).
    pub fn add_residual(
        &mut self,
        landmark: usize,
        w: f64,
        e: f64,
        global_row: &[f64],
        landmark_row: &Vector3<f64>,
    ) {
        self.landmarks[landmark].add_residual(w, e, global_row, landmark_row);
    }

    /// Adds a residual that sees no landmark (upper triangle, as
    /// [`LandmarkBlock::add_residual`]).
    pub fn add_global_residual(&mut self, w: f64, e: f64, global_row: &[f64]) {
        let g = self.globals();
        let gg = self.own_gg.as_mut_slice();
        for (c, &jc) in global_row.iter().enumerate() {
            let wc = w * jc;
            if wc == 0.0 {
                continue;
            }
            for (x, r) in gg[c * g..=c * g + c].iter_mut().zip(&global_row[..=c]) {
                *x += wc * r;
            }
            self.own_grad[c] += wc * e;
        }
    }

    /// Adds (`sign` 1) or removes (`sign` −1) `other`'s sums.
    pub fn add(&mut self, other: &Self, sign: f64) {
        self.own_gg += sign * &other.own_gg;
        self.own_grad += sign * &other.own_grad;
        for (a, b) in self.landmarks.iter_mut().zip(&other.landmarks) {
            a.add(b, sign);
        }
    }

    /// Completes the symmetric `G` blocks from their upper triangles.
    pub fn mirror(&mut self) {
        let g = self.globals();
        let blocks =
            std::iter::once(&mut self.own_gg).chain(self.landmarks.iter_mut().map(|b| &mut b.gg));
        for gg in blocks {
            for r in 0..g {
                for c in 0..r {
                    gg[(r, c)] = gg[(c, r)];
                }
            }
        }
    }

    /// The landmarks that enter the reduction: at least `min_count` residuals and an
    /// invertible `C_s`, with `C_s⁻¹`.
    fn eliminated(
        &self,
        min_count: usize,
    ) -> impl Iterator<Item = (usize, &LandmarkBlock, Matrix3<f64>)> {
        self.landmarks
            .iter()
            .enumerate()
            .filter(move |(_, b)| b.count >= min_count)
            .filter_map(|(k, b)| b.ll.try_inverse().map(|c_inv| (k, b, c_inv)))
    }

    /// The globals' information with the landmarks eliminated, and the reduced
    /// gradient, added onto `start` (a prior's normal equations, or zeros). Landmarks
    /// with fewer than `min_count` residuals or a singular `C_s` are left out.
    pub fn reduce_onto(
        &self,
        start: (DMatrix<f64>, DVector<f64>),
        min_count: usize,
    ) -> (DMatrix<f64>, DVector<f64>) {
        let (mut s, mut grad) = start;
        s += &self.own_gg;
        grad += &self.own_grad;
        for (_, block, c_inv) in self.eliminated(min_count) {
            s += &block.gg - &block.gl * c_inv * block.gl.transpose();
            grad += &block.grad_g - &block.gl * (c_inv * block.grad_l);
        }
        (s, grad)
    }

    /// [`Self::reduce_onto`] zeros.
    pub fn reduce(&self, min_count: usize) -> (DMatrix<f64>, DVector<f64>) {
        let g = self.globals();
        self.reduce_onto((DMatrix::zeros(g, g), DVector::zeros(g)), min_count)
    }

    /// The reduced system to step with: the reduction `(S, g)` (from [`Self::reduce`],
    /// possibly with a prior added or parameters held by [`hold`]) and the landmarks'
    /// back-substitution. A landmark left out of it does not move.
    pub fn system_from(
        &self,
        reduced: (DMatrix<f64>, DVector<f64>),
        min_count: usize,
    ) -> SchurSystem {
        let back = self
            .eliminated(min_count)
            .map(|(k, b, c_inv)| (k, b.gl.clone(), c_inv, b.grad_l))
            .collect();
        SchurSystem {
            reduced: reduced.0,
            gradient: reduced.1,
            landmarks: self.landmarks.len(),
            back,
        }
    }

    /// [`Self::system_from`] the plain reduction.
    pub fn system(&self, min_count: usize) -> SchurSystem {
        self.system_from(self.reduce(min_count), min_count)
    }
}

/// Holds the parameters `indices` of a reduced system where they are: their rows
/// become `1 · Δ = 0` and nothing couples to them.
pub fn hold(reduced: &mut (DMatrix<f64>, DVector<f64>), indices: impl IntoIterator<Item = usize>) {
    let (s, grad) = reduced;
    for k in indices {
        s.row_mut(k).fill(0.0);
        s.column_mut(k).fill(0.0);
        s[(k, k)] = 1.0;
        grad[k] = 0.0;
    }
}

/// The covariance `s² H⁻¹` of parameters with information `H` (through its Cholesky
/// factor); `None` unless `H` is positive definite.
pub fn covariance(information: &DMatrix<f64>, s2: f64) -> Option<DMatrix<f64>> {
    information
        .clone()
        .cholesky()
        .map(|cholesky| cholesky.inverse() * s2)
}

/// σ of each parameter from a covariance: the square roots of its diagonal (negative
/// round-off taken as 0).
pub fn sigmas(covariance: &DMatrix<f64>) -> Vec<f64> {
    covariance
        .diagonal()
        .iter()
        .map(|v| v.max(0.0).sqrt())
        .collect()
}

/// The reduced normal equations of [`SchurNormal`] with what the landmarks need to
/// follow a step of the globals. The step's layout is the globals, then three entries
/// per landmark.
#[derive(Debug, Clone)]
pub struct SchurSystem {
    /// `S` (with whatever the problem added).
    pub reduced: DMatrix<f64>,
    /// The reduced gradient.
    pub gradient: DVector<f64>,
    /// Landmarks in the layout.
    landmarks: usize,
    /// What each eliminated landmark needs to follow the globals.
    back: Vec<BackSubstitution>,
}

/// `(landmark, B_s, C_s⁻¹, g_l,s)` of an eliminated landmark: its step is
/// `−C_s⁻¹ (g_l,s + B_sᵀ Δg)`.
type BackSubstitution = (usize, DMatrix<f64>, Matrix3<f64>, Vector3<f64>);

impl SchurSystem {
    /// The globals' step of the damped reduced system.
    pub fn globals_step(&self, lambda: f64, floor: f64) -> Option<DVector<f64>> {
        let g = self.reduced.nrows();
        let mut damped = self.reduced.clone();
        for k in 0..g {
            damped[(k, k)] += lambda * self.reduced[(k, k)].max(floor);
        }
        let cholesky = damped.cholesky()?;
        Some(-cholesky.solve(&self.gradient))
    }
}

impl LinearSystem for SchurSystem {
    fn solve_damped(&self, lambda: f64, floor: f64) -> Option<DVector<f64>> {
        let dg = self.globals_step(lambda, floor)?;
        let g = dg.len();
        let mut dx = DVector::zeros(g + 3 * self.landmarks);
        dx.rows_mut(0, g).copy_from(&dg);
        for (k, gl, c_inv, grad_l) in &self.back {
            let dp = -c_inv * (grad_l + gl.transpose() * &dg);
            dx.fixed_rows_mut::<3>(g + 3 * k).copy_from(&dp);
        }
        Some(dx)
    }
}

/// [`SchurNormal`]s per time block, for a delete-one-block jackknife.
#[derive(Debug, Clone)]
pub struct BlockedNormal {
    /// One per time block.
    pub blocks: Vec<SchurNormal>,
}

impl BlockedNormal {
    /// The sums over all time blocks.
    pub fn totals(&self) -> SchurNormal {
        let mut totals = self.blocks[0].clone();
        for block in &self.blocks[1..] {
            totals.add(block, 1.0);
        }
        totals
    }

    /// The sums without time block `b`.
    pub fn without(&self, b: usize) -> SchurNormal {
        let mut totals = self.totals();
        totals.add(&self.blocks[b], -1.0);
        totals
    }

    /// Time blocks.
    pub fn len(&self) -> usize {
        self.blocks.len()
    }

    /// Whether there is no time block.
    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small problem with 2 globals and 3 landmarks, rows from a fixed pattern: the
    /// step through the Schur complement equals the dense solve of the full system.
    #[test]
    fn the_schur_step_equals_the_dense_solve() {
        let globals = 2;
        let landmarks = 3;
        let n = globals + 3 * landmarks;
        let mut normal = SchurNormal::new(globals, landmarks);
        let mut dense_h = DMatrix::<f64>::zeros(n, n);
        let mut dense_g = DVector::<f64>::zeros(n);
        for i in 0..40 {
            let t = i as f64;
            let s = i % landmarks;
            let jg = [(0.3 * t).sin() + 1.1, (0.7 * t).cos()];
            let jl = Vector3::new((1.3 * t).cos(), 0.5 + (0.2 * t).sin(), -1.0);
            let e = (0.9 * t).sin() * 0.1;
            let w = 1.0 + 0.05 * t;
            normal.add_residual(s, w, e, &jg, &jl);
            let mut row = DVector::<f64>::zeros(n);
            row[0] = jg[0];
            row[1] = jg[1];
            for k in 0..3 {
                row[globals + 3 * s + k] = jl[k];
            }
            dense_h += w * &row * row.transpose();
            dense_g += w * e * &row;
        }
        // One residual on the globals alone, as a prior would be.
        normal.add_global_residual(4.0, 0.2, &[1.0, -0.5]);
        let mut row = DVector::<f64>::zeros(n);
        row[0] = 1.0;
        row[1] = -0.5;
        dense_h += 4.0 * &row * row.transpose();
        dense_g += 4.0 * 0.2 * &row;
        normal.mirror();
        let dense = dense_h.clone().cholesky().map(|c| -c.solve(&dense_g));
        let schur = normal.system(1).solve_damped(0.0, 0.0);
        let (Some(dense), Some(schur)) = (dense, schur) else {
            panic!("singular");
        };
        assert!((&dense - &schur).amax() < 1e-10, "{dense} vs {schur}");
        // The reduced information's inverse is the globals' block of the full inverse.
        let (s, _) = normal.reduce(1);
        let full = dense_h
            .try_inverse()
            .unwrap_or_else(|| DMatrix::zeros(n, n));
        let marginal = covariance(&s, 1.0).unwrap_or_else(|| DMatrix::zeros(2, 2));
        assert!((marginal - full.view((0, 0), (2, 2))).amax() < 1e-10);
    }

    #[test]
    fn held_parameters_do_not_move_and_blocks_subtract() {
        let mut normal = SchurNormal::new(2, 1);
        for i in 0..10 {
            let t = i as f64;
            normal.add_residual(0, 1.0, t.sin(), &[1.0, t], &Vector3::new(t.cos(), 1.0, t));
        }
        normal.mirror();
        let mut reduced = normal.reduce(1);
        hold(&mut reduced, [0]);
        let step = normal
            .system_from(reduced, 1)
            .solve_damped(0.0, 0.0)
            .unwrap_or_else(|| DVector::zeros(5));
        assert_eq!(step[0], 0.0);
        assert!(step[1] != 0.0);
        let blocked = BlockedNormal {
            blocks: vec![normal.clone(), normal.clone()],
        };
        let one = blocked.without(1);
        assert_eq!(one.landmarks[0].count, 10);
        assert!((&one.landmarks[0].gg - &normal.landmarks[0].gg).amax() < 1e-12);
    }
}
