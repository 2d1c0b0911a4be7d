//! Peer comparison of `raffaello::optimize::sqp` (trust-region SQP, Clarabel QPs, forward
//! finite differences by default) with two established NLP solvers that build offline from
//! crates.io:
//!
//! * `slsqp` 1.0 — pure-Rust translation of NLopt's SLSQP (Kraft's sequential least-squares
//!   QP, line search on an `l1` merit); it needs gradients, which it gets here from finite
//!   differences: central (`h = 6e-6 max(1, |x|)`, as in the earlier runs: `slsqp`) and the
//!   same forward differences as `sqp` (`h = 1.5e-8 max(1, |x|)`: `slsqp_fwd`);
//! * `cobyla` 1.0 — pure-Rust translation of NLopt's COBYLA (derivative-free, linear models).
//!
//! Requires the dev-dependencies `slsqp = "1.0.2"` and `cobyla = "1.0.4"`.
//!
//! The run first prints one accuracy table (status, `|x − x*|∞`, `|f − f*|`, violation,
//! evaluations) for every solver on every problem from the same start point, then times each
//! solve with criterion. Evaluation counts are in *full evaluations* for `sqp` (one call returns
//! the cost and all constraints) and in *cost-function calls* for the peers (they evaluate every
//! constraint through its own closure, and their finite-difference calls are counted too).
//!
//! Then, on the real problem (demo mission, Itokawa, scale 1/2000, three legs), every seed that
//! `refine_leg` would refine is solved by the three solvers on the same [`LegProblem`] (same
//! bounds and back-off); the peers see the problem through a cache that evaluates the cost and
//! all constraints once per distinct x (and the in-bounds central-difference Jacobian of
//! `raffaello::optimize` once per distinct x where a gradient is asked for), so that their
//! per-constraint closures are cheap; evaluations are counted as *full* evaluations for all
//! solvers (every evaluation, finite-difference ones included, through one counter). The
//! ratios `sqp / slsqp` (evaluations and seconds) are computed per seed in the same run.
//! Finally the target figure: seed + refine + validate one ~211-sample leg (median of a
//! few runs; target <= 0.3 s on the 2-core machine), with and without the thesis' downsampling
//! to 54 samples. Results go to `results/bench/optimize.json`.

use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use problems::TestProblem;
use raffaello::app::check_solution;
use raffaello::constraints::Evaluator;
use raffaello::explore::{downsample_indices, seeds, Backend, Engine, Seed};
use raffaello::facility::Facility;
use raffaello::mapping::{DiffScheme, LegData, MapSettings};
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::optimize::{sqp, Evaluation, FdScheme, Problem, SqpSettings};
use raffaello::refine::{refine_leg, LegProblem, RefineSettings};
use raffaello::validate::inverse_map;
use raffaello::verdict::{solve_leg, summarize, BranchChoice};
use rayon::prelude::*;
use serde_json::json;

#[path = "common.rs"]
mod common;
#[path = "../tests/support/problems.rs"]
mod problems;

const H: f64 = 6e-6;

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max)
}

fn fd_gradient(f: &dyn Fn(&[f64]) -> f64, x: &[f64], g: &mut [f64]) {
    let mut xp = x.to_vec();
    for j in 0..x.len() {
        let h = H * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        let fp = f(&xp);
        xp[j] = x[j] - h;
        let fm = f(&xp);
        xp[j] = x[j];
        g[j] = (fp - fm) / (2.0 * h);
    }
}

fn peer_bounds(p: &TestProblem) -> Vec<(f64, f64)> {
    p.lower
        .iter()
        .zip(&p.upper)
        .map(|(l, u)| (l.max(-1e10), u.min(1e10)))
        .collect()
}

fn start(p: &TestProblem) -> Vec<f64> {
    p.x0.iter()
        .enumerate()
        .map(|(j, v)| v.clamp(p.lower[j], p.upper[j]))
        .collect()
}

struct Outcome {
    status: String,
    x: Vec<f64>,
    cost: f64,
    violation: f64,
    evals: usize,
}

fn violation(p: &TestProblem, x: &[f64]) -> f64 {
    (0..p.num_constraints()).map(|i| p.constraint(i, x)).fold(0.0, f64::max)
}

