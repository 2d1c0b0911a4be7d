//! Explorer throughput in cell-samples per second: the WGSL shader on the best wgpu adapter
//! (hardware if any, else Mesa's software adapters; `WGPU_BACKEND=gl` picks llvmpipe GL) and the
//! f64 CPU reference (`verdict::summarize` over the cells with rayon), on a 32x3x17 grid over
//! every sample of the demo leg closest to 200 samples at 1/2000. Kept short (10 samples, ~3 s
//! each) for 2-core CI machines.
//!
//! Memory: the peak RSS (VmHWM of /proc/self/status) of a child process per measurement (this
//! binary re-run with `RAFFAELLO_BENCH_RSS=MODE:N1xN2xN3`), over 2 samples of the shortest demo
//! leg on the CPU engine: 100 x N2 x 100 grids of 10k, 1M and 4M cells (N2 = 1, 100, 400)
//! streamed through `Engine::evaluate_grid` and through `explore::explore` (what `raffaello
//! explore` keeps: one chunk and O(one x2 slice of 100 x 100 cells), whatever N2), and the
//! 1M-cell grid materialised by one `Engine::evaluate` for contrast.
//!
//! `cargo bench --bench explore` also writes one JSON line to `results/bench/explore.json`, with
//! the machine, the thread count and the adapter, and the same to
//! `results/bench/explore_<backend>.json` (`scripts/bench.sh` runs it on Vulkan and on GL).

use criterion::{Criterion, Throughput};
use raffaello::constraints::{CellSummary, Evaluator};
use raffaello::explore::gpu::GpuExplorer;
use raffaello::explore::{Engine, ExploreError, Grid};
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

/// Peak resident set size of this process [kB] (VmHWM), if /proc has it.
fn vmhwm_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Child mode: evaluate a grid `N1xN2xN3` (`stream`, `explore` or `whole`) and print its peak RSS.
fn rss_child(spec: &str) {
    let (mode, shape) = spec.split_once(':').expect("MODE:N1xN2xN3");
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    let leg = legs.iter().min_by_key(|l| l.len()).expect("demo has legs");
    let fac = Facility::default();
    let h = leg.hemisphere;
    let ev = Evaluator::new(&fac, 1.0 / 2000.0, h);
    let d = LegData::new(leg.samples(&m), &fac, h);
    let grid = Grid::parse(shape, 0.01).expect("grid");
    let samples = raffaello::explore::downsample_indices(d.len(), Some(2));
    let mut engine = Engine::Cpu;
    let before = vmhwm_kb().unwrap_or(0);
    let t = Instant::now();
    let feasible = match mode {
        "stream" => {
            let mut feasible = 0usize;
            let job = raffaello::explore::GridRequest {
                ev: &ev,
                d: &d,
                grid: &grid,
                samples: &samples,
                chunk: 0,
            };
            engine
                .evaluate_grid(job, |c| {
                    feasible += c.cells.iter().filter(|s| s.feasible()).count();
                    Ok::<(), ExploreError>(())
                })
                .expect("stream");
            feasible
        }
        "explore" => {
            // The explorer as `raffaello explore` runs it, rows discarded instead of written.
            let req = raffaello::explore::ExploreRequest {
                ev: &ev,
                d: &d,
                grid,
                downsample: Some(2),
            };
            let ex = raffaello::explore::explore(&mut engine, req, &|_| {}, |_, _| Ok::<(), ExploreError>(()))
                .expect("explore");
            ex.feasible_cells
        }
        _ => {
            let all = engine
                .evaluate(&ev, &d, &grid.points(), &samples, &|_| {})
                .expect("whole");
            all.iter().filter(|s| s.feasible()).count()
        }
    };
    println!(
        "rss {mode} cells={} samples={} feasible={feasible} seconds={:.2} vmhwm_kb_before={before} vmhwm_kb={}",
        grid.cells(),
        samples.len(),
        t.elapsed().as_secs_f64(),
        vmhwm_kb().unwrap_or(0)
    );
}

/// Run one child measurement; (cells, peak RSS kB, seconds).
fn rss_measure(spec: &str) -> Option<(u64, u64, f64)> {
    let exe = std::env::current_exe().ok()?;
    let out = std::process::Command::new(exe)
        .env("RAFFAELLO_BENCH_RSS", spec)
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with("rss "))?;
    println!("{line}");
    let field = |k: &str| {
        line.split_whitespace()
            .find_map(|w| w.strip_prefix(&format!("{k}=")).map(str::to_string))
    };
    Some((
        field("cells")?.parse().ok()?,
        field("vmhwm_kb")?.parse().ok()?,
        field("seconds")?.parse().ok()?,
    ))
}

fn main() {
    if let Ok(spec) = std::env::var("RAFFAELLO_BENCH_RSS") {
        rss_child(&spec);
        return;
    }
    let scale = 1.0 / 2000.0;
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    let leg = legs
        .iter()
        .min_by_key(|l| (l.len() as i64 - 200).abs())
        .expect("demo has legs");
    let fac = Facility::default();
    let h = leg.hemisphere;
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
    let rss: Vec<serde_json::Value> = [
        "stream:100x1x100",
        "stream:100x100x100",
        "stream:100x400x100",
        "explore:100x1x100",
        "explore:100x100x100",
        "explore:100x400x100",
        "whole:100x100x100",
    ]
    .iter()
    .filter_map(|spec| {
        let (cells, kb, secs) = rss_measure(spec)?;
        Some(serde_json::json!({
            "mode": spec.split(':').next(), "grid": spec.split(':').nth(1), "cells": cells, "samples": 2,
            "peak_rss_mib": kb as f64 / 1024.0, "seconds": secs,
        }))
    })
    .collect();
    let machine = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_default();
    let line = serde_json::json!({
        "bench": "explore",
        "machine": machine,
        "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0),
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
        "gpu_over_cpu": tg.zip(tc).map(|(g, c)| c / g),
        "peak_rss": rss,
    });
    println!("{line}");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/bench");
    // `explore.json` is the last run; `explore_<backend>.json` keeps each wgpu backend's run
    // (`WGPU_BACKEND=gl` and the default Vulkan give llvmpipe through two drivers).
    let mut names = vec!["explore.json".to_string()];
    if let Some(a) = &adapter {
        names.push(format!("explore_{}.json", a.backend.to_lowercase()));
    }
    for name in names {
        if let Err(e) = std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(dir.join(&name), format!("{line}\n")))
        {
            eprintln!("cannot write results/bench/{name}: {e}");
        }
    }
}
