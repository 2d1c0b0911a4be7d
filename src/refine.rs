//! The refine stage (thesis §2.2, docs/method.md §7): the per-leg mapping problem handed to the
//! generic SQP of [`crate::optimize`], seeds from the explorer, SQP refinement of
//! x = (x1, x2, x3), the slicer for legs without a feasible solution, and downsampling.
//!
//! Problem: minimise the mean mu1 over the leg subject to the 161 rows at every sample in use
//! (the verdict's continuous joint path, [`crate::verdict`]), with bounds x1 in [-2 pi, 2 pi] (periodic; wrapped into
//! [-pi, pi) afterwards), x2 in [-x2_max, x2_max] and x3 in [0.2, 1] ([`XSpace::sqp_bounds`]). Gradients: forward
//! finite differences inside [`sqp`] (the default [`crate::optimize::FdScheme`]) — the dimension
//! is 3, the evaluator is a black box with branch logic, and the extra evaluations per iteration
//! run in parallel.
//!
//! Slicer: when the refined solution of a leg violates a row by more than the feasibility
//! tolerance, the leg is cut at its middle sample and each half is mapped on its own, recursively,
//! down to [`RefineSettings::min_slice`] samples; sub-leg ids extend the leg id (`2.1` → `2.1.1`,
//! `2.1.2`).
//!
//! Downsampling: explore and refine on M samples that keep both ends, then check every sample;
//! if the check fails, refine again on all samples from the downsampled solution.

use crate::constraints::{all_names, names, path_names, CellSummary, Evaluator, PATH_ROWS, ROWS};
use crate::curves::{CurveSpec, Curves};
use crate::explore::{downsample_indices, seeds, Engine, ExploreError, Grid, Seed};
use crate::mapping::{LegData, LegX, XSpace};
use crate::optimize::{sqp, Evaluation, IterationLog, Problem, SqpResult, SqpSettings, SqpStatus};
use crate::verdict::{evaluate, evaluate_lx, sanitize, BranchChoice, StartBranch};
use std::f64::consts::PI;

/// One leg's optimisation problem over a subset of its samples, on the verdict's rows
/// ([`crate::verdict`]) with the start branch of each robot's path held near given joints.
/// The variables are x, then the curve coefficients of `curves` when given
/// ([`CurveSpec::curves`]), whose leg rows follow the sample rows.
pub struct LegProblem<'a> {
    pub ev: &'a Evaluator,
    pub data: &'a LegData,
    pub samples: Vec<usize>,
    pub x2_max: f64,
    /// Added to every row so that a converged solution is strictly inside (default 1e-6).
    pub backoff: f64,
    /// The start branch during this run (held fixed so that the rows stay smooth in x).
    pub choice: BranchChoice,
    /// The curves refined with x (`None`: x alone, the lines).
    pub curves: Option<CurveSpec>,
}

impl LegProblem<'_> {
    /// The decision of the variables `v`.
    pub fn leg_x(&self, v: &[f64]) -> LegX {
        let x = [v[0], v[1], v[2]];
        match &self.curves {
            None => LegX::new(&self.ev.fac, x),
            Some(spec) => LegX::with_curves(&self.ev.fac, x, &spec.curves(leg_duration(self.data), &v[3..])),
        }
    }

    fn leg_row_names(&self) -> Vec<&'static str> {
        let v = vec![0.0; self.dim()];
        let lx = self.leg_x(&v);
        crate::verdict::curve_rows(self.ev, self.data, &lx, &self.samples)
            .into_iter()
            .map(|r| r.name)
            .collect()
    }
}

/// A leg's facility duration `T` [s], the time unit of its curves (1 s for a single sample).
pub fn leg_duration(d: &LegData) -> f64 {
    match (d.tau.first(), d.tau.last()) {
        (Some(a), Some(b)) if b > a => b - a,
        _ => 1.0,
    }
}

