//! GPU explorer (f32 WGSL) against the f64 CPU reference `verdict::summarize`.
//!
//! Without an adapter the tests print "skipped: no adapter" and pass, unless
//! `RAFFAELLO_REQUIRE_ADAPTER=1`, which makes them fail.
//!
//! Tolerances (f32 against f64, stated once here):
//! - classification: every cell with `|g_max| >= CLASS_BAND` is feasible on both or on neither;
//! - `g_max` and every group maximum: `|gpu - cpu| <= ABS_TOL + REL_TOL |cpu|` where the CPU value
//!   is finite and moderate (`|cpu| <= MODERATE`; joint speeds near singularities are not);
//! - cost: relative difference `<= COST_RTOL` where the CPU cost is moderate (`<= MODERATE_COST`).
//!
//! Joint speeds (and so `g_max`) are compared only on cells where no sample is out of reach
//! (CPU reach group <= 0). At and near an out-of-reach sample the arm is evaluated at (or close
//! to) the stretched/folded configuration, where the IVK arm determinant vanishes: the reference
//! regularises it (`kinematics::IVK_EPS_ARM` = 1e-6 m^3) and the shader uses its closed form, and
//! in f32 the ill-conditioned joint speeds there differ by up to a few per cent (measured 1–4 %
//! on out-of-reach cells). Those speeds have no physical meaning; every other group is compared
//! on every cell.

use raffaello::constraints::{CellSummary, Evaluator, GROUPS, GROUP_NAMES};
use raffaello::explore::gpu::GpuExplorer;
use raffaello::explore::BackendKind;
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::segment;
use raffaello::mission::SegmentConfig;
use raffaello::verdict::summarize;

const CLASS_BAND: f64 = 1e-3;
const ABS_TOL: f64 = 2e-3;
const REL_TOL: f64 = 1e-3;
const MODERATE: f64 = 50.0;
const COST_RTOL: f64 = 1e-3;
const MODERATE_COST: f64 = 1e3;
/// Group indices (constraints::GROUP_NAMES).
const JOINT_SPEED: usize = 1;
const REACH: usize = 2;

fn explorer() -> Option<GpuExplorer> {
    let required = std::env::var("RAFFAELLO_REQUIRE_ADAPTER")
        .map(|v| v == "1")
        .unwrap_or(false);
    match GpuExplorer::new(false) {
        Ok(Some(g)) => {
            let i = g.info();
            println!(
                "adapter: {} ({}, {}, software: {})",
                i.name, i.backend, i.device_type, i.software
            );
            Some(g)
        }
        Ok(None) => {
            assert!(!required, "RAFFAELLO_REQUIRE_ADAPTER=1 but no wgpu adapter was found");
            println!("skipped: no adapter");
            None
        }
        Err(e) => {
            assert!(!required, "RAFFAELLO_REQUIRE_ADAPTER=1 but the adapter failed: {e}");
            println!("skipped: no adapter ({e})");
            None
        }
    }
}

/// xorshift64*, uniform in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn cell(&mut self) -> [f64; 3] {
        let pi = std::f64::consts::PI;
        [
            -pi + 2.0 * pi * self.next(),
            -0.02 + 0.04 * self.next(),
            0.2 + 0.8 * self.next(),
        ]
    }
}

struct Case {
    ev: Evaluator,
    d: LegData,
    label: String,
}

/// The demo legs at `scale` (first leg and the first leg of the other hemisphere).
fn cases(scale: f64) -> Vec<Case> {
    cases_in(Facility::default(), scale)
}

