//! Adaptive exploration: the explorer's grid evaluated coarse first and refined only where the
//! answer can change, near the feasibility boundary and near the cost minimum.
//!
//! The grid's cells are nodes of a lattice (x1 periodic over [-pi, pi), x2 and x3 with their end
//! points). Level 0 evaluates every `stride`-th node per axis (an axis shorter than the stride
//! uses the largest power of two that fits). Each box between neighbouring evaluated nodes is
//! then either
//! * settled: all its corners have the same verdict, every corner's `|g_max|` is at least
//!   `margin` (no boundary nearby in the units of the worst row: m, rad or rad/s), and no corner
//!   is feasible with a cost within `cost_tolerance` of the best cost found so far — its interior
//!   cells take the corners' verdict without being evaluated; or
//! * split at its midpoints, the new nodes evaluated in one batch per level (on the engine, GPU
//!   or CPU), until boxes have no interior.
//!
//! The feasible fraction counts evaluated and settled cells; the best cell is the evaluated
//! feasible cell of least cost (the dense grid's best cell whenever the refinement reached it:
//! [`AdaptiveSettings`] documents the defaults measured against dense grids,
//! `results/bench/adaptive.json`).

use super::{Engine, ExploreError, Grid};
use crate::constraints::{CellSummary, Evaluator};
use crate::mapping::LegData;

/// Settings of the adaptive explorer, with the defaults measured against dense grids.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptiveSettings {
    /// Coarse spacing in cells per axis (a power of two). Default 8.
    pub stride: usize,
    /// A box whose corners have `|g_max|` below this is refined (the feasibility boundary may
    /// pass through it) [unit of the worst row]. Default 0.03.
    pub margin: f64,
    /// A box with a feasible corner whose cost is within this relative distance of the best cost
    /// so far is refined (the minimum may lie inside). Default 0.02.
    pub cost_tolerance: f64,
    /// At every level, this fraction of the boxes with the least violated corners is refined
    /// as well (the feasible domain, where there is one, lies where `g_max` is lowest; a domain
    /// narrower than the stride is otherwise missed). Default 0.05.
    pub lowest_fraction: f64,
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        Self {
            stride: 8,
            margin: 0.03,
            cost_tolerance: 0.02,
            lowest_fraction: 0.05,
        }
    }
}

/// The result of an adaptive exploration.
#[derive(Debug, Clone)]
pub struct AdaptiveExploration {
    pub grid: Grid,
    /// Summaries of the evaluated cells (index order of [`Grid::index`]); `None`: settled.
    pub cells: Vec<Option<CellSummary>>,
    /// Verdict of every cell: evaluated, or the verdict of the settled box around it.
    pub feasible: Vec<bool>,
    /// Cells evaluated per level (level 0 = the coarse lattice).
    pub evaluations_per_level: Vec<usize>,
}

impl AdaptiveExploration {
    /// Cells evaluated in all.
    pub fn evaluations(&self) -> usize {
        self.evaluations_per_level.iter().sum()
    }
    /// Feasible fraction over every cell (evaluated and settled).
    pub fn feasible_fraction(&self) -> f64 {
        self.feasible.iter().filter(|&&f| f).count() as f64 / self.feasible.len().max(1) as f64
    }
    /// The evaluated feasible cell of least cost (lowest index on ties).
    pub fn best(&self) -> Option<usize> {
        best_feasible(self.cells.iter().enumerate().filter_map(|(c, s)| s.map(|s| (c, s))))
    }
}

/// The feasible cell of least cost among `(index, summary)` pairs (lowest index on ties).
pub fn best_feasible(cells: impl Iterator<Item = (usize, CellSummary)>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (c, s) in cells {
        if s.feasible() && best.is_none_or(|(bc, b)| s.cost < b || (s.cost == b && c < bc)) {
            best = Some((c, s.cost));
        }
    }
    best.map(|b| b.0)
}

/// One axis of the lattice.
#[derive(Debug, Clone, Copy)]
struct Axis {
    n: usize,
    periodic: bool,
    stride: usize,
}

impl Axis {
    fn new(n: usize, periodic: bool, stride: usize) -> Self {
        // The largest power of two <= stride that leaves at least MIN_BOXES boxes (a short axis,
        // such as the default three x2 values, is evaluated at every node).
        let span = if periodic { n } else { n.saturating_sub(1) };
        let mut s = stride.max(1).next_power_of_two();
        while s > 1 && s * MIN_BOXES > span {
            s /= 2;
        }
        Self { n, periodic, stride: s }
    }
    /// Coarse boxes along the axis as (lo, hi) with hi possibly == n on a periodic axis (wraps).
    fn boxes(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        if self.n == 1 {
            return vec![(0, 0)];
        }
        let mut lo = 0;
        let end = if self.periodic { self.n } else { self.n - 1 };
        while lo < end {
            let hi = (lo + self.stride).min(end);
            out.push((lo, hi));
            lo = hi;
        }
        out
    }
    fn wrap(&self, i: usize) -> usize {
        if self.periodic {
            i % self.n
        } else {
            i
        }
    }
}

type Box3 = [(usize, usize); 3];

/// Fewest coarse boxes along an axis.
const MIN_BOXES: usize = 4;

