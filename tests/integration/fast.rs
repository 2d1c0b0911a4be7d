//! The explorer's fast CPU path (src/explore/fast.rs) against the f64 reference verdict
//! (`verdict::summarize`): identical summaries in full mode, the same verdict and cost in
//! verdict-only mode, on both demo bodies, every leg, with x2 != 0 and downsampled sample lists.

use raffaello::constraints::{CellSummary, Evaluator, GROUPS, ROWS};
use raffaello::explore::fast::Walk;
use raffaello::explore::simd;
use raffaello::explore::{downsample_indices, fast, Grid};
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::verdict::{summarize, Reduction};

fn legs(body: Body) -> Vec<(String, Evaluator, LegData)> {
    legs_at(body, 1.0 / 2000.0)
}

/// Every leg of a demo mission on the default facility at length scale `scale`.
fn legs_at(body: Body, scale: f64) -> Vec<(String, Evaluator, LegData)> {
    legs_on(body, scale, &Facility::default())
}

/// Every leg of a demo mission on facility `fac` at length scale `scale`.
fn legs_on(body: Body, scale: f64, fac: &Facility) -> Vec<(String, Evaluator, LegData)> {
    let m = demo(body).mission;
    segment(&m, &SegmentConfig::default())
        .into_iter()
        .map(|l| {
            let h = l.hemisphere;
            let d = LegData::new(l.samples(&m), fac, h);
            (l.id.clone(), Evaluator::new(fac, scale, h), d)
        })
        .collect()
}

fn same(a: &CellSummary, b: &CellSummary) -> bool {
    a.group_max
        .iter()
        .zip(&b.group_max)
        .all(|(x, y)| x.to_bits() == y.to_bits())
        && a.g_max.to_bits() == b.g_max.to_bits()
        && a.worst_row == b.worst_row
        && a.worst_sample == b.worst_sample
        && a.infeasible_samples == b.infeasible_samples
        && a.cost.to_bits() == b.cost.to_bits()
}

/// Equal summaries to rounding: values to 1e-12, the cost to 1e-12 relative, the same counts
/// and worst row.
fn close(a: &CellSummary, b: &CellSummary) -> bool {
    let near = |x: f64, y: f64| x == y || (x - y).abs() <= 1e-12 * x.abs().max(1.0);
    // The path groups to the lanes' path tolerance (finite differences of IVK speeds).
    let near_path = |x: f64, y: f64| x == y || (x - y).abs() <= simd::PATH_TOLERANCE;
    a.group_max[..GROUPS]
        .iter()
        .zip(&b.group_max)
        .all(|(x, y)| near(*x, *y))
        && a.group_max[GROUPS..]
            .iter()
            .zip(&b.group_max[GROUPS..])
            .all(|(x, y)| near_path(*x, *y))
        && near(a.g_max, b.g_max)
        && (a.cost.is_nan() && b.cost.is_nan() || near(a.cost, b.cost))
        && (a.worst_row, a.worst_sample, a.infeasible_samples) == (b.worst_row, b.worst_sample, b.infeasible_samples)
}

#[test]
fn fast_path_equals_the_reference_bit_for_bit() {
    let mut checked = 0;
    let mut feasible = 0;
    for body in [Body::Itokawa, Body::Bennu] {
        for (id, ev, d) in legs(body) {
            let grid = Grid::new(8, 3, 5, 0.01).unwrap();
            let cells = grid.points();
            for ds in [Some(24), None] {
                let samples = downsample_indices(d.len(), ds);
                let fastv = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Full, Walk::Scalar);
                let verd = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Verdict, Walk::Scalar);
                for (c, x) in cells.iter().enumerate() {
                    let r = summarize(&ev, &d, *x, Some(&samples));
                    assert!(
                        same(&fastv[c], &r),
                        "{body:?} leg {id} cell {c} x {x:?} ({} samples): fast {:?} vs reference {:?}",
                        samples.len(),
                        fastv[c],
                        r
                    );
                    let v = &verd[c];
                    assert_eq!(
                        v.feasible(),
                        r.feasible(),
                        "{body:?} leg {id} cell {c}: verdict-only verdict"
                    );
                    if r.feasible() {
                        assert_eq!(v.cost.to_bits(), r.cost.to_bits(), "{body:?} leg {id} cell {c}: cost");
                        assert!(same(v, &r));
                        feasible += 1;
                    } else {
                        // One violated row as found (the pre-check at principal angles: to rounding).
                        assert!(v.g_max > 0.0 && v.g_max <= r.g_max + 1e-9 && v.cost.is_nan());
                    }
                    checked += 1;
                }
            }
        }
    }
    eprintln!("fast path: {checked} cells identical to the reference ({feasible} feasible)");
    assert!(feasible > 0, "the check must include feasible cells");
}

