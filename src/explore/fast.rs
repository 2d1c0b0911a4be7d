//! Fast CPU path of the explorer: the verdict of [`crate::verdict`], reduced while it walks,
//! with the work that does not depend on every coordinate of x done once.
//!
//! * Scene poses: with the thesis' two-point scheme, `B_k = Rot(s_F, x1 + x2 tau_k)` and the
//!   three rotation logarithms per sample depend on (x1, x2) only; x3 moves the target centre
//!   `p_T(x3)` alone (`T.p = p_T`, `C.p = p_T + dL B_k A_k r_k`). Cells are grouped by (x1, x2)
//!   and each group's scene is built once, with the same floating-point operations as
//!   [`crate::mapping::scene_at_with`], so every pose is bit-identical to the reference.
//! * No per-sample storage: rows go straight into the summary reduction
//!   ([`crate::verdict::Reducer`]), which skips a capsule distance when its bounding-sphere
//!   bound shows the row cannot change the summary (exact: the summary is identical to
//!   `verdict::summarize`, held by the parity tests).
//! * [`Reduction::Verdict`] (verdict and cost of feasible cells only) walks and stops at the
//!   first violated row; unless the previous cell of the group was feasible, it first looks for
//!   a violated path-free row at the sample where that cell was violated and at a few spaced
//!   samples ([`crate::verdict::classify_scenes`], [`crate::verdict::Neighbour`]).
//!
//! Units and frames as in [`crate::verdict`]; groups run in parallel with rayon, results are
//! returned in the input order (deterministic).

use crate::constraints::{CellSummary, Evaluator};
use crate::mapping::{camera_offset, LegData, LegX};
use crate::verdict::{classify_scenes, free_rotations, reduce_scenes, scenes, BranchChoice, Neighbour, Reduction};
use rayon::prelude::*;

/// Cell summaries of `cells` over the leg samples `samples`, in the order of `cells`.
pub fn evaluate(
    ev: &Evaluator,
    d: &LegData,
    cells: &[[f64; 3]],
    samples: &[usize],
    mode: Reduction,
) -> Vec<CellSummary> {
    // Groups of cells sharing (x1, x2), in order of first appearance.
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by(|&a, &b| {
        let ka = (cells[a][0].to_bits(), cells[a][1].to_bits());
        let kb = (cells[b][0].to_bits(), cells[b][1].to_bits());
        ka.cmp(&kb).then(a.cmp(&b))
    });
    let mut groups: Vec<&[usize]> = Vec::new();
    let mut start = 0;
    for i in 1..=order.len() {
        let split = i == order.len() || {
            let (a, b) = (&cells[order[i - 1]], &cells[order[i]]);
            a[0].to_bits() != b[0].to_bits() || a[1].to_bits() != b[1].to_bits()
        };
        if split {
            groups.push(&order[start..i]);
            start = i;
        }
    }
    let parts: Vec<Vec<(usize, CellSummary)>> = groups
        .par_iter()
        .map(|g| evaluate_group(ev, d, cells, g, samples, mode))
        .collect();
    let mut out = vec![CellSummary::empty(); cells.len()];
    for part in parts {
        for (c, s) in part {
            out[c] = s;
        }
    }
    out
}

/// One (x1, x2) group: the scene once, then each cell's x3.
fn evaluate_group(
    ev: &Evaluator,
    d: &LegData,
    cells: &[[f64; 3]],
    group: &[usize],
    samples: &[usize],
    mode: Reduction,
) -> Vec<(usize, CellSummary)> {
    let x0 = cells[group[0]];
    let lx0 = LegX::new(&ev.fac, x0);
    let bs = free_rotations(d, &lx0, samples);
    let mut scene = scenes(ev, d, &lx0, &bs, samples);
    let rrs: Vec<_> = samples.iter().map(|&k| camera_offset(d, &bs[k], k, ev.scale)).collect();
    // What the previous cell of the group (along x3) tells the verdict-only walk's pre-check.
    let mut neighbour = Neighbour::Unknown;
    group
        .iter()
        .map(|&c| {
            let lx = LegX::new(&ev.fac, cells[c]);
            for (i, s) in scene.iter_mut().enumerate() {
                s.camera.p = lx.p_t + rrs[i];
                s.target.p = lx.p_t;
            }
            let summary = match mode {
                Reduction::Full => reduce_scenes(ev, d, samples, &scene, BranchChoice::Best, mode),
                Reduction::Verdict => classify_scenes(ev, d, samples, &scene, &mut neighbour),
            };
            (c, summary)
        })
        .collect()
}
