//! Block-sparse symmetric normal equations and their Cholesky factorisation in
//! envelope (profile) storage, the blocks ordered by reverse Cuthill–McKee.
//!
//! Why this solver: the systems here are pose graphs over the anchors of one
//! recording. A Cholesky factor fills in nothing outside the envelope of its matrix
//! (row `i` of `L` starts where row `i` of `H` does), so storing each row from its first
//! non-zero is exact, and factoring costs about `Σᵢ wᵢ²` (`wᵢ` the width of row `i`)
//! against the dense `n³/3`. Numbered in time, odometry and sequential registrations
//! make the matrix block-banded, but a loop closure back by a whole lap widens every row
//! of the next lap to it. Reverse Cuthill–McKee renumbers the anchors breadth-first
//! from a peripheral one, so that anchors joined by an edge get near numbers: a drive
//! that laps the same room `m` times then has an envelope `m` blocks or so wide, and the
//! factorisation is linear in the anchors. A general sparse Cholesky (a fill-reducing
//! ordering, a symbolic phase, supernodes) would gain on graphs like large 2D meshes,
//! which a drive does not make; this needs no dependency and about 150 lines.

use nalgebra::{DVector, Matrix3};

use super::LinearSystem;

/// A symmetric matrix in envelope storage (row `i` from column `first[i]` to the
/// diagonal, in the blocks' renumbered order) and a gradient: `H Δ = −g`.
#[derive(Debug, Clone)]
pub struct SparseNormal {
    /// The renumbered position of each block.
    position: Vec<usize>,
    /// First stored column of each (renumbered) row.
    first: Vec<usize>,
    /// Row `i`'s entries from `first[i]` to `i`.
    rows: Vec<Vec<f64>>,
    /// `g`.
    pub gradient: DVector<f64>,
}

/// Parameters per block (a planar pose: x, y, θ).
const BLOCK: usize = 3;

impl SparseNormal {
    /// Zero equations over `blocks` blocks of three parameters, with a non-zero block
    /// at each `(i, j)` of `pairs` (and the diagonal).
    pub fn with_blocks(blocks: usize, pairs: impl IntoIterator<Item = (usize, usize)>) -> Self {
        let mut neighbours = vec![Vec::new(); blocks];
        for (i, j) in pairs {
            if i != j && i < blocks && j < blocks {
                neighbours[i].push(j);
                neighbours[j].push(i);
            }
        }
        for list in &mut neighbours {
            list.sort_unstable();
            list.dedup();
        }
        let position = reverse_cuthill_mckee(&neighbours);
        let mut first_block: Vec<usize> = (0..blocks).collect();
        for (i, list) in neighbours.iter().enumerate() {
            for &j in list {
                let (a, b) = (position[i], position[j]);
                let (low, high) = (a.min(b), a.max(b));
                first_block[high] = first_block[high].min(low);
            }
        }
        let first: Vec<usize> = (0..BLOCK * blocks)
            .map(|i| BLOCK * first_block[i / BLOCK])
            .collect();
        let rows = first
            .iter()
            .enumerate()
            .map(|(i, &f)| vec![0.0; i - f + 1])
            .collect();
        Self {
            position,
            first,
            rows,
            gradient: DVector::zeros(BLOCK * blocks),
        }
    }

    /// Dimension.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether it has no parameter.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Entry `(i, j)`, `j ≤ i`, inside the envelope.
    fn entry(&mut self, i: usize, j: usize) -> &mut f64 {
        let f = self.first[i];
        &mut self.rows[i][j - f]
    }

    /// Adds `m` at block `(i, j)` and `mᵀ` at `(j, i)` (once, for `i = j`: `m` must then
    /// be symmetric). Block `(max, min)` must have been declared.
    pub fn add_block(&mut self, i: usize, j: usize, m: &Matrix3<f64>) {
        let (i, j) = (self.position[i], self.position[j]);
        let (high, low, m) = if i >= j {
            (i, j, *m)
        } else {
            (j, i, m.transpose())
        };
        for u in 0..BLOCK {
            for v in 0..BLOCK {
                let (r, c) = (BLOCK * high + u, BLOCK * low + v);
                if c <= r {
                    *self.entry(r, c) += m[(u, v)];
                }
            }
        }
    }

