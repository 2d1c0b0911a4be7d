//! Finite-difference derivatives of a black-box [`Problem`] (central or forward differences,
//! stencil kept inside the bounds, evaluations in parallel).
//!
//! Central: `(F(x+h e_j) − F(x−h e_j)) / 2h`, 2n evaluations, `O(h²)` truncation. Forward:
//! `(F(x+h e_j) − F(x)) / h` reusing the evaluation at `x`, n evaluations, `O(h)` truncation
//! (`½ h ∂²F/∂x_j²`). `h_j = step·max(1, |x_j|)`; near a bound the stencil turns inside the box.

use rayon::prelude::*;

use super::{Evaluation, FdScheme, Problem};

/// Derivative formula of one coordinate: `∂F/∂x_j ≈ w0·F(x) + w1·F(p1) + w2·F(p2)`.
#[derive(Debug, Clone, Copy)]
struct Weights {
    w0: f64,
    w1: f64,
    w2: f64,
}

/// Evaluate `points` (in parallel if asked); `None` if a value is non-finite or the number of
/// constraints is not `m`.
fn eval_all<P: Problem>(p: &P, points: &[Vec<f64>], m: usize, parallel: bool) -> Option<Vec<Evaluation>> {
    let evals: Vec<Evaluation> = if parallel {
        points.par_iter().map(|q| p.eval(q)).collect()
    } else {
        points.iter().map(|q| p.eval(q)).collect()
    };
    if evals.iter().any(|e| e.g.len() != m || !e.is_finite()) {
        return None;
    }
    Some(evals)
}

/// How a stencil differentiates: the scheme, the relative step (`h_j = rel_step·max(1, |x_j|)`)
/// and whether the evaluations run in parallel.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FdStep {
    pub scheme: FdScheme,
    pub rel_step: f64,
    pub parallel: bool,
}

/// The evaluations around `x` (2n central, n forward) and the weights that turn them into
/// derivatives.
pub(crate) struct Stencil {
    n: usize,
    /// Evaluations per coordinate (2 central, 1 forward).
    per: usize,
    weights: Vec<Weights>,
    /// `evals[per·j]` at `p1` of coordinate `j`, `evals[per·j+1]` at `p2` (central only).
    evals: Vec<Evaluation>,
}

impl Stencil {
    /// Evaluate the stencil at `x` (inside `[lo, hi]`). Returns `None` if an evaluation is
    /// non-finite or returns a different number of constraints than `m`.
    pub(crate) fn build<P: Problem>(p: &P, x: &[f64], lo: &[f64], hi: &[f64], step: FdStep, m: usize) -> Option<Self> {
        let FdStep {
            scheme,
            rel_step,
            parallel,
        } = step;
        if scheme == FdScheme::Forward {
            return Self::forward(p, x, lo, hi, step, m);
        }
        let n = x.len();
        let mut weights = Vec::with_capacity(n);
        let mut points = Vec::with_capacity(2 * n);
        for j in 0..n {
            let mut h = rel_step * x[j].abs().max(1.0);
            let range = hi[j] - lo[j];
            if range <= 0.0 {
                // fixed variable: derivative is irrelevant
                weights.push(Weights {
                    w0: 0.0,
                    w1: 0.0,
                    w2: 0.0,
                });
                points.push(x.to_vec());
                points.push(x.to_vec());
                continue;
            }
            if range < 4.0 * h {
                h = range / 4.0;
            }
            let (a, b, w) = if x[j] + h <= hi[j] && x[j] - h >= lo[j] {
                (
                    h,
                    -h,
                    Weights {
                        w0: 0.0,
                        w1: 0.5 / h,
                        w2: -0.5 / h,
                    },
                )
            } else if x[j] + 2.0 * h <= hi[j] {
                (
                    h,
                    2.0 * h,
                    Weights {
                        w0: -1.5 / h,
                        w1: 2.0 / h,
                        w2: -0.5 / h,
                    },
                )
            } else {
                (
                    -h,
                    -2.0 * h,
                    Weights {
                        w0: 1.5 / h,
                        w1: -2.0 / h,
                        w2: 0.5 / h,
                    },
                )
            };
            weights.push(w);
            let mut p1 = x.to_vec();
            p1[j] = (x[j] + a).clamp(lo[j], hi[j]);
            let mut p2 = x.to_vec();
            p2[j] = (x[j] + b).clamp(lo[j], hi[j]);
            points.push(p1);
            points.push(p2);
        }
        let evals = eval_all(p, &points, m, parallel)?;
        Some(Self {
            n,
            per: 2,
            weights,
            evals,
        })
    }