impl Problem for LegProblem<'_> {
    fn dim(&self) -> usize {
        3 + self.curves.as_ref().map_or(0, CurveSpec::len)
    }
    fn lower(&self) -> Vec<f64> {
        let mut v = XSpace { x2_max: self.x2_max }.sqp_bounds().0.to_vec();
        if let Some(spec) = &self.curves {
            v.extend(spec.bounds(&self.ev.fac).0);
        }
        v
    }
    fn upper(&self) -> Vec<f64> {
        let mut v = XSpace { x2_max: self.x2_max }.sqp_bounds().1.to_vec();
        if let Some(spec) = &self.curves {
            v.extend(spec.bounds(&self.ev.fac).1);
        }
        v
    }
    fn eval(&self, x: &[f64]) -> Evaluation {
        let e = evaluate_lx(self.ev, self.data, &self.leg_x(x), Some(&self.samples), self.choice);
        let mut g = Vec::with_capacity(ROWS * e.rows.len() + e.leg_rows.len());
        // `[motion] end_reserve` at the piece's first and last sample (room for the lead-in
        // and lead-out); the rows of the other samples as they are.
        let reserve = self.ev.fac.motion.end_reserve;
        let last = e.rows.len().saturating_sub(1);
        let ends = |i: usize| {
            reserve > 0.0
                && ((i == 0 && self.samples.first() == Some(&0))
                    || (i == last && self.samples.last() == Some(&(self.data.len() - 1))))
        };
        for (i, r) in e.rows.iter().enumerate() {
            let b = if ends(i) { self.backoff + reserve } else { self.backoff };
            g.extend(r.iter().map(|v| sanitize(*v) + b));
        }
        // The path rows of every segment (entry 0 has none), when the facility judges them.
        if crate::path_rows::enabled(self.ev) {
            for p in e.path.iter().skip(1) {
                g.extend(p.iter().map(|v| sanitize(*v) + self.backoff));
            }
        }
        // A leg row holds at every sample: in the SQP's l1 merit it weighs as much as one row
        // per sample, so that the merit cannot trade it against many small sample violations.
        let w = self.samples.len().max(1) as f64;
        g.extend(e.leg_rows.iter().map(|r| w * sanitize(r.value) + self.backoff));
        Evaluation {
            cost: e.summary().cost,
            g,
        }
    }
    fn constraint_name(&self, i: usize) -> String {
        let n = ROWS * self.samples.len();
        let np = if crate::path_rows::enabled(self.ev) {
            PATH_ROWS * self.samples.len().saturating_sub(1)
        } else {
            0
        };
        if i >= n + np {
            return self
                .leg_row_names()
                .get(i - n - np)
                .map_or_else(|| format!("g[{i}]"), |s| s.to_string());
        }
        if i >= n {
            let (seg, p) = ((i - n) / PATH_ROWS, (i - n) % PATH_ROWS);
            return format!(
                "segment ending at sample {}: {}",
                self.samples[seg + 1],
                path_names(self.ev.facility().roles)[p]
            );
        }
        format!(
            "sample {}: {}",
            self.samples[i / ROWS],
            names(self.ev.facility().roles)[i % ROWS]
        )
    }
}

/// Settings of the refine stage (defaults documented per field).
#[derive(Debug, Clone, serde::Serialize)]
pub struct RefineSettings {
    /// Seeding grid (default 36x3x9: coarse, the SQP does the rest).
    pub grid: Grid,
    /// Samples used by the seeding grid (default 40, both ends kept).
    pub seed_samples: usize,
    /// Seeds refined per leg (default 2: the thesis saw two close minima).
    pub seeds: usize,
    /// Downsampling of the refine stage (default none).
    pub downsample: Option<usize>,
    /// Shortest leg the slicer may produce (default 20 samples).
    pub min_slice: usize,
    /// Back-off added to every row inside the SQP so that active rows end strictly negative
    /// (default 1e-6, in the rows' units).
    pub backoff: f64,
    pub sqp: SqpSettings,
    /// Curves for the free DOFs, tried on a (sub-)leg that the lines do not map, before the
    /// slicer cuts it (default none: the lines only; `map --curves K`).
    pub curves: Option<CurveSpec>,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            grid: Grid::new(36, 3, 9, 0.02).expect("valid"),
            seed_samples: 40,
            seeds: 2,
            downsample: None,
            min_slice: 20,
            backoff: 1e-6,
            sqp: SqpSettings {
                max_iterations: 60,
                ..SqpSettings::default()
            },
            curves: None,
        }
    }
}

