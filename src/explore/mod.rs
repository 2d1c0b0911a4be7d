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
pub mod fast;
pub mod gpu;
pub mod layout;
pub mod simd;
pub mod stream;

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
    Gpu(#[from] gpu::GpuError),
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
    /// The x2 slice shown by default: x2 = 0 for an odd `n2` (the middle one).
    pub fn centre_slice(&self) -> usize {
        self.n2 / 2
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

    /// The x of cell `c`.
    pub fn point(&self, c: usize) -> [f64; 3] {
        let (i1, i2, i3) = self.unindex(c);
        [self.x1(i1), self.x2(i2), self.x3(i3)]
    }

    /// Every cell's x, in index order.
    pub fn points(&self) -> Vec<[f64; 3]> {
        self.points_in(0..self.cells())
    }

    /// The x of the cells `range`, in index order.
    pub fn points_in(&self, range: std::ops::Range<usize>) -> Vec<[f64; 3]> {
        range.map(|c| self.point(c)).collect()
    }
}

/// Backend choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The faster of the GPU (any adapter) and the CPU path on a short measured probe
    /// ([`probe`]).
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
    /// What `auto` measured to choose this engine (absent for `gpu` and `cpu`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probe: Option<Probe>,
}

impl std::fmt::Display for BackendInfo {
    /// `gpu — ADAPTER`, and for `auto` what the probe measured, e.g.
    /// `gpu — llvmpipe (Vulkan, Cpu) (auto: gpu 1.1e6/s vs cpu 0.6e6/s → gpu)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} — {}", self.kind, self.adapter)?;
        if let Some(p) = &self.probe {
            write!(f, " ({p})")?;
        }
        Ok(())
    }
}

/// What the `auto` probe measured: throughput of each engine through [`Engine::evaluate`] on
/// the same batch, in cell-samples per second (best of [`PROBE_REPEATS`] timed runs after one
/// untimed warm-up run, which includes the shader's compilation).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Probe {
    pub cells: usize,
    pub samples: usize,
    pub cpu_per_s: f64,
    /// None when no adapter could be opened (or it failed; see `gpu_error`).
    pub gpu_per_s: Option<f64>,
    pub gpu_adapter: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gpu_error: Option<String>,
    /// Largest `|g_max(gpu) - g_max(cpu)|` over the batch's cells with a moderate CPU `g_max`
    /// (|g_max| <= 50, every sample in reach), and the number of cells classified differently
    /// outside `|g_max| < 1e-3`: the two engines' agreement on the probe batch.
    pub max_g_diff: Option<f64>,
    pub misclassified: Option<usize>,
    /// Wall time of the whole probe, adapter opening included [s].
    pub seconds: f64,
    /// The engine kept.
    pub chosen: BackendKind,
}

impl std::fmt::Display for Probe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.gpu_per_s {
            Some(g) => write!(
                f,
                "auto: gpu {:.2e}/s vs cpu {:.2e}/s → {}",
                g, self.cpu_per_s, self.chosen
            ),
            None => write!(
                f,
                "auto: no usable wgpu adapter ({}), cpu {:.2e}/s → {}",
                self.gpu_error.as_deref().unwrap_or("none found"),
                self.cpu_per_s,
                self.chosen
            ),
        }
    }
}

/// Index of the reach group in [`CellSummary::group_max`].
const REACH_GROUP: usize = 2;

/// The GPU is chosen only when its probe throughput exceeds the CPU's by this factor.
pub const PROBE_MARGIN: f64 = 1.25;

/// Timed runs per engine in [`probe`].
pub const PROBE_REPEATS: usize = 2;

/// Cells per chunk of [`Engine::evaluate_grid`].
pub const STREAM_CHUNK: usize = 1 << 16;

/// One chunk of [`Engine::evaluate_grid`]: the cells `first..first + cells.len()` of the grid.
pub struct GridChunk<'a> {
    pub first: usize,
    pub points: &'a [[f64; 3]],
    pub cells: &'a [CellSummary],
}

/// What `auto` chose, with the probe's figures.
pub struct AutoChoice {
    pub engine: Engine,
    pub probe: Probe,
}

/// An evaluation engine kept alive across grids (the wgpu context is built once).
pub enum Engine {
    Cpu,
    Gpu(Box<gpu::GpuExplorer>),
    /// The engine `auto` chose by its probe ([`probe`]; never itself `Auto`).
    Auto(Box<AutoChoice>),
}

