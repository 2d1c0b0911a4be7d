//! `map-at` (one leg at a given x) and `map` (every leg: explore, seed, refine by SQP, slice,
//! validate), and the products of a mapped piece under `OUT/legs/ID/`: `trajectory.csv`
//! ([`crate::products::TrajectoryRow`]), `solution.json` ([`crate::products::LegReport`] or
//! [`crate::products::MapAtReport`]), `validation.csv`, `facility.toml` and the figures of
//! [`super::leg_plots`]. x = (x1 [rad], x2 [rad per facility second], x3 [-]); joints in rad,
//! joint speeds in rad per facility second, poses in the facility frame F.

use super::{check_solution, scale_label, AppError, LegCheck, LegProducts, LegSetup, LoadedMission};
use crate::io::{write_atomic, write_csv, write_json};
use crate::mapping::{DiffScheme, XSpace};
use crate::mission::legs::Leg;
use crate::products::{LegReport, MapAtReport, MapSummary, TrajectoryRow};
use crate::validate::{inverse_map, ValidationSeries};
use crate::verdict::PathEval;
use std::path::{Path, PathBuf};

/// Write `dir/legs/ID/{trajectory.csv, facility.toml, validation.csv, *.png}`; returns the folder.
pub fn write_leg_products(dir: &Path, p: &LegProducts) -> Result<PathBuf, AppError> {
    let ld = dir.join("legs").join(&p.leg.id);
    crate::io::create_dir_all(&ld)?;
    TrajectoryRow::write_all(&ld.join("trajectory.csv"), &p.trajectory())?;
    let fac = p.setup.facility();
    let fac_text = format!(
        "# Resolved facility configuration used for leg {} at length scale {} (rail at {} m).\n{}",
        p.leg.id,
        scale_label(p.setup.scale()),
        fac.rail.position,
        fac.to_toml()
    );
    write_atomic(&ld.join("facility.toml"), fac_text.as_bytes())?;
    let v = p.validation;
    let d = p.setup.data();
    let vrows = (0..d.len()).map(|k| {
        vec![
            k.to_string(),
            format!("{}", d.t[k]),
            format!("{}", v.position[k]),
            format!("{}", v.velocity[k]),
            format!("{}", v.velocity_relative[k]),
            format!("{}", v.camera_attitude[k]),
            format!("{}", v.target_attitude[k]),
            format!("{}", v.sun[k]),
        ]
    });
    write_csv(
        &ld.join("validation.csv"),
        &[
            "sample",
            "t_mission",
            "position_err_m",
            "velocity_err_mps",
            "velocity_err_rel",
            "camera_attitude_err_rad",
            "target_attitude_err_rad",
            "sun_err_rad",
        ],
        vrows,
    )?;
    super::leg_plots::plot_validation(&ld.join("validation.png"), &p.leg.id, v)?;
    for robot in fac.roles.lab_order() {
        let name = fac.roles.name(robot);
        super::leg_plots::plot_joints(&ld.join(format!("joints_{name}.png")), p, robot.index())?;
    }
    super::leg_plots::plot_constraint_margins(&ld.join("constraints.png"), p)?;
    if let Some(c) = p.curves {
        super::leg_plots::plot_curves(&ld.join("curves.png"), p, c)?;
    }
    Ok(ld)
}

/// One piece mapped at a given x: what [`map_and_write`] computed and where it wrote it.
pub struct MappedLeg {
    pub folder: PathBuf,
    pub solution: PathEval,
    pub check: LegCheck,
    pub validation: ValidationSeries,
}

/// Joint solution (continuity IK), the check of all 161 rows at every sample and the inverse-map
/// validation of one piece at `x` on its setup, written under `out/legs/ID`.
pub fn map_and_write(
    out: &Path,
    leg: &Leg,
    samples: &[crate::mission::Sample],
    setup: &LegSetup,
    x: [f64; 3],
    curves: Option<&crate::curves::Curves>,
    scheme: DiffScheme,
) -> Result<MappedLeg, AppError> {
    let set = setup.settings(scheme);
    let lx = match curves {
        Some(c) => crate::mapping::LegX::with_curves(setup.facility(), x, c),
        None => crate::mapping::LegX::new(setup.facility(), x),
    };
    let solution = crate::verdict::solve_leg_lx(setup.evaluator(), setup.data(), &lx, &set);
    let check = check_solution(&solution, setup.facility().roles);
    let validation = inverse_map(samples, setup.data(), setup.evaluator(), &lx, &set, &solution);
    let folder = write_leg_products(
        out,
        &LegProducts {
            leg,
            setup,
            x,
            curves,
            scheme,
            solution: &solution,
            check: &check,
            validation: &validation,
        },
    )?;
    Ok(MappedLeg {
        folder,
        solution,
        check,
        validation,
    })
}

