//! The damped Gauss–Newton / Levenberg–Marquardt driver.

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// Linearised normal equations `H Δ = −g` at some parameters, solvable damped.
pub trait LinearSystem {
    /// The step `Δ` solving `(H + λ D) Δ = −g`, `D` the diagonal of `H` with each entry
    /// at least `floor` (Marquardt's scaling); `None` when the damped matrix is not
    /// positive definite. `λ = 0` is the Gauss–Newton step.
    fn solve_damped(&self, lambda: f64, floor: f64) -> Option<DVector<f64>>;
}

/// A nonlinear least-squares problem: parameters, the cost at them, and the normal
/// equations of the cost there.
pub trait Problem {
    /// The linear system [`Problem::linearize`] returns.
    type System: LinearSystem;

    /// The current parameters.
    fn parameters(&self) -> DVector<f64>;

    /// Moves to `x` (a problem may normalise it, e.g. wrap an angle).
    fn set_parameters(&mut self, x: &DVector<f64>);

    /// The cost at the current parameters (any consistent scale: the driver only
    /// compares costs).
    fn cost(&self) -> f64;

    /// The normal equations at the current parameters.
    fn linearize(&self) -> Self::System;

    /// The size of a step, compared with [`Config::step_tolerance`]: by default the
    /// largest entry; a problem may measure only the parameters it is solved for.
    fn step_size(&self, step: &DVector<f64>) -> f64 {
        step.amax()
    }
}

/// How a step is kept from raising the cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// Levenberg–Marquardt: `λ` times the diagonal added to the normal matrix; a step
    /// that raises the cost multiplies `λ` by `grow` and is solved again, an accepted
    /// one divides it by `shrink`; the iteration gives up once `λ` reaches `max`.
    Marquardt {
        /// `λ` of the first iteration.
        initial: f64,
        /// Divisor of `λ` after an accepted step (above 1).
        shrink: f64,
        /// Factor on `λ` after a refused step (above 1).
        grow: f64,
        /// Smallest `λ`.
        min: f64,
        /// `λ` at which the driver stops with [`Stop::NoProgress`].
        max: f64,
        /// Smallest diagonal entry the damping scales by.
        diagonal_floor: f64,
    },
    /// Gauss–Newton with the step halved (at most `halvings` tries) until the cost does
    /// not grow: for a problem started at its optimum's doorstep.
    LineSearch {
        /// Tries of the step, each half the last.
        halvings: usize,
    },
}

impl Damping {
    /// Marquardt's damping from `λ = 10⁻⁴`: ×4 on a refusal, ÷3 on an acceptance,
    /// within `[10⁻⁹, 10⁸)`.
    pub const MARQUARDT: Damping = Damping::Marquardt {
        initial: 1e-4,
        shrink: 3.0,
        grow: 4.0,
        min: 1e-9,
        max: 1e8,
        diagonal_floor: f64::MIN_POSITIVE,
    };
}

/// Settings of [`minimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Most iterations (each one linearisation, and one accepted step or a stop).
    pub max_iterations: usize,
    /// The damping.
    pub damping: Damping,
    /// Converged when an accepted step lowers the cost by less than this fraction of it;
    /// `None`: no such test.
    pub relative_tolerance: Option<f64>,
    /// Converged when an accepted step's [`Problem::step_size`] is below this.
    pub step_tolerance: f64,
}

impl Default for Config {
    /// Marquardt's damping, 100 iterations, converged at a relative decrease of 10⁻¹⁰.
    fn default() -> Self {
        Self {
            max_iterations: 100,
            damping: Damping::MARQUARDT,
            relative_tolerance: Some(1e-10),
            step_tolerance: 0.0,
        }
    }
}

/// Why [`minimize`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// A step met a tolerance (or the cost is zero).
    Converged,
    /// The iteration limit was reached.
    MaxIterations,
    /// No step could lower the cost (the damping grew past its limit, the step halved
    /// to nothing, or the normal matrix is singular).
    NoProgress,
    /// Nothing to optimise (no free parameter or no residual).
    Trivial,
}

/// What [`minimize`] did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Iterations taken (one linearisation each).
    pub iterations: usize,
    /// Cost before.
    pub initial_cost: f64,
    /// Cost after.
    pub final_cost: f64,
    /// Why it stopped.
    pub stop: Stop,
}

impl Report {
    /// The report of a problem with nothing to optimise, at `cost`.
    pub fn trivial(cost: f64) -> Self {
        Self {
            iterations: 0,
            initial_cost: cost,
            final_cost: cost,
            stop: Stop::Trivial,
        }
    }

    /// Whether it stopped at a tolerance.
    pub fn converged(&self) -> bool {
        self.stop == Stop::Converged
    }
}

