//! A pose graph over submap anchors, solved by Levenberg–Marquardt ([`crate::lsq`]) on
//! its block-sparse normal equations with a robust (Cauchy) kernel on the registration
//! edges.
//!
//! The anchors are numbered in time, so odometry and sequential edges make the normal
//! matrix block-banded and each loop closure widens one block row: the envelope
//! Cholesky of [`crate::lsq::SparseNormal`] stores and factors exactly that, in time
//! linear in the anchors for a drive's graph (see there), so a long recording's graph
//! costs what its edges cost, not the cube of its anchors.

use nalgebra::{DVector, Matrix3, Vector3};
use serde::Serialize;

use super::Pose2;
use crate::frames::wrap_angle;
use crate::lsq::{self, Damping, Loss, Problem, SparseNormal};

/// The report of [`PoseGraph::optimize`]: the toolkit's.
pub use crate::lsq::Report as SolverReport;
/// Why [`PoseGraph::optimize`] stopped: the toolkit's.
pub use crate::lsq::Stop as StopReason;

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

/// Anchors (the first fixed: it carries the map frame) and relative constraints.
#[derive(Debug, Clone, Default)]
pub struct PoseGraph {
    /// `world_from_anchor` of each anchor.
    pub nodes: Vec<Pose2>,
    /// The constraints.
    pub edges: Vec<Edge>,
}

impl SolverConfig {
    fn loss(&self) -> Loss {
        Loss::Cauchy {
            scale: self.cauchy_scale,
        }
    }
}

impl PoseGraph {
    /// The robust total cost `Σ ½ ρ(eᵀΩe)`.
    pub fn cost(&self, config: &SolverConfig) -> f64 {
        self.cost_of(&self.nodes, config)
    }

    fn cost_of(&self, nodes: &[Pose2], config: &SolverConfig) -> f64 {
        let loss = config.loss();
        self.edges
            .iter()
            .map(|edge| {
                let s = edge.chi2(nodes);
                0.5 * if edge.is_robust() {
                    loss.cost_of_squared(s)
                } else {
                    s
                }
            })
            .sum()
    }

    /// Levenberg–Marquardt with the first node held fixed; the robust kernel enters as
    /// iteratively reweighted least squares (weight `ρ'(s) = 1 / (1 + s/c²)`).
    pub fn optimize(&mut self, config: &SolverConfig) -> SolverReport {
        if self.nodes.len() < 2 || self.edges.is_empty() {
            return SolverReport::trivial(self.cost(config));
        }
        let settings = lsq::Config {
            max_iterations: config.max_iterations,
            damping: Damping::Marquardt {
                initial: 1e-4,
                shrink: 1.0 / 0.3,
                grow: 10.0,
                min: 1e-12,
                max: 1e12,
                diagonal_floor: 1e-9,
            },
            relative_tolerance: Some(config.relative_tolerance),
            step_tolerance: 0.0,
        };
        lsq::minimize(
            &mut GraphProblem {
                graph: self,
                config,
            },
            &settings,
        )
    }
}

/// The graph's free anchors `(x, y, θ)` after the first, as a least-squares problem.
struct GraphProblem<'a> {
    graph: &'a mut PoseGraph,
    config: &'a SolverConfig,
}