/// `map-at`: one leg of a mission file at a given x.
#[derive(Debug, Clone, Copy)]
pub struct MapAtRequest<'a> {
    pub mission: &'a Path,
    pub leg: &'a str,
    /// The decision vector (x1, x2, x3).
    pub x: [f64; 3],
    /// Length scale dL [facility m per mission m].
    pub scale: f64,
    /// The facility file (`None`: the default facility, or the mission's).
    pub facility: Option<&'a Path>,
    pub scheme: DiffScheme,
    /// The body the `--body` flag names.
    pub body: Option<&'a crate::mission::body::TargetBody>,
}

/// Map one leg at a given x (no optimisation) and write its products.
pub fn map_at(req: &MapAtRequest, out: &Path) -> Result<MapAtReport, AppError> {
    let MapAtRequest {
        mission,
        leg: leg_id,
        x,
        scale,
        facility,
        scheme,
        body,
    } = *req;
    XSpace::check_point(x)?;
    let loaded = super::load(&super::Inputs {
        leg: Some(leg_id),
        ..super::Inputs::new(mission, facility, body)
    })?;
    let (lm, fac) = (loaded.mission, loaded.facility);
    let leg = lm.leg(leg_id)?.clone();
    let samples = leg.samples(&lm.mission);
    let setup = LegSetup::new(&fac, scale, leg.hemisphere, samples);
    let MappedLeg {
        folder,
        solution: _,
        check,
        validation,
    } = map_and_write(out, &leg, samples, &setup, x, None, scheme)?;
    let report = MapAtReport {
        leg: leg.id.clone(),
        x,
        scale,
        hemisphere: setup.hemisphere(),
        time_scale: setup.facility().time_scale,
        samples: setup.data().len(),
        cost: check.cost,
        worst: check.worst.clone(),
        feasible: check.feasible(),
        infeasible_samples: check.infeasible_samples,
        ik_failures: check.ik_failures,
        branch: check.branch,
        validation: validation.summary(),
        folder: folder.clone(),
        body: Some(lm.body_record(&fac)),
        body_assumed: lm.mission.body.is_none(),
    };
    write_json(&folder.join("solution.json"), &report)?;
    Ok(report)
}

/// Settings of `map`.
#[derive(Debug, Clone, Default)]
pub struct MapOptions {
    pub refine: crate::refine::RefineSettings,
    /// Per-leg lamp pose and rail position (`map --plan`); `None`: the facility's own setup.
    pub plan: Option<crate::plan::Plan>,
}

