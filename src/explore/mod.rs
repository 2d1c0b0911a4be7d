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

pub mod adaptive;
pub mod fast;
pub mod gpu;
pub mod layout;

use crate::constraints::{CellSummary, Evaluator, GROUPS, GROUP_NAMES};
use crate::mapping::LegData;
use crate::verdict::Reduction;
use std::f64::consts::PI;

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
    Gpu(String),
    #[error("unknown backend `{0}` (auto, gpu or cpu)")]
    BadBackend(String),
}

/// The grid over x.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    pub n1: usize,
    pub n2: usize,
    pub n3: usize,
    /// Half-range of x2 [rad per facility second].
    pub x2_max: f64,
}

impl Grid {
    pub fn new(n1: usize, n2: usize, n3: usize, x2_max: f64) -> Result<Self, ExploreError> {
        if n1 == 0 || n2 == 0 || n3 == 0 {
            return Err(ExploreError::EmptyGrid(format!("{n1}x{n2}x{n3}")));
        }
        if !(x2_max.is_finite() && x2_max >= 0.0) {
            return Err(ExploreError::BadX2Max(x2_max));
        }
        Ok(Self { n1, n2, n3, x2_max })
    }

    /// Parse `N1xN2xN3`.
    pub fn parse(s: &str, x2_max: f64) -> Result<Self, ExploreError> {
        let parts: Vec<&str> = s.split(['x', 'X']).collect();
        if parts.len() != 3 {
            return Err(ExploreError::BadGrid(s.into()));
        }
        let n: Result<Vec<usize>, _> = parts.iter().map(|p| p.trim().parse::<usize>()).collect();
        let n = n.map_err(|_| ExploreError::BadGrid(s.into()))?;
        Self::new(n[0], n[1], n[2], x2_max)
    }

    pub fn cells(&self) -> usize {
        self.n1 * self.n2 * self.n3
    }

    pub fn x1(&self, i: usize) -> f64 {
        -PI + 2.0 * PI * i as f64 / self.n1 as f64
    }
    pub fn x2(&self, j: usize) -> f64 {
        if self.n2 == 1 {
            0.0
        } else {
            -self.x2_max + 2.0 * self.x2_max * j as f64 / (self.n2 - 1) as f64
        }
    }
    pub fn x3(&self, k: usize) -> f64 {
        let (lo, hi) = crate::mapping::X3_RANGE;
        if self.n3 == 1 {
            0.5 * (lo + hi)
        } else {
            lo + (hi - lo) * k as f64 / (self.n3 - 1) as f64
        }
    }

    /// Cell index of (i1, i2, i3): x1 fastest, then x3, then x2 (so an x2 slice is contiguous).
    pub fn index(&self, i1: usize, i2: usize, i3: usize) -> usize {
        i1 + self.n1 * (i3 + self.n3 * i2)
    }

    pub fn unindex(&self, c: usize) -> (usize, usize, usize) {
        let i1 = c % self.n1;
        let i3 = (c / self.n1) % self.n3;
        let i2 = c / (self.n1 * self.n3);
        (i1, i2, i3)
    }

    /// Every cell's x, in index order.
    pub fn points(&self) -> Vec<[f64; 3]> {
        (0..self.cells())
            .map(|c| {
                let (i1, i2, i3) = self.unindex(c);
                [self.x1(i1), self.x2(i2), self.x3(i3)]
            })
            .collect()
    }
}

/// Backend choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// A hardware adapter if there is one, otherwise the CPU path (on this project's 2-core
    /// machines the f64 CPU path is faster than Mesa's software adapters; see the README).
    Auto,
    /// Any wgpu adapter, hardware or software.
    Gpu,
    /// The CPU: the fast path of [`fast`] (summaries identical to the f64 reference), rayon threads.
    Cpu,
}

