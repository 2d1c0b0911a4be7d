//! Seeds for the optimizer: one per basin of a grid's summaries. Basins are the connected
//! components of feasible cells (6-neighbourhood, x1 periodic), each seeded by its lowest-cost
//! cell (ties to the lower index); when no cell is feasible, the local minima of the worst
//! violation `g_max`. [`exact_seeds`] re-evaluates the feasible seeds by the scalar reference.

use super::{fast, stream, Grid};
use crate::constraints::{CellSummary, Evaluator};
use crate::mapping::LegData;

/// A seed cell.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Seed {
    pub cell: usize,
    pub x: [f64; 3],
    pub feasible: bool,
    #[serde(deserialize_with = "crate::io::nullable_f64")]
    pub cost: f64,
    #[serde(deserialize_with = "crate::io::nullable_f64")]
    pub g_max: f64,
    /// Cells in its basin (connected feasible component, or 1 for violation minima).
    pub basin_cells: usize,
}

/// What choosing cells needs of a cell: its verdict, worst row and cost.
pub trait Ranked {
    fn feasible(&self) -> bool;
    fn g_max(&self) -> f64;
    fn cost(&self) -> f64;
}

impl Ranked for CellSummary {
    fn feasible(&self) -> bool {
        CellSummary::feasible(self)
    }
    fn g_max(&self) -> f64 {
        self.g_max
    }
    fn cost(&self) -> f64 {
        self.cost
    }
}

/// What the explorer keeps of a cell (16 bytes) in its streaming reduction: the worst row and the
/// seeds and the maps need (the whole summary goes to `grid.csv` as it is evaluated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellBrief {
    pub g_max: f64,
    pub cost: f64,
}

impl CellBrief {
    /// The verdict, as [`CellSummary::feasible`].
    pub fn feasible(&self) -> bool {
        self.g_max <= 0.0
    }
}

impl From<&CellSummary> for CellBrief {
    fn from(c: &CellSummary) -> Self {
        Self {
            g_max: c.g_max,
            cost: c.cost,
        }
    }
}

impl Ranked for CellBrief {
    fn feasible(&self) -> bool {
        CellBrief::feasible(self)
    }
    fn g_max(&self) -> f64 {
        self.g_max
    }
    fn cost(&self) -> f64 {
        self.cost
    }
}

/// The feasible seeds' cost and worst row evaluated in full by the scalar reference over
/// `samples` (seeds chosen from [`Engine::classify`]'s summaries carry its lane-walk values,
/// the reference's to rounding).
pub fn exact_seeds(ev: &Evaluator, d: &LegData, samples: &[usize], seeds: &mut [Seed]) {
    let xs: Vec<[f64; 3]> = seeds.iter().filter(|s| s.feasible).map(|s| s.x).collect();
    let exact = fast::exact(ev, d, &xs, samples);
    for (s, e) in seeds.iter_mut().filter(|s| s.feasible).zip(exact) {
        s.cost = e.cost;
        s.g_max = e.g_max;
    }
}

/// One seed per basin, best first, at most `max`: with any feasible cell, each connected
/// component of feasible cells (6-neighbourhood, x1 periodic) gives its lowest-cost cell (ties to
/// the lower index), by cost; otherwise every local minimum of the worst violation (every
/// neighbour larger, or equal at a larger index), by violation. `cells` in [`Grid::index`]
/// order, one per cell of `grid`. The one implementation is the streaming
/// [`stream::GridReducer`], which [`explore`] feeds as the grid is evaluated.
pub fn seeds<C: Ranked>(grid: &Grid, cells: &[C], max: usize) -> Vec<Seed> {
    let mut r = stream::GridReducer::new(*grid, max, &[]);
    for c in cells {
        let b = CellBrief {
            g_max: c.g_max(),
            cost: c.cost(),
        };
        r.push(b, b.feasible(), true);
    }
    r.finish().seeds
}
