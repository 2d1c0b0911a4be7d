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

    /// Heatmap panels of one kept x2 slice ([`Exploration::slices`]): (the feasible domain as
    /// the verdict alone, two classes, [`crate::plot::Colors::Verdict`]; the cost, mean mu1
    /// over the leg, on the feasible cells), both with the feasibility boundary contoured,
    /// `seeds` marked where they lie in the slice and `optima` (x = (x1 [rad], x2, x3), e.g. the
    /// mapped optimum) drawn at their own (x1, x3) when their x2 lies within half an x2 step of
    /// the slice's (always, for a single-slice grid; the legend then gives their x2).
    pub fn slice_panels(
        &self,
        slice: &stream::Slice,
        label: &str,
        seeds: &[Seed],
        optima: &[[f64; 3]],
    ) -> (crate::plot::HeatmapPanel, crate::plot::HeatmapPanel) {
        use crate::plot::{Colors, HeatmapPanel};
        let g = &self.grid;
        let i2 = slice.i2;
        let mut gv = Vec::with_capacity(g.n1 * g.n3);
        let mut cv = Vec::with_capacity(g.n1 * g.n3);
        let mut mask = Vec::with_capacity(g.n1 * g.n3);
        let mut settled = Vec::with_capacity(g.n1 * g.n3);
        for c in &slice.cells {
            gv.push(c.brief.g_max);
            cv.push(c.brief.cost);
            mask.push(!c.feasible);
            settled.push(!c.evaluated);
        }
        // Diverging scale centred on g = 0, symmetric, over the whole range of the slice (the
        // plot's symmetric-log scale keeps the structure near zero visible on both sides).
        let gmin = gv
            .iter()
            .cloned()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::min)
            .min(-1e-6);
        let gmax = gv
            .iter()
            .cloned()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max)
            .max(1e-6);
        let feasible_costs: Vec<f64> = cv.iter().zip(&mask).filter(|(_, m)| !**m).map(|(c, _)| *c).collect();
        let (cmin, cmax) = if feasible_costs.is_empty() {
            (
                cv.iter().cloned().fold(f64::INFINITY, f64::min),
                cv.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            )
        } else {
            (
                feasible_costs.iter().cloned().fold(f64::INFINITY, f64::min),
                feasible_costs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let marks: Vec<(usize, usize)> = seeds
            .iter()
            .filter_map(|s| {
                let (i1, j2, i3) = g.unindex(s.cell);
                (j2 == i2).then_some((i1, i3))
            })
            .collect();
        let marks_label = if seeds.first().is_none_or(|s| s.feasible) {
            "seed: best cell of a basin"
        } else {
            "seed: local minimum of the violation"
        }
        .to_string();
        let x3_span = crate::mapping::X3_RANGE.1 - crate::mapping::X3_RANGE.0;
        let dx3 = if g.n3 > 1 { x3_span / (g.n3 - 1) as f64 } else { x3_span };
        // Cell i1 is centred on its x1 = -180 + 360 i1 / n1 [deg] (periodic).
        let half1 = 180.0 / g.n1 as f64;
        let x_range = (-180.0 - half1, 180.0 - half1);
        let y_range = (g.x3(0) - dx3 / 2.0, g.x3(g.n3 - 1) + dx3 / 2.0);
        let x2 = g.x2(i2);
        let feasible = mask.iter().filter(|m| !**m).count() as f64 / mask.len() as f64;
        let any_settled = settled.iter().any(|s| *s);
        let evaluated_note = if any_settled {
            format!(
                ", adaptive: {} of {} cells evaluated",
                settled.iter().filter(|s| !**s).count(),
                settled.len()
            )
        } else {
            String::new()
        };
        let cost_mask: Vec<bool> = mask.iter().zip(&settled).map(|(m, s)| *m || *s).collect();
        let feasible_cells: Vec<bool> = mask.iter().map(|m| !m).collect();
        // Optima on this slice (x2 within half a step; any x2 on a single slice).
        let half_step = if g.n2 > 1 {
            0.5 * (g.x2(1) - g.x2(0)).abs()
        } else {
            f64::INFINITY
        };
        let on_slice: Vec<&[f64; 3]> = optima
            .iter()
            .filter(|o| (o[1] - x2).abs() <= half_step + 1e-15)
            .collect();
        let points: Vec<(f64, f64)> = on_slice
            .iter()
            .map(|o| {
                let deg = o[0].to_degrees();
                (deg - 360.0 * ((deg - x_range.0) / 360.0).floor(), o[2])
            })
            .collect();
        let points_label = match on_slice.as_slice() {
            [] => String::new(),
            [o] if (o[1] - x2).abs() > 1e-12 => format!("mapped optimum (its x2 = {:.4} rad/s)", o[1]),
            [_] => "mapped optimum".into(),
            _ => "mapped optima".into(),
        };
        let dom = HeatmapPanel {
            title: format!(
                "{label}: feasible domain at x2 = {x2:.4} rad/s (feasible fraction of this x2 slice {:.1} %{evaluated_note})",
                100.0 * feasible
            ),
            x_label: "x1 [deg]".into(),
            y_label: "x3 [-]".into(),
            colorbar_label: "verdict on every\nsample and row\n(margins per row\nin grid.csv)".into(),
            nx: g.n1,
            ny: g.n3,
            x_range,
            y_range,
            values: gv,
            vmin: gmin,
            vmax: gmax,
            palette: Colors::Verdict,
            masked: any_settled.then_some(settled),
            masked_label: "settled, not evaluated (adaptive)".into(),
            marks: marks.clone(),
            marks_label: marks_label.clone(),
            contour: Some(feasible_cells.clone()),
            wrap_x: true,
            points: points.clone(),
            points_label: points_label.clone(),
        };
        let cost = HeatmapPanel {
            title: format!("{label}: cost at x2 = {x2:.4} rad/s"),
            x_label: "x1 [deg]".into(),
            y_label: "x3 [-]".into(),
            colorbar_label: "cost: mean mu1 of both arms [-], lower is better".into(),
            nx: g.n1,
            ny: g.n3,
            x_range,
            y_range,
            values: cv,
            vmin: cmin,
            vmax: if cmax > cmin { cmax } else { cmin + 1.0 },
            palette: Colors::Viridis,
            masked: Some(cost_mask),
            masked_label: if any_settled {
                "infeasible or not evaluated".into()
            } else {
                "infeasible cell".into()
            },
            marks,
            marks_label,
            contour: Some(feasible_cells),
            wrap_x: true,
            points,
            points_label,
        };
        (dom, cost)
    }
}