impl std::str::FromStr for Backend {
    type Err = ExploreError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Backend::Auto),
            "gpu" => Ok(Backend::Gpu),
            "cpu" => Ok(Backend::Cpu),
            _ => Err(ExploreError::BadBackend(s.into())),
        }
    }
}

/// Which kind of engine evaluated a grid (`"gpu"` or `"cpu"` in the files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    Gpu,
    Cpu,
}

impl std::fmt::Display for BackendKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BackendKind::Gpu => "gpu",
            BackendKind::Cpu => "cpu",
        })
    }
}

/// What actually evaluated a grid.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BackendInfo {
    pub kind: BackendKind,
    /// Adapter name (GPU) or "rayon f64, N threads" (CPU).
    pub adapter: String,
    /// Software adapter (Mesa lavapipe/llvmpipe) for the GPU kind.
    pub software: bool,
}

/// An evaluation engine kept alive across grids (the wgpu context is built once).
pub enum Engine {
    Cpu,
    Gpu(Box<gpu::GpuExplorer>),
}

impl Engine {
    /// Choose per [`Backend`].
    pub fn new(backend: Backend) -> Result<Self, ExploreError> {
        match backend {
            Backend::Cpu => Ok(Engine::Cpu),
            Backend::Gpu => match gpu::GpuExplorer::new(false) {
                Ok(Some(g)) => Ok(Engine::Gpu(Box::new(g))),
                Ok(None) => Err(ExploreError::NoAdapter),
                Err(e) => Err(ExploreError::Gpu(e.to_string())),
            },
            Backend::Auto => match gpu::GpuExplorer::new(true) {
                Ok(Some(g)) => Ok(Engine::Gpu(Box::new(g))),
                _ => Ok(Engine::Cpu),
            },
        }
    }

    pub fn info(&self) -> BackendInfo {
        match self {
            Engine::Cpu => BackendInfo {
                kind: BackendKind::Cpu,
                adapter: format!("rayon f64, {} threads", rayon::current_num_threads()),
                software: false,
            },
            Engine::Gpu(g) => {
                let i = g.info();
                BackendInfo {
                    kind: BackendKind::Gpu,
                    adapter: format!("{} ({}, {})", i.name, i.backend, i.device_type),
                    software: i.software,
                }
            }
        }
    }

    /// Evaluate `cells` over the leg samples `samples`, calling `progress(done)` per chunk.
    pub fn evaluate(
        &mut self,
        ev: &Evaluator,
        d: &LegData,
        cells: &[[f64; 3]],
        samples: &[usize],
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Vec<CellSummary>, ExploreError> {
        match self {
            Engine::Cpu => {
                let mut out = Vec::with_capacity(cells.len());
                for chunk in cells.chunks(2048) {
                    out.extend(fast::evaluate(ev, d, chunk, samples, Reduction::Full));
                    progress(out.len());
                }
                Ok(out)
            }
            Engine::Gpu(g) => {
                let mut out = Vec::with_capacity(cells.len());
                for chunk in cells.chunks(65536) {
                    let part = g
                        .evaluate(ev, d, chunk, samples)
                        .map_err(|e| ExploreError::Gpu(e.to_string()))?;
                    out.extend(part);
                    progress(out.len());
                }
                Ok(out)
            }
        }
    }
}

/// Indices of `m` samples of `0..n` that keep both ends, evenly spread (all when `m >= n`).
pub fn downsample_indices(n: usize, m: Option<usize>) -> Vec<usize> {
    match m {
        Some(m) if m >= 2 && m < n => {
            let mut v: Vec<usize> = (0..m)
                .map(|i| ((i as f64) * (n - 1) as f64 / (m - 1) as f64).round() as usize)
                .collect();
            v.dedup();
            v
        }
        _ => (0..n).collect(),
    }
}

/// A seed cell.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Seed {
    pub cell: usize,
    pub x: [f64; 3],
    pub feasible: bool,
    #[serde(deserialize_with = "crate::products::nullable_f64")]
    pub cost: f64,
    #[serde(deserialize_with = "crate::products::nullable_f64")]
    pub g_max: f64,
    /// Cells in its basin (connected feasible component, or 1 for violation minima).
    pub basin_cells: usize,
}

