//! The per-leg mapping problem (thesis §2.2, docs/method.md §7): seeds from the explorer, SQP refinement
//! of x = (x1, x2, x3), the slicer for legs without a feasible solution, and downsampling.
//!
//! Problem: minimise the mean mu1 over the leg subject to the 161 rows at every sample in use
//! (stateless IK policy, the explorer's), with bounds x1 in [-2 pi, 2 pi] (periodic; wrapped into
//! [-pi, pi) afterwards), x2 in [-x2_max, x2_max] and x3 in [0.2, 1]. Gradients: central finite
//! differences inside [`sqp`] — the dimension is 3, the evaluator is a black box with branch
//! logic, and the 6 extra evaluations per iteration run in parallel.
//!
//! Slicer: when the refined solution of a leg violates a row by more than the feasibility
//! tolerance, the leg is cut at its middle sample and each half is mapped on its own, recursively,
//! down to [`RefineSettings::min_slice`] samples; sub-leg ids extend the leg id (`2.1` → `2.1.1`,
//! `2.1.2`).
//!
//! Downsampling: explore and refine on M samples that keep both ends, then check every sample;
//! if the check fails, refine again on all samples from the downsampled solution.

use super::{sqp, Evaluation, Problem, SqpResult, SqpSettings, SqpStatus};
use crate::constraints::{free_rotations, names, summarize, CellSummary, Evaluator, ROWS};
use crate::explore::{downsample_indices, seeds, Engine, ExploreError, Grid, Seed};
use crate::mapping::{LegData, LegX};
use std::f64::consts::PI;

/// One leg's optimisation problem over a subset of its samples.
pub struct LegProblem<'a> {
    pub ev: &'a Evaluator,
    pub data: &'a LegData,
    pub samples: Vec<usize>,
    pub x2_max: f64,
    /// Added to every row so that a converged solution is strictly inside (default 1e-6).
    pub backoff: f64,
}

impl Problem for LegProblem<'_> {
    fn dim(&self) -> usize {
        3
    }
    fn lower(&self) -> Vec<f64> {
        vec![-2.0 * PI, -self.x2_max, 0.2]
    }
    fn upper(&self) -> Vec<f64> {
        vec![2.0 * PI, self.x2_max, 1.0]
    }
    fn eval(&self, x: &[f64]) -> Evaluation {
        let lx = LegX::new(&self.ev.fac, [x[0], x[1], x[2]]);
        let mut g = vec![0.0; ROWS * self.samples.len()];
        let mut cost = 0.0;
        let mut rows = [0.0; ROWS];
        let bs = free_rotations(self.data, &lx, &self.samples);
        for (i, &k) in self.samples.iter().enumerate() {
            let mu = self.ev.sample_with(self.data, &lx, &bs, k, &mut rows);
            cost += 0.5 * (mu[0] + mu[1]);
            for (dst, v) in g[i * ROWS..(i + 1) * ROWS].iter_mut().zip(rows.iter()) {
                *dst = v + self.backoff;
            }
        }
        Evaluation {
            cost: cost / self.samples.len().max(1) as f64,
            g,
        }
    }
    fn constraint_name(&self, i: usize) -> String {
        format!("sample {}: {}", self.samples[i / ROWS], names()[i % ROWS])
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
        }
    }
}

/// Result of refining one (sub-)leg.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LegRefinement {
    /// x with x1 wrapped into [-pi, pi).
    pub x: [f64; 3],
    pub status: SqpStatus,
    pub cost: f64,
    /// Worst row over all samples (stateless policy) and where.
    pub g_max: f64,
    pub worst_name: String,
    pub worst_sample: usize,
    pub feasible: bool,
    pub iterations: usize,
    pub evaluations: usize,
    pub seconds: f64,
    /// The seed this result came from.
    pub seed: Seed,
    /// Samples the refinement used (downsampled or all).
    pub samples_used: usize,
    /// The downsampled solution failed on all samples and was re-solved on all.
    pub resolved_on_all: bool,
    /// Every seed's SQP outcome (x, cost, max violation, status).
    pub attempts: Vec<(Vec<f64>, f64, f64, SqpStatus)>,
    /// Iteration log of the SQP run that produced `x`.
    pub log: Vec<super::IterationLog>,
}