/// The `auto` probe's batch: 128 cells (a 16x2x4 grid, x2 within +-0.01) over 32 samples (both
/// ends kept) of the built-in Itokawa demo leg closest to 200 samples, at 1/2000 with the default
/// facility.
pub fn probe_batch() -> ProbeBatch {
    use crate::mission::{demo, legs, SegmentConfig};
    let m = demo::demo(demo::Body::Itokawa).mission;
    let all = legs::segment(&m, &SegmentConfig::default());
    let leg = all
        .iter()
        .min_by_key(|l| (l.len() as i64 - 200).abs())
        .expect("the demo mission has legs");
    let fac = crate::facility::Facility::default();
    let h = leg.hemisphere;
    let ev = Evaluator::new(&fac, 1.0 / 2000.0, h);
    let d = LegData::new(leg.samples(&m), &fac, h);
    let cells = Grid::new(16, 2, 4, 0.01).expect("probe grid").points();
    let samples = downsample_indices(d.len(), Some(32));
    ProbeBatch { ev, d, cells, samples }
}

/// A batch the probe times: cells over samples of one leg.
pub struct ProbeBatch {
    pub ev: Evaluator,
    pub d: LegData,
    pub cells: Vec<[f64; 3]>,
    pub samples: Vec<usize>,
}

/// The probe's figures and both engines' summaries of the batch.
pub struct ProbeResult {
    pub probe: Probe,
    pub cpu: Vec<CellSummary>,
    pub gpu: Option<Vec<CellSummary>>,
}

/// Time `cpu` and `gpu` (when given) on the batch through [`Engine::evaluate`] and choose the
/// GPU when it is [`PROBE_MARGIN`] times faster, else the CPU. Returns the figures and the
/// summaries of both.
pub fn probe(cpu: &mut Engine, gpu: Option<&mut Engine>, batch: &ProbeBatch) -> Result<ProbeResult, ExploreError> {
    let t0 = std::time::Instant::now();
    let ProbeBatch { ev, d, cells, samples } = batch;
    let work = (cells.len() * samples.len()) as f64;
    let time = |e: &mut Engine| -> Result<(f64, Vec<CellSummary>), ExploreError> {
        let mut out = e.evaluate(ev, d, cells, samples, &|_| {})?;
        let mut best = f64::INFINITY;
        for _ in 0..PROBE_REPEATS {
            let t = std::time::Instant::now();
            out = e.evaluate(ev, d, cells, samples, &|_| {})?;
            best = best.min(t.elapsed().as_secs_f64());
        }
        Ok((work / best.max(1e-9), out))
    };
    let (cpu_per_s, cpu_out) = time(cpu)?;
    let (mut gpu_per_s, mut gpu_out, mut gpu_adapter, mut gpu_error) = (None, None, None, None);
    if let Some(g) = gpu {
        gpu_adapter = Some(g.info().adapter);
        match time(g) {
            Ok((r, o)) => {
                gpu_per_s = Some(r);
                gpu_out = Some(o);
            }
            Err(e) => gpu_error = Some(e.to_string()),
        }
    }
    let (max_g_diff, misclassified) = match &gpu_out {
        Some(g) => {
            let mut worst = 0.0f64;
            let mut mis = 0;
            for (a, b) in g.iter().zip(&cpu_out) {
                if b.group_max[REACH_GROUP] <= 0.0 && b.g_max.abs() <= 50.0 {
                    worst = worst.max((a.g_max - b.g_max).abs());
                }
                mis += (a.feasible() != b.feasible() && b.g_max.abs() >= 1e-3) as usize;
            }
            (Some(worst), Some(mis))
        }
        None => (None, None),
    };
    let chosen = match gpu_per_s {
        Some(g) if g > PROBE_MARGIN * cpu_per_s => BackendKind::Gpu,
        _ => BackendKind::Cpu,
    };
    Ok(ProbeResult {
        probe: Probe {
            cells: cells.len(),
            samples: samples.len(),
            cpu_per_s,
            gpu_per_s,
            gpu_adapter,
            gpu_error,
            max_g_diff,
            misclassified,
            seconds: t0.elapsed().as_secs_f64(),
            chosen,
        },
        cpu: cpu_out,
        gpu: gpu_out,
    })
}

