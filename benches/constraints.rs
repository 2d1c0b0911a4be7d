//! Sample evaluations per second of the verdict (the continuous joint path and the 161 rows and
//! the cost at every sample of a leg, `verdict::summarize`), one core and all cores.
//! Writes results/bench/constraints.json.

use criterion::{black_box, criterion_group, Criterion};
use raffaello::constraints::Evaluator;
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::verdict::summarize;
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
    let cells: Vec<[f64; 3]> = (0..256)
        .map(|i| {
            [
                -3.1 + 6.2 * (i as f64) / 256.0,
                0.0,
                0.2 + 0.8 * ((i * 7) % 17) as f64 / 16.0,
            ]
        })
        .collect();
    // What the explorer does per cell: every sample of the leg, reduced (verdict::summarize).
    let run_one = |x: &[f64; 3]| {
        let c = summarize(&ev, &d, *x, None);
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
