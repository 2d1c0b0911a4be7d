//! Feasibility-domain explorer (docs/method.md §7, thesis figs. 8–9): evaluates a dense grid over
//! x = (x1, x2, x3) — x1 [rad] over [-pi, pi) (periodic), x2 [rad per facility second] over
//! [-x2_max, x2_max], x3 [-] over [0.2, 1] — and reduces every cell, over the leg's samples, to
//! the worst value of each constraint group, the worst overall, the number of infeasible samples
//! and the cost (mean mu1). Backends: the WGSL shader through wgpu ([`gpu`], f32; hardware or
//! Mesa's software adapters) or the f64 CPU reference with rayon.
//!
//! Seeds for the optimizer: one per basin — connected components (x1 periodic) of feasible cells,
//! the lowest-cost cell of each; when nothing is feasible, the local minima of the worst
//! violation.
//!
//! `auto` ([`Backend::Auto`]) times both engines on a small fixed batch ([`probe`]: 128 cells
//! of a 16x2x4 grid over 32 samples of the built-in demo leg closest to 200 samples, through
//! [`Engine::evaluate`]) and keeps the GPU only when it is at least [`PROBE_MARGIN`] times
//! faster (so that near-equal engines do not alternate from run to run); the figures go into
//! [`BackendInfo::probe`]. Both engines give the same verdict within the parity tolerance of
//! `tests/integration/explore.rs` (f32 shader against the f64 reference, tested on the probe
//! batch), but not the same digits: with the GPU, `grid.csv` values differ in the last digits
//! (~1e-7) and cells inside `|g_max| < 1e-3` may classify differently, so files are reproducible
//! for one machine and engine; `--backend cpu` gives the same files everywhere.
//!
//! Any grid streams through [`Engine::evaluate_grid`] in chunks of at most [`STREAM_CHUNK`]
//! cells generated from the [`Grid`], and [`explore`] reduces each chunk as it comes
//! ([`stream::GridReducer`]: seeds, counts, the slices the maps show), so its memory does not
//! grow with the grid: one chunk and O(one x2 slice).

pub mod adaptive;
pub mod engine;
pub mod fast;
pub mod gpu;
pub mod grid;
pub mod layout;
pub mod seeds;
pub mod simd;
pub mod stream;

pub use engine::*;
pub use grid::*;
pub use seeds::*;

use crate::constraints::{CellSummary, Evaluator, ALL_GROUPS, ALL_GROUP_NAMES};
use crate::mapping::LegData;

/// Explorer errors.
#[derive(Debug, thiserror::Error)]
pub enum ExploreError {
    #[error("grid {0}: every dimension needs at least one cell (e.g. 64x1x33)")]
    EmptyGrid(String),
    #[error("grid `{0}`: expected N1xN2xN3 with positive integers, e.g. 128x33x65")]
    BadGrid(String),
    #[error("x2_max must be finite and >= 0, got {0}")]
    BadX2Max(f64),
    #[error("backend `gpu` requested but no wgpu adapter is available")]
    NoAdapter,
    #[error("GPU backend failed: {0}")]
    Gpu(#[from] gpu::GpuError),
    #[error("unknown backend `{0}` (auto, gpu or cpu)")]
    BadBackend(String),
}

/// Seeds an [`Exploration`] keeps (the summary's `best_cells`, marked on the maps).
pub const EXPLORE_SEEDS: usize = 4;

/// The evaluated grid of one leg at one scale, as far as the products need it: the seeds, the
/// counts and two x2 slices whole (every cell's whole summary went to the caller's row sink as
/// it was evaluated). Its size does not grow with `n2`: two x2 slices at most.
#[derive(Debug, Clone)]
pub struct Exploration {
    pub grid: Grid,
    pub backend: BackendInfo,
    pub samples_used: usize,
    pub seconds: f64,
    /// The best [`EXPLORE_SEEDS`] seeds ([`seeds`] over the cells; an adaptive exploration's
    /// settled cells take no part).
    pub seeds: Vec<Seed>,
    /// Cells feasible (settled cells count with their box's verdict).
    pub feasible_cells: usize,
    /// Cells evaluated (every cell of a dense grid).
    pub evaluations: usize,
    /// An adaptive exploration ([`adaptive`]): the cells evaluated per level; `None` for a
    /// dense grid.
    pub evaluations_per_level: Option<Vec<usize>>,
    /// The x2 slices kept whole: [`Grid::centre_slice`], then the best seed's if it differs.
    pub slices: Vec<stream::Slice>,
}

impl Exploration {
    /// Feasible fraction over every cell (settled cells count with their box's verdict).
    pub fn feasible_fraction(&self) -> f64 {
        self.feasible_cells as f64 / self.grid.cells().max(1) as f64
    }