impl Engine {
    /// Choose per [`Backend`]; `Auto` runs the probe once ([`probe`], its figures kept with the
    /// engine and reported by [`Engine::info`]).
    pub fn new(backend: Backend) -> Result<Self, ExploreError> {
        match backend {
            Backend::Cpu => Ok(Engine::Cpu),
            Backend::Gpu => match gpu::GpuExplorer::new(false) {
                Ok(Some(g)) => Ok(Engine::Gpu(Box::new(g))),
                Ok(None) => Err(ExploreError::NoAdapter),
                Err(e) => Err(ExploreError::Gpu(e)),
            },
            Backend::Auto => {
                let t0 = std::time::Instant::now();
                let (mut gpu, open_error) = match gpu::GpuExplorer::new(false) {
                    Ok(Some(g)) => (Some(Engine::Gpu(Box::new(g))), None),
                    Ok(None) => (None, None),
                    Err(e) => (None, Some(e.to_string())),
                };
                let mut cpu = Engine::Cpu;
                let mut probe = probe(&mut cpu, gpu.as_mut(), &probe_batch())?.probe;
                probe.gpu_error = probe.gpu_error.or(open_error);
                probe.seconds = t0.elapsed().as_secs_f64();
                let engine = match (probe.chosen, gpu) {
                    (BackendKind::Gpu, Some(g)) => g,
                    _ => cpu,
                };
                Ok(Engine::Auto(Box::new(AutoChoice { engine, probe })))
            }
        }
    }

    /// The probe's figures when this engine was chosen by `auto`.
    pub fn probe(&self) -> Option<&Probe> {
        match self {
            Engine::Auto(a) => Some(&a.probe),
            _ => None,
        }
    }

    pub fn info(&self) -> BackendInfo {
        match self {
            Engine::Cpu => BackendInfo {
                kind: BackendKind::Cpu,
                adapter: format!("rayon f64, {} threads", rayon::current_num_threads()),
                software: false,
                probe: None,
            },
            Engine::Gpu(g) => {
                let i = g.info();
                BackendInfo {
                    kind: BackendKind::Gpu,
                    adapter: format!("{} ({}, {})", i.name, i.backend, i.device_type),
                    software: i.software,
                    probe: None,
                }
            }
            Engine::Auto(a) => BackendInfo {
                probe: Some(a.probe.clone()),
                ..a.engine.info()
            },
        }
    }

