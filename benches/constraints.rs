//! Sample evaluations per second of the verdict (the continuous joint path and the 161 rows and
//! the cost at every sample of a leg), in the same run:
//! * on one explorer grid over the longest Itokawa leg: the f64 reference
//!   (`verdict::summarize`), the explorer's fast CPU path (`explore::fast`) for full summaries
//!   by the scalar walk (identical summaries) and by the lane walk (what `explore` writes: the
//!   reference's verdict, values to rounding), and its classification mode (verdict and cost, `Reduction::Verdict` with the path-free
//!   pre-check) by the lane walk (`explore::simd`, the default) and by the scalar walk, one
//!   thread and all threads;
//! * on every leg of both demo bodies at the feasible-fraction grid of `scripts/reproduce.sh`
//!   (72x1x33 at x2 = 0, 60 samples, 1/2000): the same five per leg, interleaved, with the leg's feasible
//!   fraction (the classification's speed falls as the fraction grows: a feasible cell costs a
//!   whole walk) and the totals.
//!
//! Every time is the least of [`REPS`] runs. Writes results/bench/constraints.json.

use criterion::{black_box, criterion_group, Criterion};
use raffaello::constraints::{CellSummary, Evaluator};
use raffaello::explore::fast::Walk;
use raffaello::explore::{downsample_indices, fast, Grid};
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::verdict::{summarize, Reduction};
use rayon::prelude::*;

#[path = "common.rs"]
mod common;

fn setup() -> (Evaluator, LegData) {
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    let leg = legs.iter().max_by_key(|l| l.len()).unwrap();
    let fac = Facility::default();
    let d = LegData::new(leg.samples(&m), &fac, leg.hemisphere);
    (Evaluator::new(&fac, 1.0 / 2000.0, leg.hemisphere), d)
}

/// Seconds of `f` and its value.
/// Repetitions of every timed evaluation; the least time counts (the machine is shared and
/// noisy: single runs of a 0.1 s leg vary by 15 %).
const REPS: usize = 3;

/// The value of `f` and its least time over [`REPS`] runs [s].
fn timed<T>(mut f: impl FnMut() -> T) -> (T, f64) {
    let mut best = f64::INFINITY;
    let mut v = None;
    for _ in 0..REPS {
        let t = std::time::Instant::now();
        v = Some(f());
        best = best.min(t.elapsed().as_secs_f64());
    }
    (v.expect("REPS >= 1"), best)
}

/// The classification must give the reference's verdict on every cell and, on a feasible cell,
/// its whole summary: bit for bit from the scalar walk (`exact`), to 1e-9 (values) and 1e-9
/// relative (cost) from the lane walk; returns the feasible count.
fn check_classification(classified: &[CellSummary], reference: &[CellSummary], what: &str, exact: bool) -> usize {
    let mut feasible = 0;
    for (c, (v, r)) in classified.iter().zip(reference).enumerate() {
        assert_eq!(v.feasible(), r.feasible(), "{what} cell {c}: verdict");
        if r.feasible() {
            if exact {
                assert_eq!(v, r, "{what} cell {c}: a feasible cell's summary");
            } else {
                let close = (v.g_max - r.g_max).abs() <= 1e-9
                    && v.group_max
                        .iter()
                        .zip(&r.group_max)
                        .all(|(a, b)| a == b || (a - b).abs() <= 1e-9)
                    && ((v.cost - r.cost) / r.cost).abs() <= 1e-9;
                assert!(close, "{what} cell {c}: a feasible cell's summary {v:?} vs {r:?}");
            }
            feasible += 1;
        } else {
            assert!(v.g_max > 0.0, "{what} cell {c}: a violated row");
        }
    }
    feasible
}

/// Full summaries through the lane walk against the reference: the same verdict, worst row and
/// sample and count of infeasible samples on every cell, values to 1e-12, a feasible cell's
/// cost to 1e-12 relative.
fn check_full(lanes: &[CellSummary], reference: &[CellSummary], what: &str) {
    for (c, (v, r)) in lanes.iter().zip(reference).enumerate() {
        assert_eq!(
            (v.feasible(), v.worst_row, v.worst_sample, v.infeasible_samples),
            (r.feasible(), r.worst_row, r.worst_sample, r.infeasible_samples),
            "{what} cell {c}: full summary in lanes"
        );
        assert!((v.g_max - r.g_max).abs() <= 1e-12, "{what} cell {c}: g_max");
        if r.feasible() {
            assert!(((v.cost - r.cost) / r.cost).abs() <= 1e-12, "{what} cell {c}: cost");
        }
    }
}