/// One seed per basin, best first, at most `max`.
pub fn seeds(grid: &Grid, cells: &[CellSummary], max: usize) -> Vec<Seed> {
    let n = grid.cells();
    let neighbours = |c: usize| {
        let (i1, i2, i3) = grid.unindex(c);
        let mut v = Vec::with_capacity(6);
        v.push(grid.index((i1 + 1) % grid.n1, i2, i3));
        v.push(grid.index((i1 + grid.n1 - 1) % grid.n1, i2, i3));
        if i3 + 1 < grid.n3 {
            v.push(grid.index(i1, i2, i3 + 1));
        }
        if i3 > 0 {
            v.push(grid.index(i1, i2, i3 - 1));
        }
        if i2 + 1 < grid.n2 {
            v.push(grid.index(i1, i2 + 1, i3));
        }
        if i2 > 0 {
            v.push(grid.index(i1, i2 - 1, i3));
        }
        v
    };
    let points = grid.points();
    let mut out = Vec::new();
    if cells.iter().any(|c| c.feasible()) {
        let mut label = vec![usize::MAX; n];
        for start in 0..n {
            if label[start] != usize::MAX || !cells[start].feasible() {
                continue;
            }
            let id = out.len();
            let mut stack = vec![start];
            label[start] = id;
            let (mut best, mut size) = (start, 0usize);
            while let Some(c) = stack.pop() {
                size += 1;
                if cells[c].cost < cells[best].cost {
                    best = c;
                }
                for nb in neighbours(c) {
                    if label[nb] == usize::MAX && cells[nb].feasible() {
                        label[nb] = id;
                        stack.push(nb);
                    }
                }
            }
            out.push(Seed {
                cell: best,
                x: points[best],
                feasible: true,
                cost: cells[best].cost,
                g_max: cells[best].g_max,
                basin_cells: size,
            });
        }
        out.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.cell.cmp(&b.cell)));
    } else {
        for c in 0..n {
            let g = cells[c].g_max;
            if neighbours(c)
                .iter()
                .all(|&nb| cells[nb].g_max > g || (cells[nb].g_max == g && nb > c))
            {
                out.push(Seed {
                    cell: c,
                    x: points[c],
                    feasible: false,
                    cost: cells[c].cost,
                    g_max: g,
                    basin_cells: 1,
                });
            }
        }
        out.sort_by(|a, b| a.g_max.total_cmp(&b.g_max).then(a.cell.cmp(&b.cell)));
    }
    out.truncate(max);
    out
}

/// The evaluated grid of one leg at one scale.
#[derive(Debug, Clone)]
pub struct Exploration {
    pub grid: Grid,
    pub points: Vec<[f64; 3]>,
    pub cells: Vec<CellSummary>,
    pub backend: BackendInfo,
    pub samples_used: usize,
    pub seconds: f64,
}

impl Exploration {
    pub fn feasible_fraction(&self) -> f64 {
        self.cells.iter().filter(|c| c.feasible()).count() as f64 / self.cells.len().max(1) as f64
    }

    /// The grid as CSV rows (header first).
    pub fn csv_header() -> Vec<String> {
        let mut h: Vec<String> = vec!["x1".into(), "x2".into(), "x3".into()];
        h.extend(GROUP_NAMES.iter().map(|s| s.to_string()));
        h.extend(
            ["g_max", "infeasible_samples", "cost", "feasible"]
                .iter()
                .map(|s| s.to_string()),
        );
        h
    }

