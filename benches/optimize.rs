//! Peer comparison of `raffaello::optimize::sqp` (trust-region SQP, Clarabel QPs, central
//! finite differences) with two established NLP solvers that build offline from crates.io:
//!
//! * `slsqp` 1.0 — pure-Rust translation of NLopt's SLSQP (Kraft's sequential least-squares
//!   QP, line search on an `l1` merit); it needs gradients, which it gets here from the same
//!   central differences (`h = 6e-6 max(1, |x|)`) that `sqp` uses;
//! * `cobyla` 1.0 — pure-Rust translation of NLopt's COBYLA (derivative-free, linear models).
//!
//! Requires the dev-dependencies `slsqp = "1.0.2"` and `cobyla = "1.0.4"`.
//!
//! The run first prints one accuracy table (status, `|x − x*|∞`, `|f − f*|`, violation,
//! evaluations) for every solver on every problem from the same start point, then times each
//! solve with criterion. Evaluation counts are in *full evaluations* for `sqp` (one call returns
//! the cost and all constraints) and in *cost-function calls* for the peers (they evaluate every
//! constraint through its own closure, and their finite-difference calls are counted too).

use std::cell::Cell;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use raffaello::optimize::problems::{self, TestProblem};
use raffaello::optimize::{sqp, SqpSettings};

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
    p.lower.iter().zip(&p.upper).map(|(l, u)| (l.max(-1e10), u.min(1e10))).collect()
}

fn start(p: &TestProblem) -> Vec<f64> {
    p.x0.iter().enumerate().map(|(j, v)| v.clamp(p.lower[j], p.upper[j])).collect()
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
    Outcome { status: format!("{:?}", r.status), x: r.x, cost: r.cost, violation: r.max_violation, evals: r.evaluations }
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
    let stop = slsqp::StopTols { ftol_rel: 1e-12, xtol_rel: 1e-10, ..Default::default() };
    let (status, x) = match slsqp::minimize(cost, &start(p), &peer_bounds(p), &cons, (), 2000, Some(stop)) {
        Ok((s, x, _)) => (format!("{s:?}"), x),
        Err((s, x, _)) => (format!("Err({s:?})"), x),
    };
    Outcome { status, cost: p.cost(&x), violation: violation(p, &x).max(0.0), evals: calls.get(), x }
}

fn run_cobyla(p: &TestProblem) -> Outcome {
    let calls = Cell::new(0usize);
    let cost = |x: &[f64], _: &mut ()| {
        calls.set(calls.get() + 1);
        p.cost(x)
    };
    // COBYLA wants c(x) >= 0
    let cons: Vec<_> = (0..p.num_constraints()).map(|i| move |x: &[f64], _: &mut ()| -p.constraint(i, x)).collect();
    let stop = cobyla::StopTols { ftol_rel: 1e-12, xtol_rel: 1e-10, ..Default::default() };
    let (status, x) =
        match cobyla::minimize(cost, &start(p), &peer_bounds(p), &cons, (), 5000, cobyla::RhoBeg::All(0.1), Some(stop)) {
            Ok((s, x, _)) => (format!("{s:?}"), x),
            Err((s, x, _)) => (format!("Err({s:?})"), x),
        };
    Outcome { status, cost: p.cost(&x), violation: violation(p, &x).max(0.0), evals: calls.get(), x }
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
        for (name, run) in [("sqp", run_sqp as fn(&TestProblem) -> Outcome), ("slsqp", run_slsqp), ("cobyla", run_cobyla)] {
            let t = Instant::now();
            let o = run(p);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            // problems without a closed-form optimum are compared with sqp's solution
            let (xs, fs) = if p.f_star.is_finite() { (p.x_star.clone(), p.f_star) } else { (reference.x.clone(), reference.cost) };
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
criterion_main!(benches);
