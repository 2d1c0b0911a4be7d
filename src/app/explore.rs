//! `explore`: the feasibility-domain explorer over x = (x1 [rad], x2 [rad per facility second],
//! x3 [-]) on one leg, at one length scale or several side by side. Writes `grid.csv`,
//! `summary.json` ([`crate::products::ExploreSummary`]) and the domain and cost heatmaps of the
//! x2 = 0 slice and of the best seed's slice; with several scales, `compare_scales.png` and
//! `compare_scales.json` ([`crate::products::ScaleFraction`]). With plans (`--plan`, one per
//! scale) each scale is explored on the leg's planned setup (lamp pose and rail, as `map --plan`
//! maps it), else on the facility's own; with a mapped folder (`--map`) the leg's mapped optima
//! are drawn on the maps. Titles say which setup.

use super::{scale_label, AppError, LegSetup};
use crate::io::write_json;
use crate::mission::legs::Leg;
use crate::products::{ExploreSummary, ScaleFraction};
use std::path::{Path, PathBuf};

/// What `explore` needs.
pub struct ExploreRequest {
    pub mission: PathBuf,
    pub leg: String,
    pub scales: Vec<f64>,
    /// The grid over x (with its x2 half-range).
    pub grid: crate::explore::Grid,
    pub backend: crate::explore::Backend,
    pub downsample: Option<usize>,
    /// Evaluate adaptively (coarse lattice refined near the boundary and the cost minimum).
    pub adaptive: Option<crate::explore::adaptive::AdaptiveSettings>,
    pub facility: Option<PathBuf>,
    /// `--body` / `--shape`: the target body of a mission that names none (as for `plan`, so
    /// that a plan made with `--body` is explored on the same mockup).
    pub body: Option<crate::mission::body::TargetBody>,
    /// `plan.json` files from `raffaello plan` (one per explored scale): explore on the leg's
    /// planned setup; empty: the facility's own lamp and rail.
    pub plans: Vec<PathBuf>,
    /// A folder written by `map` / `map-at`: the leg's mapped optima (pieces of this leg at this
    /// scale) are marked on the maps.
    pub map_dir: Option<PathBuf>,
    pub out: PathBuf,
}

/// The x of every mapped piece of leg `leg` at length scale `scale` in `map_dir/legs/*/`
/// (`map`'s pieces by their `parent`, `map-at`'s by their `leg`), sorted by folder.
pub fn mapped_optima(map_dir: &Path, leg: &str, scale: f64) -> Result<Vec<[f64; 3]>, AppError> {
    #[derive(serde::Deserialize)]
    struct Head {
        leg: String,
        #[serde(default)]
        parent: Option<String>,
        x: [f64; 3],
        scale: f64,
    }
    let legs = map_dir.join("legs");
    let rd = std::fs::read_dir(&legs).map_err(|e| crate::io::IoError::new(&legs, e))?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("solution.json").is_file())
        .collect();
    dirs.sort();
    let mut out = Vec::new();
    for d in dirs {
        let h: Head = crate::products::read_json(&d.join("solution.json"), "solution.json")?;
        let of_leg = h.parent.as_deref().unwrap_or(&h.leg) == leg;
        if of_leg && (h.scale - scale).abs() <= 1e-12 * scale {
            out.push(h.x);
        }
    }
    Ok(out)
}

/// What an exploration marks and says about its setup: the optima drawn on the maps and the
/// setup named in the titles.
#[derive(Debug, Clone, Default)]
pub struct Marks {
    /// x of the mapped optima to draw (x1 [rad], x2 [rad/s], x3 [-]).
    pub optima: Vec<[f64; 3]>,
    /// The setup in words, e.g. `planned setup: lamp az090_d1.8_h1.2, rail 0.5 m`.
    pub setup: String,
}