/// Worst differences of the lane walk against the reference over feasible cells.
#[derive(Default, Debug)]
struct LaneParity {
    cells: usize,
    feasible: usize,
    infeasible: usize,
    g_max: (f64, String),
    group_max: (f64, String),
    cost_rel: (f64, String),
    worst_row_moved: usize,
}

fn worse(slot: &mut (f64, String), e: f64, at: impl FnOnce() -> String) {
    if e > slot.0 || e.is_nan() {
        *slot = (e, at());
    }
}

#[test]
fn lane_walk_matches_the_reference_within_its_tolerance() {
    // The lane walk (explore::simd) against the f64 reference: the same verdict on every cell
    // (cells inside the tolerance are walked by the reference), a feasible cell's summary to
    // rounding, an infeasible cell holding a violated row. Both demo bodies, every leg, x2 != 0,
    // downsampled and full sample lists, and a domain-rich 36x1x17 slice.
    let mut p = LaneParity::default();
    for body in [Body::Itokawa, Body::Bennu] {
        for (id, ev, d) in legs(body) {
            for (grid, ds) in [
                (Grid::new(8, 3, 5, 0.01).unwrap(), Some(24)),
                (Grid::new(8, 3, 5, 0.01).unwrap(), None),
                (Grid::new(36, 1, 17, 0.0).unwrap(), Some(30)),
            ] {
                let cells = grid.points();
                let samples = downsample_indices(d.len(), ds);
                let lanes = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Verdict, Walk::Lanes);
                for (c, x) in cells.iter().enumerate() {
                    let r = summarize(&ev, &d, *x, Some(&samples));
                    let v = &lanes[c];
                    let at = || format!("{body:?} leg {id} cell {c} x {x:?} ({} samples)", samples.len());
                    assert_eq!(v.feasible(), r.feasible(), "{}: verdict {v:?} vs {r:?}", at());
                    p.cells += 1;
                    if r.feasible() {
                        p.feasible += 1;
                        worse(&mut p.g_max, (v.g_max - r.g_max).abs(), at);
                        for (a, b) in v.group_max.iter().zip(&r.group_max) {
                            if a != b {
                                worse(&mut p.group_max, (a - b).abs(), at);
                            }
                        }
                        worse(&mut p.cost_rel, ((v.cost - r.cost) / r.cost).abs(), at);
                        assert_eq!(v.infeasible_samples, 0);
                        if (v.worst_row, v.worst_sample) != (r.worst_row, r.worst_sample) {
                            p.worst_row_moved += 1;
                        }
                    } else {
                        p.infeasible += 1;
                        assert!(
                            v.g_max > 0.0 && v.g_max <= r.g_max + 1e-9 && v.cost.is_nan(),
                            "{}: a violated row as found {v:?} vs {r:?}",
                            at()
                        );
                    }
                }
            }
        }
    }
    eprintln!("lane walk against the reference: {p:?}");
    assert!(p.feasible > 100 && p.infeasible > 100, "both verdicts must occur");
    assert!(p.g_max.0 <= 1e-9, "g_max: {:?}", p.g_max);
    assert!(p.group_max.0 <= 1e-9, "group maxima: {:?}", p.group_max);
    assert!(p.cost_rel.0 <= 1e-9, "cost: {:?}", p.cost_rel);
    // The worst row moves only where two rows agree to rounding: rare.
    assert!(
        p.worst_row_moved * 100 <= p.feasible,
        "worst row moved on {} cells",
        p.worst_row_moved
    );
}

