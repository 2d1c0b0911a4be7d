//! The SQP driver (see the module documentation of [`crate::optimize`]).
//!
//! The run is a state struct, [`Sqp`], whose phases mirror one iteration of the algorithm (as
//! Clarabel's solver is organised): [`Sqp::setup`] checks the input and evaluates the start
//! point; each iteration calls [`Sqp::derivatives`] (finite differences and the quasi-Newton
//! update, after an accepted step only), [`Sqp::select_constraints`] (near-active set and the
//! trust-region box), [`Sqp::qp_step`] (plain QP, else [`Sqp::elastic_step`]),
//! [`Sqp::update_penalty`], [`Sqp::model`] and [`Sqp::converged`] (the convergence test), and
//! [`Sqp::trial_step`] and [`Sqp::update`] (ratio test, second-order correction, trust radius);
//! [`Sqp::finish`] turns the state into an [`SqpResult`].

// `!(a > b)` comparisons are deliberate: they are true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::fd::{FdStep, Stencil};
use super::qp::{QpData, QpMode, QpOutcome, QpSolution};
use super::{Evaluation, FdScheme, HessianStart, IterationLog, Problem, SqpResult, SqpSettings, SqpStatus};

/// Constraint generation (`WorkingSet::solve`): a candidate row whose linearisation the QP step
/// violates by more than this times `max(|g_i|, 1)` joins the working set, and the QP is solved
/// again. Local to the solver, like the defaults of [`SqpSettings`]: the generic SQP takes no
/// tolerance from the rest of the crate (`crate::tolerance`).
const WORKING_SET_TOL: f64 = 1e-9;

/// Powell-damped BFGS update of `b` with step `s` and gradient difference `y`.
/// Returns `false` (and leaves `b` unchanged) if the update is numerically meaningless.
pub(crate) fn damped_bfgs(b: &mut DMatrix<f64>, s: &DVector<f64>, y: &DVector<f64>, theta_min: f64) -> bool {
    let bs = &*b * s;
    let sbs = s.dot(&bs);
    if !(sbs > 1e-300) || !sbs.is_finite() {
        return false;
    }
    let sy = s.dot(y);
    let theta = if sy >= theta_min * sbs {
        1.0
    } else {
        (1.0 - theta_min) * sbs / (sbs - sy)
    };
    let r = y * theta + &bs * (1.0 - theta);
    let sr = s.dot(&r);
    if !(sr > 0.0) || !sr.is_finite() {
        return false;
    }
    let upd = &r * r.transpose() / sr - &bs * bs.transpose() / sbs;
    let nb = &*b + upd;
    if nb.iter().any(|v| !v.is_finite()) {
        return false;
    }
    *b = (&nb + nb.transpose()) * 0.5;
    true
}

fn scaled_norm(d: &[f64], scale: &[f64]) -> f64 {
    d.iter().zip(scale).map(|(a, s)| (a / s).abs()).fold(0.0, f64::max)
}

fn merit(e: &Evaluation, mu: f64) -> f64 {
    e.cost + mu * e.l1_violation()
}

/// The constraints of the current QP: `candidates` (every constraint whose linearisation can
/// reach the band inside the trust region) and the working subset `active` actually handed to
/// Clarabel. With constraint generation the QP starts from the near-active/kept/forced rows and
/// adds every candidate its solution violates, until none is violated — the result is the
/// solution of the QP over all candidates at a fraction of the size.
struct WorkingSet {
    candidates: Vec<usize>,
    active: Vec<usize>,
    in_work: Vec<bool>,
    jac: Vec<f64>,
    c: Vec<f64>,
}

impl WorkingSet {
    fn new(m: usize) -> Self {
        Self {
            candidates: Vec::new(),
            active: Vec::new(),
            in_work: vec![false; m],
            jac: Vec::new(),
            c: Vec::new(),
        }
    }

    fn push(&mut self, i: usize, n: usize, jac_all: &[f64], g: &[f64]) {
        if !self.in_work[i] {
            self.in_work[i] = true;
            self.active.push(i);
            self.jac.extend_from_slice(&jac_all[i * n..(i + 1) * n]);
            self.c.push(g[i]);
        }
    }

    fn reset(&mut self) {
        for &i in &self.active {
            self.in_work[i] = false;
        }
        self.active.clear();
        self.jac.clear();
        self.c.clear();
        self.candidates.clear();
    }