    /// Adds `v` to block `i` of the gradient.
    pub fn add_gradient(&mut self, i: usize, v: &nalgebra::Vector3<f64>) {
        for k in 0..BLOCK {
            self.gradient[BLOCK * i + k] += v[k];
        }
    }

    /// The Cholesky factor `L` (same envelope) of `H + λ diag(max(Hᵢᵢ, floor))`;
    /// `None` unless positive definite.
    fn factor(&self, lambda: f64, floor: f64) -> Option<Vec<Vec<f64>>> {
        let n = self.len();
        let mut l: Vec<Vec<f64>> = self.rows.clone();
        for i in 0..n {
            let fi = self.first[i];
            let d = l[i][i - fi];
            l[i][i - fi] = d + lambda * d.max(floor);
            for j in fi..i {
                let fj = self.first[j];
                let k0 = fi.max(fj);
                let mut sum = l[i][j - fi];
                for k in k0..j {
                    sum -= l[i][k - fi] * l[j][k - fj];
                }
                l[i][j - fi] = sum / l[j][j - fj];
            }
            let mut d = l[i][i - fi];
            for k in fi..i {
                d -= l[i][k - fi] * l[i][k - fi];
            }
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            l[i][i - fi] = d.sqrt();
        }
        Some(l)
    }

    /// `x` solving `L Lᵀ x = b` with the factor of [`Self::factor`].
    fn substitute(&self, l: &[Vec<f64>], b: &DVector<f64>) -> DVector<f64> {
        let n = self.len();
        let mut x = b.clone();
        for i in 0..n {
            let fi = self.first[i];
            let mut sum = x[i];
            for k in fi..i {
                sum -= l[i][k - fi] * x[k];
            }
            x[i] = sum / l[i][i - fi];
        }
        for i in (0..n).rev() {
            let fi = self.first[i];
            x[i] /= l[i][i - fi];
            let xi = x[i];
            for k in fi..i {
                x[k] -= l[i][k - fi] * xi;
            }
        }
        x
    }
}

/// [`SparseNormal`] as the linear system of a step.
pub type SparseSystem = SparseNormal;

impl LinearSystem for SparseNormal {
    fn solve_damped(&self, lambda: f64, floor: f64) -> Option<DVector<f64>> {
        let l = self.factor(lambda, floor)?;
        let n = self.len();
        let at = |i: usize| BLOCK * self.position[i / BLOCK] + i % BLOCK;
        let mut b = DVector::zeros(n);
        for i in 0..n {
            b[at(i)] = -self.gradient[i];
        }
        let x = self.substitute(&l, &b);
        Some(DVector::from_fn(n, |i, _| x[at(i)]))
    }
}