    /// Evaluate every cell of `grid` over `samples`, in chunks of at most `chunk` cells (0:
    /// [`STREAM_CHUNK`]) whose x are generated from the grid per chunk, handing each chunk to
    /// `sink` in cell order. Peak memory is that of one chunk, whatever the grid's size.
    pub fn evaluate_grid<E: From<ExploreError>>(
        &mut self,
        ev: &Evaluator,
        d: &LegData,
        grid: &Grid,
        samples: &[usize],
        chunk: usize,
        mut sink: impl FnMut(GridChunk<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let chunk = if chunk == 0 { STREAM_CHUNK } else { chunk };
        let n = grid.cells();
        let mut first = 0;
        while first < n {
            let end = (first + chunk).min(n);
            let points = grid.points_in(first..end);
            let cells = self.evaluate(ev, d, &points, samples, &|_| {})?;
            sink(GridChunk {
                first,
                points: &points,
                cells: &cells,
            })?;
            first = end;
        }
        Ok(())
    }

    /// The verdict of `cells` over `samples`: every cell's [`CellSummary::feasible`] is the
    /// reference's, and a feasible cell's summary is [`Engine::evaluate`]'s to rounding; an
    /// infeasible cell holds one violated row as found (`g_max > 0`, cost NaN). On the CPU this is
    /// the verdict-only walk ([`Reduction::Verdict`], with the path-free pre-check of
    /// [`crate::verdict::classify_scenes`]) in SIMD lanes ([`simd`]: values within about 1e-14
    /// of the reference's on the demo legs, cells near the boundary or a near-tie walked by the
    /// reference); a GPU engine evaluates in full.
    pub fn classify(
        &mut self,
        ev: &Evaluator,
        d: &LegData,
        cells: &[[f64; 3]],
        samples: &[usize],
    ) -> Result<Vec<CellSummary>, ExploreError> {
        match self {
            Engine::Cpu => Ok(fast::evaluate(ev, d, cells, samples, Reduction::Verdict)),
            Engine::Gpu(_) => self.evaluate(ev, d, cells, samples, &|_| {}),
            Engine::Auto(a) => a.engine.classify(ev, d, cells, samples),
        }
    }

    /// Cells per chunk when a grid streams through this engine over `n_samples` samples
    /// ([`explore`]): [`EXPLORE_CHUNK`] on the CPU (progress per chunk); on a GPU at least one
    /// dispatch batch ([`gpu::GpuExplorer::chunk_cells`]), so streaming adds no round trips.
    pub fn stream_chunk(&self, n_samples: usize) -> usize {
        match self {
            Engine::Cpu => EXPLORE_CHUNK,
            Engine::Gpu(g) => g.chunk_cells(n_samples).max(EXPLORE_CHUNK),
            Engine::Auto(a) => a.engine.stream_chunk(n_samples),
        }
    }

    /// Whether [`Engine::classify`] is cheaper than [`Engine::evaluate`] here (the CPU's
    /// verdict-only walk; a GPU engine evaluates in full either way).
    pub fn has_verdict_only_walk(&self) -> bool {
        match self {
            Engine::Cpu => true,
            Engine::Gpu(_) => false,
            Engine::Auto(a) => a.engine.has_verdict_only_walk(),
        }
    }

    /// Summaries for [`seeds`] (basins of feasible cells by cost when any cell is feasible,
    /// local minima of the violation otherwise): the verdict first ([`Engine::classify`]), and a
    /// full evaluation only when fewer than `feasible_needed` cells are feasible (the violations
    /// are then needed everywhere). The seeds are the same as from [`Engine::evaluate`]; for the
    /// `n` best cells alone, [`Engine::best_cells`] needs less.
    pub fn summaries_for_choice(
        &mut self,
        ev: &Evaluator,
        d: &LegData,
        cells: &[[f64; 3]],
        samples: &[usize],
        feasible_needed: usize,
    ) -> Result<Vec<CellSummary>, ExploreError> {
        if !self.has_verdict_only_walk() {
            return self.evaluate(ev, d, cells, samples, &|_| {});
        }
        let v = self.classify(ev, d, cells, samples)?;
        if v.iter().filter(|c| c.feasible()).count() >= feasible_needed.max(1) {
            Ok(v)
        } else {
            self.evaluate(ev, d, cells, samples, &|_| {})
        }
    }

    /// The `n` best cells by [`best_first`] (feasible by cost, then least violation), found
    /// with as little full evaluation as the order allows: the verdict first
    /// ([`Engine::classify`]); when fewer than `n` cells are feasible, the infeasible ones are
    /// evaluated in full in the order of their classification's violated row (a lower bound of
    /// their worst row, to rounding), and the search stops once that bound exceeds the worst of
    /// the least violations kept. The picks are those of `best_first` over full summaries, exactly.
    pub fn best_cells(
        &mut self,
        ev: &Evaluator,
        d: &LegData,
        cells: &[[f64; 3]],
        samples: &[usize],
        n: usize,
    ) -> Result<BestCells, ExploreError> {
        let n = n.max(1);
        if !self.has_verdict_only_walk() {
            let verdicts = self.evaluate(ev, d, cells, samples, &|_| {})?;
            let picks = best_first(&verdicts, n);
            return Ok(BestCells {
                full_evaluations: cells.len(),
                verdicts,
                picks,
            });
        }
        let mut verdicts = self.classify(ev, d, cells, samples)?;
        let mut picks = best_first(&verdicts, n);
        picks.retain(|&c| verdicts[c].feasible());
        // The picks' summaries exactly (the classification's are the reference's to rounding).
        let xs: Vec<[f64; 3]> = picks.iter().map(|&c| cells[c]).collect();
        for (&c, s) in picks.iter().zip(fast::exact(ev, d, &xs, samples)) {
            verdicts[c] = s;
        }
        let mut full_evaluations = picks.len();
        if picks.len() < n {
            let k = n - picks.len();
            let mut candidates: Vec<usize> = (0..cells.len()).filter(|&c| !verdicts[c].feasible()).collect();
            candidates.sort_by(|&a, &b| verdicts[a].g_max.total_cmp(&verdicts[b].g_max).then(a.cmp(&b)));
            // Least violations found so far, exact: (g_max, cell), in `best_first` order.
            let mut kept: Vec<(f64, usize)> = Vec::with_capacity(k + LOWER_BOUND_BATCH);
            for batch in candidates.chunks(LOWER_BOUND_BATCH) {
                if kept.len() == k && verdicts[batch[0]].g_max - LOWER_BOUND_SLACK > kept[k - 1].0 {
                    break;
                }
                let xs: Vec<[f64; 3]> = batch.iter().map(|&c| cells[c]).collect();
                let full = fast::exact(ev, d, &xs, samples);
                full_evaluations += batch.len();
                for (&c, s) in batch.iter().zip(full) {
                    kept.push((s.g_max, c));
                    verdicts[c] = s;
                }
                kept.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                kept.truncate(k);
            }
            picks.extend(kept.iter().map(|&(_, c)| c));
        }
        Ok(BestCells {
            verdicts,
            picks,
            full_evaluations,
        })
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
                for chunk in cells.chunks(g.chunk_cells(samples.len())) {
                    let part = g.evaluate(ev, d, chunk, samples)?;
                    out.extend(part);
                    progress(out.len());
                }
                Ok(out)
            }
            Engine::Auto(a) => a.engine.evaluate(ev, d, cells, samples, progress),
        }
    }
}