fn run_sqp(p: &TestProblem) -> Outcome {
    let r = sqp(p, &p.x0, &SqpSettings::default());
    Outcome {
        status: format!("{:?}", r.status),
        x: r.x,
        cost: r.cost,
        violation: r.max_violation,
        evals: r.evaluations,
    }
}

fn run_slsqp(p: &TestProblem) -> Outcome {
    let calls = Cell::new(0usize);
    let cost = |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| {
        calls.set(calls.get() + 1);
        if let Some(g) = grad {
            calls.set(calls.get() + 2 * x.len());
            fd_gradient(&|y| p.cost(y), x, g);
        }
        p.cost(x)
    };
    let cons: Vec<_> = (0..p.num_constraints())
        .map(|i| {
            move |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| {
                if let Some(g) = grad {
                    fd_gradient(&|y| p.constraint(i, y), x, g);
                }
                p.constraint(i, x)
            }
        })
        .collect();
    let stop = slsqp::StopTols {
        ftol_rel: 1e-12,
        xtol_rel: 1e-10,
        ..Default::default()
    };
    let (status, x) = match slsqp::minimize(cost, &start(p), &peer_bounds(p), &cons, (), 2000, Some(stop)) {
        Ok((s, x, _)) => (format!("{s:?}"), x),
        Err((s, x, _)) => (format!("Err({s:?})"), x),
    };
    peer_outcome(p, status, x, calls.get())
}

/// Outcome of a peer run, measured on the problem itself.
fn peer_outcome(p: &TestProblem, status: String, x: Vec<f64>, evals: usize) -> Outcome {
    Outcome {
        status,
        cost: p.cost(&x),
        violation: violation(p, &x).max(0.0),
        evals,
        x,
    }
}

fn run_cobyla(p: &TestProblem) -> Outcome {
    let calls = Cell::new(0usize);
    let cost = |x: &[f64], _: &mut ()| {
        calls.set(calls.get() + 1);
        p.cost(x)
    };
    // COBYLA wants c(x) >= 0
    let cons: Vec<_> = (0..p.num_constraints())
        .map(|i| move |x: &[f64], _: &mut ()| -p.constraint(i, x))
        .collect();
    let stop = cobyla::StopTols {
        ftol_rel: 1e-12,
        xtol_rel: 1e-10,
        ..Default::default()
    };
    let (status, x) = match cobyla::minimize(
        cost,
        &start(p),
        &peer_bounds(p),
        &cons,
        (),
        5000,
        cobyla::RhoBeg::All(0.1),
        Some(stop),
    ) {
        Ok((s, x, _)) => (format!("{s:?}"), x),
        Err((s, x, _)) => (format!("Err({s:?})"), x),
    };
    peer_outcome(p, status, x, calls.get())
}

fn bench_problems() -> Vec<TestProblem> {
    let mut v = problems::standard_set();
    v.push(problems::leg_like(50));
    v
}

fn accuracy_table(ps: &[TestProblem]) {
    eprintln!(
        "\n{:<18} {:<7} {:<26} {:>9} {:>9} {:>9} {:>7} {:>9}",
        "problem", "solver", "status", "|x-x*|", "|f-f*|", "viol", "evals", "ms"
    );
    for p in ps {
        let reference = run_sqp(p);
        for (name, run) in [
            ("sqp", run_sqp as fn(&TestProblem) -> Outcome),
            ("slsqp", run_slsqp),
            ("cobyla", run_cobyla),
        ] {
            let t = Instant::now();
            let o = run(p);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            // problems without a closed-form optimum are compared with sqp's solution
            let (xs, fs) = if p.f_star.is_finite() {
                (p.x_star.clone(), p.f_star)
            } else {
                (reference.x.clone(), reference.cost)
            };
            eprintln!(
                "{:<18} {:<7} {:<26} {:>9.1e} {:>9.1e} {:>9.1e} {:>7} {:>9.2}",
                p.name,
                name,
                o.status,
                dist(&o.x, &xs),
                (o.cost - fs).abs(),
                o.violation,
                o.evals,
                ms
            );
        }
    }
    eprintln!();
}