#[test]
fn full_summaries_in_lanes_match_the_reference() {
    // Full summaries (the heatmaps, grid.csv) through the lane walk against the f64 reference:
    // the same verdict, the same worst row and sample and the same count of infeasible samples
    // on every cell; group maxima, g_max and cost to rounding. Both demo bodies, every leg, at
    // 1/2000 and 1/669, x2 != 0, downsampled and full sample lists.
    let (mut cells_n, mut decided_by_lanes, mut feasible) = (0, 0, 0);
    let (mut worst_v, mut worst_c) = ((0.0f64, String::new()), (0.0f64, String::new()));
    let mut worst_ci = (0.0f64, String::new());
    let mut worst_p = (0.0f64, String::new());
    for scale in [1.0 / 2000.0, 1.0 / 669.0] {
        for body in [Body::Itokawa, Body::Bennu] {
            for (id, ev, d) in legs_at(body, scale) {
                for (grid, ds) in [
                    (Grid::new(8, 3, 5, 0.01).unwrap(), Some(24)),
                    (Grid::new(12, 1, 8, 0.0).unwrap(), None),
                ] {
                    let cells = grid.points();
                    let samples = downsample_indices(d.len(), ds);
                    let lanes = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Full, Walk::Lanes);
                    for (c, x) in cells.iter().enumerate() {
                        let r = summarize(&ev, &d, *x, Some(&samples));
                        let v = &lanes[c];
                        let at = || format!("1/{:.0} {body:?} leg {id} cell {c} x {x:?}", 1.0 / scale);
                        assert_eq!(v.feasible(), r.feasible(), "{}: verdict", at());
                        assert_eq!(
                            (v.worst_row, v.worst_sample, v.infeasible_samples),
                            (r.worst_row, r.worst_sample, r.infeasible_samples),
                            "{}: worst row, sample, infeasible samples",
                            at()
                        );
                        // The 161 rows' groups to rounding; the path groups (finite
                        // differences of IVK speeds) to the lanes' path tolerance.
                        let mut e: f64 = if r.worst_row < ROWS {
                            (v.g_max - r.g_max).abs()
                        } else {
                            0.0
                        };
                        for (a, b) in v.group_max[..GROUPS].iter().zip(&r.group_max) {
                            if a != b {
                                e = e.max((a - b).abs());
                            }
                        }
                        worse(&mut worst_v, e, at);
                        let mut ep: f64 = if r.worst_row >= ROWS {
                            (v.g_max - r.g_max).abs()
                        } else {
                            0.0
                        };
                        for (a, b) in v.group_max[GROUPS..].iter().zip(&r.group_max[GROUPS..]) {
                            if a != b {
                                ep = ep.max((a - b).abs());
                            }
                        }
                        worse(&mut worst_p, ep, at);
                        let ec = if v.cost == r.cost {
                            0.0
                        } else {
                            (v.cost - r.cost).abs() / r.cost.abs()
                        };
                        if r.feasible() {
                            worse(&mut worst_c, ec, at);
                        } else {
                            worse(&mut worst_ci, ec, at);
                        }
                        if !same(v, &r) {
                            decided_by_lanes += 1;
                        }
                        feasible += usize::from(r.feasible());
                        cells_n += 1;
                    }
                }
            }
        }
    }
    eprintln!(
        "full summaries in lanes: {cells_n} cells ({feasible} feasible), {decided_by_lanes} differ from the reference \
         at rounding; worst value difference {:e} at {}, worst relative cost difference {:e} at {} (feasible cells), \
         {:e} at {} (infeasible cells, whose arms reach near-singular poses: mu1 amplifies the rounding)",
        worst_v.0, worst_v.1, worst_c.0, worst_c.1, worst_ci.0, worst_ci.1
    );
    eprintln!("path groups: worst difference {:e} at {}", worst_p.0, worst_p.1);
    assert!(worst_v.0 <= 1e-12, "values: {worst_v:?}");
    assert!(worst_p.0 <= simd::PATH_TOLERANCE, "path rows: {worst_p:?}");
    assert!(worst_c.0 <= 1e-12, "cost of feasible cells: {worst_c:?}");
    assert!(worst_ci.0 <= 1e-6, "cost of infeasible cells: {worst_ci:?}");
    assert!(
        feasible > 0 && decided_by_lanes > 0,
        "the check must include feasible cells decided by the lanes"
    );
}

