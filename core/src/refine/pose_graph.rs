//! A pose graph over submap anchors, solved by Levenberg–Marquardt on its dense normal
//! equations with a robust (Cauchy) kernel on the registration edges.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Serialize;

use super::Pose2;
use crate::frames::wrap_angle;

/// Where a constraint comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeKind {
    /// Consecutive anchors, from the EKF trajectory.
    Odometry,
    /// Registration of two submaps adjacent in time.
    Sequential,
    /// Registration of two submaps far apart in time (a loop closure).
    Loop,
}

/// A relative-pose constraint: anchor `to` seen from anchor `from` is `measurement`.
///
/// Residual (frame of `from`):
/// `e = [R(θ_i)ᵀ (t_j − t_i) − z_t ; wrap(θ_j − θ_i − z_θ)]`, cost `½ ρ(eᵀ Ω e)`
/// with ρ the identity for odometry edges and Cauchy `c² ln(1 + s/c²)` for
/// registration edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// Index of the anchor the measurement is expressed in.
    pub from: usize,
    /// Index of the anchor measured.
    pub to: usize,
    /// `from_from_to`.
    pub measurement: Pose2,
    /// Information (inverse covariance) of (x, y, θ) in `from`'s frame.
    pub information: Matrix3<f64>,
    /// What made the constraint.
    pub kind: EdgeKind,
}

impl Edge {
    /// The residual `e` for anchors `i` (from) and `j` (to).
    pub fn residual(&self, i: &Pose2, j: &Pose2) -> Vector3<f64> {
        let (sin, cos) = i.yaw_rad.sin_cos();
        let (dx, dy) = (j.x_m - i.x_m, j.y_m - i.y_m);
        Vector3::new(
            cos * dx + sin * dy - self.measurement.x_m,
            -sin * dx + cos * dy - self.measurement.y_m,
            wrap_angle(j.yaw_rad - i.yaw_rad - self.measurement.yaw_rad),
        )
    }

    /// `∂e/∂x_i` and `∂e/∂x_j`.
    pub fn jacobians(&self, i: &Pose2, j: &Pose2) -> (Matrix3<f64>, Matrix3<f64>) {
        let (sin, cos) = i.yaw_rad.sin_cos();
        let (dx, dy) = (j.x_m - i.x_m, j.y_m - i.y_m);
        let a = Matrix3::new(
            -cos,
            -sin,
            -sin * dx + cos * dy,
            sin,
            -cos,
            -cos * dx - sin * dy,
            0.0,
            0.0,
            -1.0,
        );
        let b = Matrix3::new(cos, sin, 0.0, -sin, cos, 0.0, 0.0, 0.0, 1.0);
        (a, b)
    }

    /// The squared Mahalanobis norm `eᵀ Ω e`.
    pub fn chi2(&self, nodes: &[Pose2]) -> f64 {
        let e = self.residual(&nodes[self.from], &nodes[self.to]);
        (e.transpose() * self.information * e)[(0, 0)]
    }

    fn is_robust(&self) -> bool {
        self.kind != EdgeKind::Odometry
    }
}

/// Settings of [`PoseGraph::optimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// Largest number of iterations.
    pub max_iterations: usize,
    /// Cauchy scale c on `√(eᵀΩe)` of registration edges.
    pub cauchy_scale: f64,
    /// Stop when the relative cost decrease falls below this.
    pub relative_tolerance: f64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            cauchy_scale: 3.0,
            relative_tolerance: 1e-10,
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The cost stopped decreasing (relative tolerance).
    Converged,
    /// The iteration limit was reached.
    MaxIterations,
    /// No step could decrease the cost (the damping grew past its limit).
    NoProgress,
    /// Nothing to optimise (no free anchor or no edge).
    Trivial,
}

/// What [`PoseGraph::optimize`] did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolverReport {
    /// Iterations taken (accepted or not).
    pub iterations: usize,
    /// Robust cost before.
    pub initial_cost: f64,
    /// Robust cost after.
    pub final_cost: f64,
    /// Why it stopped.
    pub stop: StopReason,
}

/// Anchors (the first fixed: it carries the map frame) and relative constraints.
#[derive(Debug, Clone, Default)]
pub struct PoseGraph {
    /// `world_from_anchor` of each anchor.
    pub nodes: Vec<Pose2>,
    /// The constraints.
    pub edges: Vec<Edge>,
}

impl PoseGraph {
    /// The robust total cost `Σ ½ ρ(eᵀΩe)`.
    pub fn cost(&self, config: &SolverConfig) -> f64 {
        self.cost_of(&self.nodes, config)
    }

    fn cost_of(&self, nodes: &[Pose2], config: &SolverConfig) -> f64 {
        self.edges
            .iter()
            .map(|edge| {
                let s = edge.chi2(nodes);
                0.5 * if edge.is_robust() {
                    cauchy(s, config.cauchy_scale)
                } else {
                    s
                }
            })
            .sum()
    }