/// The setup words of a leg explored on `fac`: the plan's lamp pose when planned.
pub fn setup_words(plan: Option<&crate::plan::Plan>, leg: &str, fac: &crate::facility::Facility) -> String {
    match plan.and_then(|p| p.legs.iter().find(|l| l.leg == leg)) {
        Some(l) => format!("planned setup: lamp {}, rail {} m", l.lamp_name, fac.rail.position),
        None => format!("facility's own lamp, rail {} m", fac.rail.position),
    }
}

fn progress_bar(len: u64, msg: String) -> indicatif::ProgressBar {
    // Issue 16: a bar on a terminal, plain periodic lines on stderr when redirected.
    crate::progress::bar(len, msg, "cells")
}

/// How a leg's x space is sampled: the grid, the leg samples used, dense or adaptive.
#[derive(Debug, Clone, Copy)]
pub struct Sampling {
    pub grid: crate::explore::Grid,
    /// Evaluate on this many samples of the leg (both ends kept); `None`: every sample.
    pub downsample: Option<usize>,
    /// Adaptive refinement ([`crate::explore::adaptive`]); `None`: every cell.
    pub adaptive: Option<crate::explore::adaptive::AdaptiveSettings>,
}

/// Explore one leg on its setup and write grid.csv, summary.json and the heatmaps into `dir`.
pub fn explore_one(
    engine: &mut crate::explore::Engine,
    mission_name: &str,
    leg: &Leg,
    setup: &LegSetup,
    sampling: &Sampling,
    marks: &Marks,
    dir: &Path,
) -> Result<(ExploreSummary, crate::explore::Exploration), AppError> {
    let Sampling {
        grid,
        downsample,
        adaptive,
    } = *sampling;
    let adaptive = adaptive.as_ref();
    let (scale, fac, d) = (setup.scale(), setup.facility(), setup.data());
    let pb = progress_bar(grid.cells() as u64, format!("leg {} at {}", leg.id, scale_label(scale)));
    crate::io::create_dir_all(dir)?;
    // grid.csv streams as the cells are evaluated (into its temporary file, renamed at the end).
    let header = crate::explore::Exploration::csv_header();
    let csv_path = dir.join("grid.csv");
    let mut failed: Option<crate::explore::ExploreError> = None;
    let mut result: Option<crate::explore::Exploration> = None;
    let written = crate::io::write_atomic_with(&csv_path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(&header).map_err(std::io::Error::other)?;
        let rows = |x: &[f64; 3], c: &crate::constraints::CellSummary| -> Result<(), RowError> {
            out.write_record(crate::explore::Exploration::csv_row(x, c))
                .map_err(|e| RowError::Io(std::io::Error::other(e)))
        };
        let req = crate::explore::ExploreRequest {
            ev: setup.evaluator(),
            d,
            grid,
            downsample,
        };
        let ex = match adaptive {
            None => crate::explore::explore(engine, req, &|done| pb.set_position(done as u64), rows),
            Some(set) => crate::explore::explore_adaptively(engine, req, set, rows),
        };
        match ex {
            Ok(ex) => result = Some(ex),
            Err(RowError::Io(e)) => return Err(e),
            Err(RowError::Explore(e)) => {
                failed = Some(e);
                return Err(std::io::Error::other("exploration failed"));
            }
        }
        out.flush()
    });
    pb.finish_and_clear();
    if let Some(e) = failed {
        return Err(e.into());
    }
    written?;
    let ex = result.expect("written means explored");
    let best = ex.seeds.clone();
    let feasible_cells = ex.feasible_cells;
    let summary = ExploreSummary {
        mission: mission_name.to_string(),
        leg: leg.id.clone(),
        scale,
        scale_label: scale_label(scale),
        rail_position: fac.rail.position,
        grid,
        backend: ex.backend.clone(),
        cells: grid.cells(),
        samples: d.len(),
        samples_used: ex.samples_used,
        feasible_cells,
        feasible_fraction: ex.feasible_fraction(),
        best_cells: best.clone(),
        seconds: ex.seconds,
        cell_samples_per_second: (ex.evaluations * ex.samples_used) as f64 / ex.seconds.max(1e-12),
        adaptive: match (adaptive, &ex.evaluations_per_level) {
            (Some(set), Some(levels)) => Some(crate::products::AdaptiveReport {
                settings: *set,
                evaluations: ex.evaluations,
                evaluations_per_level: levels.clone(),
            }),
            _ => None,
        },
    };
    write_json(&dir.join("summary.json"), &summary)?;
    // The x2 slices worth drawing: the middle one (x2 = 0 for odd counts) and the best seed's.
    for slice in &ex.slices {
        let i2 = slice.i2;
        let label = format!("leg {} at {}", leg.id, scale_label(scale));
        let (dom, cost) = crate::plot::slices::slice_panels(&ex, slice, &label, &best, &marks.optima);
        // File names give the slice's x2 value [rad per facility second] (issue 16).
        let x2_name = format!("{:.4}", grid.x2(i2) + 0.0);
        let setup_words = if marks.setup.is_empty() {
            format!("rail at {} m", fac.rail.position)
        } else {
            marks.setup.clone()
        };
        crate::plot::render_heatmaps(
            &dir.join(format!("domain_x2_{x2_name}.png")),
            &[dom],
            &format!("Feasible domain (thesis fig. 8) — {label}, {setup_words}"),
        )?;
        crate::plot::render_heatmaps(
            &dir.join(format!("cost_x2_{x2_name}.png")),
            &[cost],
            &format!("Cost domain (thesis fig. 9) — {label}, {setup_words}"),
        )?;
    }
    Ok((summary, ex))
}