    /// The kept x2 slice `i2`, if it was kept.
    pub fn slice(&self, i2: usize) -> Option<&stream::Slice> {
        self.slices.iter().find(|s| s.i2 == i2)
    }

    /// The grid as CSV rows (header first).
    pub fn csv_header() -> Vec<String> {
        let mut h: Vec<String> = vec!["x1".into(), "x2".into(), "x3".into()];
        // The 161 rows' groups, then the path rows' (NaN in a cell the shader refused: not
        // judged, [`engine`]).
        h.extend(ALL_GROUP_NAMES.iter().map(|s| s.to_string()));
        h.extend(
            ["g_max", "infeasible_samples", "cost", "feasible"]
                .iter()
                .map(|s| s.to_string()),
        );
        h
    }

    /// The `grid.csv` row of one evaluated cell at `x` (columns of [`Exploration::csv_header`]).
    pub fn csv_row(x: &[f64; 3], c: &CellSummary) -> Vec<String> {
        let mut r: Vec<String> = x.iter().map(|v| format!("{v}")).collect();
        for g in 0..ALL_GROUPS {
            r.push(format!("{}", c.group_max[g]));
        }
        r.push(format!("{}", c.g_max));
        r.push(c.infeasible_samples.to_string());
        r.push(format!("{}", c.cost));
        r.push((if c.feasible() { "1" } else { "0" }).into());
        r
    }
}

/// Cells per chunk of the explorer's stream on the CPU ([`explore`]; progress is reported per
/// chunk).
pub const EXPLORE_CHUNK: usize = 4096;

/// What [`explore`] and [`explore_adaptively`] explore: one leg (its evaluator and data) over
/// `grid`, on `downsample` of its samples (both ends kept; `None`: every sample).
#[derive(Clone, Copy)]
pub struct ExploreRequest<'a> {
    pub ev: &'a Evaluator,
    pub d: &'a LegData,
    pub grid: Grid,
    pub downsample: Option<usize>,
}

/// Explore one leg: evaluate the grid on `engine` in chunks ([`Engine::evaluate_grid`]), handing
/// every cell's whole summary to `rows` in cell order as its chunk is done (`grid.csv`) and
/// reducing it at once ([`stream::GridReducer`]): memory is one chunk plus O(one x2 slice),
/// whatever the grid's `n2`.
pub fn explore<E: From<ExploreError>>(
    engine: &mut Engine,
    req: ExploreRequest<'_>,
    progress: &(dyn Fn(usize) + Sync),
    mut rows: impl FnMut(&[f64; 3], &CellSummary) -> Result<(), E>,
) -> Result<Exploration, E> {
    let ExploreRequest {
        ev,
        d,
        grid,
        downsample,
    } = req;
    let samples = downsample_indices(d.len(), downsample);
    let t0 = std::time::Instant::now();
    let mut red = stream::GridReducer::new(grid, EXPLORE_SEEDS, &[grid.centre_slice()]);
    let chunk = engine.stream_chunk(samples.len());
    let job = GridRequest {
        ev,
        d,
        grid: &grid,
        samples: &samples,
        chunk,
    };
    engine.evaluate_grid(job, |chunk: GridChunk<'_>| -> Result<(), E> {
        for (x, c) in chunk.points.iter().zip(chunk.cells) {
            rows(x, c)?;
            red.push(CellBrief::from(c), c.feasible(), true);
        }
        progress(chunk.first + chunk.cells.len());
        Ok(())
    })?;
    let r = red.finish();
    Ok(Exploration {
        grid,
        backend: engine.info(),
        samples_used: samples.len(),
        seconds: t0.elapsed().as_secs_f64(),
        seeds: r.seeds,
        feasible_cells: r.feasible_cells,
        evaluations: r.evaluations,
        evaluations_per_level: None,
        slices: r.slices,
    })
}

