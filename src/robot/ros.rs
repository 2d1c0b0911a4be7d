//! Timed joint trajectories of a mapped piece in the forms robot software takes, the export of
//! every piece of a map, and its one verdict line.
//!
//! Input: a mapped piece's folder `MAPDIR/legs/ID/` with `trajectory.csv` (columns `t_facility`,
//! `q{r}_{j}` [rad], `dq{r}_{j}` [rad per facility second], written by the mapping stage),
//! `facility.toml` (resolved: `rail.position` is the piece's rail position) and `solution.json`.
//!
//! Output per piece (`<stem>` = the leg id as a file name), in `OUT/` when the run is runnable
//! and in `OUT/not_runnable/` when it is not (same names; `--export-violating` writes a refused
//! run in `OUT/` all the same, marked `forced`):
//! - `<stem>.yaml` (coordinated: `r1_rail`, robot 1's joints, robot 2's, one MotoROS2
//!   multi-group message), `<stem>_r1.yaml` (the rail and robot 1), `<stem>_r2.yaml` (robot 2):
//!   each a YAML stream of **three documents, one `trajectory_msgs/JointTrajectory` per goal**,
//!   in the order they are sent (`---` starts each; a `# goal N of 3: NAME ...` comment line
//!   before each document; comments at the head of the file describe the run): `approach`
//!   (park, each via-point, the lead-in start: 2 points for the straight move), `run` (the
//!   lead-in start at rest, the mapped span's knots, the lead-out end at rest) and `return`
//!   (the lead-out end, each via-point, park). Every goal starts at rest where the one before
//!   ends, its first point at `time_from_start = 0`, and ends at rest; send goal `N + 1` when
//!   goal `N` has finished. Each point has `positions` [rad, m], `velocities` [rad/s, m/s],
//!   `accelerations` [rad/s^2, m/s^2], `effort: []` and `time_from_start` (ROS 2:
//!   `{sec, nanosec}`; ROS 1 with `--ros1`: `{secs, nsecs}`), joint names from
//!   [`crate::robot::urdf`] (`r1_rail`, `r1_joint_1_s` … `r1_joint_6_t`; `r2_joint_1_s` …). A
//!   goal has at most `[motion] max_goal_points` points (MotoROS2: 200); a run whose goal would
//!   need more is refused (this program does not write MotoROS2's point-queue form). Read the
//!   documents with `yaml.safe_load_all` (Python) or [`msg::parse_goals`]. The rail stays at
//!   the piece's rail position, velocity 0, unless the piece's rail follows a curve
//!   ([`MappedPiece::rail_moves`](crate::products::MappedPiece::rail_moves)); then its
//!   positions, velocities and accelerations are the curve's in the mapped span and the blends'
//!   around it (at park it is at the piece's rail position either way).
//! - `<stem>_joints.csv`: the same points, one line each: `time_from_start` (from the run's
//!   start), `goal`, `goal_time_from_start` (the YAML's), `t_facility`, `part`, `sample`, the
//!   positions under the URDF joint names, the velocities as `<name>.velocity`, the
//!   accelerations as `<name>.acceleration`. A goal's first point repeats the one before's last.
//! - `<stem>_run.json` (`runnable`, every violation, the goals, the knots, the paths, the
//!   triggers with their goal and time, the `job` slot), `<stem>_rehearsal.{json,md,png}`.
//!
//! Time is facility time [s]: mapped sample k is at `t_map0 + (t_facility_k - t_facility_0)`
//! from the run's start (`t_map0`, the mapped span's start, is in the header comment).
//!
//! The export's verdict ([`RobotExportSummary::verdict`], the last line `robot` and `dataset`
//! print): `RUNNABLE: k of n runs ...` when every run is runnable, else `NOT RUNNABLE: k of n
//! runs ...; first refused <piece>: <worst row> = <value> <unit> at t = ... s (<part>)`.

use crate::io::{write_atomic, IoError};
pub use crate::products::{read_piece, MappedPiece};
pub use crate::robot::msg;
use crate::robot::poly::{secs, PartKind, AXES};
pub use crate::robot::report::*;
use crate::robot::run::{plan_run_on, GoalKind, PlanOptions, Run};
pub use crate::robot::setup::setup_steps;
pub use crate::robot::trajectory::*;
use crate::robot::verdict::{merge, Violation};
use std::path::{Path, PathBuf};

