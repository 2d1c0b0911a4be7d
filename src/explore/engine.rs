//! The explorer's engines: the f64 CPU walk ([`super::fast`], rayon) and the WGSL shader
//! through wgpu ([`super::gpu`]), with the `auto` probe that times both on a fixed batch and
//! keeps the GPU only when it is [`PROBE_MARGIN`] times faster; full summaries, the verdict-only
//! classification, and the bounded search for the best cells ([`Engine::best_cells`]). Units as
//! in [`crate::verdict`].

use super::{downsample_indices, fast, gpu, ExploreError, Grid, EXPLORE_CHUNK};
use crate::constraints::{CellSummary, Evaluator};
use crate::leg::LegModel;
use crate::mapping::LegData;
use crate::verdict::Reduction;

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
    /// Where the path rows and the between-samples reserve ([`crate::path_rows`]) are judged:
    /// the shader evaluates the 161 rows only, so with a GPU engine the cells it finds feasible
    /// are judged again on the CPU (`"cpu, for the cells the shader finds feasible"`); on the CPU
    /// the walk judges them itself (`"cpu"`).
    #[serde(default)]
    pub path_rows: String,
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
pub(crate) const REACH_GROUP: usize = crate::constraints::Group::Reach.index();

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

/// What [`Engine::evaluate_grid`] evaluates: every cell of `grid` for one leg (its evaluator
/// and data) over `samples`, streamed in chunks of at most `chunk` cells (0: [`STREAM_CHUNK`]).
#[derive(Clone, Copy)]
pub struct GridRequest<'a> {
    pub ev: &'a Evaluator,
    pub d: &'a LegData,
    pub grid: &'a Grid,
    pub samples: &'a [usize],
    pub chunk: usize,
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
    let model = LegModel::new(&fac, 1.0 / 2000.0, h);
    let d = model.data(leg.samples(&m));
    let cells = Grid::new(16, 2, 4, 0.01).expect("probe grid").points();
    let samples = downsample_indices(d.len(), Some(32));
    ProbeBatch {
        model,
        d,
        cells,
        samples,
    }
}

/// A batch the probe times: cells over samples of one leg.
pub struct ProbeBatch {
    pub model: LegModel,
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
    let ProbeBatch {
        model,
        d,
        cells,
        samples,
    } = batch;
    let ev = model.evaluator();
    let work = (cells.len() * samples.len()) as f64;
    let time = |e: &mut Engine| -> Result<(f64, Vec<CellSummary>), ExploreError> {
        let mut out = e.evaluate(ev, d, cells, samples, &|_| {})?;
        let mut best = f64::INFINITY;
        for _ in 0..PROBE_REPEATS {
            let t = std::time::Instant::now();
            out = e.evaluate(ev, d, cells, samples, &|_| {})?;
            best = best.min(t.elapsed().as_secs_f64());
        }
        Ok((work / best.max(crate::tolerance::TIME_S), out))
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
                path_rows: PATH_ROWS_CPU.into(),
                probe: None,
            },
            Engine::Gpu(g) => {
                let i = g.info();
                BackendInfo {
                    kind: BackendKind::Gpu,
                    adapter: format!("{} ({}, {})", i.name, i.backend, i.device_type),
                    software: i.software,
                    path_rows: PATH_ROWS_GPU.into(),
                    probe: None,
                }
            }
            Engine::Auto(a) => BackendInfo {
                probe: Some(a.probe.clone()),
                ..a.engine.info()
            },
        }
    }

    /// Evaluate every cell of the job's `grid` over its `samples`, in chunks of at most `chunk`
    /// cells (0: [`STREAM_CHUNK`]) whose x are generated from the grid per chunk, handing each chunk to
    /// `sink` in cell order. Peak memory is that of one chunk, whatever the grid's size.
    pub fn evaluate_grid<E: From<ExploreError>>(
        &mut self,
        job: GridRequest<'_>,
        mut sink: impl FnMut(GridChunk<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let GridRequest {
            ev,
            d,
            grid,
            samples,
            chunk,
        } = job;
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
            // The seeds of a leg without a domain come from these: the reference's summaries.
            Ok(fast::exact(ev, d, cells, samples))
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
                    let mut part = g.evaluate(ev, d, chunk, samples)?;
                    judge_path_rows_on_cpu(ev, d, chunk, samples, &mut part);
                    out.extend(part);
                    progress(out.len());
                }
                Ok(out)
            }
            Engine::Auto(a) => a.engine.evaluate(ev, d, cells, samples, progress),
        }
    }
}

/// [`BackendInfo::path_rows`] of the CPU engine.
pub const PATH_ROWS_CPU: &str = "cpu";
/// [`BackendInfo::path_rows`] of a GPU engine.
pub const PATH_ROWS_GPU: &str = "cpu, for the cells the shader finds feasible";

/// What the shader does not judge ([`crate::path_rows`]: the path rows and the between-samples
/// reserve), judged on the CPU: a cell the shader finds feasible on the 161 rows is evaluated
/// again by the CPU walk ([`fast::evaluate`], full summary), which judges everything; a cell the
/// shader refuses stays refused (the reserve only raises rows, the path rows only add some) and
/// keeps its shader summary, with the path groups NaN (not judged). With `[motion] path_rows =
/// false` nothing is handed over and the path groups are `-inf`, as on the CPU.
fn judge_path_rows_on_cpu(ev: &Evaluator, d: &LegData, cells: &[[f64; 3]], samples: &[usize], out: &mut [CellSummary]) {
    if !crate::path_rows::enabled(ev) {
        for s in out.iter_mut() {
            for g in &mut s.group_max[crate::constraints::GROUPS..] {
                *g = f64::NEG_INFINITY;
            }
        }
        return;
    }
    let again: Vec<usize> = (0..out.len()).filter(|&i| out[i].feasible()).collect();
    if again.is_empty() {
        return;
    }
    let xs: Vec<[f64; 3]> = again.iter().map(|&i| cells[i]).collect();
    for (&i, s) in again.iter().zip(fast::evaluate(ev, d, &xs, samples, Reduction::Full)) {
        out[i] = s;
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
