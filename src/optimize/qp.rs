//! QP subproblems of the SQP, solved with Clarabel.
//!
//! Variables `[d (n), t (nA, elastic only)]`, `d` scaled by the box's half-width per component
//! for Clarabel (`d = sc .* u`, the box of `u` within [-1, 1]); all rows are in one nonnegative cone
//! (`A z + s = b, s >= 0`, i.e. `A z <= b`):
//!
//! | rows | meaning |
//! |---|---|
//! | `0..nA` | `∇g_iᵀ d − t_i <= −c_i` (linearised constraints; no `t_i` in plain mode) |
//! | `nA..nA+n` | `d_j <= u_j` (upper bound ∩ trust region, `u_j >= 0`) |
//! | `nA+n..nA+2n` | `−d_j <= −l_j` (lower bound ∩ trust region, `l_j <= 0`) |
//! | `nA+2n..2nA+2n` | `−t_i <= 0` (elastic only) |

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use nalgebra::DMatrix;

/// Data of one QP subproblem (borrowed from the SQP state).
pub(crate) struct QpData<'a> {
    /// Quasi-Newton Hessian `n x n` (symmetric positive definite).
    pub b: &'a DMatrix<f64>,
    /// Cost gradient.
    pub grad: &'a [f64],
    /// Linearised rows, row-major `nA x n`.
    pub jac: &'a [f64],
    /// Constraint constants `c_i` (normally `g_i(x)`).
    pub c: &'a [f64],
    /// Upper limits on `d` (>= 0).
    pub du: &'a [f64],
    /// Lower limits on `d` (<= 0).
    pub dl: &'a [f64],
}

/// Plain or elastic objective.
#[derive(Debug, Clone, Copy)]
pub(crate) enum QpMode {
    /// `½ dᵀBd + ∇fᵀd`, hard linearised constraints.
    Plain,
    /// `w·(½ dᵀBd + ∇fᵀd) + ρ Σ t_i` with `g_i + ∇g_iᵀd <= t_i, t >= 0`.
    Elastic { cost_weight: f64, rho: f64 },
}

/// Primal step and multipliers of the linearised rows.
pub(crate) struct QpSolution {
    pub d: Vec<f64>,
    pub lambda: Vec<f64>,
}

pub(crate) enum QpOutcome {
    Solved(QpSolution),
    Infeasible,
    Failed(String),
}