/// Cells the bounded search of [`Engine::best_cells`] evaluates in full at a time.
const LOWER_BOUND_BATCH: usize = 8;

/// How far a classification's violated row may lie above the cell's worst row (the pre-check
/// evaluates at principal angles: rounding, [`crate::verdict::PRECHECK_TOLERANCE`]).
const LOWER_BOUND_SLACK: f64 = crate::verdict::PRECHECK_TOLERANCE;

/// What [`Engine::best_cells`] found.
#[derive(Debug, Clone)]
pub struct BestCells {
    /// Every cell's verdict ([`CellSummary::feasible`] as the reference); the summary is the
    /// full one for feasible cells and for the infeasible cells evaluated in full, else the
    /// classification's (one violated row).
    pub verdicts: Vec<CellSummary>,
    /// The best cells by [`best_first`], best first.
    pub picks: Vec<usize>,
    /// Infeasible cells evaluated in full to rank the least violations.
    pub full_evaluations: usize,
}

/// The first `n` (at least 1) cells by "feasible, lowest cost first, then least violation",
/// ties to the lower index.
pub fn best_first(cells: &[CellSummary], n: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by(|&a, &b| {
        let (ca, cb) = (&cells[a], &cells[b]);
        match (ca.feasible(), cb.feasible()) {
            (true, false) => std::cmp::Ordering::Less,
            (false, true) => std::cmp::Ordering::Greater,
            (true, true) => ca.cost.total_cmp(&cb.cost).then(a.cmp(&b)),
            (false, false) => ca.g_max.total_cmp(&cb.g_max).then(a.cmp(&b)),
        }
    });
    order.truncate(n.max(1));
    order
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
        h.extend(GROUP_NAMES.iter().map(|s| s.to_string()));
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
        for g in 0..GROUPS {
            r.push(format!("{}", c.group_max[g]));
        }
        r.push(format!("{}", c.g_max));
        r.push(c.infeasible_samples.to_string());
        r.push(format!("{}", c.cost));
        r.push((if c.feasible() { "1" } else { "0" }).into());
        r
    }

    /// Heatmap panels of one kept x2 slice ([`Exploration::slices`]): (feasible domain as
    /// g_max, cost with infeasible masked), with `seeds` marked where they lie in the slice.
    pub fn slice_panels(
        &self,
        slice: &stream::Slice,
        label: &str,
        seeds: &[Seed],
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
        let x_range = (-180.0, 180.0);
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
        let dom = HeatmapPanel {
            title: format!(
                "{label} feasible domain, x2 = {x2:.4} rad/s facility ({:.1} % feasible{evaluated_note})",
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
            masked: any_settled.then_some(settled),
            masked_label: "settled, not evaluated (adaptive)".into(),
            marks: marks.clone(),
            marks_label: marks_label.clone(),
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
            masked: Some(cost_mask),
            masked_label: if any_settled {
                "infeasible or not evaluated".into()
            } else {
                "infeasible cell".into()
            },
            marks,
            marks_label,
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
        assert_eq!(GROUP_NAMES[REACH_GROUP], "reach");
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