/// What a refined (sub-)leg is, on the verdict over every sample ([`crate::verdict`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Every row holds on every sample, and the SQP converged to a KKT point.
    Converged,
    /// Every row holds on every sample; the SQP stopped before convergence (`status` says why):
    /// feasible, possibly not optimal.
    Feasible,
    /// Every row holds at the best feasible seed and no SQP run improved on it: the seed is
    /// returned (`status` is the SQP's).
    SeedKept,
    /// Some row is violated on some sample (`g_max`, `worst_name` say which and by how much).
    Infeasible,
}

impl Outcome {
    pub fn label(&self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::Feasible => "feasible",
            Outcome::SeedKept => "seed-kept",
            Outcome::Infeasible => "infeasible",
        }
    }
}

/// Result of refining one (sub-)leg.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LegRefinement {
    /// x with x1 wrapped into [-pi, pi).
    pub x: [f64; 3],
    /// The verdict's outcome (what a user acts on).
    pub outcome: Outcome,
    /// The SQP's own status for the run that produced `x`.
    pub status: SqpStatus,
    pub cost: f64,
    /// Worst row over all samples (the verdict) and where.
    pub g_max: f64,
    pub worst_name: String,
    pub worst_sample: usize,
    pub feasible: bool,
    /// Start branch of each robot's path at `x` (the verdict's choice).
    pub branch: [StartBranch; 2],
    pub iterations: usize,
    pub evaluations: usize,
    pub seconds: f64,
    /// The seed this result came from.
    pub seed: Seed,
    /// Samples the refinement used (downsampled or all).
    pub samples_used: usize,
    /// The downsampled solution failed on all samples and was re-solved on all.
    pub resolved_on_all: bool,
    /// Every SQP run (x, cost, max violation on its own rows, status).
    pub attempts: Vec<(Vec<f64>, f64, f64, SqpStatus)>,
    /// Iteration log of the SQP run that produced `x`.
    pub log: Vec<IterationLog>,
    /// The curves found with `x` (`None`: the lines).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub curves: Option<Curves>,
    /// The lines' result on the same (sub-)leg, when this result is the curves'.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lines: Option<AttemptSummary>,
    /// The curves' result on the same (sub-)leg, when they were tried and did not do better
    /// than this result of the lines.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub curves_attempt: Option<AttemptSummary>,
}

/// One result on a (sub-)leg, kept beside the other (lines against curves): the comparison the
/// user reads.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AttemptSummary {
    pub x: [f64; 3],
    pub feasible: bool,
    #[serde(deserialize_with = "crate::io::nullable_f64")]
    pub cost: f64,
    #[serde(deserialize_with = "crate::io::nullable_f64")]
    pub g_max: f64,
    pub worst_name: String,
}

impl AttemptSummary {
    pub fn of(r: &LegRefinement) -> Self {
        Self {
            x: r.x,
            feasible: r.feasible,
            cost: r.cost,
            g_max: r.g_max,
            worst_name: r.worst_name.clone(),
        }
    }
}

fn wrap_x1(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// `a` is a better verdict than `b`: feasible first, then lower cost; among infeasible ones, the
/// smaller worst violation.
fn better(a: &CellSummary, b: &CellSummary) -> bool {
    match (a.feasible(), b.feasible()) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => a.cost < b.cost,
        (false, false) => a.g_max < b.g_max,
    }
}

/// Start joints of both robots' paths (the first evaluated sample).
fn start_joints(e: &crate::verdict::PathEval) -> [crate::kinematics::Joints; 2] {
    match e.robots.first() {
        Some(r) => [r[0].q, r[1].q],
        None => [[0.0; 6]; 2],
    }
}