/// Map every leg of a loaded mission into `out`; returns the reports of the mapped pieces.
pub fn map_mission(
    lm: &LoadedMission,
    fac0: &crate::facility::Facility,
    scale: f64,
    engine: &mut crate::explore::Engine,
    opts: &MapOptions,
    out: &Path,
) -> Result<Vec<LegReport>, AppError> {
    if let Some(p) = &opts.plan {
        super::check_plan(p, lm, fac0, scale)?;
    }
    let scheme = DiffScheme::Thesis;
    let mut reports = Vec::new();
    let mut comparisons = Vec::new();
    // Issue 16: a bar on a terminal, plain periodic lines on stderr when redirected.
    let pb = crate::progress::bar(lm.legs.len() as u64, "mapping".into(), "legs done");
    for leg in &lm.legs {
        pb.set_message(format!("mapping leg {}", leg.id));
        let all = leg.samples(&lm.mission);
        // The leg's setup: the planned lamp pose and rail position, or the facility's own.
        let setup = super::leg_setup(fac0, opts.plan.as_ref(), leg, all, scale)?;
        let make = |a: usize, b: usize| setup.piece_data(&all[a..b]);
        let mut nodes = Vec::new();
        let leaves = crate::refine::slice_and_refine(
            engine,
            setup.evaluator(),
            &leg.id,
            (0, all.len()),
            &make,
            &opts.refine,
            &mut nodes,
        )?;
        if opts.refine.curves.is_some() {
            // Lines against curves for the whole leg: where the lines do not map it whole, the
            // lines alone are sliced too (their pieces are reported, not written).
            let lines_whole = nodes
                .first()
                .map(|n| n.refinement.lines.is_none() && n.refinement.feasible);
            let lines_leaves = if lines_whole == Some(true) {
                leaves.clone()
            } else {
                let lines_only = crate::refine::RefineSettings {
                    curves: None,
                    ..opts.refine.clone()
                };
                let mut scratch = Vec::new();
                crate::refine::slice_and_refine(
                    engine,
                    setup.evaluator(),
                    &leg.id,
                    (0, all.len()),
                    &make,
                    &lines_only,
                    &mut scratch,
                )?
            };
            comparisons.push(LegComparison {
                leg: leg.id.clone(),
                samples: all.len(),
                lines: Side::of(&lines_leaves),
                curves: Side::of(&leaves),
            });
        }
        for leaf in &leaves {
            let sub = Leg {
                id: leaf.id.clone(),
                start: leg.start + leaf.start,
                end: leg.start + leaf.end,
                ..leg.clone()
            };
            let samples = &all[leaf.start..leaf.end];
            let piece = setup.piece(samples);
            let x = leaf.refinement.x;
            let MappedLeg {
                folder,
                solution: _,
                check,
                validation,
            } = map_and_write(out, &sub, samples, &piece, x, leaf.refinement.curves.as_ref(), scheme)?;
            let r = &leaf.refinement;
            let sub_legs = nodes
                .iter()
                .find(|n| n.id == leg.id)
                .map(|n| n.sub_legs.clone())
                .unwrap_or_default();
            let fac = piece.facility();
            let report = LegReport {
                leg: sub.id.clone(),
                parent: leg.id.clone(),
                start_sample: sub.start,
                end_sample: sub.end,
                x,
                scale: piece.scale(),
                hemisphere: piece.hemisphere(),
                time_scale: fac.time_scale,
                rail_position: fac.rail.position,
                samples: piece.data().len(),
                outcome: r.outcome,
                status: r.status.clone(),
                branch: check.branch,
                cost: check.cost,
                worst: check.worst.clone(),
                feasible: check.feasible(),
                infeasible_samples: check.infeasible_samples,
                ik_failures: check.ik_failures,
                iterations: r.iterations,
                evaluations: r.evaluations,
                seconds: r.seconds,
                seed: r.seed.clone(),
                samples_used: r.samples_used,
                resolved_on_all: r.resolved_on_all,
                sub_legs: if leaf.id == leg.id { vec![] } else { sub_legs },
                validation: validation.summary(),
                curves: r.curves.clone(),
                lines: r.lines.clone(),
                curves_attempt: r.curves_attempt.clone(),
                iteration_log: r.log.clone(),
            };
            write_json(&folder.join("solution.json"), &report)?;
            reports.push(report);
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    if !comparisons.is_empty() {
        write_comparison(out, &comparisons)?;
    }
    Ok(reports)
}

/// One side (lines or curves) of a leg's comparison: how its slicer left the leg.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Side {
    /// Mapped whole (one piece, feasible on every sample).
    pub whole: bool,
    pub pieces: usize,
    pub feasible_pieces: usize,
    /// Pieces on curves.
    pub curve_pieces: usize,
    /// Mean cost over the pieces, weighted by their samples.
    pub cost: f64,
    /// Worst row value over the pieces (`< 0`: the margin of the leg).
    pub g_max: f64,
    pub worst_name: String,
}

impl Side {
    fn of(leaves: &[crate::refine::SlicedLeg]) -> Self {
        let n: usize = leaves.iter().map(|l| l.end - l.start).sum();
        let cost = leaves
            .iter()
            .map(|l| l.refinement.cost * (l.end - l.start) as f64)
            .sum::<f64>()
            / n.max(1) as f64;
        let worst = leaves.iter().max_by(|a, b| {
            crate::constraints::sanitize(a.refinement.g_max)
                .total_cmp(&crate::constraints::sanitize(b.refinement.g_max))
        });
        Side {
            whole: leaves.len() == 1 && leaves[0].refinement.feasible,
            pieces: leaves.len(),
            feasible_pieces: leaves.iter().filter(|l| l.refinement.feasible).count(),
            curve_pieces: leaves.iter().filter(|l| l.refinement.curves.is_some()).count(),
            cost,
            g_max: worst.map_or(f64::NAN, |w| w.refinement.g_max),
            worst_name: worst.map_or_else(String::new, |w| w.refinement.worst_name.clone()),
        }
    }

    fn text(&self) -> String {
        if self.whole {
            "whole".into()
        } else {
            format!("{} of {} pieces", self.feasible_pieces, self.pieces)
        }
    }
}

/// Lines against curves for one leg of `map --curves`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LegComparison {
    pub leg: String,
    pub samples: usize,
    pub lines: Side,
    pub curves: Side,
}

