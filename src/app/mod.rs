//! The commands of the program as library functions, one file per command family: each takes
//! typed options (parsed once, in the binary's `src/cli/`), loads and checks its inputs first, then computes,
//! then writes every product atomically, and returns the text the binary prints.
//!
//! - [`mission`] — `mission demo`, `legs`, and the mission's reading and checks
//! - [`load`] — the one load step of the mission commands (mission, body, facility, plans)
//! - [`explore`] — `explore` (one scale or several side by side)
//! - [`map`] — `map-at`, `map` (explore, seed, refine, slice, validate, write)
//! - [`plan`] — `plan` (lamp pose and rail per leg)
//! - [`demo`] — `demo` (the whole chain on the built-in Itokawa mission)
//! - [`export`] — `dataset`, `robot`, `urdf`, `urdf-leg`, `view`, `relabel`, `clean` (the
//!   exporters of a mapped folder); `snapshot` is [`snapshot`] here
//! - [`tables`] — `table scales | downsampling | fractions`
//! - [`kinematics`] — `kin fk | ik | jac`, `validate-kinematics`
//! - [`leg_plots`] — the figures of a mapped leg
//!
//! One [`LegSetup`] per leg ([`crate::leg`]: its compiled model, the resolved facility, the
//! scale, the hemisphere, the evaluator, and the leg's data) goes through explore, refine, map,
//! validate and export; one
//! [`LegProducts`] per mapped piece carries what [`map`] writes and [`leg_plots`] draws (its
//! [`LegCheck`] is the verdict reduced per sample). Units as in
//! the crate: m, s, rad; the length scale dL is facility metres per mission metre.

pub mod demo;
pub mod explore;
pub mod export;
pub mod frontier;
pub mod kinematics;
pub mod leg_plots;
pub mod load;
pub mod map;
pub mod mission;
pub mod plan;
pub mod rows;
pub mod tables;

pub use demo::demo;
pub use explore::{explore_cmd, explore_one, explore_with, ExploreRequest};
pub use export::{
    clean_cmd, dataset_cmd, relabel_cmd, robot_cmd, urdf_cmd, urdf_leg_cmd, view_cmd, DatasetExport, DatasetRequest,
    JobPolicy, RecordedRun, RobotExportSummary, RobotRequest, RosFlavour,
};
pub use frontier::frontier_cmd;
pub use kinematics::{
    kin_arms, kin_fk, kin_fk_batch, kin_ik, kin_ik_batch, kin_jac, pose_from_args, singularity_map, validate_kinematics,
};
pub use load::{load, Inputs, Loaded};
pub use map::{
    map_and_write, map_at, map_at_text, map_cmd, map_mission, map_table, map_verdict, runs_json, runs_of,
    write_leg_products, MapAtRequest, MapOptions, MapRequest, MappedLeg,
};
pub use mission::{export_body, legs, load_mission, mission_demo, mission_export, ExportBody, LoadedMission};
pub use plan::{plan_cmd, plan_mission, write_plan};
pub use tables::{table_downsampling, table_fractions, table_scales};

use crate::facility::{Facility, FacilityError};
use crate::io::IoError;
use crate::mapping::DiffScheme;
use crate::mission::legs::Leg;
use crate::mission::{MissionError, Sample};
use crate::plot::PlotError;
use crate::products::{TrajectoryRow, TrajectorySample, WorstConstraint};
use crate::rotation::{matrix_to_quat, quat_wxyz};
use crate::validate::ValidationSeries;
use crate::verdict::{PathEval, StartBranch};
use std::path::{Path, PathBuf};

