//! Explorer throughput in cell-samples per second: the WGSL shader on the best wgpu adapter
//! (hardware if any, else Mesa's software adapters) and the f64 CPU reference
//! (`verdict::summarize` over the cells with rayon), on a 32x3x17 grid over the demo leg
//! closest to 200 samples at 1/2000. Kept short (10 samples, ~3 s each) for 2-core CI machines.
//! `cargo bench --bench explore` also writes one JSON line to `results/bench/explore.json`.

use criterion::{Criterion, Throughput};
use raffaello::constraints::{CellSummary, Evaluator};
use raffaello::explore::gpu::GpuExplorer;
use raffaello::explore::Grid;
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::segment;
use raffaello::mission::SegmentConfig;
use raffaello::verdict::summarize;
use rayon::prelude::*;
use std::cell::RefCell;
use std::time::{Duration, Instant};

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

fn main() {
    let scale = 1.0 / 2000.0;
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    let leg = legs
        .iter()
        .min_by_key(|l| (l.len() as i64 - 200).abs())
        .expect("demo has legs");
    let fac = Facility::default();
    let h = leg.hemisphere.sign();
    let ev = Evaluator::new(&fac, scale, h);
    let d = LegData::new(leg.samples(&m), &fac, h);
    let grid = Grid::new(32, 3, 17, 0.01).expect("grid");
    let cells = grid.points();
    let mut gpu = match GpuExplorer::new(false) {
        Ok(g) => g,
        Err(e) => {
            println!("gpu: adapter failed: {e}");
            None
        }
    };
    // Every sample, for both backends (software adapters walk them in slices).
    let samples: Vec<usize> = (0..d.len()).collect();
    let cell_samples = (cells.len() * samples.len()) as u64;
    println!(
        "explore bench: leg {} ({} samples, {} used), grid 32x3x17 = {} cells, {} cell-samples per run",
        leg.id,
        d.len(),
        samples.len(),
        cells.len(),
        cell_samples
    );
    let adapter = gpu.as_ref().map(|g| g.info());
    match &adapter {
        Some(a) => println!(
            "gpu adapter: {} ({}, {}, software: {})",
            a.name, a.backend, a.device_type, a.software
        ),
        None => println!("gpu: skipped: no adapter"),
    }

    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    let gpu_times = RefCell::new(Vec::new());
    let cpu_times = RefCell::new(Vec::new());
    {
        let mut group = c.benchmark_group("explore");
        group.throughput(Throughput::Elements(cell_samples));
        if let Some(g) = gpu.as_mut() {
            group.bench_function("gpu", |b| {
                b.iter_custom(|iters| {
                    let t = Instant::now();
                    for _ in 0..iters {
                        std::hint::black_box(g.evaluate(&ev, &d, &cells, &samples).expect("gpu evaluate"));
                    }
                    let e = t.elapsed();
                    gpu_times.borrow_mut().push(e.as_secs_f64() / iters as f64);
                    e
                })
            });
        }
        group.bench_function("cpu_rayon_f64", |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    let v: Vec<CellSummary> = cells
                        .par_iter()
                        .map(|x| summarize(&ev, &d, *x, Some(&samples)))
                        .collect();
                    std::hint::black_box(v);
                }
                let e = t.elapsed();
                cpu_times.borrow_mut().push(e.as_secs_f64() / iters as f64);
                e
            })
        });
        group.finish();
    }
    c.final_summary();

    // Only a real measurement (`cargo bench`) writes the figures, not `cargo test --benches`.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let tg = median(&mut gpu_times.borrow_mut());
    let tc = median(&mut cpu_times.borrow_mut());
    let rate = |t: Option<f64>| t.map(|t| cell_samples as f64 / t);
    let line = serde_json::json!({
        "bench": "explore",
        "leg": leg.id,
        "samples": d.len(),
        "samples_used": samples.len(),
        "grid": "32x3x17",
        "cells": cells.len(),
        "cell_samples": cell_samples,
        "gpu_adapter": adapter.as_ref().map(|a| a.name.clone()),
        "gpu_backend": adapter.as_ref().map(|a| a.backend.clone()),
        "gpu_software": adapter.as_ref().map(|a| a.software),
        "gpu_seconds": tg,
        "gpu_cell_samples_per_s": rate(tg),
        "cpu_threads": rayon::current_num_threads(),
        "cpu_seconds": tc,
        "cpu_cell_samples_per_s": rate(tc),
    });
    println!("{line}");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/bench");
    if let Err(e) =
        std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(dir.join("explore.json"), format!("{line}\n")))
    {
        eprintln!("cannot write results/bench/explore.json: {e}");
    }
}