/// [`cases`] in the cell `fac`.
fn cases_in(mut fac: Facility, scale: f64) -> Vec<Case> {
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    // The shader evaluates the thesis' 161 rows at the samples: its parity is held against the
    // reference with `[motion] path_rows = false`; the engine that judges the path rows on the
    // CPU for the shader's feasible cells is tested in `gpu_engine_judges_the_path_rows_on_the_cpu`.
    fac.motion.path_rows = false;
    let arm = fac.robot1.arm.clone();
    let mut picked = vec![&legs[0]];
    if let Some(l) = legs.iter().find(|l| l.hemisphere != legs[0].hemisphere) {
        picked.push(l);
    }
    picked
        .into_iter()
        .map(|leg| {
            let h = leg.hemisphere;
            Case {
                ev: Evaluator::new(&fac, scale, h),
                d: LegData::new(leg.samples(&m), &fac, h),
                label: format!(
                    "{arm} 1/{:.0} leg {} ({}, {} samples)",
                    1.0 / scale,
                    leg.id,
                    leg.hemisphere,
                    leg.len()
                ),
            }
        })
        .collect()
}

/// Worst difference of one quantity and where it occurred.
#[derive(Default)]
struct Worst {
    diff: f64,
    cell: usize,
    gpu: f64,
    cpu: f64,
    compared: usize,
}

impl Worst {
    fn see(&mut self, c: usize, gpu: f64, cpu: f64, d: f64) {
        self.compared += 1;
        if d > self.diff || self.compared == 1 {
            *self = Worst {
                diff: d,
                cell: c,
                gpu,
                cpu,
                compared: self.compared,
            };
        }
    }
}

/// Compare and print; returns the failures.
fn compare(label: &str, cells: &[[f64; 3]], gpu: &[CellSummary], cpu: &[CellSummary]) -> Vec<String> {
    assert_eq!(gpu.len(), cpu.len());
    let mut fails = Vec::new();
    let mut g_max = Worst::default();
    let mut groups: Vec<Worst> = (0..GROUPS).map(|_| Worst::default()).collect();
    let mut cost = Worst::default();
    let mut misclassified_in_band = 0;
    let (mut same_row, mut same_sample, mut inf_diff) = (0, 0, 0u32);
    let moderate = |v: f64| v.is_finite() && v.abs() <= MODERATE;
    let tol = |v: f64| ABS_TOL + REL_TOL * v.abs();
    let mut ivk_defined = 0;
    for (c, (g, r)) in gpu.iter().zip(cpu).enumerate() {
        // No out-of-reach sample: joint speeds are well conditioned (module doc).
        let speeds = r.group_max[REACH] <= 0.0;
        ivk_defined += speeds as usize;
        if g.feasible() != r.feasible() {
            if r.g_max.abs() >= CLASS_BAND {
                fails.push(format!(
                    "{label}: cell {c} x={:?} classified differently: gpu g_max {} cpu {}",
                    cells[c], g.g_max, r.g_max
                ));
            } else {
                misclassified_in_band += 1;
            }
        }
        // The shader's worst is over the 161 rows (the path rows are the CPU's, judged for the
        // shader's feasible cells by the engine): against the reference's worst over the same.
        let r_g_max = r.group_max[..GROUPS].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if speeds && moderate(r_g_max) {
            let d = (g.g_max - r_g_max).abs();
            g_max.see(c, g.g_max, r_g_max, d);
            if d.is_nan() || d > tol(r_g_max) {
                fails.push(format!(
                    "{label}: cell {c} x={:?} g_max gpu {} cpu {}",
                    cells[c], g.g_max, r_g_max
                ));
            }
        }
        for k in 0..GROUPS {
            if moderate(r.group_max[k]) && (speeds || k != JOINT_SPEED) {
                let d = (g.group_max[k] - r.group_max[k]).abs();
                groups[k].see(c, g.group_max[k], r.group_max[k], d);
                if d.is_nan() || d > tol(r.group_max[k]) {
                    fails.push(format!(
                        "{label}: cell {c} x={:?} {} gpu {} cpu {}",
                        cells[c], GROUP_NAMES[k], g.group_max[k], r.group_max[k]
                    ));
                }
            }
        }
        if r.cost.is_finite() && r.cost <= MODERATE_COST {
            let d = (g.cost - r.cost).abs() / r.cost.abs().max(1.0);
            cost.see(c, g.cost, r.cost, d);
            if d.is_nan() || d > COST_RTOL {
                fails.push(format!(
                    "{label}: cell {c} x={:?} cost gpu {} cpu {}",
                    cells[c], g.cost, r.cost
                ));
            }
        }
        same_row += (g.worst_row == r.worst_row) as usize;
        same_sample += (g.worst_sample == r.worst_sample) as usize;
        inf_diff = inf_diff.max(g.infeasible_samples.abs_diff(r.infeasible_samples));
    }
    let n = cpu.len();
    let feasible = cpu.iter().filter(|c| c.feasible()).count();
    println!(
        "{label}: {n} cells, {feasible} feasible (cpu), {ivk_defined} with every sample in reach; \
         {misclassified_in_band} classified differently inside |g_max| < {CLASS_BAND}"
    );
    let show = |name: &str, w: &Worst, unit: &str| {
        println!(
            "  worst {name:<12} diff {:.3e}{unit} at cell {} x={:?} (gpu {:.7e}, cpu {:.7e}; {} compared)",
            w.diff,
            w.cell,
            cells.get(w.cell).copied().unwrap_or_default(),
            w.gpu,
            w.cpu,
            w.compared
        );
    };
    show("g_max", &g_max, "");
    for k in 0..GROUPS {
        show(GROUP_NAMES[k], &groups[k], "");
    }
    show("cost", &cost, " (rel)");
    println!(
        "  worst row equal in {same_row}/{n}, worst sample equal in {same_sample}/{n}, max |infeasible_samples diff| {inf_diff}"
    );
    fails
}