/// Refine one leg: seed on the coarse grid, SQP from each seed, keep the best on the verdict.
///
/// Each SQP run holds the start branch of both paths at the verdict's choice at its start point,
/// so that the rows stay smooth; at its result the other branches are re-checked and, where the
/// verdict takes another start there, the run is repeated once from that start. The result is
/// never worse than the best seed that is feasible on every sample.
pub fn refine_leg(
    engine: &mut Engine,
    ev: &Evaluator,
    d: &LegData,
    set: &RefineSettings,
) -> Result<LegRefinement, ExploreError> {
    let t0 = std::time::Instant::now();
    let seed_idx = downsample_indices(d.len(), Some(set.seed_samples));
    let points = set.grid.points();
    // Seeds use feasibility and cost when any cell is feasible, the violations otherwise.
    let cells: Vec<CellSummary> = engine.summaries_for_choice(ev, d, &points, &seed_idx, 1)?;
    let mut seed_list = seeds(&set.grid, &cells, set.seeds.max(1));
    crate::explore::exact_seeds(ev, d, &seed_idx, &mut seed_list);
    let used = downsample_indices(d.len(), set.downsample);
    let all: Vec<usize> = (0..d.len()).collect();
    let judge = |x: [f64; 3], samples: &[usize]| evaluate(ev, d, x, Some(samples), BranchChoice::Best);
    let sqp_held = |x0: [f64; 3], samples: &[usize], start: [crate::kinematics::Joints; 2]| -> SqpResult {
        let p = LegProblem {
            ev,
            data: d,
            samples: samples.to_vec(),
            x2_max: set.grid.x2_max,
            backoff: set.backoff,
            choice: BranchChoice::Near(start),
            curves: None,
        };
        sqp(&p, &x0, &set.sqp)
    };
    let mut attempts = Vec::new();
    let mut run = |x0: [f64; 3], samples: &[usize]| -> SqpResult {
        let start = start_joints(&judge(x0, samples));
        let mut r = sqp_held(x0, samples, start);
        attempts.push((r.x.clone(), r.cost, r.max_violation, r.status.clone()));
        let xr = [r.x[0], r.x[1], r.x[2]];
        let held = evaluate(ev, d, xr, Some(samples), BranchChoice::Near(start));
        let free = judge(xr, samples);
        if free.branch != held.branch {
            let r2 = sqp_held(xr, samples, start_joints(&free));
            attempts.push((r2.x.clone(), r2.cost, r2.max_violation, r2.status.clone()));
            let x2 = [r2.x[0], r2.x[1], r2.x[2]];
            let (it, evs) = (r.iterations + r2.iterations, r.evaluations + r2.evaluations);
            if better(&judge(x2, samples).summary(), &free.summary()) {
                r = r2;
            }
            r.iterations = it;
            r.evaluations = evs;
        }
        r
    };
    let x_of = |r: &SqpResult| [wrap_x1(r.x[0]), r.x[1], r.x[2]];
    let mut best: Option<(SqpResult, Seed, CellSummary)> = None;
    for s in &seed_list {
        let r = run(s.x, &used);
        let v = judge(x_of(&r), &all).summary();
        if best.as_ref().is_none_or(|(_, _, bv)| better(&v, bv)) {
            best = Some((r, s.clone(), v));
        }
    }
    let (mut r, seed, mut check) = best.expect("at least one seed");
    // A run that stalled (trust region collapsed, iteration limit) is restarted once from where it
    // stopped with a fresh quasi-Newton matrix; the better of the two is kept.
    if matches!(r.status, SqpStatus::TrustRegionCollapsed | SqpStatus::IterationLimit) {
        let r2 = run(x_of(&r), &used);
        let v2 = judge(x_of(&r2), &all).summary();
        let (it, evs) = (r.iterations + r2.iterations, r.evaluations + r2.evaluations);
        if better(&v2, &check) {
            r = r2;
            check = v2;
        }
        r.iterations = it;
        r.evaluations = evs;
    }
    let mut resolved = false;
    if used.len() < d.len() && !check.feasible() {
        let r2 = run(x_of(&r), &all);
        r = SqpResult {
            iterations: r.iterations + r2.iterations,
            evaluations: r.evaluations + r2.evaluations,
            ..r2
        };
        check = judge(x_of(&r), &all).summary();
        resolved = true;
    }
    let mut x = x_of(&r);
    let mut outcome = match (check.feasible(), &r.status) {
        (true, SqpStatus::Converged) => Outcome::Converged,
        (true, _) => Outcome::Feasible,
        (false, _) => Outcome::Infeasible,
    };
    // Never worse than the best seed that is feasible on every sample.
    let mut best_seed: Option<([f64; 3], CellSummary)> = None;
    for s in &seed_list {
        let v = judge(s.x, &all).summary();
        if v.feasible() && best_seed.as_ref().is_none_or(|(_, b)| v.cost < b.cost) {
            best_seed = Some((s.x, v));
        }
    }
    if let Some((sx, sv)) = best_seed {
        if better(&sv, &check) {
            x = sx;
            check = sv;
            outcome = Outcome::SeedKept;
        }
    }
    let branch = judge(x, &all).branch;
    Ok(LegRefinement {
        x,
        outcome,
        status: r.status.clone(),
        cost: check.cost,
        g_max: check.g_max,
        worst_name: all_names(ev.facility().roles)[check.worst_row].clone(),
        worst_sample: check.worst_sample,
        feasible: check.feasible(),
        branch,
        iterations: r.iterations,
        evaluations: r.evaluations,
        seconds: t0.elapsed().as_secs_f64(),
        seed,
        samples_used: used.len(),
        resolved_on_all: resolved,
        attempts,
        log: r.log.clone(),
        curves: None,
        lines: None,
        curves_attempt: None,
    })
}

