//! Leg refinement: SQP against brute force, the slicer on an infeasible leg, downsampling, and
//! the final check of every mapped sample.

use raffaello::app::check_solution;
use raffaello::constraints::Evaluator;
use raffaello::explore::{Backend, Engine, Grid};
use raffaello::facility::Facility;
use raffaello::mapping::{DiffScheme, LegData, MapSettings};
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, Leg, SegmentConfig};
use raffaello::mission::Mission;
use raffaello::refine::{refine_leg, slice_and_refine, Outcome, RefineSettings};
use raffaello::verdict::{solve_leg, summarize};
use rayon::prelude::*;
use std::sync::OnceLock;

fn mission() -> &'static (Mission, Vec<Leg>) {
    static M: OnceLock<(Mission, Vec<Leg>)> = OnceLock::new();
    M.get_or_init(|| {
        let m = demo(Body::Itokawa).mission;
        let legs = segment(&m, &SegmentConfig::default());
        (m, legs)
    })
}

fn leg(id: &str) -> &'static Leg {
    mission().1.iter().find(|l| l.id == id).unwrap()
}

#[test]
fn sqp_reaches_the_brute_force_optimum() {
    // The first 40 samples of leg 5.1 at 1/2000, x2 fixed at zero by its bounds.
    let (m, _) = mission();
    let l = leg("5.1");
    let samples = &l.samples(m)[..40];
    let scale = 1.0 / 2000.0;
    let fac = Facility::default();
    let d = LegData::new(samples, &fac, l.hemisphere);
    let ev = Evaluator::new(&fac, scale, l.hemisphere);
    let fine = Grid::new(360, 1, 81, 0.0).unwrap();
    let pts = fine.points();
    let cells: Vec<_> = pts.par_iter().map(|x| summarize(&ev, &d, *x, None)).collect();
    let (bi, best) = cells
        .iter()
        .enumerate()
        .filter(|(_, c)| c.feasible())
        .min_by(|a, b| a.1.cost.total_cmp(&b.1.cost))
        .expect("feasible cells");
    let mut set = RefineSettings {
        grid: Grid::new(36, 1, 9, 0.0).unwrap(),
        ..Default::default()
    };
    set.seed_samples = 40;
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let r = refine_leg(&mut engine, &ev, &d, &set).unwrap();
    let dx1 = ((r.x[0] - pts[bi][0] + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
        - std::f64::consts::PI)
        .abs();
    println!(
        "brute force (360x81): cost {:.6} at x1 = {:.3} deg, x3 = {:.4}; SQP: cost {:.6} at x1 = {:.3} deg, x3 = {:.4} ({:?}, {} iterations)",
        best.cost,
        pts[bi][0].to_degrees(),
        pts[bi][2],
        r.cost,
        r.x[0].to_degrees(),
        r.x[2],
        r.status,
        r.iterations
    );
    assert!(r.feasible, "SQP solution infeasible: {}", r.g_max);
    // Stated tolerance: the SQP optimum is no worse than the best grid cell by more than 1e-4
    // (the grid spacing is 1 deg in x1 and 0.01 in x3).
    assert!(r.cost <= best.cost + 1e-4, "SQP {} vs grid {}", r.cost, best.cost);
    assert!(
        dx1 < 3f64.to_radians() && (r.x[2] - pts[bi][2]).abs() < 0.03,
        "different basin"
    );
}

#[test]
fn an_infeasible_leg_is_reported_and_sliced() {
    // Leg 1.2 at 1/669 has no feasible cell in the explorer.
    let (m, _) = mission();
    let l = leg("1.2");
    let all = l.samples(m);
    let scale = 1.0 / 669.0;
    let fac = Facility::default();
    let ev = Evaluator::new(&fac, scale, l.hemisphere);
    let set = RefineSettings {
        min_slice: 40,
        ..Default::default()
    };
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let make = |a: usize, b: usize| LegData::new(&all[a..b], &fac, l.hemisphere);
    let mut nodes = Vec::new();
    let leaves = slice_and_refine(&mut engine, &ev, &l.id, (0, all.len()), &make, &set, &mut nodes).unwrap();
    let root = &nodes.iter().find(|n| n.id == "1.2").unwrap();
    println!(
        "root: feasible={} g_max={:.4} ({}) status {:?}",
        root.refinement.feasible, root.refinement.g_max, root.refinement.worst_name, root.refinement.status
    );
    assert!(!root.refinement.feasible && root.refinement.g_max > 0.0);
    assert_eq!(root.sub_legs, vec!["1.2.1".to_string(), "1.2.2".to_string()]);
    assert!(leaves.len() >= 2);
    for leaf in &leaves {
        assert!(leaf.id.starts_with("1.2."), "{}", leaf.id);
        assert!(leaf.end - leaf.start >= set.min_slice);
    }
    // The leaves cover the whole leg.
    assert_eq!(leaves.first().unwrap().start, 0);
    assert_eq!(leaves.last().unwrap().end, all.len());
    // The slicer decides on the verdict that is reported: every node's refinement is the
    // validator's verdict on that node's samples, and a node is cut exactly when that verdict is
    // infeasible and the node is long enough.
    for n in &nodes {
        let d = make(n.start, n.end);
        let v = solve_leg(
            &ev,
            &d,
            n.refinement.x,
            &MapSettings {
                scale,
                scheme: DiffScheme::Thesis,
            },
        )
        .summary();
        assert_eq!(v.g_max, n.refinement.g_max, "node {}", n.id);
        assert_eq!(v.feasible(), n.refinement.feasible, "node {}", n.id);
        let cut = !n.sub_legs.is_empty();
        assert_eq!(
            cut,
            !v.feasible() && n.end - n.start >= 2 * set.min_slice,
            "node {}",
            n.id
        );
        if !n.refinement.feasible {
            assert_ne!(
                n.refinement.outcome,
                Outcome::Converged,
                "a violated piece is never Converged"
            );
        }
    }
}

#[test]
fn refinement_is_never_worse_than_the_best_feasible_seed() {
    let (m, _) = mission();
    let scale = 1.0 / 2000.0;
    let fac = Facility::default();
    let set = RefineSettings::default();
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let mut with_feasible_seed = 0;
    for id in ["4.2", "5.1", "6.2"] {
        let l = leg(id);
        let d = LegData::new(l.samples(m), &fac, l.hemisphere);
        let ev = Evaluator::new(&fac, scale, l.hemisphere);
        let r = refine_leg(&mut engine, &ev, &d, &set).unwrap();
        // The seeds refine_leg starts from, judged on every sample.
        let idx = raffaello::explore::downsample_indices(d.len(), Some(set.seed_samples));
        let cells = engine.evaluate(&ev, &d, &set.grid.points(), &idx, &|_| {}).unwrap();
        let seeds = raffaello::explore::seeds(&set.grid, &cells, set.seeds);
        let best_seed = seeds
            .iter()
            .map(|s| summarize(&ev, &d, s.x, None))
            .filter(|v| v.feasible())
            .map(|v| v.cost)
            .fold(f64::INFINITY, f64::min);
        println!(
            "leg {id}: outcome {:?} ({:?}), cost {:.5}, best feasible seed {best_seed:.5}, branch {} / {}",
            r.outcome,
            r.status,
            r.cost,
            r.branch[0].label(),
            r.branch[1].label()
        );
        assert_eq!(r.feasible, summarize(&ev, &d, r.x, None).feasible());
        if best_seed.is_finite() {
            with_feasible_seed += 1;
            assert!(
                r.feasible,
                "leg {id}: a feasible seed existed but the piece is infeasible"
            );
            assert!(
                r.cost <= best_seed + 1e-12,
                "leg {id}: {} worse than the seed {best_seed}",
                r.cost
            );
        }
    }
    assert!(with_feasible_seed >= 2, "the test needs legs with feasible seeds");
}

#[test]
fn downsampled_solution_holds_on_every_sample_and_mapped_samples_satisfy_all_rows() {
    let (m, _) = mission();
    let l = leg("4.2");
    let samples = l.samples(m);
    let scale = 1.0 / 2000.0;
    let fac = Facility::default();
    let d = LegData::new(samples, &fac, l.hemisphere);
    let ev = Evaluator::new(&fac, scale, l.hemisphere);
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let set = RefineSettings {
        downsample: Some(30),
        ..Default::default()
    };
    let r = refine_leg(&mut engine, &ev, &d, &set).unwrap();
    println!(
        "DS 30 of {}: x = {:?}, feasible on all = {}, re-solved = {}",
        d.len(),
        r.x,
        r.feasible,
        r.resolved_on_all
    );
    // refine_leg checks the downsampled solution on every sample (and re-solves if needed).
    let all = summarize(&ev, &d, r.x, None);
    assert!(r.feasible && all.g_max <= 0.0, "g_max on all samples {}", all.g_max);
    // The joint solution with the continuity IK satisfies all 161 rows at every sample.
    let sol = solve_leg(
        &ev,
        &d,
        r.x,
        &MapSettings {
            scale,
            scheme: DiffScheme::Thesis,
        },
    );
    let check = check_solution(&sol, raffaello::roles::Roles::BUILT_IN);
    assert!(
        sol.failures.is_empty(),
        "{:?}",
        &sol.failures[..sol.failures.len().min(3)]
    );
    assert!(
        check.g_max.iter().all(|g| *g <= 0.0),
        "worst {} = {}",
        check.worst.name,
        check.worst.value
    );
}