/// Up to `max` cells of a coarse x2 = 0 scan (48 x 9) where every sample is in reach, nearest
/// to the feasibility boundary first, so that joint speeds and the classification are tested
/// where they matter.
fn reachable_cells(case: &Case, max: usize) -> Vec<[f64; 3]> {
    let pi = std::f64::consts::PI;
    let sub: Vec<usize> = (0..case.d.len()).step_by(4).collect();
    let mut found: Vec<(f64, [f64; 3])> = Vec::new();
    for i1 in 0..48 {
        for i3 in 0..9 {
            let x = [-pi + 2.0 * pi * (i1 as f64 + 0.5) / 48.0, 0.0, 0.2 + 0.1 * i3 as f64];
            let s = summarize(&case.ev, &case.d, x, Some(&sub));
            if s.group_max[REACH] <= 0.0 {
                found.push((s.g_max.abs(), x));
            }
        }
    }
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    found.into_iter().take(max).map(|(_, x)| x).collect()
}

fn parity(scale: f64, n_cells: usize, seed: u64) {
    parity_in(Facility::default(), scale, n_cells, seed)
}

fn parity_in(fac: Facility, scale: f64, n_cells: usize, seed: u64) {
    let Some(mut gpu) = explorer() else { return };
    let mut rng = Rng(seed);
    let mut fails = Vec::new();
    for case in cases_in(fac, scale) {
        let mut cells: Vec<[f64; 3]> = (0..n_cells).map(|_| rng.cell()).collect();
        cells.extend(reachable_cells(&case, 64));
        // Every sample of the leg (walked in slices of `GpuExplorer::slice_samples` on
        // software adapters).
        let all: Vec<usize> = (0..case.d.len()).collect();
        println!(
            "{}: all {} samples, {} per dispatch",
            case.label,
            all.len(),
            gpu.slice_samples().min(all.len())
        );
        let t = std::time::Instant::now();
        let g = gpu.evaluate(&case.ev, &case.d, &cells, &all).expect("gpu evaluate");
        let tg = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let c: Vec<CellSummary> = cells
            .iter()
            .map(|x| summarize(&case.ev, &case.d, *x, Some(&all)))
            .collect();
        let tc = t.elapsed().as_secs_f64();
        println!("{}: gpu {tg:.2} s, cpu (1 thread) {tc:.2} s", case.label);
        fails.extend(compare(&case.label, &cells, &g, &c));
    }
    for f in fails.iter().take(20) {
        println!("FAIL {f}");
    }
    assert!(fails.is_empty(), "{} parity failures (first above)", fails.len());
}