impl QpData<'_> {
    fn n(&self) -> usize {
        self.grad.len()
    }
    fn na(&self) -> usize {
        self.c.len()
    }

    /// `Σ_i max(0, c_i + ∇g_iᵀ d)`.
    pub(crate) fn linear_violation(&self, d: &[f64]) -> f64 {
        let n = self.n();
        (0..self.na())
            .map(|i| {
                let row = &self.jac[i * n..(i + 1) * n];
                (self.c[i] + row.iter().zip(d).map(|(a, b)| a * b).sum::<f64>()).max(0.0)
            })
            .sum()
    }

    /// `∇fᵀd + ½ dᵀBd`.
    pub(crate) fn quadratic_model(&self, d: &[f64]) -> f64 {
        let n = self.n();
        let mut q = 0.0;
        for j in 0..n {
            q += self.grad[j] * d[j];
            for k in 0..n {
                q += 0.5 * d[j] * self.b[(j, k)] * d[k];
            }
        }
        q
    }

    /// Solve the QP in the given mode.
    pub(crate) fn solve(&self, mode: QpMode, max_iter: u32, tol: f64) -> QpOutcome {
        let n = self.n();
        let na = self.na();
        let (elastic, w, rho) = match mode {
            QpMode::Plain => (false, 1.0, 0.0),
            QpMode::Elastic { cost_weight, rho } => (true, cost_weight, rho),
        };
        let nt = if elastic { na } else { 0 };
        let nvar = n + nt;
        let nrow = na + 2 * n + nt;
        // Clarabel solves for `u = d ./ sc` with `sc_j = max(u_j, -l_j)`, the box's half-width:
        // the box becomes O(1) whatever the trust radius, so a radius near the step tolerance
        // does not leave Clarabel a degenerate problem (it then reported spurious
        // DualInfeasible certificates).
        let sc: Vec<f64> = (0..n)
            .map(|j| {
                let h = self.du[j].max(0.0).max(-self.dl[j].min(0.0));
                if h > 0.0 && h.is_finite() {
                    h
                } else {
                    1.0
                }
            })
            .collect();

        // P: upper triangle of w·B, slack columns empty.
        let mut pcol = Vec::with_capacity(nvar + 1);
        let mut prow = Vec::with_capacity(n * (n + 1) / 2);
        let mut pval = Vec::with_capacity(n * (n + 1) / 2);
        pcol.push(0);
        for j in 0..n {
            if w != 0.0 {
                for i in 0..=j {
                    prow.push(i);
                    pval.push(w * 0.5 * (self.b[(i, j)] + self.b[(j, i)]) * sc[i] * sc[j]);
                }
            }
            pcol.push(prow.len());
        }
        for _ in 0..nt {
            pcol.push(prow.len());
        }
        let p = CscMatrix::new(nvar, nvar, pcol, prow, pval);

        let mut q = Vec::with_capacity(nvar);
        q.extend(self.grad.iter().zip(&sc).map(|(g, h)| w * g * h));
        q.extend(std::iter::repeat_n(rho, nt));

        // A, column by column (rows ascending within each column).
        let nnz = na * n + 2 * n + 2 * nt;
        let mut acol = Vec::with_capacity(nvar + 1);
        let mut arow = Vec::with_capacity(nnz);
        let mut aval = Vec::with_capacity(nnz);
        acol.push(0);
        for (j, h) in sc.iter().enumerate() {
            for i in 0..na {
                let v = self.jac[i * n + j] * h;
                if v != 0.0 {
                    arow.push(i);
                    aval.push(v);
                }
            }
            arow.push(na + j);
            aval.push(1.0);
            arow.push(na + n + j);
            aval.push(-1.0);
            acol.push(arow.len());
        }
        for i in 0..nt {
            arow.push(i);
            aval.push(-1.0);
            arow.push(na + 2 * n + i);
            aval.push(-1.0);
            acol.push(arow.len());
        }
        let a = CscMatrix::new(nrow, nvar, acol, arow, aval);

        let mut b = Vec::with_capacity(nrow);
        b.extend(self.c.iter().map(|c| -c));
        b.extend(self.du.iter().zip(&sc).map(|(u, h)| u.max(0.0) / h));
        b.extend(self.dl.iter().zip(&sc).map(|(l, h)| (-l).max(0.0) / h));
        b.extend(std::iter::repeat_n(0.0, nt));

        let cones = [NonnegativeConeT(nrow)];
        let settings = match DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(max_iter)
            .tol_gap_abs(tol)
            .tol_gap_rel(tol)
            .tol_feas(tol)
            .build()
        {
            Ok(s) => s,
            Err(e) => return QpOutcome::Failed(format!("clarabel settings: {e}")),
        };
        let mut solver = match DefaultSolver::new(&p, &q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(e) => return QpOutcome::Failed(format!("clarabel setup: {e}")),
        };
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                if sol.x.iter().any(|v| !v.is_finite()) {
                    return QpOutcome::Failed("non-finite QP solution".into());
                }
                QpOutcome::Solved(QpSolution {
                    d: sol.x[..n].iter().zip(&sc).map(|(u, h)| u * h).collect(),
                    lambda: sol.z[..na].iter().map(|z| z.max(0.0)).collect(),
                })
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpOutcome::Infeasible,
            s => QpOutcome::Failed(format!("clarabel status {s:?}")),
        }
    }
}