/// Cells per chunk of the explorer's stream on the CPU ([`explore`]; progress is reported per
/// chunk).
pub const EXPLORE_CHUNK: usize = 4096;

/// Explore one leg: evaluate the grid on `engine` in chunks ([`Engine::evaluate_grid`]), handing
/// every cell's whole summary to `rows` in cell order as its chunk is done (`grid.csv`) and
/// reducing it at once ([`stream::GridReducer`]): memory is one chunk plus O(one x2 slice),
/// whatever the grid's `n2`.
pub fn explore<E: From<ExploreError>>(
    engine: &mut Engine,
    ev: &Evaluator,
    d: &LegData,
    grid: Grid,
    downsample: Option<usize>,
    progress: &(dyn Fn(usize) + Sync),
    mut rows: impl FnMut(&[f64; 3], &CellSummary) -> Result<(), E>,
) -> Result<Exploration, E> {
    let samples = downsample_indices(d.len(), downsample);
    let t0 = std::time::Instant::now();
    let mut red = stream::GridReducer::new(grid, EXPLORE_SEEDS, &[grid.centre_slice()]);
    let chunk = engine.stream_chunk(samples.len());
    engine.evaluate_grid(ev, d, &grid, &samples, chunk, |chunk: GridChunk<'_>| -> Result<(), E> {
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
    ev: &Evaluator,
    d: &LegData,
    grid: Grid,
    downsample: Option<usize>,
    set: &adaptive::AdaptiveSettings,
    mut rows: impl FnMut(&[f64; 3], &CellSummary) -> Result<(), E>,
) -> Result<Exploration, E> {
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