/// `OUT/lines_vs_curves.{csv,md}`: per leg, how the lines and the curves map it (whole or
/// pieces, cost, worst row or margin).
pub fn write_comparison(out: &Path, c: &[LegComparison]) -> Result<(), AppError> {
    let rows = c.iter().map(|l| {
        vec![
            l.leg.clone(),
            l.samples.to_string(),
            l.lines.whole.to_string(),
            l.lines.pieces.to_string(),
            l.lines.feasible_pieces.to_string(),
            format!("{}", l.lines.cost),
            format!("{}", l.lines.g_max),
            l.lines.worst_name.clone(),
            l.curves.whole.to_string(),
            l.curves.pieces.to_string(),
            l.curves.feasible_pieces.to_string(),
            l.curves.curve_pieces.to_string(),
            format!("{}", l.curves.cost),
            format!("{}", l.curves.g_max),
            l.curves.worst_name.clone(),
        ]
    });
    write_csv(
        &out.join("lines_vs_curves.csv"),
        &[
            "leg",
            "samples",
            "lines_whole",
            "lines_pieces",
            "lines_feasible_pieces",
            "lines_cost",
            "lines_g_max",
            "lines_worst_row",
            "curves_whole",
            "curves_pieces",
            "curves_feasible_pieces",
            "curves_on_curves",
            "curves_cost",
            "curves_g_max",
            "curves_worst_row",
        ],
        rows,
    )?;
    write_atomic(&out.join("lines_vs_curves.md"), comparison_markdown(c).as_bytes())?;
    Ok(())
}

/// The comparison as a Markdown table (what `map --curves` prints and writes).
pub fn comparison_markdown(c: &[LegComparison]) -> String {
    let mut s = String::from(
        "| leg | samples | lines | lines cost | lines worst row (g_max) | curves | pieces on curves | curves cost | curves worst row (g_max) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for l in c {
        s.push_str(&format!(
            "| {} | {} | {} | {:.4} | {} ({}) | {} | {} | {:.4} | {} ({}) |\n",
            l.leg,
            l.samples,
            l.lines.text(),
            l.lines.cost,
            l.lines.worst_name,
            super::g_text(l.lines.g_max, &l.lines.worst_name),
            l.curves.text(),
            l.curves.curve_pieces,
            l.curves.cost,
            l.curves.worst_name,
            super::g_text(l.curves.g_max, &l.curves.worst_name),
        ));
    }
    s
}

/// Write a map run's `summary.json` into `out`; returns it.
pub fn write_map_summary(
    out: &Path,
    lm: &LoadedMission,
    fac: &crate::facility::Facility,
    scale: f64,
    engine: &crate::explore::Engine,
    reports: Vec<LegReport>,
    seconds: f64,
) -> Result<MapSummary, AppError> {
    let summary = MapSummary {
        mission: lm.mission.name.clone(),
        body: Some(lm.body_record(fac)),
        body_assumed: lm.mission.body.is_none(),
        scale,
        scale_label: scale_label(scale),
        backend: engine.info(),
        legs: lm.legs.len(),
        mapped_pieces: reports.len(),
        feasible_pieces: reports.iter().filter(|r| r.feasible).count(),
        seconds,
        pieces: reports,
    };
    write_json(&out.join("summary.json"), &crate::products::sorted(&summary))?;
    Ok(summary)
}