/// `map_dir/legs` and its mapped pieces' folders (those with a `trajectory.csv`), sorted.
fn piece_dirs(map_dir: &Path) -> Result<(PathBuf, Vec<PathBuf>), RobotExportError> {
    let legs_dir = map_dir.join("legs");
    let rd = std::fs::read_dir(&legs_dir).map_err(|e| RobotExportError::Read {
        path: legs_dir.clone(),
        source: e,
    })?;
    let mut all: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("trajectory.csv").is_file())
        .collect();
    all.sort();
    Ok((legs_dir, all))
}

/// [`export_all_with`] with the ROS 2 layout, refusing violating pieces, for the pieces named
/// (folder names under `legs/`; `None`: all).
pub fn export_all(
    map_dir: &Path,
    out: &Path,
    every: usize,
    policy: JobPolicy,
    pieces: Option<&[String]>,
) -> Result<RobotExportSummary, ExportAllError> {
    let mut o = RobotOptions::new(every, policy);
    o.pieces = pieces.map(<[String]>::to_vec);
    export_all_with(map_dir, out, &o)
}

/// Export every piece of `map_dir/legs/*` (sorted) to `out`: per piece the planned run
/// (approach and return planned around what the straight move violates, lead-in, the mapped
/// span at its knots, lead-out; [`crate::robot::motion`]), its verdict, the controller
/// rehearsal of the written goals ([`crate::robot::rehearse`]), the coordinated goals
/// (`<stem>.yaml`), the per-robot goals, the joint CSV, `<stem>_run.json`,
/// `<stem>_rehearsal.{json,md,png}` and, per `policy`, the coordinated INFORM job (`<stem>.JBI`,
/// runnable pieces only); a run that is not runnable in `out/not_runnable/`; then
/// `setup_steps.md` and `summary.json` with the verdict line.
pub fn export_all_with(map_dir: &Path, out: &Path, o: &RobotOptions) -> Result<RobotExportSummary, ExportAllError> {
    let (legs_dir, all) = piece_dirs(map_dir)?;
    let exported = |p: &Path| {
        o.pieces
            .as_ref()
            .is_none_or(|only| only.iter().any(|n| *n == folder_name(p)))
    };
    if !all.iter().any(|d| exported(d)) {
        return Err(RobotExportError::Bad {
            path: legs_dir,
            line: 0,
            message: "no legs found (expected legs/<ID>/trajectory.csv)".into(),
        }
        .into());
    }
    let mut every_piece: Vec<MappedPiece> = all
        .iter()
        .map(|d| read_piece(d).map_err(RobotExportError::from))
        .collect::<Result<_, _>>()?;
    // One park pose for the map: the facility's where it holds for every piece's setup, else
    // the nearest scanned one that does (said in the summary and the setup steps). Chosen over
    // every piece of the map, exported or not, so that `robot`, `dataset` and `view` park alike.
    let park = crate::robot::park::apply_park(&mut every_piece);
    let pieces: Vec<MappedPiece> = every_piece.into_iter().filter(|p| exported(&p.dir)).collect();
    // The calibration: one per export (from the first piece's facility; all must agree).
    let table = pieces[0].facility.controller.clone();
    for p in &pieces[1..] {
        if p.facility.controller != table {
            return Err(ExportAllError::Mismatch(p.dir.join("facility.toml")));
        }
    }
    let policy = o.policy;
    let arm = pieces[0].facility.arm_preset();
    let cal = if arm.vendor != "Yaskawa" {
        Err(JobsSkipped::Vendor(format!(
            "no vendor job was written: INFORM runs on Yaskawa controllers and the cell's arm is the {} {}; a lab runs these JointTrajectory goals through the vendor's ROS 2 driver ({})",
            arm.vendor,
            arm.spec.name,
            crate::arms::ros2_driver(arm.vendor)
        )))
    } else {
        match crate::robot::pulses::check(table.as_ref(), policy == JobPolicy::AllowPlaceholder) {
            Ok((c, why)) => Ok((c, why)),
            Err(crate::robot::pulses::CalibrationError::Placeholder(why)) if policy == JobPolicy::SkipPlaceholder => {
                Err(JobsSkipped::Placeholder(why))
            }
            Err(e) => {
                return Err(ExportAllError::Calibration {
                    path: pieces[0].dir.join("facility.toml"),
                    cause: e,
                })
            }
        }
    };
    let body = crate::products::map_body(map_dir)
        .map_err(|e| RobotExportError::from(crate::products::PieceError::Product(e)))?;
    let body_assumed = o.body_assumed.unwrap_or_else(|| {
        body.as_ref()
            .is_none_or(|b| b.mission == crate::products::UNSPECIFIED_BODY)
    });
    let body_notice = body_assumed.then(|| {
        o.body_notice.clone().unwrap_or_else(|| {
            let m = &pieces[0].facility.mockup;
            format!(
                "the mission names no target body: the pieces were mapped with the facility's mockup {} (semi-axes {:?} m); mount that mockup, or map again with --body if the mission's body is another",
                m.body, m.semi_axes
            )
        })
    });
    crate::io::create_dir_all(out)?;
    let mut summary = RobotExportSummary {
        flavour: o.flavour,
        pieces: vec![],
        runs: 0,
        runnable: 0,
        verdict: String::new(),
        longest_goal_points: 0,
        max_goal_points: pieces[0].facility.motion.max_goal_points,
        worst_frame_mm: 0.0,
        worst_frame_deg: 0.0,
        worst_knot_deviation: Default::default(),
        body,
        body_assumed,
        jobs_skipped: cal.as_ref().err().map(|e| e.to_string()),
        placeholder_pulses: cal.as_ref().ok().and_then(|(_, w)| w.clone()),
        setup_steps: "setup_steps.md".into(),
        hint: None,
        park,
    };
    for p in &pieces {
        let stem = crate::products::file_stem(&p.leg);
        summary.pieces.push(export_piece(p, out, &stem, o, &cal)?);
    }
    // Refusals in the blends and moves around the mapped span, of pieces mapped without a
    // reserve at their ends: the mapping left those parts no room.
    let blends = summary
        .pieces
        .iter()
        .zip(&pieces)
        .filter(|(e, p)| p.facility.motion.end_reserve == 0.0 && e.refused_around_the_span())
        .count();
    if blends > 0 {
        summary.hint = Some(format!(
            "{blends} of {} pieces are refused in the motion around the mapped span, and they were mapped with \
             `[motion] end_reserve = 0`: mapping with the default `end_reserve = {}` keeps that much on every \
             row at each piece's first and last sample, room for the lead-in and lead-out",
            pieces.len(),
            crate::facility::motion::END_RESERVE
        ));
    }
    summary.runs = summary.pieces.len();
    summary.runnable = summary.pieces.iter().filter(|p| p.runnable).count();
    for e in summary.pieces.iter().filter(|p| p.runnable) {
        if let Some(r) = &e.run {
            summary.longest_goal_points = summary
                .longest_goal_points
                .max(r.goals.iter().map(|g| g.points).max().unwrap_or(0));
        }
        if let Some(r) = &e.rehearsal {
            summary.worst_frame_mm = summary.worst_frame_mm.max(r.worst_frame_mm);
            summary.worst_frame_deg = summary.worst_frame_deg.max(r.worst_frame_deg);
            summary.worst_knot_deviation = summary.worst_knot_deviation.max(r.knots.at_dropped);
        }
    }
    summary.verdict = summary.verdict_line();
    let steps = setup_steps(&pieces, &summary.pieces, summary.park.as_ref(), body_notice.as_deref());
    write_atomic(&out.join("setup_steps.md"), steps.as_bytes())?;
    crate::io::write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// Why an export writes no INFORM jobs: a placeholder calibration under
/// [`JobPolicy::SkipPlaceholder`] (the placeholder reason, as `summary.json` records it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
enum JobsSkipped {
    #[error("{0}")]
    Placeholder(String),
    /// The arm's controller does not run INFORM (the reason names the ROS 2 driver).
    #[error("{0}")]
    Vendor(String),
}

/// The calibration the jobs are written with (and its placeholder reason), or why none are.
type Calibration = Result<(crate::robot::pulses::ControllerCalibration, Option<String>), JobsSkipped>;

/// The verdict `robot` writes a run by: planned from the park of the piece's facility, its goals
/// written and parsed back, rehearsed on the controller model; every reason it is not runnable.
enum Verdict {
    /// The run could not be planned (the reason).
    Unplanned(Violation),
    /// The run, its rehearsal and every violation.
    Planned(Box<PlannedRun>),
}

/// A planned run's verdict ([`Verdict::Planned`]).
struct PlannedRun {
    run: Run,
    rehearsal: Result<
        (crate::robot::rehearse::Rehearsal, crate::robot::rehearse::Trace),
        crate::robot::rehearse::RehearsalError,
    >,
    /// Every violation, merged (empty: runnable).
    violations: Vec<Violation>,
}

/// [`Verdict`] of piece `p` (its compiled `model`) with a trigger every `every` samples;
/// `goals_path` names the goals in an error (the written goals do not parse back): the file the
/// export writes them to, or the piece's folder where nothing is written.
fn run_verdict(
    p: &MappedPiece,
    model: &crate::leg::LegModel,
    every: usize,
    goals_path: &Path,
) -> Result<Verdict, ExportAllError> {
    let park = p.facility.parks();
    let run = match plan_run_on(p, model, every, park, PlanOptions::EXPORT) {
        Ok(r) => r,
        Err(e) => return Ok(Verdict::Unplanned(Violation::plan(&e))),
    };
    let mut vs = plan_violations(&run, &p.facility.motion);
    // The rehearsal replays the goals as written (parsed back from their text).
    let all: Vec<usize> = (0..AXES).collect();
    let text = run_yaml(&run, &all, RosFlavour::Ros2, &[])?;
    let parsed = msg::parse_goals(&text).map_err(|e| RobotExportError::Bad {
        path: goals_path.to_path_buf(),
        line: e.location().map(|l| l.line()).unwrap_or(0),
        message: format!("the written goals do not parse: {e}"),
    })?;
    let rows = crate::products::TrajectoryRow::read_all(&p.dir.join("trajectory.csv"))
        .map_err(|e| RobotExportError::from(crate::products::PieceError::Product(e)))?;
    let rehearsal = crate::robot::rehearse::rehearse_on(p, model, &rows, &run, &parsed);
    match &rehearsal {
        Ok((r, _)) => vs.extend(r.violations.iter().cloned()),
        Err(e) => vs.push(Violation::other(
            "plan",
            "rehearsal",
            "plan",
            "rehearsal",
            e.to_string(),
        )),
    }
    Ok(Verdict::Planned(Box::new(PlannedRun {
        run,
        rehearsal,
        violations: merge(vs),
    })))
}

/// One mapped piece's run verdict, as `robot` would give it ([`runs_from_park`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunCheck {
    /// The piece (its leg id, as `solution.json` names it).
    pub piece: String,
    /// Every reason its run is not runnable (empty: runnable).
    pub refused: Vec<String>,
}