fn bench(c: &mut Criterion) {
    let ps = bench_problems();
    accuracy_table(&ps);
    for p in &ps {
        let mut g = c.benchmark_group(format!("optimize/{}", p.name));
        g.bench_function("sqp", |b| b.iter(|| run_sqp(p)));
        g.bench_function("slsqp", |b| b.iter(|| run_slsqp(p)));
        g.bench_function("cobyla", |b| b.iter(|| run_cobyla(p)));
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    targets = bench
}

// ---------------------------------------------------------------------------------------------
// The real problem: legs of the demo mission.
// ---------------------------------------------------------------------------------------------

const SCALE: f64 = 1.0 / 2000.0;
/// Legs of the peer comparison (demo mission, Itokawa, default segmentation). The optima of
/// 2.2, 5.1 and 6.2 are interior (worst row about -0.08 at the solution); 3.2 (two seeds) and
/// 6.1 end on an active row (robot2.reach.max), 6.1 with sqp's trust region collapsing.
const PEER_LEGS: [&str; 5] = ["2.2", "5.1", "6.2", "3.2", "6.1"];
/// Leg of the target figure (212 samples).
const TARGET_LEG: &str = "6.2";
/// Runs of the target figure (median reported).
const TARGET_RUNS: usize = 5;

/// A [`Problem`] that counts its full evaluations (thread-safe: the stencils run in parallel).
struct Counted<'a> {
    p: LegProblem<'a>,
    n: AtomicUsize,
}

impl Problem for Counted<'_> {
    fn dim(&self) -> usize {
        self.p.dim()
    }
    fn lower(&self) -> Vec<f64> {
        self.p.lower()
    }
    fn upper(&self) -> Vec<f64> {
        self.p.upper()
    }
    fn eval(&self, x: &[f64]) -> Evaluation {
        self.n.fetch_add(1, Ordering::Relaxed);
        self.p.eval(x)
    }
}

impl Counted<'_> {
    fn evaluations(&self) -> usize {
        self.n.load(Ordering::Relaxed)
    }
}

/// One x, its evaluation and (once asked for) its finite-difference derivatives.
struct Entry {
    key: [u64; 3],
    at: Evaluation,
    /// cost gradient (3) and row-major Jacobian (m x 3)
    grad: Option<(Vec<f64>, Vec<f64>)>,
}

/// Single-entry cache in front of a [`Counted`] problem: the peers evaluate the cost and then
/// each of the m constraints through its own closure at the same x, so one entry suffices.
struct Cache<'a> {
    c: &'a Counted<'a>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    rel_step: f64,
    scheme: FdScheme,
    entry: RefCell<Option<Entry>>,
}

impl<'a> Cache<'a> {
    fn new(c: &'a Counted<'a>, scheme: FdScheme, set: &SqpSettings) -> Self {
        Self {
            lo: c.lower(),
            hi: c.upper(),
            c,
            rel_step: match scheme {
                FdScheme::Central => set.fd_step,
                FdScheme::Forward => set.fd_forward_step,
            },
            scheme,
            entry: RefCell::new(None),
        }
    }

    /// Forward differences as `raffaello::optimize` does them (`h_j = rel_step·max(1, |x_j|)`,
    /// backward at the upper bound), reusing the evaluation at x; the 3 evaluations run in
    /// parallel.
    fn forward(&self, x: &[f64; 3], at: &Evaluation) -> (Vec<f64>, Vec<f64>) {
        let mut pts = Vec::with_capacity(3);
        let mut w = Vec::with_capacity(3);
        for j in 0..3 {
            let h = (self.rel_step * x[j].abs().max(1.0)).min(0.5 * (self.hi[j] - self.lo[j]));
            let mut p = *x;
            p[j] = if x[j] + h <= self.hi[j] {
                x[j] + h
            } else {
                (x[j] - h).max(self.lo[j])
            };
            w.push(1.0 / (p[j] - x[j]));
            pts.push(p);
        }
        let ev: Vec<Evaluation> = pts.par_iter().map(|p| self.c.eval(p)).collect();
        let m = at.g.len();
        let mut gc = vec![0.0; 3];
        let mut jac = vec![0.0; 3 * m];
        for j in 0..3 {
            gc[j] = w[j] * (ev[j].cost - at.cost);
            for i in 0..m {
                jac[i * 3 + j] = w[j] * (ev[j].g[i] - at.g[i]);
            }
        }
        (gc, jac)
    }

