//! The SQP driver (see the module documentation of [`crate::optimize`]).

// `!(a > b)` comparisons are deliberate: they are true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::fd::Stencil;
use super::qp::{QpData, QpMode, QpOutcome, QpSolution};
use super::{Evaluation, IterationLog, Problem, SqpResult, SqpSettings, SqpStatus};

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

    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        b: &DMatrix<f64>,
        grad: &[f64],
        jac_all: &[f64],
        g: &[f64],
        du: &[f64],
        dl: &[f64],
        mode: QpMode,
        s: &SqpSettings,
    ) -> QpOutcome {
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
                if v > 1e-9 * g[i].abs().max(1.0) {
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

/// Pending BFGS information from the last accepted step.
struct Pending {
    s: Vec<f64>,
    grad_lagrangian_old: Vec<f64>,
    multipliers: Vec<(usize, f64)>,
}

/// Minimise `p` from `x0` (clamped into the bounds) with the trust-region SQP described in
/// [`crate::optimize`]. Never panics on numerical trouble: the outcome is in
/// [`SqpResult::status`].
pub fn sqp<P: Problem>(p: &P, x0: &[f64], s: &SqpSettings) -> SqpResult {
    let start = Instant::now();
    let n = p.dim();
    let lo = p.lower();
    let hi = p.upper();
    let mut log = Vec::new();

    let invalid = |msg: String, x: Vec<f64>| SqpResult {
        x,
        cost: f64::NAN,
        max_violation: f64::NAN,
        worst_index: 0,
        status: SqpStatus::InvalidInput(msg),
        iterations: 0,
        evaluations: 0,
        seconds: start.elapsed().as_secs_f64(),
        log: Vec::new(),
    };
    if x0.len() != n || lo.len() != n || hi.len() != n {
        return invalid(
            format!(
                "dimension mismatch: dim {n}, x0 {}, lower {}, upper {}",
                x0.len(),
                lo.len(),
                hi.len()
            ),
            x0.to_vec(),
        );
    }
    if (0..n).any(|j| !(lo[j] <= hi[j]) || lo[j].is_nan() || hi[j].is_nan()) {
        return invalid("lower bound above upper bound".into(), x0.to_vec());
    }
    if x0.iter().any(|v| !v.is_finite()) {
        return invalid("non-finite start point".into(), x0.to_vec());
    }
    if !(s.initial_trust_radius > 0.0
        && s.min_trust_radius > 0.0
        && s.max_trust_radius >= s.initial_trust_radius
        && s.fd_step > 0.0)
    {
        return invalid(
            "trust radii and fd_step must be positive, max >= initial".into(),
            x0.to_vec(),
        );
    }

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
    let mut x: Vec<f64> = (0..n).map(|j| x0[j].clamp(lo[j], hi[j])).collect();
    let mut ev = p.eval(&x);
    let mut evaluations = 1usize;
    let m = ev.g.len();

    let finish = |x: Vec<f64>, ev: &Evaluation, status, iterations, evaluations, log| {
        let (max_violation, worst_index) = ev.max_violation();
        SqpResult {
            x,
            cost: ev.cost,
            max_violation,
            worst_index,
            status,
            iterations,
            evaluations,
            seconds: start.elapsed().as_secs_f64(),
            log,
        }
    };
    if !ev.is_finite() {
        return finish(x, &ev, SqpStatus::NonFiniteEvaluation, 0, evaluations, log);
    }

    let mut b = DMatrix::<f64>::identity(n, n) * s.initial_hessian.max(1e-12);
    let mut first_update = true;
    let mut mu = s.initial_penalty.max(1e-12);
    let mut delta = s.initial_trust_radius;
    let mut need_derivatives = true;
    let mut grad = vec![0.0; n];
    let mut jac_all: Vec<f64> = Vec::new();
    let mut pending: Option<Pending> = None;
    let mut keep = vec![false; m]; // positive multiplier in the last QP
    let mut forced = vec![false; m]; // violated at a rejected trial point from this iterate
    let mut ws = WorkingSet {
        candidates: Vec::new(),
        active: Vec::new(),
        in_work: vec![false; m],
        jac: Vec::new(),
        c: Vec::new(),
    };
    let mut c_soc: Vec<f64> = Vec::new();
    let mut du = vec![0.0; n];
    let mut dl = vec![0.0; n];
    let mut status = SqpStatus::IterationLimit;
    let mut iterations = 0;
    let mut kkt_ok_here = false; // some QP at the current iterate met the KKT test

    if s.verbose {
        eprintln!(
            "sqp: n = {n}, m = {m}, x0 = {x:?}\n{:>4} {:>14} {:>10} {:>10} {:>9} {:>9} {:>7} {:>3} {:>9}",
            "it", "cost", "max g", "|d|", "radius", "penalty", "lin", "el", "ratio"
        );
    }

    for k in 0..s.max_iterations {
        iterations = k + 1;
        // ---- derivatives (only after an accepted step) --------------------------------
        if need_derivatives {
            match Stencil::build(p, &x, &lo, &hi, s.fd_step, m, s.parallel_fd) {
                Some(st) => {
                    evaluations += st.evaluations();
                    st.cost_gradient(ev.cost, &mut grad);
                    st.jacobian(&ev.g, &mut jac_all);
                    need_derivatives = false;
                }
                None => {
                    evaluations += 2 * n;
                    status = SqpStatus::NonFiniteEvaluation;
                    iterations = k;
                    break;
                }
            }
            if let Some(pd) = pending.take() {
                let mut gl = grad.clone();
                for &(i, l) in &pd.multipliers {
                    for j in 0..n {
                        gl[j] += l * jac_all[i * n + j];
                    }
                }
                let sv = DVector::from_vec(pd.s);
                let yv = DVector::from_iterator(n, (0..n).map(|j| gl[j] - pd.grad_lagrangian_old[j]));
                if first_update {
                    let sy = sv.dot(&yv);
                    if sy > 0.0 {
                        b = DMatrix::identity(n, n) * (yv.dot(&yv) / sy);
                        first_update = false;
                    }
                }
                damped_bfgs(&mut b, &sv, &yv, s.bfgs_damping);
            }
        }

        // ---- near-active set ---------------------------------------------------------
        ws.reset();
        for i in 0..m {
            let row = &jac_all[i * n..(i + 1) * n];
            let reach = ev.g[i] + (0..n).map(|j| row[j].abs() * delta * scale[j]).sum::<f64>();
            if reach > -s.active_band || keep[i] || forced[i] {
                ws.candidates.push(i);
            }
        }
        for k in 0..ws.candidates.len() {
            let i = ws.candidates[k];
            if !s.constraint_generation || ev.g[i] > -s.active_band || keep[i] || forced[i] {
                ws.push(i, n, &jac_all, &ev.g);
            }
        }
        for j in 0..n {
            du[j] = (hi[j] - x[j]).min(delta * scale[j]);
            dl[j] = -(x[j] - lo[j]).min(delta * scale[j]);
        }
        let v0: f64 = ws.candidates.iter().map(|&i| ev.g[i].max(0.0)).sum();
        let (maxg, _) = ev.max_violation();
        let feasible = maxg <= s.feasibility_tol;

        // ---- QP (plain, else elastic) -----------------------------------------------
        let qp_timer = Instant::now();
        let mut elastic = false;
        let sol: QpSolution = match ws.solve(&b, &grad, &jac_all, &ev.g, &du, &dl, QpMode::Plain, s) {
            QpOutcome::Solved(sol) => sol,
            other => {
                if !s.elastic_mode {
                    status = SqpStatus::QpFailure(match other {
                        QpOutcome::Failed(msg) => msg,
                        _ => "linearised QP infeasible and elastic mode disabled".into(),
                    });
                    break;
                }
                elastic = true;
                // best achievable linearised violation (feasibility LP)
                let feas = match ws.solve(
                    &b,
                    &grad,
                    &jac_all,
                    &ev.g,
                    &du,
                    &dl,
                    QpMode::Elastic {
                        cost_weight: 0.0,
                        rho: 1.0,
                    },
                    s,
                ) {
                    QpOutcome::Solved(f) => f,
                    QpOutcome::Infeasible => {
                        status = SqpStatus::QpFailure("elastic feasibility QP reported infeasible".into());
                        break;
                    }
                    QpOutcome::Failed(msg) => {
                        // A numerical failure of Clarabel on the elastic LP (e.g. a spurious
                        // DualInfeasible on a degenerate LP): retry with a smaller trust region
                        // before giving up.
                        delta *= 0.25;
                        if delta < s.min_trust_radius {
                            status = SqpStatus::QpFailure(msg);
                            break;
                        }
                        continue;
                    }
                };
                let v_best = ws.data(&b, &grad, &du, &dl).linear_violation(&feas.d);
                let dn = scaled_norm(&feas.d, &scale);
                let chi = (v0 - v_best).max(0.0) / dn.max(1e-300);
                if !feasible && (chi <= s.infeasibility_tol * v0.max(1.0) || v0 - v_best <= 1e-14 * v0.max(1.0)) {
                    status = SqpStatus::ConvergedInfeasible;
                    log.push(IterationLog {
                        iteration: k,
                        cost: ev.cost,
                        max_violation: maxg,
                        step_norm: 0.0,
                        trust_radius: delta,
                        merit: merit(&ev, mu),
                        penalty: mu,
                        linearised: ws.active.len(),
                        elastic: true,
                        accepted: false,
                        ratio: f64::NAN,
                        second_order_correction: false,
                        qp_seconds: qp_timer.elapsed().as_secs_f64(),
                    });
                    break;
                }
                // steering: raise μ until the step achieves a tenth of the best reduction
                let mut chosen = None;
                let mut retry: Option<String> = None;
                loop {
                    match ws.solve(
                        &b,
                        &grad,
                        &jac_all,
                        &ev.g,
                        &du,
                        &dl,
                        QpMode::Elastic {
                            cost_weight: 1.0,
                            rho: mu,
                        },
                        s,
                    ) {
                        QpOutcome::Solved(sol) => {
                            let vd = ws.data(&b, &grad, &du, &dl).linear_violation(&sol.d);
                            let enough = v0 - vd >= 0.1 * (v0 - v_best);
                            if enough || mu >= s.max_penalty {
                                chosen = Some(sol);
                                break;
                            }
                            mu = (mu * 10.0).min(s.max_penalty);
                        }
                        QpOutcome::Infeasible => {
                            status = SqpStatus::QpFailure("elastic QP reported infeasible".into());
                            break;
                        }
                        QpOutcome::Failed(msg) => {
                            retry = Some(msg);
                            break;
                        }
                    }
                }
                match (chosen, retry) {
                    (Some(sol), _) => sol,
                    (None, Some(msg)) => {
                        // Numerical failure of the elastic QP: retry with a smaller trust region.
                        delta *= 0.25;
                        if delta < s.min_trust_radius {
                            status = SqpStatus::QpFailure(msg);
                            break;
                        }
                        continue;
                    }
                    (None, None) => break,
                }
            }
        };

        // ---- penalty update ---------------------------------------------------------
        let lam_max = sol.lambda.iter().cloned().fold(0.0, f64::max);
        if !elastic && mu < 1.1 * lam_max {
            mu = (1.5 * lam_max).min(s.max_penalty).max(mu);
        }

        // ---- model, convergence -------------------------------------------------------
        let d = &sol.d;
        let step_norm = scaled_norm(d, &scale);
        let vlin = ws.data(&b, &grad, &du, &dl).linear_violation(d);
        let pred = -ws.data(&b, &grad, &du, &dl).quadratic_model(d) + mu * (v0 - vlin);
        let phi = merit(&ev, mu);
        let tr_active = step_norm >= 0.99 * delta;
        let kkt = {
            let bd = &b * DVector::from_column_slice(d);
            let stat = (0..n).map(|j| (bd[j] * scale[j]).abs()).fold(0.0, f64::max);
            let comp = sol
                .lambda
                .iter()
                .zip(&ws.c)
                .map(|(l, c)| (l * c).abs())
                .fold(0.0, f64::max);
            stat.max(comp) / (1.0 + ev.cost.abs())
        };
        let mut entry = IterationLog {
            iteration: k,
            cost: ev.cost,
            max_violation: maxg,
            step_norm,
            trust_radius: delta,
            merit: phi,
            penalty: mu,
            linearised: ws.active.len(),
            elastic,
            accepted: false,
            ratio: f64::NAN,
            second_order_correction: false,
            qp_seconds: qp_timer.elapsed().as_secs_f64(),
        };
        let precision_limit = pred <= 1e-14 * (1.0 + phi.abs());
        let kkt_ok = !elastic && feasible && !tr_active && kkt <= s.kkt_tol;
        // A KKT point that is still slightly infeasible takes one more (cheap, quadratically
        // convergent) step; if that step fails, the trust-region collapse below reports
        // `Converged` from `kkt_ok_here`.
        kkt_ok_here |= kkt_ok;
        let clean = maxg <= 0.01 * s.feasibility_tol;
        if !elastic && feasible && ((kkt_ok && clean) || (!tr_active && step_norm <= s.step_tol) || precision_limit) {
            status = SqpStatus::Converged;
            log.push(entry);
            break;
        }

        // remember which constraints carried multipliers
        keep.iter_mut().for_each(|v| *v = false);
        for (a, &i) in ws.active.iter().enumerate() {
            if sol.lambda[a] > 1e-10 * (1.0 + lam_max) {
                keep[i] = true;
            }
        }

        // ---- trial point, ratio test, second-order correction ------------------------
        let mut accepted = None; // (x, eval, ratio, soc, d)
        let mut trial_violated: Option<Evaluation> = None;
        if pred > 0.0 {
            let xt: Vec<f64> = (0..n).map(|j| (x[j] + d[j]).clamp(lo[j], hi[j])).collect();
            let et = p.eval(&xt);
            evaluations += 1;
            if et.is_finite() && et.g.len() == m {
                let ratio = (phi - merit(&et, mu)) / pred;
                entry.ratio = ratio;
                if ratio >= s.acceptance_ratio {
                    accepted = Some((xt, et, ratio, false, d.clone()));
                } else {
                    if s.second_order_correction && !elastic && et.l1_violation() > 0.0 {
                        // SOC: linearise g(x+d) around x with the same Jacobian
                        c_soc.clear();
                        for (a, &i) in ws.active.iter().enumerate() {
                            let row = &ws.jac[a * n..(a + 1) * n];
                            c_soc.push(et.g[i] - row.iter().zip(d.iter()).map(|(u, v)| u * v).sum::<f64>());
                        }
                        let qs = QpData {
                            b: &b,
                            grad: &grad,
                            jac: &ws.jac,
                            c: &c_soc,
                            du: &du,
                            dl: &dl,
                        };
                        if let QpOutcome::Solved(ss) = qs.solve(QpMode::Plain, s.qp_max_iterations, s.qp_tol) {
                            let xs: Vec<f64> = (0..n).map(|j| (x[j] + ss.d[j]).clamp(lo[j], hi[j])).collect();
                            let es = p.eval(&xs);
                            evaluations += 1;
                            if es.is_finite() && es.g.len() == m {
                                let rs = (phi - merit(&es, mu)) / pred;
                                if rs >= s.acceptance_ratio {
                                    entry.ratio = rs;
                                    accepted = Some((xs, es, rs, true, ss.d));
                                }
                            }
                        }
                    }
                    if accepted.is_none() {
                        trial_violated = Some(et);
                    }
                }
            }
        }

        match accepted {
            Some((xn, en, ratio, soc, dn)) => {
                // Lagrangian gradient at the old point with the new multipliers
                let mut gl = grad.clone();
                let mut mult = Vec::new();
                for (a, &i) in ws.active.iter().enumerate() {
                    let l = sol.lambda[a];
                    if l > 0.0 {
                        mult.push((i, l));
                        for j in 0..n {
                            gl[j] += l * jac_all[i * n + j];
                        }
                    }
                }
                let sv: Vec<f64> = (0..n).map(|j| xn[j] - x[j]).collect();
                pending = Some(Pending {
                    s: sv,
                    grad_lagrangian_old: gl,
                    multipliers: mult,
                });
                let sn = scaled_norm(&dn, &scale);
                if ratio >= s.expand_ratio && sn >= 0.99 * delta {
                    delta = (2.0 * delta).min(s.max_trust_radius);
                } else if ratio < s.shrink_ratio {
                    delta = (0.5 * delta).max(s.min_trust_radius * 0.5);
                }
                x = xn;
                ev = en;
                need_derivatives = true;
                kkt_ok_here = false;
                forced.iter_mut().for_each(|v| *v = false);
                entry.accepted = true;
                entry.second_order_correction = soc;
                entry.cost = ev.cost;
                entry.max_violation = ev.max_violation().0;
                entry.merit = merit(&ev, mu);
            }
            None => {
                // A rejected step of the elastic QP below the step tolerance: the linearised
                // violation cannot be reduced at the resolution of the model (finite-difference
                // noise dominates), so an infeasible iterate is a stationary point of the
                // violation. Before this test such runs shrank the trust radius to zero and
                // ended `TrustRegionCollapsed`, a status nobody can act on.
                if elastic && !feasible && step_norm <= s.step_tol {
                    status = SqpStatus::ConvergedInfeasible;
                    log.push(entry);
                    break;
                }
                delta = 0.25 * step_norm.min(delta);
                if let Some(et) = trial_violated {
                    for i in 0..m {
                        if et.g[i] > -s.active_band {
                            forced[i] = true;
                        }
                    }
                }
            }
        }
        if s.verbose {
            eprintln!(
                "{:>4} {:>14.8e} {:>10.3e} {:>10.3e} {:>9.2e} {:>9.2e} {:>7} {:>3} {:>9.2e} {:>8.2e}{}",
                k,
                entry.cost,
                entry.max_violation,
                entry.step_norm,
                entry.trust_radius,
                entry.penalty,
                entry.linearised,
                if entry.elastic { "E" } else { "" },
                entry.ratio,
                entry.qp_seconds,
                if entry.second_order_correction {
                    " soc"
                } else if entry.accepted {
                    ""
                } else {
                    " rejected"
                }
            );
        }
        let entry_accepted = entry.accepted;
        log.push(entry);
        if delta < s.min_trust_radius {
            status = if kkt_ok_here && !entry_accepted {
                SqpStatus::Converged
            } else {
                SqpStatus::TrustRegionCollapsed
            };
            break;
        }
    }

    if s.verbose {
        let (mv, wi) = ev.max_violation();
        eprintln!(
            "sqp: {status:?} after {iterations} iterations, {evaluations} evaluations: cost {:.10e}, max violation {mv:.3e} ({})",
            ev.cost,
            if m > 0 { p.constraint_name(wi) } else { "-".into() }
        );
    }
    finish(x, &ev, status, iterations, evaluations, log)
}
