//! What the robot export reports, per piece and for the map (`summary.json`, `<stem>_run.json`):
//! the plan of each run (parts and goals, times [s] from the run's start), its verdict and
//! rehearsal, the INFORM job, and the one verdict line ([`RobotExportSummary::verdict_line`]):
//! `RUNNABLE: k of n runs ...` or `NOT RUNNABLE: k of n runs ...; first refused <piece>: ...`.
//! Pose errors in mm and deg, deviations in m and rad.

use crate::robot::park::ParkChoice;
use crate::robot::poly::PartKind;
use crate::robot::run::GoalKind;
use crate::robot::trajectory::RosFlavour;
use crate::robot::verdict::{self, SpanCheck, Violation};
use std::path::Path;

/// The folder (inside the export's output) of the runs that are not runnable.
pub const NOT_RUNNABLE_DIR: &str = "not_runnable";

/// Points of one exported goal.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GoalPoints {
    pub goal: GoalKind,
    pub points: usize,
    /// `[motion] max_goal_points`.
    pub limit: usize,
    /// Start and end [s from the run's start].
    pub t0: f64,
    pub t1: f64,
}

/// The plan of a run, its verdict and its goals, per piece.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// Parts of the run: name, start and end [s from the run's start], exported points.
    pub parts: Vec<RunPart>,
    /// The exported goals, in the order they are sent.
    pub goals: Vec<GoalPoints>,
    pub duration_s: f64,
    /// Camera triggers (frames) in the mapped span.
    pub triggers: usize,
    /// The plan's verdict of every part: approach, lead-in, lead-out and return at
    /// `[motion] check_step_s`; the mapped span at the controller's rate where its knots were
    /// reduced.
    pub checks: Vec<SpanCheck>,
    /// How the approach and the return were planned (straight, or around a violation).
    pub paths: Vec<crate::robot::paths::PathReport>,
    /// The mapped span's knots and the tolerance they reach.
    pub knots: crate::robot::knots::KnotReport,
    /// Largest |exported time - mapped time| of a mapped sample [s] (nanosecond rounding).
    pub time_rounding_s: f64,
}

/// One part of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunPart {
    pub part: PartKind,
    pub t0: f64,
    pub t1: f64,
    /// Exported points in the part (a goal's first point counted in the part it starts).
    pub points: usize,
    /// Polynomial segments the controller follows in it (moves of a path, Hermite segments
    /// between knots).
    pub segments: usize,
}

/// What [`export_all`] wrote for one piece.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PieceExport {
    pub leg: String,
    pub folder: String,
    pub samples: usize,
    /// Duration of the mapped span [s].
    pub duration_s: f64,
    /// The mapping's own worst row over the piece's samples (`g_max` of `trajectory.csv`; > 0:
    /// the mapped piece itself violates a row).
    pub mapped_g_max: Option<f64>,
    /// Files relative to the output folder (`not_runnable/...` for a refused run).
    pub files: Vec<String>,
    /// Whether the run passes: the plan's verdict, the goals' sizes and the rehearsal hold.
    pub runnable: bool,
    /// Why it is not runnable (empty: it is), one line per violation.
    pub refused: Vec<String>,
    /// Every violation: each violated row of each part (value, unit, time), each axis over its
    /// acceleration or jerk limit, the rail, the frames, the goals, the plan.
    pub violations: Vec<Violation>,
    /// Written as runnable (in the output folder itself, with the JBI) although refused
    /// (`--export-violating`).
    pub forced: bool,
    pub run: Option<RunReport>,
    pub rehearsal: Option<crate::robot::rehearse::Rehearsal>,
    /// The coordinated INFORM job, when written.
    pub job: Option<crate::robot::inform::JobReport>,
}

impl PieceExport {
    /// Whether a part around the mapped span (approach, lead-in, lead-out, return) fails the
    /// run's verdict or its rehearsal.
    pub fn refused_around_the_span(&self) -> bool {
        self.violations
            .iter()
            .any(|v| ["approach", "lead_in", "lead_out", "return"].contains(&v.part.as_str()))
    }
}

/// What [`export_all`] wrote (also `summary.json` in the output folder).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotExportSummary {
    pub flavour: RosFlavour,
    pub pieces: Vec<PieceExport>,
    /// Runs and of them runnable.
    pub runs: usize,
    pub runnable: usize,
    /// The one verdict line (the last line `robot` and `dataset` print).
    pub verdict: String,
    /// Points of the longest exported goal of a runnable run, and `[motion] max_goal_points`.
    pub longest_goal_points: usize,
    pub max_goal_points: usize,
    /// Worst camera-to-mockup relative pose error at a frame of a runnable run [mm, deg].
    pub worst_frame_mm: f64,
    pub worst_frame_deg: f64,
    /// Worst camera and mockup deviation from the mapped poses at a dropped sample of a
    /// runnable run (the knot reduction, as rehearsed) [m, rad].
    pub worst_knot_deviation: crate::robot::frames::PoseError,
    /// The target body the pieces were mapped with (the map's record, when it has one).
    pub body: Option<crate::products::BodyRecord>,
    /// Whether that body is an assumption (the mission named none and no `--body` confirmed
    /// it): said on the first line of `setup_steps.md` too.
    pub body_assumed: bool,
    /// Why the INFORM jobs were not written (placeholder calibration without permission), if so.
    pub jobs_skipped: Option<String>,
    /// The placeholder reason when jobs were written with placeholder pulses.
    pub placeholder_pulses: Option<String>,
    /// The manual steps between pieces (`setup_steps.md`).
    pub setup_steps: String,
    /// Advice where pieces are refused in the motion around the mapped span and the mapping
    /// kept no reserve there (`[motion] end_reserve = 0`).
    pub hint: Option<String>,
    /// The park pose every run starts and ends at ([`crate::robot::park::choose_park`]), its verdict, and
    /// whether it replaced the default park or suggests one for the facility file's.
    pub park: Option<ParkChoice>,
}