    /// Levenberg–Marquardt with the first node held fixed; the robust kernel enters as
    /// iteratively reweighted least squares (weight `ρ'(s) = 1 / (1 + s/c²)`).
    pub fn optimize(&mut self, config: &SolverConfig) -> SolverReport {
        let initial_cost = self.cost(config);
        let free = self.nodes.len().saturating_sub(1);
        if free == 0 || self.edges.is_empty() {
            return SolverReport {
                iterations: 0,
                initial_cost,
                final_cost: initial_cost,
                stop: StopReason::Trivial,
            };
        }
        let dim = 3 * free;
        let mut lambda = 1e-4;
        let mut cost = initial_cost;
        let mut stop = StopReason::MaxIterations;
        let mut iterations = 0;
        while iterations < config.max_iterations {
            iterations += 1;
            let (h, g) = self.normal_equations(config, dim);
            let mut accepted = false;
            while lambda < 1e12 {
                let mut damped = h.clone();
                for k in 0..dim {
                    damped[(k, k)] += lambda * (h[(k, k)].max(1e-9));
                }
                let Some(cholesky) = damped.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let step = cholesky.solve(&(-&g));
                let candidate = self.stepped(&step);
                let new_cost = self.cost_of(&candidate, config);
                if new_cost <= cost {
                    let decrease = cost - new_cost;
                    self.nodes = candidate;
                    let previous = cost;
                    cost = new_cost;
                    lambda = (lambda * 0.3).max(1e-12);
                    accepted = true;
                    if decrease <= config.relative_tolerance * previous.max(1e-300) {
                        stop = StopReason::Converged;
                    }
                    break;
                }
                lambda *= 10.0;
            }
            if !accepted {
                stop = if cost == 0.0 {
                    StopReason::Converged
                } else {
                    StopReason::NoProgress
                };
                break;
            }
            if stop == StopReason::Converged {
                break;
            }
        }
        SolverReport {
            iterations,
            initial_cost,
            final_cost: cost,
            stop,
        }
    }

    fn normal_equations(&self, config: &SolverConfig, dim: usize) -> (DMatrix<f64>, DVector<f64>) {
        let mut h = DMatrix::<f64>::zeros(dim, dim);
        let mut g = DVector::<f64>::zeros(dim);
        for edge in &self.edges {
            let (xi, xj) = (&self.nodes[edge.from], &self.nodes[edge.to]);
            let e = edge.residual(xi, xj);
            let (a, b) = edge.jacobians(xi, xj);
            let weight = if edge.is_robust() {
                let s = (e.transpose() * edge.information * e)[(0, 0)];
                1.0 / (1.0 + s / (config.cauchy_scale * config.cauchy_scale))
            } else {
                1.0
            };
            let omega = edge.information * weight;
            let blocks = [(edge.from, a), (edge.to, b)];
            for (node_r, jr) in &blocks {
                let Some(r) = node_r.checked_sub(1) else {
                    continue;
                };
                let gr = jr.transpose() * omega * e;
                for k in 0..3 {
                    g[3 * r + k] += gr[k];
                }
                for (node_c, jc) in &blocks {
                    let Some(c) = node_c.checked_sub(1) else {
                        continue;
                    };
                    let block = jr.transpose() * omega * jc;
                    for u in 0..3 {
                        for v in 0..3 {
                            h[(3 * r + u, 3 * c + v)] += block[(u, v)];
                        }
                    }
                }
            }
        }
        (h, g)
    }

    fn stepped(&self, step: &DVector<f64>) -> Vec<Pose2> {
        let mut nodes = self.nodes.clone();
        for (k, node) in nodes.iter_mut().enumerate().skip(1) {
            let o = 3 * (k - 1);
            *node = Pose2::new(
                node.x_m + step[o],
                node.y_m + step[o + 1],
                node.yaw_rad + step[o + 2],
            );
        }
        nodes
    }
}