#[test]
fn gpu_matches_cpu_reference_at_1_2000() {
    parity(1.0 / 2000.0, 192, 0x5eed_2000);
}

#[test]
fn gpu_matches_cpu_reference_at_1_669() {
    parity(1.0 / 669.0, 192, 0x5eed_0669);
}

/// The second built-in cell: two KUKA KR 16-2, whose upper arm lies along link 2 x (the
/// kernel's `a2x` term) and whose joint 1 turns about -z.
#[test]
fn gpu_matches_cpu_reference_in_the_kuka_cell() {
    parity_in(
        raffaello::facility::cells::kuka_kr16_pair(),
        1.0 / 2000.0,
        128,
        0x5eed_0016,
    );
}

/// Downsampled subsets, chunked dispatches and an empty subset give what the reference gives.
#[test]
fn gpu_subsets_and_chunks() {
    let Some(mut gpu) = explorer() else { return };
    let case = cases(1.0 / 2000.0).remove(0);
    let mut rng = Rng(7);
    let cells: Vec<[f64; 3]> = (0..37).map(|_| rng.cell()).collect();
    let n = case.d.len();
    let subset: Vec<usize> = (0..n).step_by(5).chain([n - 1]).collect();
    let whole = gpu.evaluate(&case.ev, &case.d, &cells, &subset).unwrap();
    let cpu: Vec<CellSummary> = cells
        .iter()
        .map(|x| summarize(&case.ev, &case.d, *x, Some(&subset)))
        .collect();
    let fails = compare(
        &format!("{} subset of {}", case.label, subset.len()),
        &cells,
        &whole,
        &cpu,
    );
    assert!(fails.is_empty(), "{fails:#?}");
    for (g, c) in whole.iter().zip(&cpu) {
        assert!(
            subset.contains(&g.worst_sample),
            "worst sample {} not in the subset",
            g.worst_sample
        );
        assert_eq!(g.worst_row < 161, c.worst_row < 161);
    }
    gpu.limit_chunk_cells(5);
    let chunked = gpu.evaluate(&case.ev, &case.d, &cells, &subset).unwrap();
    // Bit for bit (the path groups, which the shader does not judge, are NaN in both).
    let bits = |v: &[CellSummary]| -> Vec<(Vec<u64>, u64, usize, usize, u32, u64)> {
        v.iter()
            .map(|c| {
                let g = c.group_max.iter().map(|x| x.to_bits()).collect();
                (
                    g,
                    c.g_max.to_bits(),
                    c.worst_row,
                    c.worst_sample,
                    c.infeasible_samples,
                    c.cost.to_bits(),
                )
            })
            .collect()
    };
    assert_eq!(bits(&chunked), bits(&whole), "chunked dispatch differs");
    let none = gpu.evaluate(&case.ev, &case.d, &cells, &[]).unwrap();
    let none_cpu = summarize(&case.ev, &case.d, cells[0], Some(&[]));
    assert_eq!(none[0], none_cpu);
    assert!(gpu.evaluate(&case.ev, &case.d, &cells, &[n]).is_err());
    assert!(gpu.evaluate(&case.ev, &case.d, &[], &subset).unwrap().is_empty());
}

