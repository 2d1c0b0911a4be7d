//! Sample evaluations per second of the verdict (the continuous joint path and the 161 rows and
//! the cost at every sample of a leg) on an explorer grid: the f64 reference
//! (`verdict::summarize`), the explorer's fast CPU path (`explore::fast`, identical summaries) and
//! its verdict-only mode, one thread and all threads, in the same run.
//! Writes results/bench/constraints.json.

use criterion::{black_box, criterion_group, Criterion};
use raffaello::constraints::{CellSummary, Evaluator};
use raffaello::explore::{fast, Grid};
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
    let d = LegData::new(leg.samples(&m), &fac, leg.hemisphere.sign());
    (Evaluator::new(&fac, 1.0 / 2000.0, leg.hemisphere.sign()), d)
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
    let time = |f: &dyn Fn() -> Vec<CellSummary>| {
        let t = std::time::Instant::now();
        let v = f();
        (v, t.elapsed().as_secs_f64())
    };
    let (r1, t_ref1) = time(&|| pool1.install(|| cells.iter().map(reference).collect()));
    let (r2, t_ref) = time(&|| cells.par_iter().map(reference).collect());
    let (f1, t_fast1) = time(&|| pool1.install(|| fast::evaluate(&ev, &d, &cells, &samples, Reduction::Full)));
    let (f2, t_fast) = time(&|| fast::evaluate(&ev, &d, &cells, &samples, Reduction::Full));
    let (v2, t_verdict) = time(&|| fast::evaluate(&ev, &d, &cells, &samples, Reduction::Verdict));
    let (_, t_verdict1) = time(&|| pool1.install(|| fast::evaluate(&ev, &d, &cells, &samples, Reduction::Verdict)));
    // Parity, in the same run: the fast path is the reference bit for bit; the verdict-only walk
    // gives the same verdict and, for feasible cells, the same cost.
    assert_eq!(r1, r2, "parallel reference must equal serial");
    assert_eq!(f1, r1, "fast path must equal the reference");
    assert_eq!(f2, r1, "fast path must equal the reference");
    let mut feasible = 0;
    for (v, r) in v2.iter().zip(&r1) {
        assert_eq!(v.feasible(), r.feasible());
        if r.feasible() {
            assert_eq!(v.cost.to_bits(), r.cost.to_bits());
            feasible += 1;
        }
    }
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
            "fast_verdict_only_one_thread": n / t_verdict1,
            "fast_verdict_only_all_threads": n / t_verdict,
        },
        "ratio_to_reference_all_threads": {
            "fast_full": t_ref / t_fast,
            "fast_verdict_only": t_ref / t_verdict,
        },
        "parity": "fast_full identical to the reference on every cell (bit for bit); verdict-only: same verdict on every cell, same cost on every feasible cell",
        "target_per_second": 4.0e6,
        "target_ratio": 5.0,
    });
    println!("{}", serde_json::to_string_pretty(&v).unwrap());
    common::write("constraints", &v);
}