/// Cauchy `ρ(s) = c² ln(1 + s/c²)`.
fn cauchy(s: f64, c: f64) -> f64 {
    let c2 = c * c;
    c2 * (s / c2).ln_1p()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn analytic_jacobians_match_central_differences() {
        let edge = Edge {
            from: 0,
            to: 1,
            measurement: Pose2::new(0.3, -0.2, 0.4),
            information: Matrix3::identity(),
            kind: EdgeKind::Odometry,
        };
        let xi = Pose2::new(1.0, 2.0, 0.6);
        let xj = Pose2::new(1.7, 1.5, 1.3);
        let (a, b) = edge.jacobians(&xi, &xj);
        let h = 1e-6;
        for k in 0..3 {
            let bump = |p: &Pose2, d: f64| {
                let mut v = [p.x_m, p.y_m, p.yaw_rad];
                v[k] += d;
                Pose2::new(v[0], v[1], v[2])
            };
            let da = (edge.residual(&bump(&xi, h), &xj) - edge.residual(&bump(&xi, -h), &xj))
                / (2.0 * h);
            let db = (edge.residual(&xi, &bump(&xj, h)) - edge.residual(&xi, &bump(&xj, -h)))
                / (2.0 * h);
            for r in 0..3 {
                assert!((da[r] - a[(r, k)]).abs() < 1e-7, "A[{r},{k}]");
                assert!((db[r] - b[(r, k)]).abs() < 1e-7, "B[{r},{k}]");
            }
        }
    }

    /// A square loop of 4 × 5 poses, odometry with a heading and scale bias (drift),
    /// exact closures at the corners: the solution comes back to the truth within the
    /// bow that a constant heading bias leaves between closures (≈ 0.01 rad × 5 m × 5/8).
    #[test]
    fn a_synthetic_loop_recovers_the_truth() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut truth = vec![Pose2::default()];
        for side in 0..4 {
            for step in 0..5 {
                let last = *truth.last().unwrap_or(&Pose2::default());
                let turn = if step == 4 && side < 3 {
                    std::f64::consts::FRAC_PI_2
                } else {
                    0.0
                };
                truth.push(last.compose(&Pose2::new(1.0, 0.0, turn)));
            }
        }
        let n = truth.len();
        let sigma_t = 0.01;
        let sigma_r = 0.002;
        let mut graph = PoseGraph::default();
        let mut chain = vec![truth[0]];
        for k in 1..n {
            let true_rel = truth[k - 1].between(&truth[k]);
            // Drift: 3 % long and 0.01 rad per step to the left, plus noise.
            let measured = Pose2::new(
                true_rel.x_m * 1.03 + sigma_t * (rng.random::<f64>() - 0.5),
                true_rel.y_m + sigma_t * (rng.random::<f64>() - 0.5),
                true_rel.yaw_rad + 0.01 + sigma_r * (rng.random::<f64>() - 0.5),
            );
            let last = chain[k - 1];
            chain.push(last.compose(&measured));
            graph.edges.push(Edge {
                from: k - 1,
                to: k,
                measurement: measured,
                information: Matrix3::from_diagonal(&Vector3::new(
                    1.0 / 0.03f64.powi(2),
                    1.0 / 0.03f64.powi(2),
                    1.0 / 0.01f64.powi(2),
                )),
                kind: EdgeKind::Odometry,
            });
        }
        // The start corner is seen again from each corner and at the end (exact
        // closures), and two corners see each other across the loop.
        for (from, to) in [(0, 5), (0, 10), (0, 15), (0, n - 1), (5, 15)] {
            graph.edges.push(Edge {
                from,
                to,
                measurement: truth[from].between(&truth[to]),
                information: Matrix3::from_diagonal(&Vector3::new(1e4, 1e4, 1e5)),
                kind: EdgeKind::Loop,
            });
        }
        graph.nodes = chain.clone();
        let rms = |nodes: &[Pose2]| {
            (nodes
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a.x_m - b.x_m).powi(2) + (a.y_m - b.y_m).powi(2))
                .sum::<f64>()
                / n as f64)
                .sqrt()
        };
        let before = rms(&graph.nodes);
        let report = graph.optimize(&SolverConfig::default());
        let after = rms(&graph.nodes);
        assert!(report.final_cost < report.initial_cost);
        assert_eq!(report.stop, StopReason::Converged);
        assert!(before > 0.3, "before {before}");
        assert!(after < 0.15 * before, "before {before}, after {after}");
        assert!(after < 0.04, "after {after}");
        // The closures themselves hold.
        for corner in [5, 10, 15, n - 1] {
            let d = (graph.nodes[corner].x_m - truth[corner].x_m)
                .hypot(graph.nodes[corner].y_m - truth[corner].y_m);
            assert!(d < 0.01, "corner {corner}: {d}");
        }
    }

    #[test]
    fn a_robust_edge_limits_a_wrong_closure() {
        let mut graph = PoseGraph {
            nodes: vec![Pose2::default(), Pose2::new(1.0, 0.0, 0.0)],
            edges: vec![
                Edge {
                    from: 0,
                    to: 1,
                    measurement: Pose2::new(1.0, 0.0, 0.0),
                    information: Matrix3::identity() * 1e4,
                    kind: EdgeKind::Odometry,
                },
                Edge {
                    from: 0,
                    to: 1,
                    measurement: Pose2::new(6.0, 0.0, 0.0),
                    information: Matrix3::identity() * 1e4,
                    kind: EdgeKind::Loop,
                },
            ],
        };
        graph.optimize(&SolverConfig::default());
        assert!(
            (graph.nodes[1].x_m - 1.0).abs() < 0.01,
            "{:?}",
            graph.nodes[1]
        );
    }
}