    /// The peers may step a rounding error outside the box; the problem is evaluated inside.
    fn clamp(&self, x: &[f64]) -> [f64; 3] {
        [0, 1, 2].map(|j| x[j].clamp(self.lo[j], self.hi[j]))
    }

    /// Central differences kept inside the bounds, as `raffaello::optimize` does them
    /// (`h_j = rel_step·max(1, |x_j|)`, shifted one-sided second-order formula near a bound),
    /// reusing the evaluation at the centre; the 6 evaluations run in parallel.
    fn derivatives(&self, x: &[f64; 3], at: &Evaluation) -> (Vec<f64>, Vec<f64>) {
        if self.scheme == FdScheme::Forward {
            return self.forward(x, at);
        }
        let mut pts = Vec::with_capacity(6);
        let mut w = Vec::with_capacity(3);
        for j in 0..3 {
            let mut h = self.rel_step * x[j].abs().max(1.0);
            let range = self.hi[j] - self.lo[j];
            if range < 4.0 * h {
                h = range / 4.0;
            }
            let (a, b, ww) = if x[j] + h <= self.hi[j] && x[j] - h >= self.lo[j] {
                (h, -h, [0.0, 0.5 / h, -0.5 / h])
            } else if x[j] + 2.0 * h <= self.hi[j] {
                (h, 2.0 * h, [-1.5 / h, 2.0 / h, -0.5 / h])
            } else {
                (-h, -2.0 * h, [1.5 / h, -2.0 / h, 0.5 / h])
            };
            w.push(ww);
            for d in [a, b] {
                let mut p = *x;
                p[j] = (x[j] + d).clamp(self.lo[j], self.hi[j]);
                pts.push(p);
            }
        }
        let ev: Vec<Evaluation> = pts.par_iter().map(|p| self.c.eval(p)).collect();
        let m = at.g.len();
        let mut gc = vec![0.0; 3];
        let mut jac = vec![0.0; 3 * m];
        for j in 0..3 {
            let [w0, w1, w2] = w[j];
            let (e1, e2) = (&ev[2 * j], &ev[2 * j + 1]);
            gc[j] = w0 * at.cost + w1 * e1.cost + w2 * e2.cost;
            for i in 0..m {
                jac[i * 3 + j] = w0 * at.g[i] + w1 * e1.g[i] + w2 * e2.g[i];
            }
        }
        (gc, jac)
    }

    /// Run `f` on the (cached) evaluation at x and, if `want_grad`, its derivatives.
    fn with<R>(
        &self,
        x: &[f64],
        want_grad: bool,
        f: impl FnOnce(&Evaluation, Option<&(Vec<f64>, Vec<f64>)>) -> R,
    ) -> R {
        let xc = self.clamp(x);
        let key = xc.map(f64::to_bits);
        let mut slot = self.entry.borrow_mut();
        if slot.as_ref().is_none_or(|e| e.key != key) {
            *slot = Some(Entry {
                key,
                at: self.c.eval(&xc),
                grad: None,
            });
        }
        let e = slot.as_mut().expect("filled");
        if want_grad && e.grad.is_none() {
            e.grad = Some(self.derivatives(&xc, &e.at));
        }
        f(&e.at, if want_grad { e.grad.as_ref() } else { None })
    }
}

/// One solve of a leg problem from a seed.
#[derive(Clone)]
struct LegOutcome {
    status: String,
    x: [f64; 3],
    cost: f64,
    /// `max(0, max g)` of the LegProblem (back-off included), as `sqp` reports it.
    violation: f64,
    /// Worst row over all samples without back-off (`refine_leg`'s feasibility test: <= 0).
    g_max: f64,
    evals: usize,
    /// QP subproblems (sqp only).
    iterations: Option<usize>,
    seconds: f64,
}

fn leg_problem<'a>(ev: &'a Evaluator, d: &'a LegData, set: &RefineSettings) -> Counted<'a> {
    Counted {
        p: LegProblem {
            ev,
            data: d,
            samples: (0..d.len()).collect(),
            x2_max: set.grid.x2_max,
            backoff: set.backoff,
            choice: BranchChoice::Best,
            curves: None,
        },
        n: AtomicUsize::new(0),
    }
}