/// Minimises `problem` from its current parameters and leaves it at the best
/// parameters found (a step is kept only when it does not raise the cost).
pub fn minimize<P: Problem>(problem: &mut P, config: &Config) -> Report {
    let initial_cost = problem.cost();
    if problem.parameters().is_empty() {
        return Report::trivial(initial_cost);
    }
    let mut cost = initial_cost;
    let mut lambda = match config.damping {
        Damping::Marquardt { initial, .. } => initial,
        Damping::LineSearch { .. } => 0.0,
    };
    let mut stop = Stop::MaxIterations;
    let mut iterations = 0;
    while iterations < config.max_iterations {
        iterations += 1;
        let system = problem.linearize();
        let x0 = problem.parameters();
        let accepted = match config.damping {
            Damping::Marquardt {
                shrink,
                grow,
                min,
                max,
                diagonal_floor,
                ..
            } => {
                let mut accepted = None;
                while lambda < max {
                    let Some(step) = system.solve_damped(lambda, diagonal_floor) else {
                        lambda *= grow;
                        continue;
                    };
                    problem.set_parameters(&(&x0 + &step));
                    let trial = problem.cost();
                    if trial <= cost {
                        accepted = Some((trial, problem.step_size(&step)));
                        lambda = (lambda / shrink).max(min);
                        break;
                    }
                    lambda *= grow;
                }
                accepted
            }
            Damping::LineSearch { halvings } => system.solve_damped(0.0, 0.0).and_then(|step| {
                let mut scale = 1.0;
                for _ in 0..halvings {
                    problem.set_parameters(&(&x0 + scale * &step));
                    let trial = problem.cost();
                    if trial <= cost {
                        return Some((trial, problem.step_size(&step)));
                    }
                    scale *= 0.5;
                }
                None
            }),
        };
        let Some((trial, step_size)) = accepted else {
            problem.set_parameters(&x0);
            stop = if cost == 0.0 {
                Stop::Converged
            } else {
                Stop::NoProgress
            };
            break;
        };
        let decrease = cost - trial;
        let previous = cost;
        cost = trial;
        let small_decrease = config
            .relative_tolerance
            .is_some_and(|tolerance| decrease / previous.max(f64::MIN_POSITIVE) < tolerance);
        if step_size < config.step_tolerance || small_decrease {
            stop = Stop::Converged;
            break;
        }
    }
    Report {
        iterations,
        initial_cost,
        final_cost: cost,
        stop,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::SchurNormal;
    use nalgebra::DMatrix;

    /// Rosenbrock's valley as least squares, `r = (10 (y − x²), 1 − x)`: its minimum
    /// is exactly (1, 1) with cost 0.
    struct Rosenbrock {
        x: DVector<f64>,
    }

    impl Rosenbrock {
        fn residuals(&self) -> ([f64; 2], [[f64; 2]; 2]) {
            let (x, y) = (self.x[0], self.x[1]);
            (
                [10.0 * (y - x * x), 1.0 - x],
                [[-20.0 * x, 10.0], [-1.0, 0.0]],
            )
        }
    }

    impl Problem for Rosenbrock {
        type System = crate::lsq::SchurSystem;
        fn parameters(&self) -> DVector<f64> {
            self.x.clone()
        }
        fn set_parameters(&mut self, x: &DVector<f64>) {
            self.x.copy_from(x);
        }
        fn cost(&self) -> f64 {
            let (r, _) = self.residuals();
            r[0] * r[0] + r[1] * r[1]
        }
        fn linearize(&self) -> Self::System {
            let (r, j) = self.residuals();
            let mut normal = SchurNormal::new(2, 0);
            for (e, row) in r.iter().zip(&j) {
                normal.add_global_residual(1.0, *e, row);
            }
            normal.mirror();
            normal.system(1)
        }
    }

    #[test]
    fn marquardt_finds_the_exact_minimum_of_rosenbrock() {
        let mut problem = Rosenbrock {
            x: DVector::from_vec(vec![-1.2, 1.0]),
        };
        let report = minimize(&mut problem, &Config::default());
        assert_eq!(report.stop, Stop::Converged, "{report:?}");
        assert!(report.final_cost < 1e-20, "{report:?}");
        assert!((problem.x[0] - 1.0).abs() < 1e-9 && (problem.x[1] - 1.0).abs() < 1e-9);
        assert!(report.initial_cost > 20.0);
    }

    /// A linear problem: one Gauss–Newton step lands on the normal equations' solution.
    #[test]
    fn gauss_newton_solves_a_linear_problem_in_one_step() {
        struct Line {
            x: DVector<f64>,
        }
        let a = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0]);
        let b = DVector::from_vec(vec![1.0, 2.9, 5.1, 7.0]);
        impl Line {
            fn residual(&self, a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
                a * &self.x - b
            }
        }
        struct Fit<'a> {
            line: Line,
            a: &'a DMatrix<f64>,
            b: &'a DVector<f64>,
        }
        impl Problem for Fit<'_> {
            type System = crate::lsq::SchurSystem;
            fn parameters(&self) -> DVector<f64> {
                self.line.x.clone()
            }
            fn set_parameters(&mut self, x: &DVector<f64>) {
                self.line.x.copy_from(x);
            }
            fn cost(&self) -> f64 {
                self.line.residual(self.a, self.b).norm_squared()
            }
            fn linearize(&self) -> Self::System {
                let r = self.line.residual(self.a, self.b);
                let mut normal = SchurNormal::new(2, 0);
                for i in 0..4 {
                    normal.add_global_residual(1.0, r[i], &[self.a[(i, 0)], self.a[(i, 1)]]);
                }
                normal.mirror();
                normal.system(1)
            }
        }
        let mut fit = Fit {
            line: Line {
                x: DVector::zeros(2),
            },
            a: &a,
            b: &b,
        };
        let config = Config {
            max_iterations: 1,
            damping: Damping::LineSearch { halvings: 1 },
            relative_tolerance: None,
            step_tolerance: 0.0,
        };
        minimize(&mut fit, &config);
        let exact = (a.transpose() * &a)
            .cholesky()
            .map(|c| c.solve(&(a.transpose() * &b)))
            .unwrap_or_else(|| DVector::zeros(2));
        assert!(
            (&fit.line.x - &exact).amax() < 1e-12,
            "{} vs {exact}",
            fit.line.x
        );
    }
}