/// Errors of the commands.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Mission(#[from] MissionError),
    #[error(transparent)]
    Arms(#[from] crate::arms::ArmsError),
    #[error("{}: line {line}, field `{field}`: {reason}", file.display())]
    KinCsv {
        file: PathBuf,
        line: usize,
        field: String,
        reason: String,
    },
    #[error(transparent)]
    Facility(#[from] FacilityError),
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Frontier(#[from] crate::frontier::FrontierError),
    #[error(transparent)]
    Explore(#[from] crate::explore::ExploreError),
    #[error(transparent)]
    Plan(#[from] crate::plan::PlanError),
    #[error(transparent)]
    Product(#[from] crate::products::ProductError),
    #[error(transparent)]
    Snapshot(#[from] crate::snapshot::SnapshotError),
    #[error(transparent)]
    X(#[from] crate::mapping::XError),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error(transparent)]
    Robot(#[from] crate::robot::ros::ExportAllError),
    #[error(transparent)]
    Urdf(#[from] crate::robot::urdf::UrdfError),
    #[error(transparent)]
    View(#[from] crate::view::ViewError),
    #[error(transparent)]
    Relabel(#[from] crate::relabel::RelabelError),
    #[error(transparent)]
    Clean(#[from] crate::clean::CleanError),
    #[error("{file}: no leg `{id}`; the legs are: {available}")]
    NoSuchLeg {
        file: PathBuf,
        id: String,
        available: String,
    },
    #[error("{}: leg `{id}` (samples {start}..{end}) cannot be mapped: {reason}", file.display())]
    Unmappable {
        file: PathBuf,
        id: String,
        start: usize,
        end: usize,
        reason: String,
    },
    #[error("{}: the mission names the body {file_body}, the flag {flag_body}: drop the flag or edit the file", file.display())]
    BodyConflict {
        file: PathBuf,
        file_body: String,
        flag_body: String,
    },
    #[error(
        "{}: the mission names no target body, and the pieces were mapped with the facility's mockup {mockup}: \
         say which body the lab mounts (--body {mockup} confirms it) or accept the assumption (--assume-body, said in every product)",
        map.display()
    )]
    BodyUnnamed { map: PathBuf, mockup: String },
    #[error(
        "{}: the pieces were mapped with the mockup {mockup} but --body names {flag}: their verdict holds for {mockup} only; \
         map the mission again with --body {flag}",
        map.display()
    )]
    BodyNotMapped { map: PathBuf, mockup: String, flag: String },
    #[error("invalid length scale `{0}`: give a positive number such as 1/2000 or 0.0005")]
    BadScale(String),
    #[error("the plan was made at {plan} but the map runs at {map}")]
    PlanScale { plan: String, map: String },
    #[error("the plan has no setup for leg {0} (was it made for another mission?)")]
    PlanMissingLeg(String),
    #[error("the plan was made for another facility ({diff}): pass the same --facility as to `plan`, or plan again")]
    PlanFacility { diff: String },
    #[error("the plan was made for mission `{plan}`, not `{map}` (another mission or body): plan this one")]
    PlanMission { plan: String, map: String },
    #[error(
        "leg {leg} has {plan} samples in the plan but {map} in this mission: the plan was made for another mission"
    )]
    PlanLegSamples { leg: String, plan: usize, map: usize },
    #[error("no plan given for length scale {scale} (the plans are at {plans}): pass one plan.json per scale")]
    PlanForScale { scale: String, plans: String },
    #[error("every pose value must be a finite number, got {0:?}")]
    NonFinitePose([f64; 7]),
    #[error("quaternion (w, x, y, z) = ({}, {}, {}, {}) has norm {norm}, not 1 (tolerance {tol})", q[0], q[1], q[2], q[3])]
    QuaternionNorm { q: [f64; 4], norm: f64, tol: f64 },
}

/// Parse a length scale: `1/2000`, `0.0005` or `5e-4` (finite and > 0).
pub fn parse_scale(s: &str) -> Result<f64, AppError> {
    let v = if let Some((a, b)) = s.split_once('/') {
        let a: f64 = a.trim().parse().map_err(|_| AppError::BadScale(s.into()))?;
        let b: f64 = b.trim().parse().map_err(|_| AppError::BadScale(s.into()))?;
        a / b
    } else {
        s.trim().parse().map_err(|_| AppError::BadScale(s.into()))?
    };
    if !(v.is_finite() && v > 0.0) {
        return Err(AppError::BadScale(s.into()));
    }
    Ok(v)
}

/// Human form of a scale: `1/2000`.
pub fn scale_label(s: f64) -> String {
    let inv = 1.0 / s;
    if (inv - inv.round()).abs() < 1e-6 * inv {
        format!("1/{}", inv.round())
    } else {
        format!("{s}")
    }
}

/// Check that plan `p` was made for this mission (name, leg ids and sample counts), this
/// facility (its recorded TOML, [`crate::plan::Plan::facility_difference`]) and this length
/// scale; the error names the difference.
pub fn check_plan(p: &crate::plan::Plan, lm: &LoadedMission, fac: &Facility, scale: f64) -> Result<(), AppError> {
    if (p.scale - scale).abs() > 1e-12 * scale {
        return Err(AppError::PlanScale {
            plan: scale_label(p.scale),
            map: scale_label(scale),
        });
    }
    if p.mission != lm.mission.name {
        return Err(AppError::PlanMission {
            plan: p.mission.clone(),
            map: lm.mission.name.clone(),
        });
    }
    for l in &lm.legs {
        let Some(q) = p.legs.iter().find(|q| q.leg == l.id) else {
            return Err(AppError::PlanMissingLeg(l.id.clone()));
        };
        if q.samples != l.len() {
            return Err(AppError::PlanLegSamples {
                leg: l.id.clone(),
                plan: q.samples,
                map: l.len(),
            });
        }
    }
    if let Some(diff) = p.facility_difference(fac) {
        return Err(AppError::PlanFacility { diff });
    }
    Ok(())
}

/// Facility from a file or the built-in default.
pub fn load_facility(path: Option<&Path>) -> Result<Facility, AppError> {
    Ok(match path {
        Some(p) => Facility::load(p)?,
        None => Facility::default(),
    })
}

/// `snapshot`: render the digital twin of a mapped leg at one sample.
pub fn snapshot(dir: &Path, leg: &str, sample: usize, out: &Path) -> Result<String, AppError> {
    crate::io::create_dir_all(out)?;
    let s = crate::snapshot::compute(dir, leg, sample, out)?;
    let scene = crate::plot::twin::TwinScene {
        facility: &s.facility,
        caps: &s.caps,
        lamp: &s.lamp,
        camera: &s.camera,
        target: &s.target,
        semi_axes: s.semi_axes,
        title: &s.title,
    };
    crate::plot::twin::render_twin(&s.path, &scene)?;
    Ok(s.report())
}

pub use crate::leg::LegSetup;

/// The setup of `leg` (of `samples`): the plan's lamp pose and rail for it when a plan is given,
/// else `base` as it is.
pub fn leg_setup(
    base: &Facility,
    plan: Option<&crate::plan::Plan>,
    leg: &Leg,
    samples: &[Sample],
    scale: f64,
) -> Result<LegSetup, AppError> {
    let fac = match plan {
        Some(p) => p
            .facility_for(base, &leg.id)
            .ok_or_else(|| AppError::PlanMissingLeg(leg.id.clone()))?,
        None => base.clone(),
    };
    Ok(LegSetup::new(&fac, scale, leg.hemisphere, samples))
}

/// The verdict on a mapped leg, per sample and overall ([`crate::verdict`]).
#[derive(Debug, Clone)]
pub struct LegCheck {
    /// max over rows per sample (NaN counted as violated).
    pub g_max: Vec<f64>,
    pub mu1: Vec<[f64; 2]>,
    pub worst: WorstConstraint,
    pub cost: f64,
    pub infeasible_samples: usize,
    /// Start branch of each robot's path.
    pub branch: [StartBranch; 2],
    /// (sample, robot) pairs with an IK failure.
    pub ik_failures: usize,
}

impl LegCheck {
    /// The verdict: every sample satisfies every row (`g_max <= 0`; NaN counts as violated).
    pub fn feasible(&self) -> bool {
        self.worst.value <= 0.0 && self.infeasible_samples == 0
    }
}

/// Reduce the verdict of a whole leg to its check.
pub fn check_solution(sol: &PathEval, roles: crate::roles::Roles) -> LegCheck {
    let s = sol.summary();
    let mut worst = WorstConstraint {
        name: crate::constraints::all_names(roles)[s.worst_row].clone(),
        value: s.g_max,
        sample: s.worst_sample,
    };
    // A curve's leg row (distance window, exposure ratio, rail travel and limits) binds the
    // whole leg; it is reported at the leg's first sample.
    if let Some(r) = sol.leg_worst() {
        if crate::verdict::sanitize(r.value) > worst.value {
            worst = WorstConstraint {
                name: r.name.to_string(),
                value: crate::verdict::sanitize(r.value),
                sample: 0,
            };
        }
    }
    LegCheck {
        g_max: sol.sample_max(),
        mu1: sol.mu.clone(),
        worst,
        cost: s.cost,
        infeasible_samples: s.infeasible_samples as usize,
        branch: sol.branch,
        ik_failures: sol.failures.len(),
    }
}

/// A plain-text table with every column as wide as its widest cell (header included), two
/// spaces between columns; columns flagged in `right` are right-aligned (numbers), the others
/// left-aligned. Each header sits over its own column whatever the content.
pub fn text_table(headers: &[&str], right: &[bool], rows: &[Vec<String>]) -> String {
    let n = headers.len();
    let mut w: Vec<usize> = headers.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (i, c) in r.iter().enumerate().take(n) {
            w[i] = w[i].max(c.chars().count());
        }
    }
    fn line<'a>(w: &[usize], right: &[bool], cells: impl Iterator<Item = &'a str>) -> String {
        let n = w.len();
        let mut s = String::new();
        for (i, c) in cells.enumerate().take(n) {
            let pad = w[i].saturating_sub(c.chars().count());
            if i > 0 {
                s.push_str("  ");
            }
            if right.get(i).copied().unwrap_or(false) {
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            } else {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            }
        }
        s.trim_end().to_string() + "\n"
    }
    let mut out = line(&w, right, headers.iter().copied());
    for r in rows {
        out.push_str(&line(&w, right, r.iter().map(|c| c.as_str())));
    }
    out
}

/// The unit of a constraint row's g value (`m`, `rad` or `rad/s`), by the row's name
/// ([`crate::constraints::LAYOUT`]); empty for a name that is no row.
pub fn row_unit(name: &str) -> &'static str {
    crate::constraints::row_unit(name)
}

/// A g value with its unit, compact: `+0.0213 m`, `-1.2e-5 rad`.
pub fn g_text(value: f64, name: &str) -> String {
    let unit = row_unit(name);
    let a = value.abs();
    let num = if value == 0.0 || (1e-3..1e4).contains(&a) {
        format!("{value:+.4}")
    } else {
        format!("{value:+.3e}")
    };
    if unit.is_empty() {
        num
    } else {
        format!("{num} {unit}")
    }
}

/// The closing verdict line that every command prints last on stdout (issue 30): `FEASIBLE`
/// or `INFEASIBLE`, then the worst row with its value, unit and sample, then `detail`.
pub fn verdict_line(feasible: bool, worst: &WorstConstraint, detail: &str) -> String {
    let word = if feasible { "FEASIBLE" } else { "INFEASIBLE" };
    let sep = if detail.is_empty() { "" } else { "; " };
    format!(
        "{word}: worst row {} = {} at sample {}{sep}{detail}",
        worst.name,
        g_text(worst.value, &worst.name),
        worst.sample
    )
}

/// The closing verdict line of the pieces an exporter read from a mapped folder (`dataset`,
/// `robot`, `view`): their `legs/FOLDER/solution.json` verdicts. FEASIBLE only when every piece
/// carries a verdict and it is feasible; a file without one counts as infeasible and is named.
pub fn pieces_verdict(map_dir: &Path, folders: &[String]) -> Result<String, AppError> {
    let mut worst: Option<(String, WorstConstraint)> = None;
    let (mut bad, mut missing) = (Vec::new(), Vec::new());
    for f in folders {
        let h = crate::products::SolutionHead::read(&map_dir.join("legs").join(f).join("solution.json"))?;
        if !h.verdict_written {
            missing.push(f.clone());
        }
        if !h.feasible {
            bad.push(f.clone());
        }
        if let Some(w) = h.worst {
            let v = crate::constraints::sanitize(w.value);
            if worst
                .as_ref()
                .is_none_or(|(_, b)| v > crate::constraints::sanitize(b.value))
            {
                worst = Some((f.clone(), w));
            }
        }
    }
    let word = if bad.is_empty() && !folders.is_empty() {
        "FEASIBLE"
    } else {
        "INFEASIBLE"
    };
    let mut s = format!(
        "{word}: {} of {} pieces feasible on every sample",
        folders.len() - bad.len(),
        folders.len()
    );
    if let Some((f, w)) = &worst {
        s.push_str(&format!(
            "; worst row {} = {} (piece {f}, sample {})",
            w.name,
            g_text(w.value, &w.name),
            w.sample
        ));
    }
    if !bad.is_empty() {
        s.push_str(&format!("; infeasible: {}", bad.join(", ")));
    }
    if !missing.is_empty() {
        s.push_str(&format!(
            "; no verdict in solution.json (older product, counted infeasible): {}",
            missing.join(", ")
        ));
    }
    Ok(s)
}

/// Everything `map-at` and `map` write for one piece.
pub struct LegProducts<'a> {
    pub leg: &'a Leg,
    /// The piece's setup (its data covers exactly the piece's samples).
    pub setup: &'a LegSetup,
    pub x: [f64; 3],
    /// The curves of the free DOFs (`None`: the lines).
    pub curves: Option<&'a crate::curves::Curves>,
    pub scheme: DiffScheme,
    pub solution: &'a PathEval,
    pub check: &'a LegCheck,
    pub validation: &'a ValidationSeries,
}

impl LegProducts<'_> {
    /// The rows of `trajectory.csv`.
    pub fn trajectory(&self) -> Vec<TrajectoryRow> {
        let d = self.setup.data();
        let fac = self.setup.facility();
        let axis = fac.lamp_axis();
        let pose = |p: &crate::rotation::Pose| ([p.p.x, p.p.y, p.p.z], quat_wxyz(&matrix_to_quat(&p.r)));
        (0..d.len())
            .map(|k| {
                let [r1, r2] = &self.solution.robots[k];
                let s = &self.solution.scene[k];
                TrajectoryRow::new(&TrajectorySample {
                    t_mission: d.t[k],
                    t_facility: d.tau[k],
                    q: [r1.q, r2.q],
                    dq: [r1.qd, r2.qd],
                    roles: fac.roles,
                    camera: pose(&s.camera),
                    target: pose(&s.target),
                    phase_deg: d.phase[k].to_degrees(),
                    mu1: self.check.mu1[k],
                    g_max: self.check.g_max[k],
                    // The leg's setup: lamp pose in F (constant over the leg) and robot 1's
                    // rail (constant unless it follows a curve).
                    lamp_position: fac.lamp.position,
                    lamp_axis: [axis.x, axis.y, axis.z],
                    rail: if s.rail != 0.0 {
                        fac.rail.position + s.rail
                    } else {
                        fac.rail.position
                    },
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_headers_sit_over_their_columns() {
        let rows = vec![
            vec![
                "1.1".to_string(),
                "12.5".to_string(),
                "feasible".to_string(),
                "robot1.joint5.upper".to_string(),
            ],
            vec![
                "10.2a".to_string(),
                "-1234.25".to_string(),
                "INFEASIBLE".to_string(),
                "x".to_string(),
            ],
        ];
        let t = text_table(
            &["leg", "x1[deg]", "verdict", "worst row"],
            &[false, true, false, false],
            &rows,
        );
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 3);
        // Left-aligned columns start where their header starts; right-aligned ones end there.
        let start = |l: &str, s: &str| l.find(s).unwrap();
        for (k, row) in rows.iter().enumerate() {
            let l = lines[k + 1];
            assert_eq!(start(l, &row[2]), start(lines[0], "verdict"), "{t}");
            assert_eq!(start(l, &row[3]), start(lines[0], "worst row"), "{t}");
            assert_eq!(
                start(l, &row[1]) + row[1].len(),
                start(lines[0], "x1[deg]") + "x1[deg]".len(),
                "{t}"
            );
        }
    }

    #[test]
    fn verdict_lines_name_the_row_with_its_unit() {
        let w = WorstConstraint {
            name: "robot2.reach.max".into(),
            value: 1321.4,
            sample: 3,
        };
        assert_eq!(row_unit("robot1.joint1.upper"), "rad");
        let l = verdict_line(false, &w, "150 of 150 samples violate a constraint");
        assert!(
            l.starts_with("INFEASIBLE: worst row robot2.reach.max = +1321.4000 "),
            "{l}"
        );
        assert!(
            l.ends_with("at sample 3; 150 of 150 samples violate a constraint"),
            "{l}"
        );
        let ok = WorstConstraint { value: -0.0123, ..w };
        assert!(verdict_line(true, &ok, "").starts_with("FEASIBLE: "));
    }
}