/// The walk split into slices (one dispatch per slice, the state carried in a storage buffer)
/// gives bit for bit what fewer, longer slices give: slices of 7 and 64 samples (and one slice
/// per pass on hardware) over the demo leg closest to 200 samples, debug rows included.
#[test]
fn gpu_slices_give_the_same_bits_as_longer_slices() {
    let Some(mut gpu) = explorer() else { return };
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    let leg = legs
        .iter()
        .min_by_key(|l| (l.len() as i64 - 200).abs())
        .expect("demo legs");
    let fac = Facility::default();
    let h = leg.hemisphere;
    let ev = Evaluator::new(&fac, 1.0 / 2000.0, h);
    let d = LegData::new(leg.samples(&m), &fac, h);
    let mut rng = Rng(0x511ce);
    let cells: Vec<[f64; 3]> = (0..70).map(|_| rng.cell()).collect();
    let all: Vec<usize> = (0..d.len()).collect();
    let pos = all.len() - 2;
    let adapter_slice = gpu.slice_samples();
    let (long, long_rows) = gpu.evaluate_raw(&ev, &d, &cells, &all, Some(pos)).unwrap();
    for s in [64, 7] {
        gpu.limit_slice_samples(s);
        let (short, short_rows) = gpu.evaluate_raw(&ev, &d, &cells, &all, Some(pos)).unwrap();
        println!(
            "leg {} ({} samples): slices of {} vs {}: {} cells",
            leg.id,
            d.len(),
            s,
            adapter_slice.min(d.len()),
            cells.len()
        );
        assert_eq!(short, long, "slices of {s} differ");
        let same_rows = short_rows
            .iter()
            .zip(&long_rows)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same_rows, "debug rows differ with slices of {s}");
    }
}

/// `auto`'s probe: both engines through `Engine::evaluate` on the probe batch agree within the
/// parity tolerance (so the choice changes no verdict), the figures are reported, and an `auto`
/// engine keeps them.
#[test]
fn auto_probe_engines_agree_and_report_what_they_measured() {
    use raffaello::explore::{probe, probe_batch, Backend, Engine};
    let Some(g) = explorer() else { return };
    let batch = probe_batch();
    let mut cpu = Engine::Cpu;
    let mut gpu = Engine::Gpu(Box::new(g));
    let t = std::time::Instant::now();
    let r = probe(&mut cpu, Some(&mut gpu), &batch).expect("probe");
    let secs = t.elapsed().as_secs_f64();
    let (p, c, gs) = (r.probe, r.cpu, r.gpu.expect("gpu summaries"));
    println!(
        "probe: {p} ({} cells x {} samples, {secs:.3} s, max |g_max diff| {:?})",
        p.cells, p.samples, p.max_g_diff
    );
    // The GPU engine's cells the shader found feasible are the CPU's summaries (the engine
    // judges the path rows there); the others carry the shader's 161 rows without the
    // between-samples reserve, and the two engines classify alike outside the f32 band.
    for (i, (g, cc)) in gs.iter().zip(&c).enumerate() {
        if g.group_max[raffaello::constraints::GROUPS..]
            .iter()
            .all(|v| v.is_finite())
        {
            assert_eq!(g, cc, "probe cell {i}: judged on the CPU");
        } else if cc.g_max.abs() >= CLASS_BAND {
            assert!(
                !g.feasible() && !cc.feasible(),
                "probe cell {i}: classified differently"
            );
        }
    }
    assert_eq!(p.misclassified, Some(0));
    assert!(p.cpu_per_s > 0.0 && p.gpu_per_s.unwrap() > 0.0);
    let faster = p.gpu_per_s.unwrap() > raffaello::explore::PROBE_MARGIN * p.cpu_per_s;
    assert_eq!(p.chosen, if faster { BackendKind::Gpu } else { BackendKind::Cpu });
    let auto = Engine::new(Backend::Auto).expect("auto");
    let info = auto.info();
    let ap = info.probe.clone().expect("auto reports its probe");
    println!("auto: {info} (probe {:.3} s in all)", ap.seconds);
    assert_eq!(info.kind, ap.chosen);
    assert!(info.to_string().contains("auto: gpu"), "{info}");
    assert!(Engine::Cpu.info().probe.is_none());
}