/// Why a streamed row could not be written: the evaluation or the file.
enum RowError {
    Explore(crate::explore::ExploreError),
    Io(std::io::Error),
}

impl From<crate::explore::ExploreError> for RowError {
    fn from(e: crate::explore::ExploreError) -> Self {
        RowError::Explore(e)
    }
}

/// `explore`: one scale, or several side by side with `--compare-scales`.
pub fn explore_cmd(req: &ExploreRequest) -> Result<String, AppError> {
    // Issue 16: check the inputs before probing for a GPU (no adapter noise on a bad argument).
    // The facility the exploration runs on (with the mission's body as its mockup), so that a
    // plan is checked against what `plan` saw.
    let plans: Vec<&Path> = req.plans.iter().map(PathBuf::as_path).collect();
    let loaded = super::load(&super::Inputs {
        leg: Some(&req.leg),
        plans: &plans,
        ..super::Inputs::new(&req.mission, req.facility.as_deref(), req.body.as_ref())
    })?;
    let mut optima = Vec::new();
    if let Some(m) = &req.map_dir {
        for &scale in &req.scales {
            optima.extend(mapped_optima(m, &req.leg, scale)?.into_iter().map(|x| (scale, x)));
        }
    }
    let mut engine = crate::explore::Engine::new(req.backend)?;
    explore_with(&mut engine, req, &loaded, &optima)
}

