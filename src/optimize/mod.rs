//! Trust-region SQP for small, smooth, black-box problems with many inequality constraints.
//!
//! A generic solver: it knows nothing of the testbed (no domain imports). Its one user,
//! [`crate::refine`], chooses a 3-vector `x = (x1, x2, x3)` per trajectory leg by minimising a
//! smooth cost subject to up to ~50 000 smooth inequality constraints `g_i(x) <= 0` and box
//! bounds. Evaluations are expensive (0.1–1 ms for *all* constraints at once) and no analytic
//! derivatives exist, so the method is built around three facts:
//!
//! * **tiny dimension** — derivatives by forward finite differences (n evaluations reusing the
//!   iterate's, run in parallel with rayon; central differences on request), dense
//!   quasi-Newton Hessian (damped BFGS started as the identity in the scaled variables),
//!   dense `n x n` algebra;
//! * **many constraints, few of them matter** — only the *near-active* constraints are
//!   linearised (see [`SqpSettings::active_band`]); constraints that the linear model proves to
//!   stay clear of zero over the whole trust region are left out of the QP, and any constraint
//!   that a rejected trial point reveals as violated is added back;
//! * **robustness over speed** — every QP is solved by Clarabel's interior-point method, a box
//!   trust region (scaled per component by the bound ranges) globalises the steps with the
//!   `l1` exact-penalty merit function, and an *elastic* QP takes over whenever the
//!   linearisation is inconsistent, so the solver always returns a [`SqpStatus`] instead of
//!   failing.
//!
//! The API follows Clarabel.rs: a [`Problem`] trait describes the model, [`SqpSettings`] holds
//! every tunable with a documented default, and [`sqp`] returns an [`SqpResult`] whose
//! [`SqpStatus`] is plain data — the solver never panics on numerical trouble.
//!
//! # Algorithm (one iteration)
//!
//! At the iterate `x` with cost `f`, constraints `g`, gradient `∇f`, Jacobian `J`, BFGS matrix
//! `B`, trust radius `Δ` (relative) and penalty `μ`:
//!
//! 1. select the linearised set `A` (near-active, previously active, or forced);
//! 2. solve the QP
//!    `min ½ dᵀBd + ∇fᵀd  s.t.  g_i + ∇g_iᵀd <= 0 (i ∈ A),  lo <= x + d <= hi,  |d_j| <= Δ·s_j`
//!    where `s_j` is the bound range of component `j`;
//! 3. if it is infeasible, solve the *elastic* QP
//!    `min ½ dᵀBd + ∇fᵀd + μ Σ t_i  s.t.  g_i + ∇g_iᵀd <= t_i,  t >= 0` (same boxes),
//!    raising `μ` until the step achieves a fair share of the best possible linearised
//!    violation reduction (steering); if even the best reduction is zero, `x` is a stationary
//!    point of the violation and the run ends with [`SqpStatus::ConvergedInfeasible`];
//! 4. update `μ >= 1.5 max λ_i` from the QP multipliers (plain QP);
//! 5. compare the actual reduction of the merit `φ(x) = f(x) + μ Σ_i max(0, g_i(x))` with the
//!    reduction predicted by the `l1` QP model; accept if the ratio is `>= acceptance_ratio`,
//!    otherwise try one second-order correction (Maratos effect), otherwise shrink `Δ`;
//! 6. on acceptance recompute derivatives and update `B` with Powell-damped BFGS on the
//!    Lagrangian gradient difference.
//!
//! Convergence is declared when the iterate is feasible (`max g <= feasibility_tol`), the QP
//! step is not held back by the trust region, and either the scaled KKT residual of the QP
//! solution is below `kkt_tol` or the scaled step is below `step_tol`.
//!
//! # Example
//!
//! ```
//! use raffaello::optimize::{sqp, Evaluation, Problem, SqpSettings, SqpStatus};
//!
//! /// min (x0-2)² + (x1-1)²  s.t.  x0² + x1² <= 1
//! struct Disc;
//! impl Problem for Disc {
//!     fn dim(&self) -> usize { 2 }
//!     fn lower(&self) -> Vec<f64> { vec![-2.0, -2.0] }
//!     fn upper(&self) -> Vec<f64> { vec![2.0, 2.0] }
//!     fn eval(&self, x: &[f64]) -> Evaluation {
//!         Evaluation {
//!             cost: (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
//!             g: vec![x[0] * x[0] + x[1] * x[1] - 1.0],
//!         }
//!     }
//! }
//!
//! let r = sqp(&Disc, &[0.0, 0.0], &SqpSettings::default());
//! assert_eq!(r.status, SqpStatus::Converged);
//! let s = 5f64.sqrt();
//! assert!((r.x[0] - 2.0 / s).abs() < 1e-6 && (r.x[1] - 1.0 / s).abs() < 1e-6);
//! ```

mod fd;
#[cfg(test)]
#[path = "../../tests/support/problems.rs"]
mod problems;
mod qp;
mod settings;
mod solver;

use serde::{Deserialize, Serialize};

pub use fd::{finite_difference_jacobian, FdJacobian};

/// Finite-difference formula of the derivatives (see [`SqpSettings`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FdScheme {
    /// `(F(x+h) − F(x−h)) / 2h`: 2n evaluations per derivative, `O(h²)` error.
    Central,
    /// `(F(x+h) − F(x)) / h`, reusing `F(x)`: n evaluations, `O(h)` error.
    Forward,
}