/// The streaming evaluation hands over every cell once, in order, in chunks of the requested
/// size, with what `Engine::evaluate` gives for the same points.
#[test]
fn streaming_grid_evaluation_equals_the_whole() {
    use raffaello::explore::{Engine, Grid};
    let case = cases(1.0 / 2000.0).remove(0);
    let grid = Grid::new(9, 2, 5, 0.01).unwrap();
    let samples = raffaello::explore::downsample_indices(case.d.len(), Some(12));
    let mut engines = vec![("cpu", Engine::Cpu)];
    if let Some(g) = explorer() {
        engines.push(("gpu", Engine::Gpu(Box::new(g))));
    }
    for (name, mut e) in engines {
        let whole = e
            .evaluate(&case.ev, &case.d, &grid.points(), &samples, &|_| {})
            .unwrap();
        let mut got = Vec::new();
        let mut sizes = Vec::new();
        let job = raffaello::explore::GridRequest {
            ev: &case.ev,
            d: &case.d,
            grid: &grid,
            samples: &samples,
            chunk: 37,
        };
        e.evaluate_grid(job, |c| {
            assert_eq!(c.first, got.len());
            assert_eq!(c.points, &grid.points_in(c.first..c.first + c.cells.len())[..]);
            sizes.push(c.cells.len());
            got.extend_from_slice(c.cells);
            Ok::<(), raffaello::explore::ExploreError>(())
        })
        .unwrap();
        assert_eq!(sizes, vec![37, 37, 16], "{name}");
        // Bit for bit (a path group the shader did not judge is NaN in both).
        let bits = |v: &[CellSummary]| -> Vec<Vec<u64>> {
            v.iter()
                .map(|c| {
                    let mut b: Vec<u64> = c.group_max.iter().map(|x| x.to_bits()).collect();
                    b.extend([c.g_max.to_bits(), c.worst_row as u64, c.worst_sample as u64]);
                    b.extend([c.infeasible_samples as u64, c.cost.to_bits()]);
                    b
                })
                .collect()
        };
        assert_eq!(bits(&got), bits(&whole), "{name}: streamed summaries differ");
    }
}