    fn data<'a>(&'a self, b: &'a DMatrix<f64>, grad: &'a [f64], du: &'a [f64], dl: &'a [f64]) -> QpData<'a> {
        QpData {
            b,
            grad,
            jac: &self.jac,
            c: &self.c,
            du,
            dl,
        }
    }

    fn solve(&mut self, lin: &Linearisation, mode: QpMode, s: &SqpSettings) -> QpOutcome {
        let Linearisation {
            b,
            grad,
            jac_all,
            g,
            du,
            dl,
        } = *lin;
        let n = grad.len();
        loop {
            let out = self.data(b, grad, du, dl).solve(mode, s.qp_max_iterations, s.qp_tol);
            let QpOutcome::Solved(sol) = out else { return out };
            let mut added = false;
            for k in 0..self.candidates.len() {
                let i = self.candidates[k];
                if self.in_work[i] {
                    continue;
                }
                let row = &jac_all[i * n..(i + 1) * n];
                let v = g[i] + row.iter().zip(&sol.d).map(|(a, d)| a * d).sum::<f64>();
                if v > WORKING_SET_TOL * g[i].abs().max(1.0) {
                    self.push(i, n, jac_all, g);
                    added = true;
                }
            }
            if !added {
                return QpOutcome::Solved(sol);
            }
        }
    }
}

/// The iterate's QP data for [`WorkingSet::solve`]: the quasi-Newton matrix, the cost gradient,
/// every row's gradient (row-major, `m × n`) and value, and the step's bounds.
#[derive(Clone, Copy)]
struct Linearisation<'a> {
    b: &'a DMatrix<f64>,
    grad: &'a [f64],
    jac_all: &'a [f64],
    g: &'a [f64],
    du: &'a [f64],
    dl: &'a [f64],
}

/// A trial step's outcome: the accepted point, or the evaluation of the rejected trial point
/// where one was made (so that a caller can tell why).
struct Trial {
    accepted: Option<Accepted>,
    violated: Option<Evaluation>,
}

/// Pending BFGS information from the last accepted step.
struct Pending {
    s: Vec<f64>,
    grad_lagrangian_old: Vec<f64>,
    multipliers: Vec<(usize, f64)>,
}

/// What a phase decided: go on with its result, start the next iteration (the trust radius
/// was cut after a numerical QP failure), or stop with a status.
enum Flow<T> {
    Go(T),
    Retry,
    Stop(SqpStatus),
}

/// The iterate's violation figures that several phases of one iteration use.
#[derive(Clone, Copy)]
struct Iterate {
    /// `Σ max(0, g_i)` over the candidates.
    v0: f64,
    /// `max(0, max_i g_i)`.
    maxg: f64,
    /// `maxg <= feasibility_tol`.
    feasible: bool,
}

/// The QP model of one step.
struct Model {
    step_norm: f64,
    /// Predicted reduction of the `l1` merit.
    pred: f64,
    /// Merit at the iterate.
    phi: f64,
    /// The step is held back by the trust region.
    tr_active: bool,
    /// Scaled KKT residual.
    kkt: f64,
}

/// An accepted trial point: `(x, evaluation, ratio, from the SOC, step)`.
type Accepted = (Vec<f64>, Evaluation, f64, bool, Vec<f64>);

/// State of one SQP run (see the module documentation for the phases).
pub(crate) struct Sqp<'a, P: Problem> {
    p: &'a P,
    s: &'a SqpSettings,
    start: Instant,
    n: usize,
    m: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Per-component scale `s_j` of the trust region and of the convergence tests.
    scale: Vec<f64>,
    x: Vec<f64>,
    ev: Evaluation,
    evaluations: usize,
    iterations: usize,
    /// Quasi-Newton Hessian of the Lagrangian.
    b: DMatrix<f64>,
    first_update: bool,
    /// `l1` penalty.
    mu: f64,
    /// Relative trust radius.
    delta: f64,
    need_derivatives: bool,
    grad: Vec<f64>,
    /// Row-major `m x n` Jacobian at `x`.
    jac_all: Vec<f64>,
    pending: Option<Pending>,
    /// Positive multiplier in the last QP.
    keep: Vec<bool>,
    /// Violated at a rejected trial point from this iterate.
    forced: Vec<bool>,
    ws: WorkingSet,
    c_soc: Vec<f64>,
    du: Vec<f64>,
    dl: Vec<f64>,
    /// Some QP at the current iterate met the KKT test.
    kkt_ok_here: bool,
    log: Vec<IterationLog>,
}