/// The verdict of x with curves over the samples of a [`crate::verdict::PathEval`]: the rows'
/// summary with the curves' leg rows folded into the worst value.
struct CurveVerdict {
    summary: CellSummary,
    g_max: f64,
    worst_name: String,
    worst_sample: usize,
}

impl CurveVerdict {
    fn of(e: &crate::verdict::PathEval, roles: crate::roles::Roles) -> Self {
        let summary = e.summary();
        let mut v = Self {
            g_max: summary.g_max,
            worst_name: all_names(roles)[summary.worst_row].clone(),
            worst_sample: summary.worst_sample,
            summary,
        };
        if let Some(r) = e.leg_worst() {
            if sanitize(r.value) > v.g_max {
                v.g_max = sanitize(r.value);
                v.worst_name = r.name.to_string();
                v.worst_sample = 0;
            }
        }
        v
    }
    fn feasible(&self) -> bool {
        self.summary.feasible() && self.g_max <= 0.0
    }
    /// Feasible first, then lower cost; among infeasible ones the smaller worst value.
    fn better(&self, o: &Self) -> bool {
        match (self.feasible(), o.feasible()) {
            (true, false) => true,
            (false, true) => false,
            (true, true) => self.summary.cost < o.summary.cost,
            (false, false) => self.g_max < o.g_max,
        }
    }
}

/// Keep the better of the run `r` (verdict `check`) and `r2` (verdict `c2`), counting the
/// iterations and evaluations of both.
fn keep_better(r: &mut SqpResult, check: &mut CurveVerdict, r2: SqpResult, c2: CurveVerdict) {
    let (it, evs) = (r.iterations + r2.iterations, r.evaluations + r2.evaluations);
    if c2.better(check) {
        *r = r2;
        *check = c2;
    }
    r.iterations = it;
    r.evaluations = evs;
}

/// Phase 1 of the curve refinement stops at this margin below every row (rows' units).
pub const PHASE1_MARGIN: f64 = 1e-3;

/// The least-violation form of a problem (phase 1): minimise `t` subject to `g_i(v) <= t`, over
/// `(v, t)` with `t >= floor`. From any `v` with `t = max g(v)` every iterate is feasible, so the
/// SQP lowers the worst row itself rather than the l1 sum of the violations (what its elastic
/// mode lowers on an infeasible problem). Reaching `t < 0` is a feasible start for phase 2.
struct LeastViolation<'a, P: Problem> {
    inner: &'a P,
    floor: f64,
}

impl<P: Problem> Problem for LeastViolation<'_, P> {
    fn dim(&self) -> usize {
        self.inner.dim() + 1
    }
    fn lower(&self) -> Vec<f64> {
        let mut v = self.inner.lower();
        v.push(self.floor);
        v
    }
    fn upper(&self) -> Vec<f64> {
        let mut v = self.inner.upper();
        v.push(1e3);
        v
    }
    fn eval(&self, x: &[f64]) -> Evaluation {
        let n = self.inner.dim();
        let t = x[n];
        let e = self.inner.eval(&x[..n]);
        Evaluation {
            cost: t,
            g: e.g.into_iter().map(|g| g - t).collect(),
        }
    }
    fn constraint_name(&self, i: usize) -> String {
        self.inner.constraint_name(i)
    }
}