/// The run verdict of each piece of `map_dir` that `pieces` names (leg ids, as `solution.json`),
/// exactly as [`export_all_with`] gives it with a trigger every `every` samples: the map's park
/// chosen over every piece ([`crate::robot::park::apply_park`]), each run planned from it and
/// rehearsed. Nothing is written.
pub fn runs_from_park(map_dir: &Path, pieces: &[String], every: usize) -> Result<Vec<RunCheck>, ExportAllError> {
    let (_, all) = piece_dirs(map_dir)?;
    let mut every_piece: Vec<MappedPiece> = all
        .iter()
        .map(|d| read_piece(d).map_err(RobotExportError::from))
        .collect::<Result<_, _>>()?;
    crate::robot::park::apply_park(&mut every_piece);
    let mut out = Vec::new();
    for p in every_piece.iter().filter(|p| pieces.contains(&p.leg)) {
        let name = p.leg.clone();
        // Nothing is written: an error names the piece's folder, the goals' source.
        let refused = match run_verdict(p, &p.model(), every, &p.dir)? {
            Verdict::Unplanned(v) => vec![v.text],
            Verdict::Planned(r) => r.violations.into_iter().map(|v| v.text).collect(),
        };
        out.push(RunCheck { piece: name, refused });
    }
    Ok(out)
}