fn wrap_x1(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// Refine one leg: seed on the coarse grid, SQP from each seed, keep the best.
pub fn refine_leg(
    engine: &mut Engine,
    ev: &Evaluator,
    d: &LegData,
    set: &RefineSettings,
) -> Result<LegRefinement, ExploreError> {
    let t0 = std::time::Instant::now();
    let seed_idx = downsample_indices(d.len(), Some(set.seed_samples));
    let points = set.grid.points();
    let cells: Vec<CellSummary> = engine.evaluate(ev, d, &points, &seed_idx, &|_| {})?;
    let seed_list = seeds(&set.grid, &cells, set.seeds.max(1));
    let used = downsample_indices(d.len(), set.downsample);
    let run = |x0: [f64; 3], samples: Vec<usize>| -> SqpResult {
        let p = LegProblem {
            ev,
            data: d,
            samples,
            x2_max: set.grid.x2_max,
            backoff: set.backoff,
        };
        sqp(&p, &x0, &set.sqp)
    };
    let mut best: Option<(SqpResult, Seed)> = None;
    let mut attempts = Vec::new();
    for s in &seed_list {
        let r = run(s.x, used.clone());
        attempts.push((r.x.clone(), r.cost, r.max_violation, r.status.clone()));
        let better = match &best {
            None => true,
            Some((b, _)) => {
                let (fa, fb) = (
                    r.max_violation <= set.sqp.feasibility_tol,
                    b.max_violation <= set.sqp.feasibility_tol,
                );
                (fa && !fb)
                    || (fa == fb
                        && if fa {
                            r.cost < b.cost
                        } else {
                            r.max_violation < b.max_violation
                        })
            }
        };
        if better {
            best = Some((r, s.clone()));
        }
    }
    let (mut r, seed) = best.expect("at least one seed");
    // A run that stalled (trust region collapsed, iteration limit) is restarted once from where it
    // stopped with a fresh quasi-Newton matrix; the better of the two is kept.
    if matches!(r.status, SqpStatus::TrustRegionCollapsed | SqpStatus::IterationLimit) {
        let x0 = [r.x[0], r.x[1], r.x[2]];
        let r2 = run(x0, used.clone());
        attempts.push((r2.x.clone(), r2.cost, r2.max_violation, r2.status.clone()));
        let tol = set.sqp.feasibility_tol;
        let better = (r2.max_violation <= tol && (r.max_violation > tol || r2.cost < r.cost))
            || (r.max_violation > tol && r2.max_violation < r.max_violation);
        let (it, ev) = (r.iterations + r2.iterations, r.evaluations + r2.evaluations);
        if better {
            r = r2;
        }
        r.iterations = it;
        r.evaluations = ev;
    }
    let mut x = [wrap_x1(r.x[0]), r.x[1], r.x[2]];
    let mut check = summarize(ev, d, x, None);
    let mut resolved = false;
    if used.len() < d.len() && check.g_max > 0.0 {
        let r2 = run(x, (0..d.len()).collect());
        attempts.push((r2.x.clone(), r2.cost, r2.max_violation, r2.status.clone()));
        r = SqpResult {
            iterations: r.iterations + r2.iterations,
            evaluations: r.evaluations + r2.evaluations,
            ..r2
        };
        x = [wrap_x1(r.x[0]), r.x[1], r.x[2]];
        check = summarize(ev, d, x, None);
        resolved = true;
    }
    Ok(LegRefinement {
        x,
        status: r.status.clone(),
        cost: check.cost,
        g_max: check.g_max,
        worst_name: names()[check.worst_row].clone(),
        worst_sample: check.worst_sample,
        feasible: check.g_max <= 0.0,
        iterations: r.iterations,
        evaluations: r.evaluations,
        seconds: t0.elapsed().as_secs_f64(),
        seed,
        samples_used: used.len(),
        resolved_on_all: resolved,
        attempts,
        log: r.log.clone(),
    })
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
    let r = refine_leg(engine, ev, &d, set)?;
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