/// [`explore_cmd`] on an engine the caller keeps (one wgpu context for several explorations)
/// and inputs it loaded ([`super::load`]; their plans one per scale, none: the facility's own
/// setup), with the optima to draw as (length scale they were mapped at, x): each is drawn on
/// the maps of its own scale only. The request's mission, facility, body and plan paths are
/// not read again.
pub fn explore_with(
    engine: &mut crate::explore::Engine,
    req: &ExploreRequest,
    loaded: &super::Loaded,
    optima: &[(f64, [f64; 3])],
) -> Result<String, AppError> {
    let grid = req.grid;
    let (lm, fac, plans) = (&loaded.mission, &loaded.facility, &loaded.plans[..]);
    let leg = lm.leg(&req.leg)?.clone();
    let info = engine.info();
    let mut text = format!("backend: {info}\n");
    let mut results = Vec::new();
    for &scale in &req.scales {
        let dir = if req.scales.len() == 1 {
            req.out.clone()
        } else {
            req.out.join(format!("scale_1_{}", (1.0 / scale).round()))
        };
        let plan = plan_for_scale(plans, scale)?;
        let setup = super::leg_setup(fac, plan, &leg, leg.samples(&lm.mission), scale)?;
        let marks = Marks {
            optima: optima
                .iter()
                .filter(|(s, _)| (s - scale).abs() <= 1e-12 * scale)
                .map(|(_, x)| *x)
                .collect(),
            setup: setup_words(plan, &leg.id, setup.facility()),
        };
        let sampling = Sampling {
            grid,
            downsample: req.downsample,
            adaptive: req.adaptive,
        };
        let (s, ex) = explore_one(engine, &lm.mission.name, &leg, &setup, &sampling, &marks, &dir)?;
        let best_row = best_cell_row(&s, &setup, req.downsample)?;
        text.push_str(&scale_report(&s, &marks, &dir));
        // Only the middle slice's domain panel is kept for the side-by-side figure (not the
        // whole grid of every scale).
        let label = format!(
            "{}, {}",
            s.scale_label,
            marks.setup.trim_start_matches("planned setup: ")
        );
        let panel = (req.scales.len() > 1)
            .then(|| {
                ex.slice(grid.centre_slice())
                    .map(|sl| crate::plot::slices::slice_panels(&ex, sl, &label, &s.best_cells, &marks.optima).0)
            })
            .flatten();
        drop(ex);
        results.push((s, panel, plan.is_some(), best_row));
    }
    if results.len() > 1 {
        text.push_str(&compare_scales(req, &leg.id, &results)?);
    }
    // The closing verdict: the best cell of the (last) exploration.
    let (last, _, _, row) = results.last().expect("at least one scale");
    text.push_str(&explore_verdict(last, row.as_deref().unwrap_or("")));
    text.push('\n');
    Ok(text)
}

/// One explored scale as [`explore_with`] keeps it: the summary, the middle slice's domain
/// panel (with several scales), whether it ran on a plan, and the best cell's worst row.
type ScaleResult = (ExploreSummary, Option<crate::plot::HeatmapPanel>, bool, Option<String>);

/// The plan of length scale `scale` among `plans` (`None` when there are no plans: the
/// facility's own setup); an error when plans were given but none is of this scale.
fn plan_for_scale(plans: &[crate::plan::Plan], scale: f64) -> Result<Option<&crate::plan::Plan>, AppError> {
    if plans.is_empty() {
        return Ok(None);
    }
    Ok(Some(
        plans
            .iter()
            .find(|p| (p.scale - scale).abs() <= 1e-12 * scale)
            .ok_or_else(|| AppError::PlanForScale {
                scale: scale_label(scale),
                plans: plans
                    .iter()
                    .map(|p| scale_label(p.scale))
                    .collect::<Vec<_>>()
                    .join(", "),
            })?,
    ))
}

/// The best cell's worst row, for the verdict line: one cell on the f64 reference.
fn best_cell_row(s: &ExploreSummary, setup: &LegSetup, downsample: Option<usize>) -> Result<Option<String>, AppError> {
    Ok(match s.best_cells.first() {
        Some(b) => {
            let idx = crate::explore::downsample_indices(setup.data().len(), downsample);
            let v = crate::explore::Engine::Cpu.evaluate(setup.evaluator(), setup.data(), &[b.x], &idx, &|_| {})?;
            let roles = setup.facility().roles;
            v.first()
                .map(|c| crate::constraints::all_names(roles)[c.worst_row].clone())
        }
        None => None,
    })
}