fn export_piece(
    p: &MappedPiece,
    out: &Path,
    stem: &str,
    o: &RobotOptions,
    cal: &Calibration,
) -> Result<PieceExport, ExportAllError> {
    let mut ex = PieceExport {
        leg: p.leg.clone(),
        folder: folder_name(&p.dir),
        samples: p.len(),
        duration_s: p.time_from_start(p.len() - 1),
        mapped_g_max: p
            .g_max
            .as_ref()
            .map(|g| g.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        files: vec![],
        runnable: false,
        refused: vec![],
        violations: vec![],
        forced: false,
        run: None,
        rehearsal: None,
        job: None,
    };
    // The piece's model, compiled once for its run, rehearsal and job.
    let model = p.model();
    let (run, rehearsal, vs) = match run_verdict(p, &model, o.every, &out.join(format!("{stem}.yaml")))? {
        Verdict::Unplanned(v) => {
            ex.refused.push(v.text.clone());
            ex.violations.push(v);
            return Ok(ex);
        }
        Verdict::Planned(r) => {
            let r = *r;
            (r.run, r.rehearsal, r.violations)
        }
    };
    let m = &p.facility.motion;
    ex.violations = vs;
    ex.refused = ex.violations.iter().map(|v| v.text.clone()).collect();
    ex.runnable = ex.violations.is_empty();
    ex.forced = !ex.runnable && o.export_violating;
    let as_runnable = ex.runnable || ex.forced;
    let (dir, prefix) = if as_runnable {
        (out.to_path_buf(), String::new())
    } else {
        (out.join(NOT_RUNNABLE_DIR), format!("{NOT_RUNNABLE_DIR}/"))
    };
    let why = ex.refused.join("; ");
    let mut files = write_run(p, &run, &dir, stem, o.flavour, (!ex.runnable).then_some(why.as_str()))?;
    if let Ok((r, trace)) = &rehearsal {
        let name = format!("{stem}_rehearsal.json");
        crate::io::write_json(&dir.join(&name), r)?;
        files.push(name);
        let name = format!("{stem}_rehearsal.md");
        write_atomic(&dir.join(&name), crate::robot::rehearse::markdown(r).as_bytes())?;
        files.push(name);
        if let Some(draw) = o.rehearsal_figure {
            let name = format!("{stem}_rehearsal.png");
            draw(&dir.join(&name), r, trace, &run).map_err(ExportAllError::Figure)?;
            files.push(name);
        }
    }
    ex.rehearsal = rehearsal.ok().map(|(r, _)| r);
    ex.run = Some(run_report(&run, m));
    // The coordinated INFORM job (runnable pieces): written unless its pulses miss the frame
    // tolerance (then only its report, which says why).
    if let (Ok((c, placeholder)), true) = (cal, as_runnable) {
        let (text, rep) = crate::robot::inform::coordinated_job_on(p, &model, c, o.every, placeholder.as_deref())?;
        if let Some(text) = text {
            let name = format!("{stem}.JBI");
            write_atomic(&dir.join(&name), text.as_bytes())?;
            files.push(name);
        }
        ex.job = Some(rep);
    }
    let run_goal0 = run.goal(GoalKind::Run).t0_ns();
    let name = format!("{stem}_run.json");
    crate::io::write_json(
        &dir.join(&name),
        &serde_json::json!({
            "leg": p.leg,
            "runnable": ex.runnable,
            "forced": ex.forced,
            "violations": ex.violations,
            "run": ex.run,
            "job": ex.job,
            "triggers": run.triggers.iter().map(|t| {
                let mut v = serde_json::json!({
                    "frame": t.frame, "sample": t.sample, "time_from_start": secs(t.t_ns),
                    "goal": GoalKind::Run.name(), "goal_time_from_start": secs(t.t_ns - run_goal0),
                    "t_facility": p.t_facility[t.sample],
                });
                // The frame's exposure factor only when the lamp distance follows a curve.
                if let Some(e) = t.exposure {
                    v["exposure"] = e.into();
                }
                v
            }).collect::<Vec<_>>(),
            // The coordinated INFORM job's report (`null`: no job written).
            "job": ex.job,
        }),
    )?;
    files.push(name);
    ex.files = files.into_iter().map(|f| format!("{prefix}{f}")).collect();
    Ok(ex)
}

/// The plan's own reasons to refuse a run: every violated row of its verdict, a path search
/// that found nothing, a goal over `[motion] max_goal_points`.
fn plan_violations(run: &Run, m: &crate::facility::MotionConfig) -> Vec<Violation> {
    let mut vs: Vec<Violation> = Vec::new();
    // The plan's verdict of every part, every violated row.
    for c in &run.checks {
        vs.extend(c.violated.iter().map(|v| Violation::of_row(c.part, v, "verdict")));
    }
    for pr in run.paths.iter().filter(|r| !r.passed && r.tried > 0) {
        vs.push(Violation::other(pr.part.name(), "path", "plan", "verdict", format!(
                "no path around the straight move's violation found ({} candidates tried: other joint orders, retracts of joints L and U)",
                pr.tried
            )));
    }
    // Goals MotoROS2 accepts.
    for g in &run.goals {
        if g.points.len() > m.max_goal_points {
            let mut v = Violation::other(&format!("goal.{}", g.kind.name()), "goal.points", "goal", "export", format!(
                    "goal {} needs {} points ({} knots within the knot tolerance), more than [motion] max_goal_points = {}; this program does not write MotoROS2's point-queue (streaming) form: loosen [motion] knot_tolerance_m / knot_tolerance_deg, map the leg in shorter pieces, or raise max_goal_points for a driver that takes more",
                    g.kind.name(),
                    g.points.len(),
                    run.knots.knots,
                    m.max_goal_points,
                ))
.with_value(g.points.len() as f64, "points");
            v.limit = Some(m.max_goal_points as f64);
            vs.push(v);
        }
    }
    vs
}

/// The report of a planned run: its parts, goals, verdict, paths and knots.
fn run_report(run: &Run, m: &crate::facility::MotionConfig) -> RunReport {
    let count = |k: PartKind| {
        run.goals
            .iter()
            .enumerate()
            .flat_map(|(gi, g)| g.points.iter().enumerate().filter(move |(i, _)| gi == 0 || *i > 0))
            .filter(|(_, x)| x.part == k)
            .count()
    };
    RunReport {
        parts: run
            .parts
            .iter()
            .map(|pt| RunPart {
                part: pt.kind,
                t0: secs(pt.t0_ns),
                t1: secs(pt.t1_ns),
                points: count(pt.kind),
                segments: pt.segments.len(),
            })
            .collect(),
        goals: run
            .goals
            .iter()
            .map(|g| GoalPoints {
                goal: g.kind,
                points: g.points.len(),
                limit: m.max_goal_points,
                t0: secs(g.t0_ns()),
                t1: secs(g.t1_ns()),
            })
            .collect(),
        duration_s: run.duration_s(),
        triggers: run.triggers.len(),
        checks: run.checks.clone(),
        paths: run.paths.clone(),
        knots: run.knots.clone(),
        time_rounding_s: run.time_rounding_s,
    }
}

/// Errors of [`export_all`].
#[derive(Debug, thiserror::Error)]
pub enum ExportAllError {
    #[error(transparent)]
    Piece(#[from] RobotExportError),
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{}: {cause}", path.display())]
    Calibration {
        path: PathBuf,
        cause: crate::robot::pulses::CalibrationError,
    },
    #[error(transparent)]
    Job(#[from] crate::robot::inform::InformError),
    #[error("{}: [controller] differs from the first leg's: one export needs one calibration", .0.display())]
    Mismatch(PathBuf),
    /// The rehearsal figure failed (its own message names the file).
    #[error(transparent)]
    Figure(Box<dyn std::error::Error + Send + Sync>),
}