/// The outcome of a mapped piece as table text: the verdict's outcome, with the SQP status when
/// the SQP did not converge (`feasible (IterationLimit)`).
fn outcome_text(r: &LegReport) -> String {
    use crate::optimize::SqpStatus;
    use crate::refine::Outcome;
    match (&r.outcome, &r.status) {
        (Outcome::Converged, _) => "converged".into(),
        (o, SqpStatus::QpFailure(_)) => format!("{} (QpFailure)", o.label()),
        (o, SqpStatus::InvalidInput(_)) => format!("{} (InvalidInput)", o.label()),
        (o, st) => format!("{} ({st:?})", o.label()),
    }
}

/// The per-leg table printed by `map` and `demo`: one unit per quantity (x1 in degrees, x2 in
/// rad per facility second, as in `plan`'s table; the CSVs keep rad), every header over its
/// column ([`super::text_table`]). `verdict` is the piece's verdict on every sample, `worst
/// row` and `g_max` its worst constraint, `SQP` the refinement's outcome.
pub fn map_table(reports: &[LegReport]) -> String {
    let rows: Vec<Vec<String>> = reports
        .iter()
        .map(|r| {
            vec![
                r.leg.clone(),
                r.samples.to_string(),
                format!("{:.2}", r.x[0].to_degrees()),
                format!("{:.5}", r.x[1]),
                format!("{:.3}", r.x[2]),
                format!("{:.4}", r.cost),
                if r.feasible { "feasible" } else { "INFEASIBLE" }.to_string(),
                r.worst.name.clone(),
                super::g_text(r.worst.value, &r.worst.name),
                outcome_text(r),
                format!("{:.3}", r.seconds),
            ]
        })
        .collect();
    super::text_table(
        &[
            "leg",
            "samples",
            "x1[deg]",
            "x2[rad/s]",
            "x3[-]",
            "cost[mu1]",
            "verdict",
            "worst row",
            "g_max",
            "SQP",
            "time[s]",
        ],
        &[false, true, true, true, true, true, false, false, true, false, true],
        &rows,
    ) + &curves_table(reports)
}

/// The per-leg comparison of `map --curves` (empty for the lines alone).
fn comparison_text(out: &Path, curves: bool) -> String {
    if !curves {
        return String::new();
    }
    match std::fs::read_to_string(out.join("lines_vs_curves.md")) {
        Ok(t) => format!("\nper leg, lines against curves (also in lines_vs_curves.csv):\n{t}"),
        Err(_) => String::new(),
    }
}

/// What each piece mapped with, when `map --curves` tried curves on any (empty otherwise):
/// lines against curves per piece, the one the piece uses first.
pub fn curves_table(reports: &[LegReport]) -> String {
    if !reports.iter().any(|r| r.curves.is_some() || r.curves_attempt.is_some()) {
        return String::new();
    }
    let verdict = |f: bool| if f { "feasible" } else { "INFEASIBLE" };
    let rows: Vec<Vec<String>> = reports
        .iter()
        .map(|r| {
            let (lines, curves) = match (&r.curves, &r.lines, &r.curves_attempt) {
                (Some(_), Some(l), _) => (
                    (l.feasible, l.g_max, l.worst_name.clone(), l.cost),
                    Some((r.feasible, r.worst.value, r.worst.name.clone(), r.cost)),
                ),
                (_, _, Some(c)) => (
                    (r.feasible, r.worst.value, r.worst.name.clone(), r.cost),
                    Some((c.feasible, c.g_max, c.worst_name.clone(), c.cost)),
                ),
                _ => ((r.feasible, r.worst.value, r.worst.name.clone(), r.cost), None),
            };
            let cell = |v: &(bool, f64, String, f64)| {
                vec![
                    verdict(v.0).to_string(),
                    format!("{} = {}", v.2, super::g_text(v.1, &v.2)),
                    format!("{:.4}", v.3),
                ]
            };
            let mut row = vec![
                r.leg.clone(),
                if r.curves.is_some() { "curves" } else { "lines" }.to_string(),
            ];
            row.extend(cell(&lines));
            match &curves {
                Some(c) => row.extend(cell(c)),
                None => row.extend(["not tried (lines map it)".to_string(), String::new(), String::new()]),
            }
            row
        })
        .collect();
    format!(
        "\nlines against curves (curves are tried where the lines do not map a piece):\n{}",
        super::text_table(
            &[
                "piece",
                "uses",
                "lines",
                "lines worst row",
                "lines cost",
                "curves",
                "curves worst row",
                "curves cost",
            ],
            &[false, false, false, false, true, false, false, true],
            &rows,
        )
    )
}