    pub fn csv_rows(&self) -> Vec<Vec<String>> {
        self.points
            .iter()
            .zip(&self.cells)
            .map(|(x, c)| {
                let mut r: Vec<String> = x.iter().map(|v| format!("{v}")).collect();
                for g in 0..GROUPS {
                    r.push(format!("{}", c.group_max[g]));
                }
                r.push(format!("{}", c.g_max));
                r.push(c.infeasible_samples.to_string());
                r.push(format!("{}", c.cost));
                r.push((if c.feasible() { "1" } else { "0" }).into());
                r
            })
            .collect()
    }

    /// Heatmap panels of one x2 slice: (feasible domain as g_max, cost with infeasible masked).
    pub fn slice_panels(
        &self,
        i2: usize,
        label: &str,
        seeds: &[Seed],
    ) -> (crate::plot::HeatmapPanel, crate::plot::HeatmapPanel) {
        use crate::plot::{Colors, HeatmapPanel};
        let g = &self.grid;
        let mut gv = Vec::with_capacity(g.n1 * g.n3);
        let mut cv = Vec::with_capacity(g.n1 * g.n3);
        let mut mask = Vec::with_capacity(g.n1 * g.n3);
        for i3 in 0..g.n3 {
            for i1 in 0..g.n1 {
                let c = &self.cells[g.index(i1, i2, i3)];
                gv.push(c.g_max);
                cv.push(c.cost);
                mask.push(!c.feasible());
            }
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
        let x3_span = crate::mapping::X3_RANGE.1 - crate::mapping::X3_RANGE.0;
        let dx3 = if g.n3 > 1 { x3_span / (g.n3 - 1) as f64 } else { x3_span };
        let x_range = (-180.0, 180.0);
        let y_range = (g.x3(0) - dx3 / 2.0, g.x3(g.n3 - 1) + dx3 / 2.0);
        let x2 = g.x2(i2);
        let feasible = mask.iter().filter(|m| !**m).count() as f64 / mask.len() as f64;
        let dom = HeatmapPanel {
            title: format!(
                "{label} feasible domain, x2 = {x2:.4} rad/s facility ({:.1} % feasible)",
                100.0 * feasible
            ),
            x_label: "x1 [deg]".into(),
            y_label: "x3 [-]".into(),
            colorbar_label: "worst constraint g_max [m, rad or rad/s by row] (< 0 feasible, blue)".into(),
            nx: g.n1,
            ny: g.n3,
            x_range,
            y_range,
            values: gv,
            vmin: gmin,
            vmax: gmax,
            palette: Colors::Diverging,
            masked: None,
            marks: marks.clone(),
        };
        let cost = HeatmapPanel {
            title: format!("{label} cost mu1, x2 = {x2:.4} rad/s facility"),
            x_label: "x1 [deg]".into(),
            y_label: "x3 [-]".into(),
            colorbar_label: "mean mu1 [-]".into(),
            nx: g.n1,
            ny: g.n3,
            x_range,
            y_range,
            values: cv,
            vmin: cmin,
            vmax: if cmax > cmin { cmax } else { cmin + 1.0 },
            palette: Colors::Viridis,
            masked: Some(mask),
            marks,
        };
        (dom, cost)
    }
}

/// Explore one leg: evaluate the grid on `engine`.
pub fn explore(
    engine: &mut Engine,
    ev: &Evaluator,
    d: &LegData,
    grid: Grid,
    downsample: Option<usize>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Exploration, ExploreError> {
    let samples = downsample_indices(d.len(), downsample);
    let points = grid.points();
    let t0 = std::time::Instant::now();
    let cells = engine.evaluate(ev, d, &points, &samples, progress)?;
    Ok(Exploration {
        grid,
        points,
        cells,
        backend: engine.info(),
        samples_used: samples.len(),
        seconds: t0.elapsed().as_secs_f64(),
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
    fn downsampling_keeps_both_ends() {
        let v = downsample_indices(211, Some(54));
        assert_eq!(v.first(), Some(&0));
        assert_eq!(v.last(), Some(&210));
        assert_eq!(v.len(), 54);
        assert_eq!(downsample_indices(10, None).len(), 10);
    }
}