/// The report of one explored scale: counts and time, the adaptive line, the best cells'
/// table and the folder written.
fn scale_report(s: &ExploreSummary, marks: &Marks, dir: &Path) -> String {
    let mut text = format!(
        "leg {} at {} ({}): {} cells x {} samples in {:.2} s; feasible fraction of the grid {:.2} % ({} of {} cells, every x2 slice)\n",
        s.leg,
        s.scale_label,
        marks.setup,
        s.cells,
        s.samples_used,
        s.seconds,
        100.0 * s.feasible_fraction,
        s.feasible_cells,
        s.cells
    );
    if let Some(a) = &s.adaptive {
        text.push_str(&format!(
            "  adaptive: {} of {} cells evaluated ({:.1}x fewer; per level {:?})\n",
            a.evaluations,
            s.cells,
            s.cells as f64 / a.evaluations.max(1) as f64,
            a.evaluations_per_level
        ));
    }
    let rows: Vec<Vec<String>> = s
        .best_cells
        .iter()
        .map(|b| {
            vec![
                format!("{:.2}", b.x[0].to_degrees()),
                format!("{:.5}", b.x[1]),
                format!("{:.3}", b.x[2]),
                if b.feasible { "feasible" } else { "INFEASIBLE" }.to_string(),
                format!("{:.4}", b.cost),
                format!("{:+.3e}", b.g_max),
                b.basin_cells.to_string(),
            ]
        })
        .collect();
    if !rows.is_empty() {
        text.push_str("  best cells (seeds):\n");
        for line in super::text_table(
            &[
                "x1[deg]",
                "x2[rad/s]",
                "x3[-]",
                "verdict",
                "cost[mu1]",
                "g_max",
                "basin[cells]",
            ],
            &[true, true, true, false, true, true, true],
            &rows,
        )
        .lines()
        {
            text.push_str(&format!("    {line}\n"));
        }
    }
    text.push_str(&format!("  wrote {}\n", dir.display()));
    text
}

/// The side-by-side products of several scales of leg `leg_id`: `compare_scales.png` (the
/// middle slices' domain panels, one colour range) and `compare_scales.json`; returns the
/// report's line naming the figure.
fn compare_scales(req: &ExploreRequest, leg_id: &str, results: &[ScaleResult]) -> Result<String, AppError> {
    let panels: Vec<_> = results.iter().filter_map(|(_, p, _, _)| p.clone()).collect();
    let path = req.out.join("compare_scales.png");
    let title = results
        .iter()
        .map(|(s, _, _, _)| {
            format!(
                "{}: feasible fraction of the grid {:.1} %",
                s.scale_label,
                100.0 * s.feasible_fraction
            )
        })
        .collect::<Vec<_>>()
        .join("   vs   ");
    let setups = if results.iter().all(|(_, _, planned, _)| *planned) {
        "each scale on its own planned setup"
    } else {
        "the facility's own lamp and rail at every scale"
    };
    crate::plot::render_heatmaps(&path, &panels, &format!("Leg {leg_id}: {title} ({setups})"))?;
    let cmp: Vec<ScaleFraction> = results
        .iter()
        .map(|(s, _, _, _)| ScaleFraction {
            scale: s.scale_label.clone(),
            rail_position: s.rail_position,
            feasible_fraction: s.feasible_fraction,
            feasible_cells: s.feasible_cells,
            cells: s.cells,
        })
        .collect();
    write_json(&req.out.join("compare_scales.json"), &crate::products::sorted(&cmp))?;
    Ok(format!("side by side: {}\n", path.display()))
}

/// The closing verdict line of an exploration: FEASIBLE when a cell is feasible on every
/// sample used, with the best cell; else INFEASIBLE with the least violation found.
pub fn explore_verdict(s: &ExploreSummary, worst_row: &str) -> String {
    match s.best_cells.first() {
        None => "INFEASIBLE: no cell evaluated".into(),
        Some(b) => {
            let what = if b.feasible {
                format!(
                    "{} of {} cells feasible on the {} samples used",
                    s.feasible_cells, s.cells, s.samples_used
                )
            } else {
                format!("no cell feasible on the {} samples used", s.samples_used)
            };
            let row = worst_row;
            format!(
                "{}: {what} at {}; best cell x = ({:.2} deg, {:.5} rad/s, {:.3}), worst row {} = {}",
                if b.feasible { "FEASIBLE" } else { "INFEASIBLE" },
                s.scale_label,
                b.x[0].to_degrees(),
                b.x[1],
                b.x[2],
                row,
                super::g_text(b.g_max, row)
            )
        }
    }
}