fn finish(
    ev: &Evaluator,
    d: &LegData,
    set: &RefineSettings,
    status: String,
    x: &[f64],
    evals: usize,
    seconds: f64,
) -> LegOutcome {
    let c = leg_problem(ev, d, set);
    let lo = c.lower();
    let hi = c.upper();
    let x = [0, 1, 2].map(|j| x[j].clamp(lo[j], hi[j]));
    let e = c.p.eval(&x);
    LegOutcome {
        status,
        x,
        cost: e.cost,
        violation: e.max_violation().0,
        g_max: summarize(ev, d, x, None).g_max,
        evals,
        iterations: None,
        seconds,
    }
}

fn leg_sqp(ev: &Evaluator, d: &LegData, set: &RefineSettings, x0: [f64; 3]) -> LegOutcome {
    let c = leg_problem(ev, d, set);
    let t = Instant::now();
    let r = sqp(&c, &x0, &set.sqp);
    let s = t.elapsed().as_secs_f64();
    assert_eq!(r.evaluations, c.evaluations(), "sqp's evaluation count");
    LegOutcome {
        iterations: Some(r.iterations),
        ..finish(ev, d, set, format!("{:?}", r.status), &r.x, c.evaluations(), s)
    }
}

fn leg_bounds(c: &Counted) -> Vec<(f64, f64)> {
    c.lower().into_iter().zip(c.upper()).collect()
}

fn leg_slsqp(ev: &Evaluator, d: &LegData, set: &RefineSettings, x0: [f64; 3], scheme: FdScheme) -> LegOutcome {
    let c = leg_problem(ev, d, set);
    let cache = Cache::new(&c, scheme, &set.sqp);
    let m = c.p.samples.len() * raffaello::constraints::ROWS;
    let t = Instant::now();
    let cost = |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| {
        cache.with(x, grad.is_some(), |e, dv| {
            if let (Some(g), Some((gc, _))) = (grad, dv) {
                g.copy_from_slice(gc);
            }
            e.cost
        })
    };
    let cons: Vec<_> = (0..m)
        .map(|i| {
            let cache = &cache;
            move |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| {
                cache.with(x, grad.is_some(), |e, dv| {
                    if let (Some(g), Some((_, jac))) = (grad, dv) {
                        g.copy_from_slice(&jac[3 * i..3 * i + 3]);
                    }
                    e.g[i]
                })
            }
        })
        .collect();
    let stop = slsqp::StopTols {
        ftol_rel: 1e-12,
        xtol_rel: 1e-10,
        ..Default::default()
    };
    let (status, x) = match slsqp::minimize(cost, &x0, &leg_bounds(&c), &cons, (), 300, Some(stop)) {
        Ok((s, x, _)) => (format!("{s:?}"), x),
        Err((s, x, _)) => (format!("Err({s:?})"), x),
    };
    let s = t.elapsed().as_secs_f64();
    finish(ev, d, set, status, &x, c.evaluations(), s)
}

fn leg_cobyla(ev: &Evaluator, d: &LegData, set: &RefineSettings, x0: [f64; 3]) -> LegOutcome {
    let c = leg_problem(ev, d, set);
    let cache = Cache::new(&c, FdScheme::Central, &set.sqp);
    let m = c.p.samples.len() * raffaello::constraints::ROWS;
    let bounds = leg_bounds(&c);
    let t = Instant::now();
    let cost = |x: &[f64], _: &mut ()| cache.with(x, false, |e, _| e.cost);
    // COBYLA wants c(x) >= 0
    let cons: Vec<_> = (0..m)
        .map(|i| {
            let cache = &cache;
            move |x: &[f64], _: &mut ()| cache.with(x, false, |e, _| -e.g[i])
        })
        .collect();
    // initial simplex: 10 % of each bound range, like sqp's initial trust radius
    let rho = cobyla::RhoBeg::Set(bounds.iter().map(|(l, u)| 0.1 * (u - l)).collect());
    let stop = cobyla::StopTols {
        ftol_rel: 1e-12,
        xtol_abs: bounds.iter().map(|(l, u)| 1e-9 * (u - l)).collect(),
        ..Default::default()
    };
    let (status, x) = match cobyla::minimize(cost, &x0, &bounds, &cons, (), 2000, rho, Some(stop)) {
        Ok((s, x, _)) => (format!("{s:?}"), x),
        Err((s, x, _)) => (format!("Err({s:?})"), x),
    };
    let s = t.elapsed().as_secs_f64();
    finish(ev, d, set, status, &x, c.evaluations(), s)
}