#[test]
fn adaptive_exploration_finds_the_dense_grid_best_cell_with_fewer_evaluations() {
    use raffaello::explore::adaptive::{best_feasible, explore_adaptive, AdaptiveSettings};
    use raffaello::explore::{Backend, Engine};
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let grid = Grid::new(72, 3, 33, 0.02).unwrap();
    let all = legs(Body::Itokawa);
    // Leg 2.2 (a feasible domain of a few per cent) and 1.2 (none at 1/2000).
    for id in ["2.2", "1.2"] {
        let (_, ev, d) = all.iter().find(|(i, _, _)| i == id).unwrap();
        let samples = downsample_indices(d.len(), Some(16));
        let dense = engine.evaluate(ev, d, &grid.points(), &samples, &|_| {}).unwrap();
        let a = explore_adaptive(&mut engine, ev, d, grid, &samples, &AdaptiveSettings::default()).unwrap();
        let fd = dense.iter().filter(|c| c.feasible()).count() as f64 / dense.len() as f64;
        let wrong = dense
            .iter()
            .zip(&a.feasible)
            .filter(|(c, f)| c.feasible() != **f)
            .count();
        eprintln!(
            "leg {id}: dense {} evaluations, fraction {fd:.4}; adaptive {} evaluations {:?}, fraction {:.4}, {wrong} cells misclassified",
            dense.len(),
            a.evaluations(),
            a.evaluations_per_level,
            a.feasible_fraction()
        );
        assert_eq!(
            a.best(),
            best_feasible(dense.iter().copied().enumerate()),
            "leg {id}: best cell"
        );
        assert!((a.feasible_fraction() - fd).abs() <= 0.005, "leg {id}: fraction");
        assert!(
            a.evaluations() * 2 < dense.len(),
            "leg {id}: {} evaluations",
            a.evaluations()
        );
        // Every evaluated cell is the dense grid's cell.
        for (c, s) in a.cells.iter().enumerate() {
            if let Some(s) = s {
                assert_eq!(s, &dense[c]);
            }
        }
    }
    // Degenerate grids: one cell, one axis.
    let (_, ev, d) = &all[0];
    let samples = downsample_indices(d.len(), Some(8));
    for g in [
        Grid::new(1, 1, 1, 0.0).unwrap(),
        Grid::new(5, 1, 1, 0.0).unwrap(),
        Grid::new(3, 2, 2, 0.01).unwrap(),
    ] {
        let a = explore_adaptive(&mut engine, ev, d, g, &samples, &AdaptiveSettings::default()).unwrap();
        assert_eq!(a.feasible.len(), g.cells());
        assert_eq!(
            a.evaluations(),
            g.cells(),
            "{g:?}: every cell of a grid this small is a node"
        );
    }
}