/// `explore` reduces the grid as it streams (`explore::stream::GridReducer`): its seeds, feasible
/// count and kept slices are those of the whole grid evaluated at once, on a leg with a large
/// feasible domain (basins) and on one with none (violation minima); its row sink gets every
/// cell, in order.
#[test]
fn explore_keeps_what_the_whole_grid_gives() {
    use raffaello::explore::{explore, seeds, CellBrief, Engine, ExploreError, Grid, EXPLORE_SEEDS};
    let m = demo(Body::Itokawa).mission;
    let fac = Facility::default();
    let grid = Grid::new(24, 5, 9, 0.02).unwrap();
    let mut kinds = Vec::new();
    for id in ["6.2", "1.2"] {
        let leg = segment(&m, &SegmentConfig::default())
            .into_iter()
            .find(|l| l.id == id)
            .unwrap();
        let h = leg.hemisphere;
        let ev = Evaluator::new(&fac, 1.0 / 2000.0, h);
        let d = LegData::new(leg.samples(&m), &fac, h);
        let samples = raffaello::explore::downsample_indices(d.len(), Some(12));
        let whole = Engine::Cpu
            .evaluate(&ev, &d, &grid.points(), &samples, &|_| {})
            .unwrap();
        let mut rows = Vec::new();
        let req = raffaello::explore::ExploreRequest {
            ev: &ev,
            d: &d,
            grid,
            downsample: Some(12),
        };
        let ex = explore(&mut Engine::Cpu, req, &|_| {}, |x, c| {
            rows.push((*x, *c));
            Ok::<(), ExploreError>(())
        })
        .unwrap();
        assert_eq!(rows.len(), grid.cells());
        for (c, (x, s)) in rows.iter().enumerate() {
            assert_eq!((*x, s), (grid.point(c), &whole[c]), "leg {id} cell {c}");
        }
        let want = seeds(&grid, &whole, EXPLORE_SEEDS);
        assert_eq!(ex.seeds, want, "leg {id}");
        assert_eq!(ex.feasible_cells, whole.iter().filter(|c| c.feasible()).count());
        assert_eq!(ex.evaluations, grid.cells());
        let mut want_i2 = vec![grid.centre_slice()];
        let (_, best_i2, _) = grid.unindex(want[0].cell);
        if best_i2 != grid.centre_slice() {
            want_i2.push(best_i2);
        }
        assert_eq!(ex.slices.iter().map(|s| s.i2).collect::<Vec<_>>(), want_i2, "leg {id}");
        for s in &ex.slices {
            for (p, k) in s.cells.iter().enumerate() {
                let c = s.i2 * grid.n1 * grid.n3 + p;
                assert_eq!(k.brief, CellBrief::from(&whole[c]), "leg {id} cell {c}");
                assert_eq!(k.feasible, whole[c].feasible());
                assert!(k.evaluated);
            }
        }
        kinds.push(want[0].feasible);
        println!(
            "leg {id}: {} feasible of {}, seeds {:?}, slices {want_i2:?}",
            ex.feasible_cells,
            grid.cells(),
            ex.seeds.iter().map(|s| (s.cell, s.basin_cells)).collect::<Vec<_>>()
        );
    }
    assert_eq!(kinds, [true, false], "one leg with basins, one with violation minima");
}

/// A GPU engine judges what the shader does not (the path rows and the between-samples reserve,
/// `[motion] path_rows = true`) on the CPU: every cell the shader finds feasible is the CPU
/// engine's summary exactly, every verdict the CPU's outside the f32 band, and a refused cell's
/// path groups are NaN (not judged).
#[test]
fn gpu_engine_judges_the_path_rows_on_the_cpu() {
    use raffaello::constraints::{ALL_GROUPS, GROUPS};
    use raffaello::explore::{Engine, Grid};
    let Some(g) = explorer() else { return };
    let m = demo(Body::Itokawa).mission;
    let leg = segment(&m, &SegmentConfig::default()).remove(0);
    let fac = Facility::default();
    assert!(fac.motion.path_rows);
    let d = LegData::new(leg.samples(&m), &fac, leg.hemisphere);
    let ev = raffaello::constraints::Evaluator::new(&fac, 1.0 / 2000.0, leg.hemisphere);
    let cells = Grid::new(24, 1, 9, 0.0).unwrap().points();
    let samples = raffaello::explore::downsample_indices(d.len(), Some(40));
    let mut gpu = Engine::Gpu(Box::new(g));
    let on_gpu = gpu.evaluate(&ev, &d, &cells, &samples, &|_| {}).unwrap();
    let on_cpu = Engine::Cpu.evaluate(&ev, &d, &cells, &samples, &|_| {}).unwrap();
    let (mut handed, mut refused) = (0, 0);
    for (c, (a, b)) in on_gpu.iter().zip(&on_cpu).enumerate() {
        if a.group_max[GROUPS..].iter().all(|v| v.is_nan()) {
            // Refused by the shader: refused by the CPU too (outside the f32 band).
            refused += 1;
            assert!(!a.feasible());
            if b.g_max > CLASS_BAND {
                assert!(!b.feasible(), "cell {c}");
            }
        } else {
            handed += 1;
            assert_eq!(a, b, "cell {c}: a cell judged on the CPU is the CPU's summary");
            assert!(a.group_max[GROUPS..ALL_GROUPS].iter().all(|v| v.is_finite()));
        }
    }
    println!("gpu engine: {handed} cells judged again on the CPU, {refused} refused by the shader");
    assert!(handed > 0 && refused > 0, "{handed} handed, {refused} refused");
}