/// Refine a (sub-)leg with curves for the free DOFs of `spec` ([`crate::curves`]), from the
/// lines' result `lines` with every coefficient zero: the same verdict and the same SQP, over x
/// and the coefficients (forward-difference gradients), the start branch held as in
/// [`refine_leg`]. A stalled run is restarted once from where it stopped; a downsampled
/// solution that fails on every sample is re-solved on all.
pub fn refine_curves(
    ev: &Evaluator,
    d: &LegData,
    lines: &LegRefinement,
    spec: &CurveSpec,
    set: &RefineSettings,
) -> LegRefinement {
    let t0 = std::time::Instant::now();
    let used = downsample_indices(d.len(), set.downsample);
    let all: Vec<usize> = (0..d.len()).collect();
    let duration = leg_duration(d);
    let mut v0 = vec![0.0; 3 + spec.len()];
    v0[..3].copy_from_slice(&lines.x);
    let lx_of = |v: &[f64]| LegX::with_curves(&ev.fac, [v[0], v[1], v[2]], &spec.curves(duration, &v[3..]));
    let judge = |v: &[f64], idx: &[usize]| evaluate_lx(ev, d, &lx_of(v), Some(idx), BranchChoice::Best);
    let problem = |samples: &[usize], start: [crate::kinematics::Joints; 2]| LegProblem {
        ev,
        data: d,
        samples: samples.to_vec(),
        x2_max: set.grid.x2_max,
        backoff: set.backoff,
        choice: BranchChoice::Near(start),
        curves: Some(*spec),
    };
    let mut attempts = Vec::new();
    let mut run = |v: &[f64], samples: &[usize]| -> SqpResult {
        let start = start_joints(&judge(v, samples));
        let r = sqp(&problem(samples, start), v, &set.sqp);
        attempts.push((r.x.clone(), r.cost, r.max_violation, r.status.clone()));
        r
    };
    let mut r = run(&v0, &used);
    let mut check = CurveVerdict::of(&judge(&r.x, &all), ev.facility().roles);
    let mut phase1_attempts = Vec::new();
    if !check.feasible() {
        // Phase 1 from the better of the lines and the first run: lower the worst row itself;
        // where it reaches below zero, phase 2 (the cost) from there.
        let from = if check.g_max < lines.g_max {
            r.x.clone()
        } else {
            v0.clone()
        };
        let start = start_joints(&judge(&from, &used));
        let p = problem(&used, start);
        let t0 = p.eval(&from).g.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let phase1 = LeastViolation {
            inner: &p,
            floor: -PHASE1_MARGIN,
        };
        let mut w0 = from.clone();
        w0.push(if t0.is_finite() { t0 } else { 1e3 });
        let r1 = sqp(&phase1, &w0, &set.sqp);
        phase1_attempts.push((r1.x.clone(), r1.cost, r1.max_violation, r1.status.clone()));
        let v1 = r1.x[..r1.x.len() - 1].to_vec();
        let c1 = CurveVerdict::of(&judge(&v1, &all), ev.facility().roles);
        keep_better(&mut r, &mut check, SqpResult { x: v1, ..r1 }, c1);
        if check.feasible() {
            let r2 = run(&r.x.clone(), &used);
            let c2 = CurveVerdict::of(&judge(&r2.x, &all), ev.facility().roles);
            keep_better(&mut r, &mut check, r2, c2);
        }
    }
    if matches!(r.status, SqpStatus::TrustRegionCollapsed | SqpStatus::IterationLimit) {
        let r2 = run(&r.x.clone(), &used);
        let c2 = CurveVerdict::of(&judge(&r2.x, &all), ev.facility().roles);
        keep_better(&mut r, &mut check, r2, c2);
    }
    let mut resolved = false;
    if used.len() < d.len() && !check.feasible() {
        let r2 = run(&r.x.clone(), &all);
        r = SqpResult {
            iterations: r.iterations + r2.iterations,
            evaluations: r.evaluations + r2.evaluations,
            ..r2
        };
        resolved = true;
    }
    attempts.extend(phase1_attempts);
    let x = [wrap_x1(r.x[0]), r.x[1], r.x[2]];
    let curves = spec.curves(duration, &r.x[3..]);
    let final_eval = evaluate_lx(ev, d, &LegX::with_curves(&ev.fac, x, &curves), None, BranchChoice::Best);
    let check_w = CurveVerdict::of(&final_eval, ev.facility().roles);
    let outcome = match (check_w.feasible(), &r.status) {
        (true, SqpStatus::Converged) => Outcome::Converged,
        (true, _) => Outcome::Feasible,
        (false, _) => Outcome::Infeasible,
    };
    LegRefinement {
        x,
        outcome,
        status: r.status.clone(),
        cost: check_w.summary.cost,
        g_max: check_w.g_max,
        worst_name: check_w.worst_name.clone(),
        worst_sample: check_w.worst_sample,
        feasible: check_w.feasible(),
        branch: final_eval.branch,
        iterations: r.iterations,
        evaluations: r.evaluations,
        seconds: t0.elapsed().as_secs_f64(),
        seed: lines.seed.clone(),
        samples_used: used.len(),
        resolved_on_all: resolved,
        attempts,
        log: r.log.clone(),
        curves: Some(curves),
        lines: Some(AttemptSummary::of(lines)),
        curves_attempt: None,
    }
}