#[test]
fn path_free_rows_need_no_path() {
    // The verdict-only pre-check (`verdict::path_free_violation`) evaluates rows 48–160 at
    // principal joint angles, sample by sample. They must be the rows of the continuous path
    // (any wrist branch, any 2 pi multiple) to rounding, and it must report the first of them
    // above the tolerance.
    use raffaello::constraints::GROUP_RANGES;
    use raffaello::verdict::{evaluate, path_free_violation, BranchChoice, PRECHECK_TOLERANCE};
    let slack = 1e-9;
    let (mut found, mut clear, mut flipped) = (0, 0, 0);
    for body in [Body::Itokawa, Body::Bennu] {
        for (id, ev, d) in legs(body) {
            let grid = Grid::new(6, 3, 4, 0.01).unwrap();
            for x in grid.points() {
                let samples = downsample_indices(d.len(), Some(20));
                let pe = evaluate(&ev, &d, x, Some(&samples), BranchChoice::Best);
                flipped += pe.branch.iter().filter(|b| b.flip || b.k4 != 0 || b.k6 != 0).count();
                for (i, reserved) in pe.rows.iter().enumerate() {
                    // The sample's rows without the between-samples reserve (the pre-check
                    // judges a sample alone: a violation there is one with the reserve too).
                    let mut plain = *reserved;
                    for (g, (a, b)) in GROUP_RANGES.iter().enumerate() {
                        for v in &mut plain[*a..*b] {
                            *v -= pe.reserve[i][g];
                        }
                    }
                    let rows = &plain;
                    let free = &rows[GROUP_RANGES[2].0..];
                    let first = free.iter().position(|v| v.is_finite() && *v > PRECHECK_TOLERANCE);
                    match path_free_violation(&ev, &d, &pe.samples, &pe.scene, i) {
                        Some((v, row)) => {
                            let r = rows[row];
                            assert!(
                                (r - v).abs() <= slack && r > 0.0,
                                "{body:?} leg {id} x {x:?} sample {i}: row {row} pre-check {v} vs path {r}"
                            );
                            let earlier = &rows[GROUP_RANGES[2].0..row];
                            assert!(
                                earlier.iter().all(|v| v.is_nan() || *v <= PRECHECK_TOLERANCE + slack),
                                "{body:?} leg {id} x {x:?} sample {i}: an earlier row was missed"
                            );
                            found += 1;
                        }
                        None => {
                            assert!(
                                first.is_none_or(|r| free[r] <= PRECHECK_TOLERANCE + slack),
                                "{body:?} leg {id} x {x:?} sample {i}: row {:?} violated on the path, missed",
                                first.map(|r| r + GROUP_RANGES[2].0)
                            );
                            clear += 1;
                        }
                    }
                }
            }
        }
    }
    eprintln!("pre-check: {found} samples with a path-free violation, {clear} without; {flipped} paths off the principal start");
    assert!(
        found > 0 && clear > 0 && flipped > 0,
        "both outcomes and flipped starts must occur"
    );
}

#[test]
fn choices_from_the_classification_equal_those_from_the_full_summaries() {
    // `Engine::summaries_for_choice` (the verdict first, a full evaluation only when fewer
    // than `n` cells are feasible) must lead to the same seeds and the same "feasible by cost,
    // then least violation" picks as the full summaries, on legs with and without a domain.
    use raffaello::explore::{exact_seeds, seeds, Backend, Engine};
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    use raffaello::explore::best_first as order;
    let grid = Grid::new(24, 1, 11, 0.0).unwrap();
    let cells = grid.points();
    let (mut with_domain, mut without) = (0, 0);
    for body in [Body::Itokawa, Body::Bennu] {
        for (id, ev, d) in legs(body) {
            let samples = downsample_indices(d.len(), Some(16));
            let full = fast::exact(&ev, &d, &cells, &samples);
            for n in [1, 3] {
                let chosen = engine.summaries_for_choice(&ev, &d, &cells, &samples, n).unwrap();
                let mut from_choice = seeds(&grid, &chosen, 4);
                exact_seeds(&ev, &d, &samples, &mut from_choice);
                assert_eq!(from_choice, seeds(&grid, &full, 4), "{body:?} leg {id}: seeds");
                assert_eq!(order(&chosen, n), order(&full, n), "{body:?} leg {id}: the {n} picks");
                let pick = order(&full, n);
                for c in pick {
                    // The classification's summaries are the reference's to rounding (the lane
                    // walk); a full evaluation's are the reference's.
                    assert!(
                        close(&chosen[c], &full[c]),
                        "{body:?} leg {id}: picked cell {c}: {:?} vs {:?}",
                        chosen[c],
                        full[c]
                    );
                }
            }
            if full.iter().any(|c| c.feasible()) {
                with_domain += 1;
            } else {
                without += 1;
            }
        }
    }
    assert!(
        with_domain > 0 && without > 0,
        "{with_domain} legs with a domain, {without} without"
    );
}