    /// Forward differences (one evaluation per coordinate; backward at the upper bound).
    fn forward<P: Problem>(p: &P, x: &[f64], lo: &[f64], hi: &[f64], step: FdStep, m: usize) -> Option<Self> {
        let FdStep { rel_step, parallel, .. } = step;
        let n = x.len();
        let mut weights = Vec::with_capacity(n);
        let mut points = Vec::with_capacity(n);
        for j in 0..n {
            let range = hi[j] - lo[j];
            let mut q = x.to_vec();
            if range <= 0.0 {
                weights.push(Weights {
                    w0: 0.0,
                    w1: 0.0,
                    w2: 0.0,
                });
                points.push(q);
                continue;
            }
            let h = (rel_step * x[j].abs().max(1.0)).min(0.5 * range);
            let w = if x[j] + h <= hi[j] {
                q[j] = x[j] + h;
                1.0 / (q[j] - x[j])
            } else {
                q[j] = (x[j] - h).max(lo[j]);
                1.0 / (q[j] - x[j])
            };
            weights.push(Weights { w0: -w, w1: w, w2: 0.0 });
            points.push(q);
        }
        let evals = eval_all(p, &points, m, parallel)?;
        Some(Self {
            n,
            per: 1,
            weights,
            evals,
        })
    }

    /// Number of problem evaluations the stencil used.
    pub(crate) fn evaluations(&self) -> usize {
        self.evals.len()
    }

    /// Cost gradient, given the cost `f0` at the centre.
    pub(crate) fn cost_gradient(&self, f0: f64, out: &mut [f64]) {
        let per = self.per;
        for (j, (o, w)) in out.iter_mut().zip(self.weights.iter()).take(self.n).enumerate() {
            *o = w.w0 * f0 + w.w1 * self.evals[per * j].cost;
            if per == 2 {
                *o += w.w2 * self.evals[2 * j + 1].cost;
            }
        }
    }

    /// Full Jacobian, row-major `m x n`, given the constraint values `g0` at the centre.
    /// `out` is resized (its allocation is reused between iterations).
    pub(crate) fn jacobian(&self, g0: &[f64], out: &mut Vec<f64>) {
        let n = self.n;
        let m = g0.len();
        out.clear();
        out.resize(m * n, 0.0);
        let per = self.per;
        for j in 0..n {
            let w = self.weights[j];
            let g1 = &self.evals[per * j].g;
            if per == 2 {
                let g2 = &self.evals[2 * j + 1].g;
                for i in 0..m {
                    out[i * n + j] = w.w0 * g0[i] + w.w1 * g1[i] + w.w2 * g2[i];
                }
            } else {
                for i in 0..m {
                    out[i * n + j] = w.w0 * g0[i] + w.w1 * g1[i];
                }
            }
        }
    }
}

/// Finite-difference derivatives of a [`Problem`] at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct FdJacobian {
    /// The evaluation at `x`.
    pub at: Evaluation,
    /// `∇cost(x)` (length n).
    pub cost_gradient: Vec<f64>,
    /// `∂g_i/∂x_j` at `jacobian[i * n + j]` (row-major, `m x n`).
    pub jacobian: Vec<f64>,
    /// Number of evaluations used (`2n + 1`).
    pub evaluations: usize,
}

/// Central-difference gradient and Jacobian of `p` at `x` (clamped into the bounds) with
/// relative step `rel_step` (`h_j = rel_step·max(1, |x_j|)`; the stencil is shifted inside the
/// bounds near them). The 2n evaluations run in parallel. Returns `None` if an evaluation is
/// non-finite or the constraint count changes.
pub fn finite_difference_jacobian<P: Problem>(p: &P, x: &[f64], rel_step: f64) -> Option<FdJacobian> {
    let lo = p.lower();
    let hi = p.upper();
    let xc: Vec<f64> = x.iter().enumerate().map(|(j, v)| v.clamp(lo[j], hi[j])).collect();
    let at = p.eval(&xc);
    if !at.is_finite() {
        return None;
    }
    let step = FdStep {
        scheme: FdScheme::Central,
        rel_step,
        parallel: true,
    };
    let st = Stencil::build(p, &xc, &lo, &hi, step, at.g.len())?;
    let mut cost_gradient = vec![0.0; xc.len()];
    st.cost_gradient(at.cost, &mut cost_gradient);
    let mut jacobian = Vec::new();
    st.jacobian(&at.g, &mut jacobian);
    let evaluations = st.evaluations() + 1;
    Some(FdJacobian {
        at,
        cost_gradient,
        jacobian,
        evaluations,
    })
}
