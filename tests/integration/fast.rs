//! The explorer's fast CPU path (src/explore/fast.rs) against the f64 reference verdict
//! (`verdict::summarize`): identical summaries in full mode, the same verdict and cost in
//! verdict-only mode, on both demo bodies, every leg, with x2 != 0 and downsampled sample lists.

use raffaello::constraints::{CellSummary, Evaluator};
use raffaello::explore::{downsample_indices, fast, Grid};
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::verdict::{summarize, Reduction};

fn legs(body: Body) -> Vec<(String, Evaluator, LegData)> {
    let m = demo(body).mission;
    let fac = Facility::default();
    segment(&m, &SegmentConfig::default())
        .into_iter()
        .map(|l| {
            let h = l.hemisphere.sign();
            let d = LegData::new(l.samples(&m), &fac, h);
            (l.id.clone(), Evaluator::new(&fac, 1.0 / 2000.0, h), d)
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
                let fastv = fast::evaluate(&ev, &d, &cells, &samples, Reduction::Full);
                let verd = fast::evaluate(&ev, &d, &cells, &samples, Reduction::Verdict);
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
                        assert!(v.g_max > 0.0 && v.g_max <= r.g_max && v.cost.is_nan());
                    }
                    checked += 1;
                }
            }
        }
    }
    eprintln!("fast path: {checked} cells identical to the reference ({feasible} feasible)");
    assert!(feasible > 0, "the check must include feasible cells");
}