#[test]
fn the_bounded_search_picks_what_full_summaries_pick() {
    // `Engine::best_cells` evaluates infeasible cells in full only until their classification's
    // violated row (a lower bound) rules the rest out; its picks must be `best_first` of the full
    // summaries, at 1/2000 and at 1/669 (where almost nothing is feasible: the bound does the work).
    use raffaello::explore::{best_first, Backend, Engine};
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let grid = Grid::new(24, 1, 7, 0.0).unwrap();
    let cells = grid.points();
    let (mut bounded, mut total) = (0, 0);
    for scale in [1.0 / 2000.0, 1.0 / 669.0] {
        for body in [Body::Itokawa, Body::Bennu] {
            for (id, ev, d) in legs_at(body, scale) {
                let samples = downsample_indices(d.len(), Some(16));
                let full = fast::exact(&ev, &d, &cells, &samples);
                for n in [1, 3, 10] {
                    let b = engine.best_cells(&ev, &d, &cells, &samples, n).unwrap();
                    let what = format!("{body:?} leg {id} at 1/{:.0}, n = {n}", 1.0 / scale);
                    assert_eq!(b.picks, best_first(&full, n), "{what}: picks");
                    for (c, (v, f)) in b.verdicts.iter().zip(&full).enumerate() {
                        assert_eq!(v.feasible(), f.feasible(), "{what}: cell {c} verdict");
                    }
                    for &c in &b.picks {
                        assert_eq!(b.verdicts[c], full[c], "{what}: picked cell {c} summary");
                    }
                    if !full.iter().any(|c| c.feasible()) {
                        bounded += b.full_evaluations;
                        total += cells.len();
                    }
                }
            }
        }
    }
    eprintln!("bounded search: {bounded} of {total} cells evaluated in full where none is feasible");
    assert!(
        total > 0 && bounded < total,
        "the bound must save work: {bounded} of {total}"
    );
}

#[test]
fn lanes_decide_most_cells_themselves() {
    // The parity test above would pass with a lane walk that left every cell to the scalar
    // reference: here the packs of `simd::classify_pack` are called directly on domain-rich
    // legs, every decided cell must carry the reference's verdict, and the lanes must decide
    // almost every cell themselves.
    use raffaello::explore::simd::{classify_pack, Outcome};
    use raffaello::lanes::LANES;
    use raffaello::mapping::LegX;
    use raffaello::verdict::{free_rotations, scenes};
    let (mut decided, mut scalar, mut feasible) = (0, 0, 0);
    for (body, want) in [(Body::Itokawa, "6.2"), (Body::Bennu, "4.2")] {
        let all = legs(body);
        let (_, ev, d) = all.iter().find(|(i, _, _)| i == want).unwrap();
        let samples = downsample_indices(d.len(), Some(30));
        let grid = Grid::new(12, 1, 17, 0.0).unwrap();
        let cells = grid.points();
        let scene_of = |x: [f64; 3]| {
            let lx = LegX::new(ev.facility(), x);
            let bs = free_rotations(d, &lx, &samples);
            scenes(ev, d, &lx, &bs, &samples)
        };
        // Packs along x3 at fixed x1 (the explorer's groups).
        for i1 in 0..12 {
            let column: Vec<[f64; 3]> = cells.iter().copied().filter(|x| x[0] == cells[i1][0]).collect();
            for pack in column.chunks(LANES) {
                let sc: Vec<_> = pack.iter().map(|&x| scene_of(x)).collect();
                let refs: Vec<&[_]> = sc.iter().map(|s| s.as_slice()).collect();
                for (x, o) in pack.iter().zip(classify_pack(ev, d, &samples, &refs)) {
                    let r = summarize(ev, d, *x, Some(&samples));
                    match o {
                        Outcome::Decided(s) => {
                            assert_eq!(
                                s.feasible(),
                                r.feasible(),
                                "{body:?} leg {want} x {x:?}: {s:?} vs {r:?}"
                            );
                            decided += 1;
                            feasible += usize::from(s.feasible());
                        }
                        Outcome::Scalar => scalar += 1,
                    }
                }
            }
        }
    }
    eprintln!("lanes: {decided} cells decided ({feasible} feasible), {scalar} left to the reference");
    assert!(feasible > 20, "feasible cells must be among them");
    assert!(
        decided >= 9 * (decided + scalar) / 10,
        "{decided} decided, {scalar} left"
    );
}