/// The renumbered position of each node of the graph `neighbours` (sorted adjacency
/// lists): reverse Cuthill–McKee, each connected part breadth-first from a
/// pseudo-peripheral node, neighbours in order of degree.
fn reverse_cuthill_mckee(neighbours: &[Vec<usize>]) -> Vec<usize> {
    let n = neighbours.len();
    let degree = |i: usize| neighbours[i].len();
    let mut visited = vec![false; n];
    let mut order = Vec::with_capacity(n);
    // Breadth-first from `start` over unvisited nodes: the levels, marking nothing.
    let levels = |start: usize, visited: &[bool]| {
        let mut seen = visited.to_vec();
        seen[start] = true;
        let mut levels = vec![vec![start]];
        loop {
            let mut next = Vec::new();
            for &u in levels.last().into_iter().flatten() {
                for &v in &neighbours[u] {
                    if !seen[v] {
                        seen[v] = true;
                        next.push(v);
                    }
                }
            }
            if next.is_empty() {
                return levels;
            }
            levels.push(next);
        }
    };
    while let Some(seed) = (0..n).filter(|&i| !visited[i]).min_by_key(|&i| degree(i)) {
        // A pseudo-peripheral start: the lowest-degree node of the last level, while
        // that makes the level structure deeper.
        let mut start = seed;
        let mut depth = levels(start, &visited).len();
        for _ in 0..8 {
            let last = levels(start, &visited);
            let Some(&candidate) = last
                .last()
                .and_then(|l| l.iter().min_by_key(|&&i| degree(i)))
            else {
                break;
            };
            let deeper = levels(candidate, &visited).len();
            if deeper <= depth {
                break;
            }
            (start, depth) = (candidate, deeper);
        }
        visited[start] = true;
        let mut head = order.len();
        order.push(start);
        while head < order.len() {
            let u = order[head];
            head += 1;
            let mut next: Vec<usize> = neighbours[u]
                .iter()
                .copied()
                .filter(|&v| !visited[v])
                .collect();
            next.sort_by_key(|&v| degree(v));
            for v in next {
                visited[v] = true;
                order.push(v);
            }
        }
    }
    let mut position = vec![0; n];
    for (k, &node) in order.iter().rev().enumerate() {
        position[node] = k;
    }
    position
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Vector3};

    /// A chain of 30 blocks with two closures across it: the envelope solve equals the
    /// dense one, damped and not.
    #[test]
    fn the_envelope_solve_equals_the_dense_solve() {
        let blocks = 30;
        let mut pairs: Vec<(usize, usize)> = (1..blocks).map(|i| (i - 1, i)).collect();
        pairs.extend([(0, 29), (4, 17)]);
        let mut sparse = SparseNormal::with_blocks(blocks, pairs.iter().copied());
        let n = 3 * blocks;
        let mut dense = DMatrix::<f64>::zeros(n, n);
        let mut gradient = DVector::<f64>::zeros(n);
        let block = |t: f64| {
            let a = Matrix3::new(
                1.0 + t.sin(),
                0.2,
                t.cos(),
                0.1 * t,
                2.0,
                -0.3,
                0.0,
                0.5,
                1.0,
            );
            a.transpose() * a
        };
        for (e, &(i, j)) in pairs.iter().enumerate() {
            let t = e as f64;
            // An edge adds [A; −A] ⊗ …: diagonal blocks +M, off-diagonal −M.
            let m = block(t);
            sparse.add_block(i, i, &m);
            sparse.add_block(j, j, &m);
            sparse.add_block(i, j, &(-m));
            for u in 0..3 {
                for v in 0..3 {
                    dense[(3 * i + u, 3 * i + v)] += m[(u, v)];
                    dense[(3 * j + u, 3 * j + v)] += m[(u, v)];
                    dense[(3 * i + u, 3 * j + v)] -= m[(u, v)];
                    dense[(3 * j + u, 3 * i + v)] -= m[(v, u)];
                }
            }
            let g = Vector3::new(t.sin(), 0.3, -t.cos());
            sparse.add_gradient(j, &g);
            for k in 0..3 {
                gradient[3 * j + k] += g[k];
            }
        }
        // A prior on the first block makes it positive definite.
        let prior = Matrix3::identity() * 10.0;
        sparse.add_block(0, 0, &prior);
        for k in 0..3 {
            dense[(k, k)] += 10.0;
        }
        for lambda in [0.0, 0.5] {
            let mut damped = dense.clone();
            for k in 0..n {
                damped[(k, k)] += lambda * dense[(k, k)];
            }
            let expected = damped.cholesky().map(|c| c.solve(&(-&gradient)));
            let got = sparse.solve_damped(lambda, 0.0);
            let (Some(expected), Some(got)) = (expected, got) else {
                panic!("not positive definite");
            };
            assert!(
                (&expected - &got).amax() < 1e-9 * expected.amax(),
                "λ {lambda}: {}",
                (&expected - &got).amax()
            );
        }
    }

    #[test]
    fn a_singular_system_has_no_step() {
        let sparse = SparseNormal::with_blocks(2, [(0, 1)]);
        assert!(sparse.solve_damped(0.0, 0.0).is_none());
    }
}