/// The lines' result `r` of a (sub-)leg, or the curves' when the lines do not map it and the
/// curves do better (feasible, or a smaller worst violation); the other is kept beside it. Not
/// tried where a DOF-independent row (camera–mockup separation, phase) fails on some sample.
pub fn with_curves_if_better(ev: &Evaluator, d: &LegData, r: LegRefinement, set: &RefineSettings) -> LegRefinement {
    match &set.curves {
        // No curve moves a DOF-independent row ([`crate::diagnose`]): not tried where one fails.
        Some(spec) if !r.feasible && !crate::diagnose::fixed_row_violated_of(ev, d) => {
            let rc = refine_curves(ev, d, &r, spec, set);
            if rc.feasible || rc.g_max < r.g_max {
                rc
            } else {
                LegRefinement {
                    curves_attempt: Some(AttemptSummary::of(&rc)),
                    ..r
                }
            }
        }
        _ => r,
    }
}

/// A (sub-)leg outcome of the slicer: sample range within the parent leg and its refinement.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SlicedLeg {
    pub id: String,
    /// Sample range within the original leg, end exclusive.
    pub start: usize,
    pub end: usize,
    pub refinement: LegRefinement,
    /// Ids of the sub-legs it was cut into (empty when it maps as a whole).
    pub sub_legs: Vec<String>,
}

/// Map a leg, cutting it in halves recursively where no feasible solution is found. `make_data`
/// builds the leg data for a sample range of the parent leg. Returns the leaves (mapped pieces)
/// and every node visited (for the report), in order.
pub fn slice_and_refine<F>(
    engine: &mut Engine,
    ev: &Evaluator,
    id: &str,
    range: (usize, usize),
    make_data: &F,
    set: &RefineSettings,
    nodes: &mut Vec<SlicedLeg>,
) -> Result<Vec<SlicedLeg>, ExploreError>
where
    F: Fn(usize, usize) -> LegData,
{
    let d = make_data(range.0, range.1);
    // Curves before cuts: a whole leg on curves beats pieces on lines.
    let r = with_curves_if_better(ev, &d, refine_leg(engine, ev, &d, set)?, set);
    let n = range.1 - range.0;
    if r.feasible || n < 2 * set.min_slice {
        let leaf = SlicedLeg {
            id: id.into(),
            start: range.0,
            end: range.1,
            refinement: r,
            sub_legs: vec![],
        };
        nodes.push(leaf.clone());
        return Ok(vec![leaf]);
    }
    let mid = range.0 + n / 2;
    let ids = [format!("{id}.1"), format!("{id}.2")];
    nodes.push(SlicedLeg {
        id: id.into(),
        start: range.0,
        end: range.1,
        refinement: r,
        sub_legs: ids.to_vec(),
    });
    // The two halves share the cut sample so the sliced trajectory covers every sample.
    let mut leaves = slice_and_refine(engine, ev, &ids[0], (range.0, mid + 1), make_data, set, nodes)?;
    leaves.extend(slice_and_refine(
        engine,
        ev,
        &ids[1],
        (mid, range.1),
        make_data,
        set,
        nodes,
    )?);
    Ok(leaves)
}