/// Explore one leg adaptively ([`adaptive::explore_adaptive`]): the same products as [`explore`]
/// for the cells evaluated (handed to `rows` in cell order); settled cells keep only their
/// verdict (NaN briefs: no seed, no value on the maps). The adaptive search itself holds a
/// verdict per cell of the grid.
pub fn explore_adaptively<E: From<ExploreError>>(
    engine: &mut Engine,
    req: ExploreRequest<'_>,
    set: &adaptive::AdaptiveSettings,
    mut rows: impl FnMut(&[f64; 3], &CellSummary) -> Result<(), E>,
) -> Result<Exploration, E> {
    let ExploreRequest {
        ev,
        d,
        grid,
        downsample,
    } = req;
    let samples = downsample_indices(d.len(), downsample);
    let t0 = std::time::Instant::now();
    let a = adaptive::explore_adaptive(engine, ev, d, grid, &samples, set)?;
    let seconds = t0.elapsed().as_secs_f64();
    let placeholder = CellBrief {
        g_max: f64::NAN,
        cost: f64::NAN,
    };
    let mut red = stream::GridReducer::new(grid, EXPLORE_SEEDS, &[grid.centre_slice()]);
    for (c, (s, settled)) in a.cells.iter().zip(&a.feasible).enumerate() {
        match s {
            Some(s) => {
                rows(&grid.point(c), s)?;
                red.push(CellBrief::from(s), s.feasible(), true);
            }
            None => red.push(placeholder, *settled, false),
        }
    }
    let r = red.finish();
    Ok(Exploration {
        grid,
        backend: engine.info(),
        samples_used: samples.len(),
        seconds,
        seeds: r.seeds,
        feasible_cells: r.feasible_cells,
        evaluations: r.evaluations,
        evaluations_per_level: Some(a.evaluations_per_level),
        slices: r.slices,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_indexing_round_trips_and_rejects_zero_cells() {
        let g = Grid::new(4, 3, 5, 0.01).unwrap();
        for c in 0..g.cells() {
            let (a, b, d) = g.unindex(c);
            assert_eq!(g.index(a, b, d), c);
        }
        assert!(Grid::parse("0x1x3", 0.0).is_err());
        assert!(Grid::parse("4x1", 0.0).is_err());
        assert_eq!(Grid::parse("8x1x3", 0.0).unwrap().cells(), 24);
        assert_eq!(g.x2(0), -0.01);
        assert_eq!(g.x2(2), 0.01);
    }

    #[test]
    fn reach_group_index() {
        assert_eq!(ALL_GROUP_NAMES[engine::REACH_GROUP], "reach");
    }

    #[test]
    fn grid_points_one_by_one_equal_the_whole() {
        let g = Grid::new(5, 3, 4, 0.02).unwrap();
        let all = g.points();
        assert_eq!(g.points_in(7..19), all[7..19].to_vec());
        assert_eq!(g.point(59), all[59]);
    }

    #[test]
    fn downsampling_keeps_both_ends() {
        let v = downsample_indices(211, Some(54));
        assert_eq!(v.first(), Some(&0));
        assert_eq!(v.last(), Some(&210));
        assert_eq!(v.len(), 54);
        assert_eq!(downsample_indices(10, None).len(), 10);
    }
}
