//! Adaptive exploration against the dense grid on every leg of both demo missions at the
//! explorer's default resolution (72x3x33, x2_max 0.02, 1/2000, 60 samples per leg): cells
//! evaluated, feasible fraction and best cell of each. Writes results/bench/adaptive.json.

use raffaello::explore::adaptive::{best_feasible, explore_adaptive, AdaptiveSettings};
use raffaello::explore::{downsample_indices, Backend, Engine, Grid};
use raffaello::mission::demo::Body;

#[path = "common.rs"]
mod common;

fn main() {
    // RAFFAELLO_ADAPTIVE="stride,margin,cost_tolerance,lowest_fraction" tries other settings.
    let mut set = AdaptiveSettings::default();
    if let Ok(v) = std::env::var("RAFFAELLO_ADAPTIVE") {
        let p: Vec<f64> = v.split(',').map(|x| x.parse().expect("number")).collect();
        set = AdaptiveSettings {
            stride: p[0] as usize,
            margin: p[1],
            cost_tolerance: p[2],
            lowest_fraction: p[3],
        };
    }
    let bodies: Vec<Body> = match std::env::var("RAFFAELLO_ADAPTIVE_BODY").as_deref() {
        Ok("itokawa") => vec![Body::Itokawa],
        _ => vec![Body::Itokawa, Body::Bennu],
    };
    let grid = Grid::new(72, 3, 33, 0.02).unwrap();
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let mut rows = Vec::new();
    let (mut dense_total, mut adaptive_total) = (0usize, 0usize);
    let mut worst_fraction_gap: f64 = 0.0;
    let mut best_same = 0;
    let mut best_legs = 0;
    for common::DemoLeg { body, id, ev, data: d } in common::demo_legs(&bodies) {
        let samples = downsample_indices(d.len(), Some(60));
        let t = std::time::Instant::now();
        let dense = engine.evaluate(&ev, &d, &grid.points(), &samples, &|_| {}).unwrap();
        let t_dense = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let a = explore_adaptive(&mut engine, &ev, &d, grid, &samples, &set).unwrap();
        let t_adaptive = t.elapsed().as_secs_f64();
        let f_dense = dense.iter().filter(|c| c.feasible()).count() as f64 / dense.len() as f64;
        let f_adaptive = a.feasible_fraction();
        let misclassified = dense
            .iter()
            .zip(&a.feasible)
            .filter(|(c, f)| c.feasible() != **f)
            .count();
        let b_dense = best_feasible(dense.iter().copied().enumerate());
        let b_adaptive = a.best();
        if b_dense.is_some() {
            best_legs += 1;
            if b_dense == b_adaptive {
                best_same += 1;
            }
        }
        worst_fraction_gap = worst_fraction_gap.max((f_dense - f_adaptive).abs());
        dense_total += dense.len();
        adaptive_total += a.evaluations();
        eprintln!(
            "{body:?} {:>4}: dense {} cells f={:.4} best {:?} | adaptive {} cells f={:.4} best {:?} ({} misclassified)",
            id,
            dense.len(),
            f_dense,
            b_dense,
            a.evaluations(),
            f_adaptive,
            b_adaptive,
            misclassified
        );
        rows.push(serde_json::json!({
            "body": format!("{body:?}"), "leg": id,
            "dense_evaluations": dense.len(), "adaptive_evaluations": a.evaluations(),
            "evaluations_per_level": a.evaluations_per_level,
            "dense_fraction": f_dense, "adaptive_fraction": f_adaptive,
            "misclassified_cells": misclassified,
            "dense_best": b_dense, "adaptive_best": b_adaptive,
            "dense_best_cost": b_dense.map(|c| dense[c].cost),
            "adaptive_best_cost": b_adaptive.and_then(|c| a.cells[c].map(|s| s.cost)),
            "dense_seconds": t_dense, "adaptive_seconds": t_adaptive,
        }));
    }
    let v = serde_json::json!({
        "machine": common::machine(),
        "threads": rayon::current_num_threads(),
        "backend": engine.info().adapter,
        "grid": "72x3x33 (x2_max 0.02), 1/2000, 60 samples per leg, default facility",
        "settings": set,
        "dense_evaluations": dense_total,
        "adaptive_evaluations": adaptive_total,
        "evaluation_ratio": dense_total as f64 / adaptive_total as f64,
        "worst_fraction_gap": worst_fraction_gap,
        "best_cell_same": format!("{best_same} of {best_legs} legs with a feasible cell"),
        "legs": rows,
    });
    println!("{}", serde_json::to_string_pretty(&v).unwrap());
    common::write("adaptive", &v);
}