/// The closing verdict line of a set of mapped pieces (`map`, `demo`): FEASIBLE when every
/// piece is, else INFEASIBLE naming the worst piece's worst row.
pub fn map_verdict(reports: &[LegReport]) -> String {
    let bad = reports.iter().filter(|r| !r.feasible).count();
    let worst = reports.iter().max_by(|a, b| {
        crate::constraints::sanitize(a.worst.value).total_cmp(&crate::constraints::sanitize(b.worst.value))
    });
    match worst {
        None => "INFEASIBLE: no piece was mapped".into(),
        Some(w) => format!(
            "{}: {} of {} pieces feasible on every sample; worst row {} = {} (leg {}, sample {})",
            if bad == 0 { "FEASIBLE" } else { "INFEASIBLE" },
            reports.len() - bad,
            reports.len(),
            w.worst.name,
            super::g_text(w.worst.value, &w.worst.name),
            w.leg,
            w.worst.sample
        ),
    }
}

/// The robot export's verdict on the runs of the feasible pieces of the map in `map_dir`
/// ([`crate::robot::ros::runs_from_park`]: the map's park, each run planned from it and
/// rehearsed, a trigger at every sample as `robot` has by default). Nothing is written.
pub fn feasible_runs(map_dir: &Path, reports: &[LegReport]) -> Result<Vec<crate::robot::ros::RunCheck>, AppError> {
    let feasible: Vec<String> = reports.iter().filter(|r| r.feasible).map(|r| r.leg.clone()).collect();
    runs_of(map_dir, &feasible)
}

/// [`feasible_runs`] of the pieces `legs` names (leg ids; none: no runs).
pub fn runs_of(map_dir: &Path, legs: &[String]) -> Result<Vec<crate::robot::ros::RunCheck>, AppError> {
    if legs.is_empty() {
        return Ok(Vec::new());
    }
    Ok(crate::robot::ros::runs_from_park(map_dir, legs, 1)?)
}

/// The robot export's verdict on `runs` as data, for `map --json` and `map-at --json`: how many
/// feasible pieces were checked, how many run from the park, and each piece with every reason
/// its run is refused (empty: runnable), as [`runs_text`] says it in words.
pub fn runs_json(runs: &[crate::robot::ros::RunCheck]) -> serde_json::Value {
    serde_json::json!({
        "checked": runs.len(),
        "runnable": runs.iter().filter(|c| c.refused.is_empty()).count(),
        "pieces": runs,
    })
}

/// The lines that close `map` and `demo`: where `robot` would refuse a feasible piece's run, a
/// line naming each with its first reason; then the verdict line ([`map_verdict`]) with the
/// count of feasible pieces that run from the park, so that the one verdict says both.
pub fn closing_lines(reports: &[LegReport], runs: &[crate::robot::ros::RunCheck]) -> String {
    let (mut text, clause) = runs_text(runs);
    text.push_str(&map_verdict(reports));
    text.push_str(&clause);
    text.push('\n');
    text
}

/// What [`closing_lines`] says of `runs`: the refusal line (empty when every run holds) and the
/// verdict line's clause (`; m of n run from the park`; empty without runs).
fn runs_text(runs: &[crate::robot::ros::RunCheck]) -> (String, String) {
    let refused: Vec<String> = runs
        .iter()
        .filter(|c| !c.refused.is_empty())
        .map(|c| format!("{} ({})", c.piece, c.refused[0]))
        .collect();
    let line = if refused.is_empty() {
        String::new()
    } else {
        format!(
            "robot would refuse {} of {} feasible pieces (the run from the park): {}\n",
            refused.len(),
            runs.len(),
            refused.join("; ")
        )
    };
    let clause = if runs.is_empty() {
        String::new()
    } else {
        format!("; {} of {} run from the park", runs.len() - refused.len(), runs.len())
    };
    (line, clause)
}