/// Explore `grid` adaptively on `engine` over the leg samples `samples`.
pub fn explore_adaptive(
    engine: &mut Engine,
    ev: &Evaluator,
    d: &LegData,
    grid: Grid,
    samples: &[usize],
    set: &AdaptiveSettings,
) -> Result<AdaptiveExploration, ExploreError> {
    let axes = [
        Axis::new(grid.n1, true, set.stride),
        Axis::new(grid.n2, false, set.stride),
        Axis::new(grid.n3, false, set.stride),
    ];
    let n = grid.cells();
    let mut cells: Vec<Option<CellSummary>> = vec![None; n];
    let mut feasible = vec![false; n];
    let mut per_level = Vec::new();
    let index = |i: [usize; 3]| grid.index(axes[0].wrap(i[0]), axes[1].wrap(i[1]), axes[2].wrap(i[2]));
    let corners = |b: &Box3| -> Vec<usize> {
        let mut v = Vec::with_capacity(8);
        for &a in &[b[0].0, b[0].1] {
            for &bb in &[b[1].0, b[1].1] {
                for &c in &[b[2].0, b[2].1] {
                    v.push(index([a, bb, c]));
                }
            }
        }
        v.sort_unstable();
        v.dedup();
        v
    };
    let mut boxes: Vec<Box3> = Vec::new();
    for a in axes[0].boxes() {
        for b in axes[1].boxes() {
            for c in axes[2].boxes() {
                boxes.push([a, b, c]);
            }
        }
    }
    // Evaluate the cells of `want` not yet evaluated, in index order (one batch).
    let mut evaluate = |want: Vec<usize>, cells: &mut Vec<Option<CellSummary>>| -> Result<usize, ExploreError> {
        let mut todo: Vec<usize> = want.into_iter().filter(|&c| cells[c].is_none()).collect();
        todo.sort_unstable();
        todo.dedup();
        let x: Vec<[f64; 3]> = todo
            .iter()
            .map(|&c| {
                let (i1, i2, i3) = grid.unindex(c);
                [grid.x1(i1), grid.x2(i2), grid.x3(i3)]
            })
            .collect();
        let out = engine.evaluate(ev, d, &x, samples, &|_| {})?;
        for (c, s) in todo.iter().zip(out) {
            cells[*c] = Some(s);
        }
        Ok(todo.len())
    };
    per_level.push(evaluate(boxes.iter().flat_map(&corners).collect(), &mut cells)?);
    while !boxes.is_empty() {
        let best_cost = best_feasible(cells.iter().enumerate().filter_map(|(c, s)| s.map(|s| (c, s))))
            .and_then(|c| cells[c].map(|s| s.cost));
        let mut split: Vec<Box3> = Vec::new();
        // The least violated corner of each box, and the level's quantile of it.
        let lowest: Vec<f64> = boxes
            .iter()
            .map(|b| {
                corners(b)
                    .iter()
                    .map(|&c| cells[c].expect("corners evaluated").g_max)
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let mut sorted = lowest.clone();
        sorted.sort_by(|a, b| a.total_cmp(b));
        let q = ((set.lowest_fraction * sorted.len() as f64).ceil() as usize).min(sorted.len());
        let threshold = if q == 0 { f64::NEG_INFINITY } else { sorted[q - 1] };
        for (bi, b) in boxes.iter().enumerate() {
            let cs = corners(b);
            let sums: Vec<CellSummary> = cs.iter().map(|&c| cells[c].expect("corners evaluated")).collect();
            let f0 = sums[0].feasible();
            let uniform = sums.iter().all(|s| s.feasible() == f0);
            let near = sums.iter().any(|s| s.g_max.abs() < set.margin || s.g_max.is_nan()) || lowest[bi] <= threshold;
            let promising = best_cost.is_some_and(|bc| {
                sums.iter()
                    .any(|s| s.feasible() && s.cost <= bc + set.cost_tolerance * bc.abs())
            });
            let interior = b.iter().any(|(lo, hi)| hi - lo > 1);
            if uniform && !near && !promising {
                // Settled: every cell of the box takes the corners' verdict.
                for i1 in b[0].0..=b[0].1 {
                    for i2 in b[1].0..=b[1].1 {
                        for i3 in b[2].0..=b[2].1 {
                            feasible[index([i1, i2, i3])] = f0;
                        }
                    }
                }
            } else if interior {
                split.push(*b);
            }
        }
        // Split each box at its midpoints (axes with an interior only).
        let mut next: Vec<Box3> = Vec::new();
        for b in &split {
            let halves: Vec<Vec<(usize, usize)>> = b
                .iter()
                .map(|&(lo, hi)| {
                    if hi - lo > 1 {
                        let m = (lo + hi) / 2;
                        vec![(lo, m), (m, hi)]
                    } else {
                        vec![(lo, hi)]
                    }
                })
                .collect();
            for &a in &halves[0] {
                for &bb in &halves[1] {
                    for &c in &halves[2] {
                        next.push([a, bb, c]);
                    }
                }
            }
        }
        if next.is_empty() {
            break;
        }
        per_level.push(evaluate(next.iter().flat_map(&corners).collect(), &mut cells)?);
        boxes = next;
    }
    // Evaluated cells carry their own verdict (settled boxes only fill unevaluated cells; a
    // corner shared with a split box keeps its value).
    for (c, s) in cells.iter().enumerate() {
        if let Some(s) = s {
            feasible[c] = s.feasible();
        }
    }
    Ok(AdaptiveExploration {
        grid,
        cells,
        feasible,
        evaluations_per_level: per_level,
    })
}
