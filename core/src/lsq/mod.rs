//! The least-squares toolkit every estimator of `core` solves with: one damped
//! Gauss–Newton / Levenberg–Marquardt driver, the linear systems it steps through, robust
//! weights and the robust scale.
//!
//! ```text
//!  Problem (parameters, cost, linearize) ──► minimize ──► Report (iterations, cost, Stop)
//!        │                                     │ Damping::Marquardt: λ on the diagonal
//!        ▼                                     │ Damping::LineSearch: Gauss–Newton, halving
//!  LinearSystem: SchurSystem (a global block + 3-parameter landmark blocks, eliminated)
//!                SparseSystem (block-sparse normal equations, envelope Cholesky)
//! ```
//!
//! - [`minimize`] drives a [`Problem`]: it asks for the linearised normal equations at the
//!   current parameters, solves them damped, and keeps a step that does not raise the cost.
//! - [`SchurNormal`] gathers normal equations whose residuals each see the globals and at
//!   most one landmark (the mount angles and a trajectory correction as globals, the
//!   scene's planes as landmarks); [`SchurNormal::reduce`] eliminates the landmarks
//!   (`S = Σ_s G_s − B_s C_s⁻¹ B_sᵀ`) and [`SchurSystem`] solves the reduced system, then
//!   each landmark. The reduced information is also what the globals' covariance is
//!   made of ([`covariance`]).
//! - [`SparseNormal`] holds block-sparse normal equations (a pose graph over a long
//!   recording) and solves them by a Cholesky factorisation in envelope storage.
//! - [`truncated_step`] is the Gauss–Newton step along the constrained directions only,
//!   for a registration's association loop (ICP pairs the points anew before each step).
//! - [`Loss`] gives the robust weights of iteratively reweighted least squares (Huber,
//!   Cauchy); [`median`] and [`mad_sigma`] the robust scale they are set by.

mod driver;
mod robust;
mod schur;
mod sparse;
mod truncated;

pub use driver::{Config, Damping, LinearSystem, Problem, Report, Stop, minimize};
pub use robust::{Loss, mad_sigma, median};
pub use schur::{BlockedNormal, LandmarkBlock, SchurNormal, SchurSystem, covariance, hold, sigmas};
pub use sparse::{SparseNormal, SparseSystem};
pub use truncated::truncated_step;
