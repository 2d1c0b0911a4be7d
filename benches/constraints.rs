//! Sample evaluations per second (161 rows and the cost), one core and all cores.
//! Target: at least 1 million per second on the 2-core machine. Writes results/bench/constraints.json.

use criterion::{black_box, criterion_group, Criterion};
#[allow(unused_imports)]
use raffaello::constraints::summarize;
use raffaello::constraints::{Evaluator, ROWS};
use raffaello::facility::Facility;
use raffaello::mapping::{LegData, LegX};
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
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
    let lx = LegX::new(&ev.fac, [2.7, 0.001, 0.6]);
    let mut g = [0.0; ROWS];
    let mut grp = c.benchmark_group("constraints");
    grp.sample_size(30).measurement_time(std::time::Duration::from_secs(2));
    grp.bench_function("sample_161_rows_and_cost", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % d.len();
            ev.sample(&d, &lx, black_box(k), &mut g)
        })
    });
    grp.finish();
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let (ev, d) = setup();
    let cells: Vec<[f64; 3]> = (0..256)
        .map(|i| {
            [
                -3.1 + 6.2 * (i as f64) / 256.0,
                0.0,
                0.2 + 0.8 * ((i * 7) % 17) as f64 / 16.0,
            ]
        })
        .collect();
    // What the explorer does per cell: every sample of the leg, reduced (constraints::summarize).
    let run_one = |x: &[f64; 3]| {
        let c = raffaello::constraints::summarize(&ev, &d, *x, None);
        c.cost + c.g_max
    };
    let n = (cells.len() * d.len()) as f64;
    let t = std::time::Instant::now();
    let s1: f64 = cells.iter().map(run_one).sum();
    let one = n / t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let s2: f64 = cells.par_iter().map(run_one).sum();
    let all = n / t.elapsed().as_secs_f64();
    assert!(
        (s1 - s2).abs() <= 1e-9 * s1.abs(),
        "parallel evaluation must equal serial: {s1} vs {s2}"
    );
    let v = serde_json::json!({
        "machine": common::machine(),
        "samples_per_leg": d.len(),
        "sample_evaluations_per_second_one_core": one,
        "sample_evaluations_per_second_all_cores": all,
        "threads": rayon::current_num_threads(),
        "target_per_second": 1.0e6,
    });
    println!("{}", serde_json::to_string_pretty(&v).unwrap());
    common::write("constraints", &v);
}