/// Start of the quasi-Newton matrix (see [`SqpSettings`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HessianStart {
    /// `B0 = initial_hessian·I`, replaced by `(yᵀy/sᵀy)·I` at the first update.
    Identity,
    /// `B0 = initial_hessian·diag(1/s_j²)`: the identity in the scaled variables `x_j/s_j`.
    Scaled,
}
pub use settings::{defaults, SettingsError, SqpSettings};
pub use solver::sqp;

/// A smooth optimisation problem `min cost(x) s.t. g(x) <= 0, lower <= x <= upper`.
///
/// The evaluator is a black box: one call returns the cost and *all* constraint values.
/// It must be `Sync` because finite-difference evaluations run in parallel (rayon).
pub trait Problem: Sync {
    /// Number of variables `n`.
    fn dim(&self) -> usize;
    /// Lower bounds (length `n`; `f64::NEG_INFINITY` allowed).
    fn lower(&self) -> Vec<f64>;
    /// Upper bounds (length `n`; `f64::INFINITY` allowed).
    fn upper(&self) -> Vec<f64>;
    /// Cost and constraint values at `x` (always called with `lower <= x <= upper`).
    /// Every call must return the same number of constraints. Non-finite values are
    /// tolerated at trial points (the step is rejected) but not at the start point.
    fn eval(&self, x: &[f64]) -> Evaluation;
    /// Human-readable name of constraint `i` (used in verbose output only).
    fn constraint_name(&self, i: usize) -> String {
        format!("g[{i}]")
    }
}

/// Result of one evaluation of a [`Problem`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Objective value.
    pub cost: f64,
    /// Constraint values; `g_i <= 0` is feasible.
    pub g: Vec<f64>,
}

impl Evaluation {
    /// `true` if the cost and every constraint value are finite.
    pub fn is_finite(&self) -> bool {
        self.cost.is_finite() && self.g.iter().all(|v| v.is_finite())
    }

    /// `(max(0, max_i g_i), argmax_i g_i)`; `(0, 0)` without constraints.
    pub fn max_violation(&self) -> (f64, usize) {
        let mut worst = 0;
        let mut gmax = f64::NEG_INFINITY;
        for (i, &v) in self.g.iter().enumerate() {
            if v > gmax {
                gmax = v;
                worst = i;
            }
        }
        (gmax.max(0.0), worst)
    }

    /// `Σ_i max(0, g_i)` (the `l1` violation used by the merit function).
    pub fn l1_violation(&self) -> f64 {
        self.g.iter().map(|v| v.max(0.0)).sum()
    }
}

/// Why [`sqp`] stopped. Statuses are results, never panics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SqpStatus {
    /// Feasible first-order (KKT) point within the tolerances.
    Converged,
    /// Stationary point of the constraint violation with `max g > feasibility_tol`: the problem
    /// is locally infeasible. `x` minimises the `l1` violation locally; see `max_violation`.
    ConvergedInfeasible,
    /// `max_iterations` QP subproblems were solved without convergence.
    IterationLimit,
    /// The trust radius fell below `min_trust_radius` (no acceptable step; often noise).
    TrustRegionCollapsed,
    /// Clarabel failed on a QP subproblem (message: the QP status or setup error).
    QpFailure(String),
    /// The start point (or a finite-difference stencil) produced a non-finite value.
    NonFiniteEvaluation,
    /// Inconsistent input (dimensions, bounds, settings).
    InvalidInput(String),
}

/// One line of the iteration log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    /// Iteration (QP subproblem) index, from 0.
    pub iteration: usize,
    /// Cost at the iterate (after the step if it was accepted).
    pub cost: f64,
    /// `max(0, max_i g_i)` at the iterate (after the step if accepted).
    pub max_violation: f64,
    /// Scaled step `‖d ./ s‖∞` of the QP step (0 if no step was tried).
    pub step_norm: f64,
    /// Relative trust radius used by this QP.
    pub trust_radius: f64,
    /// Merit `f + μ Σ max(0, g_i)` at the iterate (after the step if accepted).
    pub merit: f64,
    /// Penalty parameter `μ`.
    pub penalty: f64,
    /// Number of linearised constraints in the QP.
    pub linearised: usize,
    /// The elastic QP was used.
    pub elastic: bool,
    /// The step was accepted.
    pub accepted: bool,
    /// `ared / pred` (NaN if not computed).
    pub ratio: f64,
    /// The accepted step came from the second-order correction.
    pub second_order_correction: bool,
    /// Seconds spent in Clarabel during this iteration.
    pub qp_seconds: f64,
}

/// Outcome of [`sqp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqpResult {
    /// Final iterate (always within the bounds).
    pub x: Vec<f64>,
    /// Cost at `x`.
    pub cost: f64,
    /// `max(0, max_i g_i(x))`.
    pub max_violation: f64,
    /// `argmax_i g_i(x)` (the most violated, or least slack, constraint).
    pub worst_index: usize,
    /// Why the run stopped.
    pub status: SqpStatus,
    /// Number of QP subproblems solved.
    pub iterations: usize,
    /// Number of calls of [`Problem::eval`].
    pub evaluations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// One entry per iteration.
    pub log: Vec<IterationLog>,
}

#[cfg(test)]
mod tests;