/// `map`: every leg of a mission file.
#[derive(Debug, Clone, Copy)]
pub struct MapRequest<'a> {
    pub mission: &'a Path,
    /// Length scale dL [facility m per mission m].
    pub scale: f64,
    /// The facility file (`None`: the default facility, or the mission's).
    pub facility: Option<&'a Path>,
    /// The setup plan (`plan.json`) made at this scale.
    pub plan: Option<&'a Path>,
    /// Keep every sample (`None`) or about this many per leg.
    pub downsample: Option<usize>,
    /// The curves of the free DOFs (`None`: the lines).
    pub curves: Option<crate::curves::CurveSpec>,
    pub backend: crate::explore::Backend,
    /// The body the `--body` flag names.
    pub body: Option<&'a crate::mission::body::TargetBody>,
}

/// `map`: every leg of a mission file.
pub fn map_cmd(req: &MapRequest, out: &Path) -> Result<(String, Vec<crate::robot::ros::RunCheck>), AppError> {
    let MapRequest {
        mission,
        scale,
        facility,
        plan,
        downsample,
        curves,
        backend,
        body,
    } = *req;
    let plans: Vec<&Path> = plan.into_iter().collect();
    let loaded = super::load(&super::Inputs {
        plans: &plans,
        scale: Some(scale),
        ..super::Inputs::new(mission, facility, body)
    })?;
    let (lm, fac, mut loaded_plans) = (loaded.mission, loaded.facility, loaded.plans);
    let mut engine = crate::explore::Engine::new(backend)?;
    let mut opts = MapOptions {
        refine: crate::refine::RefineSettings::default(),
        plan: loaded_plans.pop(),
    };
    opts.refine.downsample = downsample;
    opts.refine.curves = curves;
    let t0 = std::time::Instant::now();
    let reports = map_mission(&lm, &fac, scale, &mut engine, &opts, out)?;
    let secs = t0.elapsed().as_secs_f64();
    let summary = write_map_summary(out, &lm, &fac, scale, &engine, reports, secs)?;
    let mut text = map_table(&summary.pieces);
    text.push_str(&comparison_text(out, opts.refine.curves.is_some()));
    text.push_str(&format!(
        "{} legs at {}{} -> {} mapped pieces, {} feasible on every sample; {:.2} s; wrote {}\n",
        summary.legs,
        scale_label(scale),
        if opts.plan.is_some() {
            " on the planned setups"
        } else {
            " on the facility's own lamp and rail"
        },
        summary.mapped_pieces,
        summary.feasible_pieces,
        secs,
        out.display()
    ));
    let runs = feasible_runs(out, &summary.pieces)?;
    text.push_str(&closing_lines(&summary.pieces, &runs));
    Ok((text, runs))
}

/// The short human summary of `map-at` (its report, [`MapAtReport`], is the `solution.json`;
/// `--json` prints that instead). The last line is the verdict ([`super::verdict_line`]), with
/// the robot export's verdict on the piece's run from the park when `runs` has it
/// ([`feasible_runs`], as `map` says it).
pub fn map_at_text(r: &MapAtReport, runs: &[crate::robot::ros::RunCheck]) -> String {
    let v = &r.validation;
    let mut s = format!(
        "leg {} at {} ({} samples): x1 = {:.2} deg, x2 = {:.5} rad/s, x3 = {:.3}\n",
        r.leg,
        scale_label(r.scale),
        r.samples,
        r.x[0].to_degrees(),
        r.x[1],
        r.x[2]
    );
    s.push_str(&format!(
        "  cost {:.4} (mean mu1, lower is better); {} of {} samples infeasible; {} IK failures\n",
        r.cost, r.infeasible_samples, r.samples, r.ik_failures
    ));
    s.push_str(&format!(
        "  inverse-map validation: position {:.2e} m, velocity {:.2e} m/s, attitude {:.2e} rad (largest errors)\n",
        v.position_max,
        v.velocity_max,
        v.camera_attitude_max.max(v.target_attitude_max)
    ));
    s.push_str(&format!("  wrote {}\n", r.folder.display()));
    let detail = if r.feasible {
        "every sample within every limit".to_string()
    } else {
        format!("{} of {} samples violate a constraint", r.infeasible_samples, r.samples)
    };
    let (line, clause) = runs_text(runs);
    s.push_str(&line);
    s.push_str(&super::verdict_line(r.feasible, &r.worst, &detail));
    s.push_str(&clause);
    s.push('\n');
    s
}