impl Problem for GraphProblem<'_> {
    type System = SparseNormal;

    fn parameters(&self) -> DVector<f64> {
        DVector::from_iterator(
            3 * (self.graph.nodes.len() - 1),
            self.graph.nodes[1..]
                .iter()
                .flat_map(|n| [n.x_m, n.y_m, n.yaw_rad]),
        )
    }

    fn set_parameters(&mut self, x: &DVector<f64>) {
        for (k, node) in self.graph.nodes.iter_mut().enumerate().skip(1) {
            let o = 3 * (k - 1);
            *node = Pose2::new(x[o], x[o + 1], x[o + 2]);
        }
    }

    fn cost(&self) -> f64 {
        self.graph.cost(self.config)
    }

    /// `JᵀWJ` and `JᵀWe` over the free anchors (the first anchor's rows dropped), with
    /// the Cauchy weight of each registration edge at its residual.
    fn linearize(&self) -> SparseNormal {
        let graph = &*self.graph;
        let free = graph.nodes.len() - 1;
        let pairs = graph
            .edges
            .iter()
            .filter_map(|e| Some((e.from.checked_sub(1)?, e.to.checked_sub(1)?)));
        let mut normal = SparseNormal::with_blocks(free, pairs);
        let loss = self.config.loss();
        for edge in &graph.edges {
            let (xi, xj) = (&graph.nodes[edge.from], &graph.nodes[edge.to]);
            let e = edge.residual(xi, xj);
            let (a, b) = edge.jacobians(xi, xj);
            let weight = if edge.is_robust() {
                loss.weight_of_squared((e.transpose() * edge.information * e)[(0, 0)])
            } else {
                1.0
            };
            let omega = edge.information * weight;
            let blocks = [(edge.from.checked_sub(1), a), (edge.to.checked_sub(1), b)];
            for (r, jr) in blocks.iter().filter_map(|(r, j)| Some(((*r)?, j))) {
                normal.add_gradient(r, &(jr.transpose() * omega * e));
                normal.add_block(r, r, &(jr.transpose() * omega * jr));
            }
            if let (Some(r), Some(c)) = (blocks[0].0, blocks[1].0) {
                let m = a.transpose() * omega * b;
                if r == c {
                    normal.add_block(r, r, &(m + m.transpose()));
                } else {
                    normal.add_block(r, c, &m);
                }
            }
        }
        normal
    }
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

    /// A long recording's graph: ten laps of a 200-anchor circle (2 000 anchors), every
    /// anchor closed to the one a lap earlier every 10 anchors, exact measurements, and
    /// the anchors started from a biased dead reckoning (2 % long, 0.5 mrad a step to the
    /// left: metres off by the end). The truth costs nothing, so the solver must land on
    /// it.
    #[test]
    fn a_long_graph_with_many_closures_is_solved_to_the_truth() {
        let per_lap = 200;
        let laps = 10;
        let n = per_lap * laps;
        let step = Pose2::new(0.1, 0.0, std::f64::consts::TAU / per_lap as f64);
        let biased = Pose2::new(0.102, 0.0, step.yaw_rad + 5e-4);
        let mut truth = vec![Pose2::default()];
        let mut start = vec![Pose2::default()];
        let mut graph = PoseGraph::default();
        for k in 1..n {
            truth.push(truth[k - 1].compose(&step));
            start.push(start[k - 1].compose(&biased));
            graph.edges.push(Edge {
                from: k - 1,
                to: k,
                measurement: step,
                information: Matrix3::from_diagonal(&Vector3::new(1e4, 1e4, 1e5)),
                kind: EdgeKind::Odometry,
            });
        }
        for k in (per_lap..n).step_by(10) {
            graph.edges.push(Edge {
                from: k - per_lap,
                to: k,
                measurement: truth[k - per_lap].between(&truth[k]),
                information: Matrix3::from_diagonal(&Vector3::new(1e4, 1e4, 1e5)),
                kind: EdgeKind::Loop,
            });
        }
        graph.nodes = start;
        let worst = |nodes: &[Pose2]| {
            nodes
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a.x_m - b.x_m).hypot(a.y_m - b.y_m))
                .fold(0.0, f64::max)
        };
        let before = worst(&graph.nodes);
        let report = graph.optimize(&SolverConfig::default());
        let after = worst(&graph.nodes);
        assert_eq!(report.stop, StopReason::Converged, "{report:?}");
        assert!(before > 1.0, "before {before}");
        assert!(after < 1e-6, "before {before}, after {after}, {report:?}");
    }
}