impl RobotExportSummary {
    /// The verdict line (module doc): `RUNNABLE: n of n runs ...` or `NOT RUNNABLE: k of n runs
    /// ...; first refused <piece>: <worst row> ...`.
    pub fn verdict_line(&self) -> String {
        let n = self.pieces.len();
        let k = self.pieces.iter().filter(|p| p.runnable).count();
        if n == 0 {
            return "NOT RUNNABLE: 0 of 0 runs (no piece to export)".into();
        }
        let e = &self.worst_knot_deviation;
        if k == n {
            return format!(
                "RUNNABLE: {k} of {n} runs; longest goal {} points (limit {}); worst frame label error {:.3e} mm, {:.3e} deg; worst knot deviation camera {:.3e} mm, {:.3e} deg, mockup {:.3e} mm, {:.3e} deg",
                self.longest_goal_points,
                self.max_goal_points,
                self.worst_frame_mm,
                self.worst_frame_deg,
                1e3 * e.camera_m,
                e.camera_rad.to_degrees(),
                1e3 * e.mockup_m,
                e.mockup_rad.to_degrees()
            );
        }
        let refused: Vec<&PieceExport> = self.pieces.iter().filter(|p| !p.runnable).collect();
        let first = refused[0];
        let why = verdict::worst(&first.violations)
            .map(|v| v.short())
            .unwrap_or_else(|| "see summary.json".into());
        let forced = refused.iter().filter(|p| p.forced).count();
        format!(
            "NOT RUNNABLE: {k} of {n} runs runnable; first refused {}: {why}; refused: {}{}",
            first.leg,
            refused.iter().map(|p| p.leg.as_str()).collect::<Vec<_>>().join(", "),
            if forced > 0 {
                format!(" ({forced} written as runnable anyway: --export-violating)")
            } else {
                format!(" (their files are in {NOT_RUNNABLE_DIR}/)")
            }
        )
    }
}

/// How [`export_all`] treats the INFORM jobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobPolicy {
    /// Refuse (error) when the calibration is a placeholder.
    Require,
    /// Skip the jobs (recorded in the summary) when the calibration is a placeholder.
    SkipPlaceholder,
    /// Write them, marked DO NOT RUN, even with placeholder pulses.
    AllowPlaceholder,
}

/// Options of [`export_all_with`].
#[derive(Debug, Clone)]
pub struct RobotOptions {
    /// Camera trigger every `every` samples.
    pub every: usize,
    pub policy: JobPolicy,
    pub flavour: RosFlavour,
    /// Write pieces whose motion check or rehearsal violates a row as runnable all the same.
    pub export_violating: bool,
    /// Only these pieces (folder names under `legs/`); `None`: every piece. The dataset passes
    /// the pieces it exported, so that a piece it skipped gets no trajectory or job either.
    pub pieces: Option<Vec<String>>,
    /// Whether the body is an assumption, and the notice that says so (`None`: from the map:
    /// assumed where its record names no body, [`crate::products::map_body`]).
    pub body_assumed: Option<bool>,
    pub body_notice: Option<String>,
    /// Draws `<stem>_rehearsal.png` from a piece's rehearsal (`app` passes the figure of
    /// `plot::rehearsal`); `None`: no figure.
    pub rehearsal_figure: Option<RehearsalFigure>,
}

/// A figure of a rehearsal, drawn into the file it is given.
pub type RehearsalFigure = fn(
    &Path,
    &crate::robot::rehearse::Rehearsal,
    &crate::robot::rehearse::Trace,
    &crate::robot::run::Run,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>>;

impl RobotOptions {
    /// A trigger every `every` samples, the ROS 2 layout, refusing violating pieces, every
    /// piece, the body as the map records it.
    pub fn new(every: usize, policy: JobPolicy) -> Self {
        RobotOptions {
            every,
            policy,
            flavour: RosFlavour::Ros2,
            export_violating: false,
            pieces: None,
            body_assumed: None,
            body_notice: None,
            rehearsal_figure: None,
        }
    }
}

pub(crate) fn folder_name(d: &Path) -> String {
    d.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}