/// Every leg of both demo bodies at the feasible-fraction grid: per leg and in total.
fn mission_legs() -> serde_json::Value {
    let grid = Grid::new(72, 1, 33, 0.0).unwrap();
    let cells = grid.points();
    let (mut t_ref, mut t_fast, mut t_class, mut t_scalar, mut evals) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut t_full_lanes = 0.0;
    let mut worst_full_ratio: Option<(f64, String)> = None;
    let mut rows = Vec::new();
    for common::DemoLeg { body, id, ev, data: d } in common::demo_legs(&[Body::Itokawa, Body::Bennu]) {
        let samples = downsample_indices(d.len(), Some(60));
        let n = (cells.len() * samples.len()) as f64;
        // The three interleaved, REPS rounds, the least time of each: a burst of load on the
        // shared machine then hits all three alike rather than one.
        let (mut tr, mut tf, mut tc, mut ts) = (f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut tl = f64::INFINITY;
        let (mut r, mut f, mut v, mut vs, mut fl) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..REPS {
            let t = std::time::Instant::now();
            r = cells
                .par_iter()
                .map(|x| summarize(&ev, &d, *x, Some(&samples)))
                .collect::<Vec<_>>();
            tr = tr.min(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            f = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Full, Walk::Scalar);
            tf = tf.min(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            fl = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Full, Walk::Lanes);
            tl = tl.min(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            v = fast::evaluate(&ev, &d, &cells, &samples, Reduction::Verdict);
            tc = tc.min(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            vs = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Verdict, Walk::Scalar);
            ts = ts.min(t.elapsed().as_secs_f64());
        }
        let what = format!("{body:?} leg {id}");
        assert_eq!(
            f, r,
            "{what}: the scalar walk's full summaries must equal the reference"
        );
        check_full(&fl, &r, &what);
        let feasible = check_classification(&v, &r, &what, false);
        check_classification(&vs, &r, &what, true);
        t_ref += tr;
        t_fast += tf;
        t_class += tc;
        t_scalar += ts;
        t_full_lanes += tl;
        evals += n;
        if worst_full_ratio.as_ref().is_none_or(|(w, _)| tf / tl < *w) {
            worst_full_ratio = Some((tf / tl, what.clone()));
        }
        rows.push(serde_json::json!({
            "body": format!("{body:?}"),
            "leg": id,
            "samples_used": samples.len(),
            "feasible_fraction": feasible as f64 / cells.len() as f64,
            "reference_per_second": n / tr,
            "fast_full_per_second": n / tf,
            "full_lanes_per_second": n / tl,
            "full_lanes_speedup": tf / tl,
            "classification_per_second": n / tc,
            "classification_ratio": tr / tc,
            "classification_scalar_walk_per_second": n / ts,
            "lane_walk_speedup": ts / tc,
        }));
    }
    let slowest = rows
        .iter()
        .min_by(|a, b| {
            a["classification_ratio"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["classification_ratio"].as_f64().unwrap())
        })
        .cloned();
    serde_json::json!({
        "grid": "72x1x33 (x2 = 0), 60 samples per leg, 1/2000, default facility",
        "legs": rows.len(),
        "sample_evaluations": evals,
        "sample_evaluations_per_second": {
            "reference_f64": evals / t_ref,
            "fast_full": evals / t_fast,
            "full_lanes": evals / t_full_lanes,
            "classification": evals / t_class,
            "classification_scalar_walk": evals / t_scalar,
        },
        "ratio_to_reference": {
            "fast_full": t_ref / t_fast,
            "classification": t_ref / t_class,
            "classification_scalar_walk": t_ref / t_scalar,
        },
        "full_lanes_speedup_over_the_scalar_walk": {
            "total": t_fast / t_full_lanes,
            "least_leg": worst_full_ratio.as_ref().map(|(w, _)| *w),
            "least_leg_is": worst_full_ratio.map(|(_, l)| l),
            "target": 2.5,
        },
        "slowest_leg_for_classification": slowest,
        "per_leg": rows,
    })
}

fn bench(c: &mut Criterion) {
    let (ev, d) = setup();
    let mut grp = c.benchmark_group("constraints");
    grp.sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    grp.bench_function("leg_verdict_one_cell", |b| {
        b.iter(|| summarize(&ev, &d, black_box([2.7, 0.001, 0.6]), None))
    });
    grp.finish();
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let (ev, d) = setup();
    // An explorer grid (x1 fastest, as `Grid::points` orders it) over every sample of the leg.
    let grid = Grid::new(32, 3, 17, 0.02).unwrap();
    let cells = grid.points();
    let samples: Vec<usize> = (0..d.len()).collect();
    let n = (cells.len() * d.len()) as f64;
    let pool1 = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let threads = rayon::current_num_threads();
    let reference = |x: &[f64; 3]| summarize(&ev, &d, *x, None);
    let (r1, t_ref1) = timed(|| pool1.install(|| cells.iter().map(reference).collect::<Vec<_>>()));
    let (r2, t_ref) = timed(|| cells.par_iter().map(reference).collect::<Vec<_>>());
    let full_scalar = || fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Full, Walk::Scalar);
    let (f1, t_fast1) = timed(|| pool1.install(full_scalar));
    let (f2, t_fast) = timed(full_scalar);
    let (fl2, t_full_lanes) = timed(|| fast::evaluate(&ev, &d, &cells, &samples, Reduction::Full));
    let (v2, t_verdict) = timed(|| fast::evaluate(&ev, &d, &cells, &samples, Reduction::Verdict));
    let (v1, t_verdict1) = timed(|| pool1.install(|| fast::evaluate(&ev, &d, &cells, &samples, Reduction::Verdict)));
    let scalar_walk = || fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Verdict, Walk::Scalar);
    let (s2, t_scalar) = timed(scalar_walk);
    let (s1, t_scalar1) = timed(|| pool1.install(scalar_walk));
    // Parity, in the same run: the fast path is the reference bit for bit; the classification
    // gives the same verdict on every cell and, for feasible cells, the same summary.
    assert_eq!(r1, r2, "parallel reference must equal serial");
    assert_eq!(f1, r1, "fast path must equal the reference");
    assert_eq!(f2, r1, "fast path must equal the reference");
    check_full(&fl2, &r1, "grid, full summaries in lanes");
    let feasible = check_classification(&v2, &r1, "grid", false);
    check_classification(&v1, &r1, "grid, one thread", false);
    check_classification(&s2, &r1, "grid, scalar walk", true);
    check_classification(&s1, &r1, "grid, scalar walk, one thread", true);
    let mission = mission_legs();
    let v = serde_json::json!({
        "machine": common::machine(),
        "threads": threads,
        "leg_samples": d.len(),
        "grid": "32x3x17 (x2_max 0.02)",
        "cells": cells.len(),
        "feasible_cells": feasible,
        "sample_evaluations": n,
        "sample_evaluations_per_second": {
            "reference_f64_one_thread": n / t_ref1,
            "reference_f64_all_threads": n / t_ref,
            "fast_full_one_thread": n / t_fast1,
            "fast_full_all_threads": n / t_fast,
            "full_lanes_all_threads": n / t_full_lanes,
            "classification_one_thread": n / t_verdict1,
            "classification_all_threads": n / t_verdict,
            "classification_scalar_walk_one_thread": n / t_scalar1,
            "classification_scalar_walk_all_threads": n / t_scalar,
        },
        "ratio_to_reference_all_threads": {
            "fast_full": t_ref / t_fast,
            "full_lanes": t_ref / t_full_lanes,
            "classification": t_ref / t_verdict,
            "classification_scalar_walk": t_ref / t_scalar,
        },
        "parity": "fast_full (the scalar walk) identical to the reference on every cell (bit for bit); full_lanes (the lane walk's full summaries, what explore writes): the reference's verdict, worst row and sample and infeasible count on every cell, values to 1e-12, feasible costs to 1e-12 relative; classification: the reference's verdict on every cell (the lane walk leaves every cell with a row within 1e-7 of 0, and every near-tie, to the scalar reference; a pre-check violation counts only above 1e-9), and on every feasible cell the reference's summary: to 1e-9 (values) and 1e-9 relative (cost) from the lane walk, bit for bit from the scalar walk",
        "lane_walk": { "lanes": raffaello::lanes::LANES, "avx2": raffaello::explore::simd::uses_avx2() },
        "mission_legs": mission,
        "target_per_second": 4.0e6,
        "target_ratio": 5.0,
    });
    println!("{}", serde_json::to_string_pretty(&v).unwrap());
    common::write("constraints", &v);
}