/// The KUKA cell with its arm described in OPW terms (`examples/facility_opw_kr16.toml`).
fn opw_cell() -> Facility {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/facility_opw_kr16.toml");
    Facility::load(std::path::Path::new(path)).expect("the OPW example loads")
}

/// An arm the facility file describes in OPW terms maps as the built-in preset it describes:
/// over lamp poses and rail positions of the cell, on random and reachable cells of an Itokawa
/// leg in each hemisphere at 1/978, the same cells feasible, the same worst row and sample, and
/// every group's worst value within 1e-9 (CPU reference; measured: equal to the bit).
#[test]
fn an_arm_described_in_opw_terms_maps_as_its_preset() {
    let scale = 1.0 / 978.0;
    let (opw_fac, kuka_fac) = (opw_cell(), raffaello::facility::cells::kuka_kr16_pair());
    let (lamps, _) = kuka_fac.lamp_candidates(std::path::Path::new("kuka")).unwrap();
    let rails = kuka_fac.rail.candidate_positions();
    let mut rng = Rng(0x0bb0_0041);
    let (mut worst, mut feasible, mut cells_seen, mut setups) = (0.0f64, 0, 0, 0);
    let mut binding = std::collections::BTreeSet::new();
    'setups: for lamp in lamps.iter().step_by(lamps.len().div_ceil(4)) {
        for rail in rails.iter().step_by(rails.len().div_ceil(3)) {
            setups += 1;
            let opw = cases_in(opw_fac.with_setup(lamp, *rail), scale);
            let kuka = cases_in(kuka_fac.with_setup(lamp, *rail), scale);
            assert_eq!(opw.len(), 2, "a leg in each hemisphere");
            for (a, b) in opw.iter().zip(&kuka) {
                let mut cells: Vec<[f64; 3]> = (0..12).map(|_| rng.cell()).collect();
                cells.extend(reachable_cells(b, 12));
                let all: Vec<usize> = (0..b.d.len()).step_by(3).collect();
                for x in &cells {
                    let (sa, sb) = (
                        summarize(&a.ev, &a.d, *x, Some(&all)),
                        summarize(&b.ev, &b.d, *x, Some(&all)),
                    );
                    assert_eq!(sa.g_max <= 0.0, sb.g_max <= 0.0, "{} at {x:?}", b.label);
                    assert_eq!(
                        (sa.worst_row, sa.worst_sample),
                        (sb.worst_row, sb.worst_sample),
                        "{} at {x:?}",
                        b.label
                    );
                    for (g, (u, v)) in sa.group_max.iter().zip(&sb.group_max).enumerate() {
                        if u.is_finite() || v.is_finite() {
                            worst = worst.max((u - v).abs());
                            assert!((u - v).abs() < 1e-9, "{} at {x:?}: group {g} {u} vs {v}", b.label);
                        }
                    }
                    feasible += usize::from(sb.g_max <= 0.0);
                    binding.insert(sb.worst_row);
                    cells_seen += 1;
                }
            }
            if feasible >= 8 && binding.len() >= 4 {
                break 'setups;
            }
        }
    }
    println!(
        "OPW-described KR 16-2 vs the preset: {setups} lamp and rail setups, {cells_seen} cells, {feasible} feasible, {} distinct worst rows, worst group difference {worst:.1e}",
        binding.len()
    );
    assert!(
        feasible > 0 && binding.len() >= 3,
        "{feasible} feasible, worst rows {binding:?}"
    );
}

/// The shader takes an arm described in OPW terms (its layout comes from the same chain).
#[test]
fn gpu_matches_cpu_reference_for_an_arm_described_in_opw_terms() {
    parity_in(opw_cell(), 1.0 / 978.0, 32, 0x5eed_0978);
}