fn outcome_json(o: &LegOutcome) -> serde_json::Value {
    json!({
        "status": o.status,
        "x": o.x,
        "cost": o.cost,
        "max_violation": o.violation,
        "g_max_all_samples": o.g_max,
        "feasible": o.g_max <= 0.0,
        "evaluations": o.evals,
        "iterations": o.iterations,
        "seconds": o.seconds,
    })
}

/// The peer comparison on the real legs.
fn peer_legs(legs: &[&str]) -> serde_json::Value {
    let m = demo(Body::Itokawa).mission;
    let all = segment(&m, &SegmentConfig::default());
    let fac = Facility::default();
    let set = RefineSettings::default();
    let mut engine = Engine::new(Backend::Cpu).expect("cpu engine");
    let mut out = Vec::new();
    eprintln!(
        "\nreal legs (demo Itokawa, scale 1/2000): same seeds, same LegProblem\n{:<5} {:>4} {:<4} {:<7} {:<16} {:>9} {:>10} {:>8} {:>13} {:>9} {:>9} {:>9} {:>6} {:>8}",
        "leg", "n", "seed", "solver", "status", "x1", "x2", "x3", "cost", "cost-sqp", "viol", "g_max", "evals", "ms"
    );
    for id in legs {
        let Some(leg) = all.iter().find(|l| l.id == *id) else {
            eprintln!(
                "leg {id} not in the demo mission (legs: {:?})",
                all.iter().map(|l| l.id.as_str()).collect::<Vec<_>>()
            );
            continue;
        };
        let hem = leg.hemisphere;
        let d = LegData::new(leg.samples(&m), &fac, hem);
        let ev = Evaluator::new(&fac, SCALE, hem);
        // seeds exactly as refine_leg computes them
        let seed_idx = downsample_indices(d.len(), Some(set.seed_samples));
        let t = Instant::now();
        let cells = engine
            .evaluate(&ev, &d, &set.grid.points(), &seed_idx, &|_| {})
            .expect("seeding grid");
        let seed_list: Vec<Seed> = seeds(&set.grid, &cells, set.seeds.max(1));
        let seeding_seconds = t.elapsed().as_secs_f64();
        eprintln!(
            "{id:<5} {:>4} seeding grid {}x{}x{} on {} samples: {:.1} ms, {} seed(s)",
            d.len(),
            set.grid.n1,
            set.grid.n2,
            set.grid.n3,
            seed_idx.len(),
            seeding_seconds * 1e3,
            seed_list.len()
        );
        let mut seeds_json = Vec::new();
        for (si, s) in seed_list.iter().enumerate() {
            let runs = [
                ("sqp", leg_sqp(&ev, &d, &set, s.x)),
                ("slsqp", leg_slsqp(&ev, &d, &set, s.x, FdScheme::Central)),
                ("slsqp_fwd", leg_slsqp(&ev, &d, &set, s.x, FdScheme::Forward)),
                ("cobyla", leg_cobyla(&ev, &d, &set, s.x)),
            ];
            let mut solvers = serde_json::Map::new();
            for (name, o) in &runs {
                eprintln!(
                    "{:<5} {:>4} {:<4} {:<7} {:<16} {:>9.5} {:>10.3e} {:>8.5} {:>13.10} {:>9.1e} {:>9.1e} {:>9.1e} {:>6} {:>8.1}",
                    id,
                    d.len(),
                    si,
                    name,
                    o.status,
                    o.x[0],
                    o.x[1],
                    o.x[2],
                    o.cost,
                    o.cost - runs[0].1.cost,
                    o.violation,
                    o.g_max,
                    o.evals,
                    o.seconds * 1e3
                );
                solvers.insert(name.to_string(), outcome_json(o));
            }
            // peers that end feasible with a lower cost than sqp's (feasible) solution
            let ref_o = &runs[0].1;
            for (name, o) in &runs[1..] {
                if o.g_max <= 0.0 && (ref_o.g_max > 0.0 || o.cost < ref_o.cost - 1e-9 * ref_o.cost.abs().max(1.0)) {
                    eprintln!(
                        "  note: {name} ends feasible below sqp on leg {id} seed {si}: cost {:.9} vs {:.9} (sqp g_max {:.1e})",
                        o.cost, ref_o.cost, ref_o.g_max
                    );
                }
            }
            // the ratios of this run: sqp over each SLSQP variant
            let mut ratios = serde_json::Map::new();
            for (name, o) in &runs[1..3] {
                let (re, rt) = (ref_o.evals as f64 / o.evals as f64, ref_o.seconds / o.seconds);
                eprintln!(
                    "  ratio sqp/{name} on leg {id} seed {si}: evaluations {re:.2}, seconds {rt:.2}, cost difference {:.1e}",
                    ref_o.cost - o.cost
                );
                ratios.insert(
                    name.to_string(),
                    json!({ "evaluations": re, "seconds": rt, "cost_difference": ref_o.cost - o.cost }),
                );
            }
            let cob = &runs[3].1;
            let gap = (cob.cost - ref_o.cost) / ref_o.cost.abs();
            eprintln!(
                "  cobyla vs sqp on leg {id} seed {si}: relative cost gap {gap:+.2e} ({})",
                cob.status
            );
            ratios.insert("cobyla_relative_cost_gap".into(), json!(gap));
            seeds_json.push(json!({ "seed": s, "solvers": solvers, "sqp_over_peer": ratios }));
        }
        out.push(json!({ "leg": id, "samples": d.len(), "hemisphere": hem.sign(), "seeding_seconds": seeding_seconds, "seeds": seeds_json }));
    }
    eprintln!();
    serde_json::Value::Array(out)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Seed + refine + validate one leg, `runs` times; the median of each stage.
fn target(id: &str, runs: usize) -> serde_json::Value {
    let m = demo(Body::Itokawa).mission;
    let all = segment(&m, &SegmentConfig::default());
    let leg = all.iter().find(|l| l.id == id).expect("target leg").clone();
    let fac = Facility::default();
    let hem = leg.hemisphere;
    let samples = leg.samples(&m);
    let map = MapSettings {
        scale: SCALE,
        scheme: DiffScheme::Thesis,
    };
    let mut engine = Engine::new(Backend::Cpu).expect("cpu engine");
    let mut variants = serde_json::Map::new();
    eprintln!(
        "target: seed + refine + validate leg {id} ({} samples), median of {runs} runs, target <= 0.3 s",
        samples.len()
    );
    for (name, set) in [
        ("full", RefineSettings::default()),
        (
            "downsample_54",
            RefineSettings {
                downsample: Some(54),
                ..Default::default()
            },
        ),
    ] {
        let (mut t_setup, mut t_refine, mut t_val, mut t_total) = (vec![], vec![], vec![], vec![]);
        let mut last = None;
        for _ in 0..runs {
            let t0 = Instant::now();
            let d = LegData::new(samples, &fac, hem);
            let ev = Evaluator::new(&fac, SCALE, hem);
            let t1 = Instant::now();
            let r = refine_leg(&mut engine, &ev, &d, &set).expect("refine");
            let t2 = Instant::now();
            let sol = solve_leg(&ev, &d, r.x, &map);
            let check = check_solution(&sol, raffaello::roles::Roles::BUILT_IN);
            let val = inverse_map(samples, &d, &ev, &raffaello::mapping::LegX::new(&fac, r.x), &map, &sol);
            let t3 = Instant::now();
            t_setup.push((t1 - t0).as_secs_f64());
            t_refine.push((t2 - t1).as_secs_f64());
            t_val.push((t3 - t2).as_secs_f64());
            t_total.push((t3 - t1).as_secs_f64());
            last = Some((r, check, val.summary(), d, ev));
        }
        let (r, check, vs, d, ev) = last.expect("runs >= 1");
        // the downsampled phase's solutions (one per seed) on all samples
        let ds_gmax: Vec<f64> = r
            .attempts
            .iter()
            .map(|(x, ..)| {
                let wrap = (x[0] + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
                summarize(&ev, &d, [wrap, x[1], x[2]], None).g_max
            })
            .collect();
        let (ts, tr, tv, tt) = (median(t_setup), median(t_refine), median(t_val), median(t_total));
        eprintln!(
            "  {name:<14} setup {:>6.1} ms  refine {:>6.1} ms  validate {:>6.1} ms  refine+validate {:>6.1} ms ({})  \
             x = [{:.5}, {:.3e}, {:.5}] cost {:.7} g_max {:.2e} feasible {} samples_used {} resolved_on_all {} evals {} \
             | check: {} infeasible samples, worst {} = {:.2e} | inverse map: pos {:.1e} m, att {:.1e} rad",
            ts * 1e3,
            tr * 1e3,
            tv * 1e3,
            tt * 1e3,
            if tt <= 0.3 { "meets 0.3 s" } else { "MISSES 0.3 s" },
            r.x[0],
            r.x[1],
            r.x[2],
            r.cost,
            r.g_max,
            r.feasible,
            r.samples_used,
            r.resolved_on_all,
            r.evaluations,
            check.infeasible_samples,
            check.worst.name,
            check.worst.value,
            vs.position_max,
            vs.camera_attitude_max.max(vs.target_attitude_max)
        );
        if set.downsample.is_some() {
            eprintln!(
                "  downsampled solutions (per seed) on all {} samples: g_max {:?}",
                d.len(),
                ds_gmax
            );
        }
        variants.insert(
            name.into(),
            json!({
                "settings_downsample": set.downsample,
                "median_seconds": { "setup": ts, "refine_leg": tr, "validate": tv, "refine_plus_validate": tt, "end_to_end": ts + tt },
                "meets_target": tt <= 0.3,
                "refinement": {
                    "x": r.x, "status": r.status, "cost": r.cost, "g_max": r.g_max, "worst": r.worst_name,
                    "feasible": r.feasible, "samples_used": r.samples_used, "resolved_on_all": r.resolved_on_all,
                    "iterations": r.iterations, "evaluations": r.evaluations, "seed": r.seed,
                },
                "downsampled_solutions_g_max_all_samples": ds_gmax,
                "downsampled_solution_feasible_on_all_samples": ds_gmax.iter().any(|g| *g <= 0.0) && !r.resolved_on_all,
                "check": { "infeasible_samples": check.infeasible_samples, "worst": check.worst, "cost": check.cost },
                "validation": vs,
            }),
        );
    }
    eprintln!();
    json!({ "leg": id, "samples": samples.len(), "scale": SCALE, "runs": runs, "target_seconds": 0.3, "thesis_matlab_seconds": 28.0, "variants": variants })
}

fn main() {
    // `cargo bench` passes --bench; under `cargo test --benches` run a short smoke version and
    // leave the results file alone.
    let full = std::env::args().any(|a| a == "--bench");
    benches();
    Criterion::default().configure_from_args().final_summary();
    let t = Instant::now();
    let legs = if full {
        peer_legs(&PEER_LEGS)
    } else {
        peer_legs(&PEER_LEGS[..1])
    };
    let tgt = target(TARGET_LEG, if full { TARGET_RUNS } else { 1 });
    eprintln!("real-problem section: {:.1} s", t.elapsed().as_secs_f64());
    if full {
        let v = json!({
            "machine": common::machine(),
            "threads": rayon::current_num_threads(),
            "scale": SCALE,
            "refine_settings": RefineSettings::default(),
            "peer_comparison": {
                "note": "same seeds (refine_leg's coarse grid), same LegProblem (all samples, bounds, back-off); \
                         peers see a per-x cache of the full evaluation and of the in-bounds finite-difference Jacobian \
                         (slsqp: central, slsqp_fwd and sqp: forward, cobyla: none); \
                         evaluations = full evaluations (cost + all rows over all samples); max_violation includes the back-off, \
                         g_max_all_samples does not (feasible: <= 0)",
                "legs": legs,
            },
            "target": tgt,
        });
        common::write("optimize", &v);
    }
}