#[test]
fn cells_the_lanes_cannot_decide_are_walked_by_the_reference() {
    // A lamp of zero length is a degenerate capsule, which the lanes leave to the scalar
    // reference (its segment distance has its own branch there): every cell goes through the
    // `Outcome::Scalar` path, and the result must be the scalar walk's bit for bit.
    use raffaello::explore::simd::{classify_pack, Outcome};
    let mut fac = Facility::default();
    fac.lamp.length = 0.0;
    let all = legs_on(Body::Itokawa, 1.0 / 2000.0, &fac);
    let (_, ev, d) = all.iter().find(|(i, _, _)| i == "6.2").unwrap();
    let (ev, d) = (ev.clone(), d.clone());
    let samples = downsample_indices(d.len(), Some(20));
    let cells = Grid::new(12, 1, 9, 0.0).unwrap().points();
    let lanes = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Verdict, Walk::Lanes);
    let scalar = fast::evaluate_with(&ev, &d, &cells, &samples, Reduction::Verdict, Walk::Scalar);
    let feasible = scalar.iter().filter(|s| s.feasible()).count();
    assert!(feasible > 0, "the check must include feasible cells");
    for (c, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
        assert!(same(a, b), "cell {c}: lanes {a:?} vs scalar {b:?}");
    }
    // And the packs say so.
    use raffaello::mapping::LegX;
    use raffaello::verdict::{free_rotations, scenes};
    let sc: Vec<_> = cells[..4]
        .iter()
        .map(|&x| {
            let lx = LegX::new(ev.facility(), x);
            scenes(&ev, &d, &lx, &free_rotations(&d, &lx, &samples), &samples)
        })
        .collect();
    let refs: Vec<&[_]> = sc.iter().map(|s| s.as_slice()).collect();
    assert!(classify_pack(&ev, &d, &samples, &refs)
        .iter()
        .all(|o| *o == Outcome::Scalar));
    eprintln!(
        "degenerate lamp: {} cells, {feasible} feasible, every one walked by the reference",
        cells.len()
    );
}

#[test]
fn a_cell_summary_in_lanes_does_not_depend_on_its_pack() {
    // Full summaries pack cells of different (x1, x2) groups into one lane walk. Shifting the
    // cell list by one, two and three cells moves every cell to another lane and beside other
    // cells (and groups): each summary must stay the same, bit for bit.
    let (id, ev, d) = legs(Body::Bennu).swap_remove(3);
    let cells = Grid::new(6, 2, 5, 0.01).unwrap().points();
    let samples = downsample_indices(d.len(), Some(20));
    let whole = fast::evaluate(&ev, &d, &cells, &samples, Reduction::Full);
    for shift in 1..4 {
        let part = fast::evaluate(&ev, &d, &cells[shift..], &samples, Reduction::Full);
        for (c, (a, b)) in part.iter().zip(&whole[shift..]).enumerate() {
            assert!(
                same(a, b),
                "leg {id}, shift {shift}, cell {}: {a:?} vs {b:?}",
                c + shift
            );
        }
    }
}