/// Minimise `p` from `x0` (clamped into the bounds) with the trust-region SQP described in
/// [`crate::optimize`]. Never panics on numerical trouble: the outcome is in
/// [`SqpResult::status`].
pub fn sqp<P: Problem>(p: &P, x0: &[f64], s: &SqpSettings) -> SqpResult {
    match Sqp::setup(p, x0, s) {
        Ok(state) => state.run(),
        Err(result) => *result,
    }
}

impl<'a, P: Problem> Sqp<'a, P> {
    /// Check the input, evaluate the start point and initialise the state. An invalid input
    /// or a non-finite start point is returned as the final result.
    pub(crate) fn setup(p: &'a P, x0: &[f64], s: &'a SqpSettings) -> Result<Self, Box<SqpResult>> {
        let start = Instant::now();
        let n = p.dim();
        let lo = p.lower();
        let hi = p.upper();
        let invalid = |msg: String| {
            Box::new(SqpResult {
                x: x0.to_vec(),
                cost: f64::NAN,
                max_violation: f64::NAN,
                worst_index: 0,
                status: SqpStatus::InvalidInput(msg),
                iterations: 0,
                evaluations: 0,
                seconds: start.elapsed().as_secs_f64(),
                log: Vec::new(),
            })
        };
        if x0.len() != n || lo.len() != n || hi.len() != n {
            return Err(invalid(format!(
                "dimension mismatch: dim {n}, x0 {}, lower {}, upper {}",
                x0.len(),
                lo.len(),
                hi.len()
            )));
        }
        if (0..n).any(|j| !(lo[j] <= hi[j]) || lo[j].is_nan() || hi[j].is_nan()) {
            return Err(invalid("lower bound above upper bound".into()));
        }
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(invalid("non-finite start point".into()));
        }
        s.validate().map_err(|e| invalid(e.to_string()))?;
        let scale: Vec<f64> = (0..n)
            .map(|j| {
                let r = hi[j] - lo[j];
                if r.is_finite() && r > 0.0 {
                    r
                } else {
                    x0[j].abs().max(1.0)
                }
            })
            .collect();
        let x: Vec<f64> = (0..n).map(|j| x0[j].clamp(lo[j], hi[j])).collect();
        let ev = p.eval(&x);
        let m = ev.g.len();
        let b0 = match s.hessian_start {
            HessianStart::Identity => DMatrix::<f64>::identity(n, n) * s.initial_hessian.max(1e-12),
            HessianStart::Scaled => DMatrix::from_diagonal(&DVector::from_iterator(
                n,
                scale.iter().map(|c| s.initial_hessian.max(1e-12) / (c * c)),
            )),
        };
        let state = Self {
            p,
            s,
            start,
            n,
            m,
            lo,
            hi,
            scale,
            x,
            ev,
            evaluations: 1,
            iterations: 0,
            b: b0,
            first_update: true,
            mu: s.initial_penalty.max(1e-12),
            delta: s.initial_trust_radius,
            need_derivatives: true,
            grad: vec![0.0; n],
            jac_all: Vec::new(),
            pending: None,
            keep: vec![false; m],
            forced: vec![false; m],
            ws: WorkingSet::new(m),
            c_soc: Vec::new(),
            du: vec![0.0; n],
            dl: vec![0.0; n],
            kkt_ok_here: false,
            log: Vec::new(),
        };
        if !state.ev.is_finite() {
            return Err(Box::new(state.finish(SqpStatus::NonFiniteEvaluation)));
        }
        Ok(state)
    }

    /// Iterate until a phase stops the run or `max_iterations` QPs were solved.
    pub(crate) fn run(mut self) -> SqpResult {
        if self.s.verbose {
            eprintln!(
                "sqp: n = {}, m = {}, x0 = {:?}\n{:>4} {:>14} {:>10} {:>10} {:>9} {:>9} {:>7} {:>3} {:>9}",
                self.n, self.m, self.x, "it", "cost", "max g", "|d|", "radius", "penalty", "lin", "el", "ratio"
            );
        }
        let mut status = SqpStatus::IterationLimit;
        for k in 0..self.s.max_iterations {
            match self.iteration(k) {
                Flow::Go(()) | Flow::Retry => {}
                Flow::Stop(st) => {
                    status = st;
                    break;
                }
            }
        }
        if self.s.verbose {
            let (mv, wi) = self.ev.max_violation();
            eprintln!(
                "sqp: {status:?} after {} iterations, {} evaluations: cost {:.10e}, max violation {mv:.3e} ({})",
                self.iterations,
                self.evaluations,
                self.ev.cost,
                if self.m > 0 {
                    self.p.constraint_name(wi)
                } else {
                    "-".into()
                }
            );
        }
        self.finish(status)
    }

    /// One iteration (one QP subproblem, or a retry after a numerical QP failure).
    fn iteration(&mut self, k: usize) -> Flow<()> {
        self.iterations = k + 1;
        if self.need_derivatives {
            if let Err(status) = self.derivatives() {
                self.iterations = k;
                return Flow::Stop(status);
            }
        }
        let it = self.select_constraints();
        let qp_timer = Instant::now();
        let (sol, elastic) = match self.qp_step(&it, k, qp_timer) {
            Flow::Go(v) => v,
            Flow::Retry => return Flow::Retry,
            Flow::Stop(st) => return Flow::Stop(st),
        };
        self.update_penalty(&sol, elastic);
        let model = self.model(&sol, &it);
        let mut entry = IterationLog {
            iteration: k,
            cost: self.ev.cost,
            max_violation: it.maxg,
            step_norm: model.step_norm,
            trust_radius: self.delta,
            merit: model.phi,
            penalty: self.mu,
            linearised: self.ws.active.len(),
            elastic,
            accepted: false,
            ratio: f64::NAN,
            second_order_correction: false,
            qp_seconds: qp_timer.elapsed().as_secs_f64(),
        };
        if self.converged(&it, &model, elastic) {
            self.log.push(entry);
            return Flow::Stop(SqpStatus::Converged);
        }
        self.remember_multipliers(&sol);
        let (accepted, trial_violated) = self.trial_step(&sol, elastic, &model, &mut entry);
        let trial = Trial {
            accepted,
            violated: trial_violated,
        };
        if let Err(status) = self.update(trial, &sol, &it, &model, elastic, &mut entry) {
            self.log.push(entry);
            return Flow::Stop(status);
        }
        if self.s.verbose {
            print_entry(&entry);
        }
        let entry_accepted = entry.accepted;
        self.log.push(entry);
        if self.delta < self.s.min_trust_radius {
            return Flow::Stop(if self.kkt_ok_here && !entry_accepted {
                SqpStatus::Converged
            } else {
                SqpStatus::TrustRegionCollapsed
            });
        }
        Flow::Go(())
    }

    /// Finite-difference gradient and Jacobian at `x`, then the quasi-Newton update with the
    /// step that led here.
    fn derivatives(&mut self) -> Result<(), SqpStatus> {
        let (p, s, n, m) = (self.p, self.s, self.n, self.m);
        let step = match s.fd_scheme {
            FdScheme::Central => s.fd_step,
            FdScheme::Forward => s.fd_forward_step,
        };
        let fd = FdStep {
            scheme: s.fd_scheme,
            rel_step: step,
            parallel: s.parallel_fd,
        };
        match Stencil::build(p, &self.x, &self.lo, &self.hi, fd, m) {
            Some(st) => {
                self.evaluations += st.evaluations();
                st.cost_gradient(self.ev.cost, &mut self.grad);
                st.jacobian(&self.ev.g, &mut self.jac_all);
                self.need_derivatives = false;
            }
            None => {
                self.evaluations += match s.fd_scheme {
                    FdScheme::Central => 2 * n,
                    FdScheme::Forward => n,
                };
                return Err(SqpStatus::NonFiniteEvaluation);
            }
        }
        self.quasi_newton_update();
        Ok(())
    }

    /// Powell-damped BFGS on the Lagrangian gradient difference of the last accepted step; the
    /// first update rescales `B0` to `(yᵀy / sᵀy) I`.
    fn quasi_newton_update(&mut self) {
        let n = self.n;
        let Some(pd) = self.pending.take() else { return };
        let mut gl = self.grad.clone();
        for &(i, l) in &pd.multipliers {
            for j in 0..n {
                gl[j] += l * self.jac_all[i * n + j];
            }
        }
        let sv = DVector::from_vec(pd.s);
        let yv = DVector::from_iterator(n, (0..n).map(|j| gl[j] - pd.grad_lagrangian_old[j]));
        if self.first_update && self.s.hessian_start == HessianStart::Identity {
            let sy = sv.dot(&yv);
            if sy > 0.0 {
                self.b = DMatrix::identity(n, n) * (yv.dot(&yv) / sy);
                self.first_update = false;
            }
        }
        damped_bfgs(&mut self.b, &sv, &yv, self.s.bfgs_damping);
    }

    /// The near-active candidates and the initial working set, and the trust-region box.
    fn select_constraints(&mut self) -> Iterate {
        let (n, m, s) = (self.n, self.m, self.s);
        self.ws.reset();
        for i in 0..m {
            let row = &self.jac_all[i * n..(i + 1) * n];
            let reach = self.ev.g[i] + (0..n).map(|j| row[j].abs() * self.delta * self.scale[j]).sum::<f64>();
            if reach > -s.active_band || self.keep[i] || self.forced[i] {
                self.ws.candidates.push(i);
            }
        }
        for k in 0..self.ws.candidates.len() {
            let i = self.ws.candidates[k];
            if !s.constraint_generation || self.ev.g[i] > -s.active_band || self.keep[i] || self.forced[i] {
                self.ws.push(i, n, &self.jac_all, &self.ev.g);
            }
        }
        for j in 0..n {
            self.du[j] = (self.hi[j] - self.x[j]).min(self.delta * self.scale[j]);
            self.dl[j] = -(self.x[j] - self.lo[j]).min(self.delta * self.scale[j]);
        }
        let v0: f64 = self.ws.candidates.iter().map(|&i| self.ev.g[i].max(0.0)).sum();
        let (maxg, _) = self.ev.max_violation();
        Iterate {
            v0,
            maxg,
            feasible: maxg <= s.feasibility_tol,
        }
    }

    fn solve_qp(&mut self, mode: QpMode) -> QpOutcome {
        let lin = Linearisation {
            b: &self.b,
            grad: &self.grad,
            jac_all: &self.jac_all,
            g: &self.ev.g,
            du: &self.du,
            dl: &self.dl,
        };
        self.ws.solve(&lin, mode, self.s)
    }

    /// Cut the trust radius after a numerical QP failure; stop if it collapses.
    fn retry_smaller(&mut self, msg: String) -> Flow<QpSolution> {
        self.delta *= 0.25;
        if self.delta < self.s.min_trust_radius {
            Flow::Stop(SqpStatus::QpFailure(msg))
        } else {
            Flow::Retry
        }
    }

    /// The plain QP step; if the linearisation is inconsistent, the elastic step.
    /// Returns the solution and whether it is elastic.
    fn qp_step(&mut self, it: &Iterate, k: usize, qp_timer: Instant) -> Flow<(QpSolution, bool)> {
        match self.solve_qp(QpMode::Plain) {
            QpOutcome::Solved(sol) => Flow::Go((sol, false)),
            other => {
                if !self.s.elastic_mode {
                    return Flow::Stop(SqpStatus::QpFailure(match other {
                        QpOutcome::Failed(msg) => msg,
                        _ => "linearised QP infeasible and elastic mode disabled".into(),
                    }));
                }
                match self.elastic_step(it, k, qp_timer) {
                    Flow::Go(sol) => Flow::Go((sol, true)),
                    Flow::Retry => Flow::Retry,
                    Flow::Stop(st) => Flow::Stop(st),
                }
            }
        }
    }

    /// Elastic mode: the best achievable linearised violation (feasibility LP), the
    /// infeasible-stationarity test, then steering of `μ` until the elastic QP step achieves a
    /// tenth of the best reduction.
    fn elastic_step(&mut self, it: &Iterate, k: usize, qp_timer: Instant) -> Flow<QpSolution> {
        let s = self.s;
        let feas = match self.solve_qp(QpMode::Elastic {
            cost_weight: 0.0,
            rho: 1.0,
        }) {
            QpOutcome::Solved(f) => f,
            QpOutcome::Infeasible => {
                return Flow::Stop(SqpStatus::QpFailure(
                    "elastic feasibility QP reported infeasible".into(),
                ))
            }
            // A numerical failure of Clarabel on the elastic LP (e.g. a spurious
            // DualInfeasible on a degenerate LP): retry with a smaller trust region before
            // giving up.
            QpOutcome::Failed(msg) => return self.retry_smaller(msg),
        };
        let v0 = it.v0;
        let v_best = self
            .ws
            .data(&self.b, &self.grad, &self.du, &self.dl)
            .linear_violation(&feas.d);
        let dn = scaled_norm(&feas.d, &self.scale);
        let chi = (v0 - v_best).max(0.0) / dn.max(1e-300);
        if !it.feasible && (chi <= s.infeasibility_tol * v0.max(1.0) || v0 - v_best <= 1e-14 * v0.max(1.0)) {
            self.log.push(IterationLog {
                iteration: k,
                cost: self.ev.cost,
                max_violation: it.maxg,
                step_norm: 0.0,
                trust_radius: self.delta,
                merit: merit(&self.ev, self.mu),
                penalty: self.mu,
                linearised: self.ws.active.len(),
                elastic: true,
                accepted: false,
                ratio: f64::NAN,
                second_order_correction: false,
                qp_seconds: qp_timer.elapsed().as_secs_f64(),
            });
            return Flow::Stop(SqpStatus::ConvergedInfeasible);
        }
        loop {
            match self.solve_qp(QpMode::Elastic {
                cost_weight: 1.0,
                rho: self.mu,
            }) {
                QpOutcome::Solved(sol) => {
                    let vd = self
                        .ws
                        .data(&self.b, &self.grad, &self.du, &self.dl)
                        .linear_violation(&sol.d);
                    let enough = v0 - vd >= 0.1 * (v0 - v_best);
                    if enough || self.mu >= s.max_penalty {
                        return Flow::Go(sol);
                    }
                    self.mu = (self.mu * 10.0).min(s.max_penalty);
                }
                QpOutcome::Infeasible => {
                    return Flow::Stop(SqpStatus::QpFailure("elastic QP reported infeasible".into()))
                }
                // Numerical failure of the elastic QP: retry with a smaller trust region.
                QpOutcome::Failed(msg) => return self.retry_smaller(msg),
            }
        }
    }

    /// `μ >= 1.5 max λ_i` after a plain QP.
    fn update_penalty(&mut self, sol: &QpSolution, elastic: bool) {
        let lam_max = sol.lambda.iter().cloned().fold(0.0, f64::max);
        if !elastic && self.mu < 1.1 * lam_max {
            self.mu = (1.5 * lam_max).min(self.s.max_penalty).max(self.mu);
        }
    }

    /// Predicted merit reduction, merit, trust-region activity and KKT residual of the step.
    fn model(&self, sol: &QpSolution, it: &Iterate) -> Model {
        let n = self.n;
        let d = &sol.d;
        let step_norm = scaled_norm(d, &self.scale);
        let qp = self.ws.data(&self.b, &self.grad, &self.du, &self.dl);
        let vlin = qp.linear_violation(d);
        let pred = -qp.quadratic_model(d) + self.mu * (it.v0 - vlin);
        let phi = merit(&self.ev, self.mu);
        let tr_active = step_norm >= 0.99 * self.delta;
        let kkt = {
            let bd = &self.b * DVector::from_column_slice(d);
            let stat = (0..n).map(|j| (bd[j] * self.scale[j]).abs()).fold(0.0, f64::max);
            let comp = sol
                .lambda
                .iter()
                .zip(&self.ws.c)
                .map(|(l, c)| (l * c).abs())
                .fold(0.0, f64::max);
            stat.max(comp) / (1.0 + self.ev.cost.abs())
        };
        Model {
            step_norm,
            pred,
            phi,
            tr_active,
            kkt,
        }
    }

    /// The convergence test: feasible, and a clean KKT point, or a step below the tolerance,
    /// or a predicted reduction at the precision limit.
    fn converged(&mut self, it: &Iterate, md: &Model, elastic: bool) -> bool {
        let s = self.s;
        let precision_limit = md.pred <= 1e-14 * (1.0 + md.phi.abs());
        let kkt_ok = !elastic && it.feasible && !md.tr_active && md.kkt <= s.kkt_tol;
        // A KKT point that is still slightly infeasible takes one more (cheap, quadratically
        // convergent) step; if that step fails, the trust-region collapse reports `Converged`
        // from `kkt_ok_here`.
        self.kkt_ok_here |= kkt_ok;
        let clean = it.maxg <= 0.01 * s.feasibility_tol;
        !elastic
            && it.feasible
            && ((kkt_ok && clean) || (!md.tr_active && md.step_norm <= s.step_tol) || precision_limit)
    }

    /// Remember which constraints carried multipliers (kept in the next QP).
    fn remember_multipliers(&mut self, sol: &QpSolution) {
        let lam_max = sol.lambda.iter().cloned().fold(0.0, f64::max);
        self.keep.iter_mut().for_each(|v| *v = false);
        for (a, &i) in self.ws.active.iter().enumerate() {
            if sol.lambda[a] > 1e-10 * (1.0 + lam_max) {
                self.keep[i] = true;
            }
        }
    }

    /// Evaluate the trial point `x + d` and test the merit ratio; after a rejected step that
    /// violated constraints, try one second-order correction. Returns the accepted point, or
    /// the rejected trial evaluation (its violated rows are forced into the next QP).
    fn trial_step(
        &mut self,
        sol: &QpSolution,
        elastic: bool,
        md: &Model,
        entry: &mut IterationLog,
    ) -> (Option<Accepted>, Option<Evaluation>) {
        let (p, s, n, m) = (self.p, self.s, self.n, self.m);
        let d = &sol.d;
        if !(md.pred > 0.0) {
            return (None, None);
        }
        let xt: Vec<f64> = (0..n)
            .map(|j| (self.x[j] + d[j]).clamp(self.lo[j], self.hi[j]))
            .collect();
        let et = p.eval(&xt);
        self.evaluations += 1;
        if !(et.is_finite() && et.g.len() == m) {
            return (None, None);
        }
        let ratio = (md.phi - merit(&et, self.mu)) / md.pred;
        entry.ratio = ratio;
        if ratio >= s.acceptance_ratio {
            return (Some((xt, et, ratio, false, d.clone())), None);
        }
        if s.second_order_correction && !elastic && et.l1_violation() > 0.0 {
            // SOC: linearise g(x+d) around x with the same Jacobian
            self.c_soc.clear();
            for (a, &i) in self.ws.active.iter().enumerate() {
                let row = &self.ws.jac[a * n..(a + 1) * n];
                self.c_soc
                    .push(et.g[i] - row.iter().zip(d.iter()).map(|(u, v)| u * v).sum::<f64>());
            }
            let qs = QpData {
                b: &self.b,
                grad: &self.grad,
                jac: &self.ws.jac,
                c: &self.c_soc,
                du: &self.du,
                dl: &self.dl,
            };
            if let QpOutcome::Solved(ss) = qs.solve(QpMode::Plain, s.qp_max_iterations, s.qp_tol) {
                let xs: Vec<f64> = (0..n)
                    .map(|j| (self.x[j] + ss.d[j]).clamp(self.lo[j], self.hi[j]))
                    .collect();
                let es = p.eval(&xs);
                self.evaluations += 1;
                if es.is_finite() && es.g.len() == m {
                    let rs = (md.phi - merit(&es, self.mu)) / md.pred;
                    if rs >= s.acceptance_ratio {
                        entry.ratio = rs;
                        return (Some((xs, es, rs, true, ss.d)), None);
                    }
                }
            }
        }
        (None, Some(et))
    }

    /// Move to an accepted point (and schedule the quasi-Newton update) or stay, and adapt the
    /// trust radius. A rejected elastic step below the step tolerance ends the run as
    /// [`SqpStatus::ConvergedInfeasible`] (returned as `Err`).
    fn update(
        &mut self,
        trial: Trial,
        sol: &QpSolution,
        it: &Iterate,
        md: &Model,
        elastic: bool,
        entry: &mut IterationLog,
    ) -> Result<(), SqpStatus> {
        let Trial {
            accepted,
            violated: trial_violated,
        } = trial;
        let (s, n, m) = (self.s, self.n, self.m);
        match accepted {
            Some((xn, en, ratio, soc, dn)) => {
                // Lagrangian gradient at the old point with the new multipliers
                let mut gl = self.grad.clone();
                let mut mult = Vec::new();
                for (a, &i) in self.ws.active.iter().enumerate() {
                    let l = sol.lambda[a];
                    if l > 0.0 {
                        mult.push((i, l));
                        for j in 0..n {
                            gl[j] += l * self.jac_all[i * n + j];
                        }
                    }
                }
                let sv: Vec<f64> = (0..n).map(|j| xn[j] - self.x[j]).collect();
                self.pending = Some(Pending {
                    s: sv,
                    grad_lagrangian_old: gl,
                    multipliers: mult,
                });
                let sn = scaled_norm(&dn, &self.scale);
                if ratio >= s.expand_ratio && sn >= 0.99 * self.delta {
                    self.delta = (2.0 * self.delta).min(s.max_trust_radius);
                } else if ratio < s.shrink_ratio {
                    self.delta = (0.5 * self.delta).max(s.min_trust_radius * 0.5);
                }
                self.x = xn;
                self.ev = en;
                self.need_derivatives = true;
                self.kkt_ok_here = false;
                self.forced.iter_mut().for_each(|v| *v = false);
                entry.accepted = true;
                entry.second_order_correction = soc;
                entry.cost = self.ev.cost;
                entry.max_violation = self.ev.max_violation().0;
                entry.merit = merit(&self.ev, self.mu);
            }
            None => {
                // A rejected step of the elastic QP below the step tolerance: the linearised
                // violation cannot be reduced at the resolution of the model (finite-difference
                // noise dominates), so an infeasible iterate is a stationary point of the
                // violation. Before this test such runs shrank the trust radius to zero and
                // ended `TrustRegionCollapsed`, a status nobody can act on.
                if elastic && !it.feasible && md.step_norm <= s.step_tol {
                    return Err(SqpStatus::ConvergedInfeasible);
                }
                self.delta = 0.25 * md.step_norm.min(self.delta);
                if let Some(et) = &trial_violated {
                    if s.curvature_from_rejections && !elastic {
                        self.curvature_from_rejection(sol, it, et);
                    }
                }
                if let Some(et) = trial_violated {
                    for i in 0..m {
                        if et.g[i] > -s.active_band {
                            self.forced[i] = true;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// A rejected interior step `d` (no multiplier, no violation at either end) measured the
    /// cost's curvature along `d`: `c = 2 (f(x+d) − f(x) − ∇fᵀd)`, capped at `4 dᵀBd`. Where the
    /// model has less,
    /// `dᵀBd < c`, the rank-one correction `B += (c − dᵀBd) (Bd)(Bd)ᵀ / (dᵀBd)²` gives the model
    /// that curvature (`B` stays positive definite), so that the next QP step is a Newton step
    /// along `d` instead of a blind cut of the trust radius. No extra evaluation.
    fn curvature_from_rejection(&mut self, sol: &QpSolution, it: &Iterate, et: &Evaluation) {
        let n = self.n;
        if !it.feasible
            || self.ev.l1_violation() > 0.0
            || et.l1_violation() > 0.0
            || sol.lambda.iter().any(|l| *l > 1e-8)
        {
            return;
        }
        let d: Vec<f64> = (0..n)
            .map(|j| (self.x[j] + sol.d[j]).clamp(self.lo[j], self.hi[j]) - self.x[j])
            .collect();
        let dv = DVector::from_column_slice(&d);
        let bd = &self.b * &dv;
        let dbd = dv.dot(&bd);
        let gd: f64 = (0..n).map(|j| self.grad[j] * d[j]).sum();
        // A long rejected step averages the curvature of a strongly nonlinear stretch; at most
        // a fourfold stiffening per rejection keeps it from overriding the other directions.
        let c = (2.0 * (et.cost - self.ev.cost - gd)).min(4.0 * dbd);
        if !(dbd > 1e-300) || !(c > dbd) || !c.is_finite() {
            return;
        }
        let nb = &self.b + &bd * bd.transpose() * ((c - dbd) / (dbd * dbd));
        if nb.iter().all(|v| v.is_finite()) {
            self.b = (&nb + nb.transpose()) * 0.5;
        }
    }

    /// The final result from the current iterate.
    pub(crate) fn finish(self, status: SqpStatus) -> SqpResult {
        let (max_violation, worst_index) = self.ev.max_violation();
        SqpResult {
            x: self.x,
            cost: self.ev.cost,
            max_violation,
            worst_index,
            status,
            iterations: self.iterations,
            evaluations: self.evaluations,
            seconds: self.start.elapsed().as_secs_f64(),
            log: self.log,
        }
    }
}

fn print_entry(e: &IterationLog) {
    eprintln!(
        "{:>4} {:>14.8e} {:>10.3e} {:>10.3e} {:>9.2e} {:>9.2e} {:>7} {:>3} {:>9.2e} {:>8.2e}{}",
        e.iteration,
        e.cost,
        e.max_violation,
        e.step_norm,
        e.trust_radius,
        e.penalty,
        e.linearised,
        if e.elastic { "E" } else { "" },
        e.ratio,
        e.qp_seconds,
        if e.second_order_correction {
            " soc"
        } else if e.accepted {
            ""
        } else {
            " rejected"
        }
    );
}
