//! The commands of the program as library functions: load and check inputs first, then compute,
//! then write every product atomically. `main.rs` only parses arguments and prints.

use crate::constraints::{names, Evaluator};
use crate::facility::{Facility, FacilityError};
use crate::io::{write_atomic, write_csv, write_json, IoError};
use crate::kinematics::GP12;
use crate::mapping::{DiffScheme, LegData, MapSettings};
use crate::mission::legs::{find_leg, segment, Leg, SegmentConfig};
use crate::mission::{Mission, MissionError};
use crate::plot::{render_lines, LinePanel, PlotError, Series};
use crate::rotation::{matrix_to_quat, quat_wxyz};
use crate::validate::{inverse_map, ValidationSeries, ValidationSummary};
use crate::verdict::{PathEval, StartBranch};
use std::path::{Path, PathBuf};

/// Errors of the commands.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Mission(#[from] MissionError),
    #[error(transparent)]
    Facility(#[from] FacilityError),
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Explore(#[from] crate::explore::ExploreError),
    #[error("{file}: no leg `{id}`; the legs are: {available}")]
    NoSuchLeg {
        file: PathBuf,
        id: String,
        available: String,
    },
    #[error("invalid length scale `{0}`: give a positive number such as 1/2000 or 0.0005")]
    BadScale(String),
    #[error(transparent)]
    Plan(#[from] crate::plan::PlanError),
    #[error("{0}")]
    Invalid(String),
}

/// Parse a length scale: `1/2000`, `0.0005` or `5e-4`.
pub fn parse_scale(s: &str) -> Result<f64, PipelineError> {
    let v = if let Some((a, b)) = s.split_once('/') {
        let a: f64 = a.trim().parse().map_err(|_| PipelineError::BadScale(s.into()))?;
        let b: f64 = b.trim().parse().map_err(|_| PipelineError::BadScale(s.into()))?;
        a / b
    } else {
        s.trim().parse().map_err(|_| PipelineError::BadScale(s.into()))?
    };
    if !(v.is_finite() && v > 0.0) {
        return Err(PipelineError::BadScale(s.into()));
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

/// Facility from a file or the built-in default.
pub fn load_facility(path: Option<&Path>) -> Result<Facility, PipelineError> {
    Ok(match path {
        Some(p) => Facility::load(p)?,
        None => Facility::default(),
    })
}

/// A loaded mission with its legs.
pub struct LoadedMission {
    pub path: PathBuf,
    pub mission: Mission,
    /// The mappable legs (at least [`crate::mission::legs::MIN_LEG_SAMPLES`] samples).
    pub legs: Vec<Leg>,
    /// Legs too short to map, with the reason in [`Leg::unmappable`] (never mapped or explored).
    pub unmappable: Vec<Leg>,
}

/// Load and segment a mission file; short legs go to [`LoadedMission::unmappable`].
pub fn load_mission(path: &Path) -> Result<LoadedMission, PipelineError> {
    let mission = crate::mission::load(path)?;
    let (legs, unmappable) = segment(&mission, &SegmentConfig::default())
        .into_iter()
        .partition(|l| l.mappable());
    Ok(LoadedMission {
        path: path.to_path_buf(),
        mission,
        legs,
        unmappable,
    })
}

impl LoadedMission {
    pub fn leg(&self, id: &str) -> Result<&Leg, PipelineError> {
        if let Some(l) = find_leg(&self.unmappable, id) {
            return Err(PipelineError::Invalid(format!(
                "{}: leg `{id}` (samples {}..{}) cannot be mapped: {}",
                self.path.display(),
                l.start,
                l.end,
                l.unmappable.as_deref().unwrap_or("too short")
            )));
        }
        find_leg(&self.legs, id).ok_or_else(|| PipelineError::NoSuchLeg {
            file: self.path.clone(),
            id: id.into(),
            available: self.legs.iter().map(|l| l.id.as_str()).collect::<Vec<_>>().join(", "),
        })
    }
}

/// The worst constraint of a mapped leg.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WorstConstraint {
    pub name: String,
    pub value: f64,
    pub sample: usize,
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

/// Reduce the verdict of a whole leg to its check.
pub fn check_solution(sol: &PathEval) -> LegCheck {
    let s = sol.summary();
    LegCheck {
        g_max: sol.sample_max(),
        mu1: sol.mu.clone(),
        worst: WorstConstraint {
            name: names()[s.worst_row].clone(),
            value: s.g_max,
            sample: s.worst_sample,
        },
        cost: s.cost,
        infeasible_samples: s.infeasible_samples as usize,
        branch: sol.branch,
        ik_failures: sol.failures.len(),
    }
}

/// Leading columns of `trajectory.csv`.
pub fn trajectory_header() -> Vec<String> {
    let mut h: Vec<String> = vec!["t_mission".into(), "t_facility".into()];
    for pre in ["q1", "q2", "dq1", "dq2"] {
        for j in 1..=6 {
            h.push(format!("{pre}_{j}"));
        }
    }
    for s in [
        "cam_x",
        "cam_y",
        "cam_z",
        "cam_qw",
        "cam_qx",
        "cam_qy",
        "cam_qz",
        "tgt_x",
        "tgt_y",
        "tgt_z",
        "tgt_qw",
        "tgt_qx",
        "tgt_qy",
        "tgt_qz",
        "phase_deg",
        "mu1_r1",
        "mu1_r2",
        "g_max",
        "lamp_x",
        "lamp_y",
        "lamp_z",
        "lamp_axis_x",
        "lamp_axis_y",
        "lamp_axis_z",
        "rail",
    ] {
        h.push(s.into());
    }
    h
}

/// Everything `map-at` and `map` write for one leg.
pub struct LegProducts<'a> {
    pub leg: &'a Leg,
    pub samples: &'a [crate::mission::Sample],
    pub data: &'a LegData,
    pub facility: &'a Facility,
    pub x: [f64; 3],
    pub settings: MapSettings,
    pub solution: &'a PathEval,
    pub check: &'a LegCheck,
    pub validation: &'a ValidationSeries,
}

/// Write `dir/legs/ID/{trajectory.csv, facility.toml, validation.csv, *.png}`; returns the folder.
pub fn write_leg_products(dir: &Path, p: &LegProducts) -> Result<PathBuf, PipelineError> {
    let ld = dir.join("legs").join(&p.leg.id);
    crate::io::create_dir_all(&ld)?;
    let rows = (0..p.data.len()).map(|k| {
        let [r1, r2] = &p.solution.robots[k];
        let s = &p.solution.scene[k];
        let mut r: Vec<String> = vec![format!("{}", p.data.t[k]), format!("{}", p.data.tau[k])];
        for v in r1.q.iter().chain(r2.q.iter()).chain(r1.qd.iter()).chain(r2.qd.iter()) {
            r.push(format!("{v}"));
        }
        for pose in [&s.camera, &s.target] {
            for v in pose.p.iter() {
                r.push(format!("{v}"));
            }
            for v in quat_wxyz(&matrix_to_quat(&pose.r)) {
                r.push(format!("{v}"));
            }
        }
        r.push(format!("{}", p.data.phase[k].to_degrees()));
        r.push(format!("{}", p.check.mu1[k][0]));
        r.push(format!("{}", p.check.mu1[k][1]));
        r.push(format!("{}", p.check.g_max[k]));
        // The leg's setup (constant over the leg): lamp pose in F [m] and robot 1's rail [m].
        let axis = p.facility.lamp_axis();
        for v in p.facility.lamp.position.iter().chain(axis.iter()) {
            r.push(format!("{v}"));
        }
        r.push(format!("{}", p.facility.rail.position));
        r
    });
    let header = trajectory_header();
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_csv(&ld.join("trajectory.csv"), &hdr, rows)?;
    let fac_text = format!(
        "# Resolved facility configuration used for leg {} at length scale {} (rail at {} m).\n{}",
        p.leg.id,
        scale_label(p.settings.scale),
        p.facility.rail.position,
        p.facility.to_toml()
    );
    write_atomic(&ld.join("facility.toml"), fac_text.as_bytes())?;
    let v = p.validation;
    let vrows = (0..p.data.len()).map(|k| {
        vec![
            k.to_string(),
            format!("{}", p.data.t[k]),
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
    plot_validation(&ld.join("validation.png"), &p.leg.id, v)?;
    for r in 0..2 {
        plot_joints(&ld.join(format!("joints_robot{}.png", r + 1)), p, r)?;
    }
    plot_constraint_margins(&ld.join("constraints.png"), p)?;
    Ok(ld)
}

// ---- issue 16: constraint groups against time (constraints.png of every mapped leg) ----

/// Worst row of each constraint group at every sample of the written joint solution, in the
/// rows' own units, drawn by [`crate::plot::render_constraint_margins`] (angles shown in deg).
fn plot_constraint_margins(path: &Path, p: &LegProducts) -> Result<(), PlotError> {
    use crate::constraints::{GROUPS, GROUP_RANGES, LAYOUT};
    // The verdict's own rows (NaN counted as violated), worst per group per sample.
    let mut worst: Vec<Vec<f64>> = (0..GROUPS).map(|_| Vec::with_capacity(p.data.len())).collect();
    for g in &p.solution.rows {
        for (gi, (a, b)) in GROUP_RANGES.iter().enumerate() {
            worst[gi].push(
                g[*a..*b]
                    .iter()
                    .map(|v| crate::verdict::sanitize(*v))
                    .fold(f64::NEG_INFINITY, f64::max),
            );
        }
    }
    let groups: Vec<crate::plot::GroupSeries> = worst
        .into_iter()
        .enumerate()
        .map(|(gi, w)| {
            // Angles (rad in the rows) are shown in degrees.
            let angle = LAYOUT[gi].unit == "rad";
            crate::plot::GroupSeries {
                name: LAYOUT[gi].name.into(),
                unit: if angle { "deg".into() } else { LAYOUT[gi].unit.into() },
                worst: if angle {
                    w.iter().map(|v| v.to_degrees()).collect()
                } else {
                    w
                },
            }
        })
        .collect();
    crate::plot::render_constraint_margins(
        path,
        &format!(
            "Leg {}: worst constraint of each group against time (g <= 0 feasible; margins included)",
            p.leg.id
        ),
        &p.data.tau,
        "facility time [s]",
        &groups,
    )
}

fn plot_validation(path: &Path, id: &str, v: &ValidationSeries) -> Result<(), PlotError> {
    let idx = |s: &[f64]| {
        s.iter()
            .enumerate()
            .map(|(i, &e)| (i as f64, e.max(1e-300)))
            .collect::<Vec<_>>()
    };
    let one = |title: &str, y: &str, s: &[f64], c: usize| LinePanel {
        title: title.into(),
        x_label: "sample [-]".into(),
        y_label: format!("error [{y}]"),
        series: vec![Series {
            label: title.into(),
            points: idx(s),
            color: c,
            dashed: false,
        }],
        log_y: true,
    };
    render_lines(
        path,
        &[
            one("camera position error |r - r_in| (N)", "m", &v.position, 0),
            one("camera velocity error |v - v_in| (N)", "m/s", &v.velocity, 3),
            one("camera attitude error", "rad", &v.camera_attitude, 2),
            one("target attitude error", "rad", &v.target_attitude, 4),
        ],
        2,
        2,
        &format!("Leg {id}: inverse-map validation against the input"),
    )
}

fn plot_joints(path: &Path, p: &LegProducts, r: usize) -> Result<(), PlotError> {
    let tau = &p.data.tau;
    let mut panels = Vec::new();
    let m_q = p.facility.margins.joint_angle_deg;
    let m_v = p.facility.margins.joint_speed;
    for (kind, unit) in [("angle", "deg"), ("speed", "rad/s")] {
        for j in 0..6 {
            let spec = &GP12.joints[j];
            let series_pts: Vec<(f64, f64)> = (0..tau.len())
                .map(|k| {
                    let st = &p.solution.robots[k][r];
                    (
                        tau[k],
                        if kind == "angle" {
                            st.q[j].to_degrees()
                        } else {
                            st.qd[j]
                        },
                    )
                })
                .collect();
            let (lo, hi, mlo, mhi) = if kind == "angle" {
                let (l, u) = (spec.lower.to_degrees(), spec.upper.to_degrees());
                (l, u, l + m_q, u - m_q)
            } else {
                (
                    -spec.max_speed,
                    spec.max_speed,
                    -spec.max_speed + m_v,
                    spec.max_speed - m_v,
                )
            };
            let t0 = tau.first().copied().unwrap_or(0.0);
            let t1 = tau.last().copied().unwrap_or(1.0);
            let line = |v: f64, c: usize| Series {
                label: String::new(),
                points: vec![(t0, v), (t1, v)],
                color: c,
                dashed: true,
            };
            panels.push(LinePanel {
                title: format!("joint {} {kind}", j + 1),
                x_label: "facility time [s]".into(),
                y_label: format!("{kind} [{unit}]"),
                series: vec![
                    Series {
                        label: format!("q{}", j + 1),
                        points: series_pts,
                        color: 0,
                        dashed: false,
                    },
                    line(lo, 3),
                    line(hi, 3),
                    line(mlo, 1),
                    line(mhi, 1),
                ],
                log_y: false,
            });
        }
    }
    // Rows: angles of joints 1-3, 4-6, then speeds of joints 1-3, 4-6.
    render_lines(
        path,
        &panels,
        4,
        3,
        &format!(
            "Leg {}: robot {} ({}) joint angles and speeds, axes scaled to the data; limits (red dashed) and limits with margins (orange dashed) where in range",
            p.leg.id,
            r + 1,
            if r == 0 { "camera" } else { "mockup" }
        ),
    )
}

/// One leg mapped at a given x: what [`map_and_write`] computed and where it wrote it.
pub struct MappedLeg {
    pub folder: PathBuf,
    pub data: LegData,
    pub solution: PathEval,
    pub check: LegCheck,
    pub validation: ValidationSeries,
}

/// Joint solution (continuity IK), the check of all 161 rows at every sample and the inverse-map
/// validation of one leg at `x`, written under `out/legs/ID`.
pub fn map_and_write(
    out: &Path,
    leg: &Leg,
    samples: &[crate::mission::Sample],
    fac: &Facility,
    ev: &Evaluator,
    x: [f64; 3],
    set: MapSettings,
) -> Result<MappedLeg, PipelineError> {
    let data = LegData::new(samples, fac, leg.hemisphere.sign());
    let solution = crate::verdict::solve_leg(ev, &data, x, &set);
    let check = check_solution(&solution);
    let validation = inverse_map(samples, &data, fac, x, &set, &solution);
    let folder = write_leg_products(
        out,
        &LegProducts {
            leg,
            samples,
            data: &data,
            facility: fac,
            x,
            settings: set,
            solution: &solution,
            check: &check,
            validation: &validation,
        },
    )?;
    Ok(MappedLeg {
        folder,
        data,
        solution,
        check,
        validation,
    })
}

/// What `map-at` computed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MapAtReport {
    pub leg: String,
    pub x: [f64; 3],
    pub scale: f64,
    pub hemisphere: f64,
    pub time_scale: f64,
    pub samples: usize,
    pub cost: f64,
    pub worst: WorstConstraint,
    pub infeasible_samples: usize,
    pub ik_failures: usize,
    /// Start branch of each robot's joint path (the verdict's choice).
    pub branch: [StartBranch; 2],
    pub validation: ValidationSummary,
    pub folder: PathBuf,
}

/// Map one leg at a given x (no optimisation) and write its products.
#[allow(clippy::too_many_arguments)]
pub fn map_at(
    mission: &Path,
    leg_id: &str,
    x: [f64; 3],
    scale: f64,
    facility: Option<&Path>,
    scheme: DiffScheme,
    out: &Path,
) -> Result<MapAtReport, PipelineError> {
    for (i, v) in x.iter().enumerate() {
        if !v.is_finite() {
            return Err(PipelineError::Invalid(format!(
                "x{} must be a finite number, got {v}",
                i + 1
            )));
        }
    }
    let (x3_lo, x3_hi) = crate::mapping::X3_RANGE;
    if !(x3_lo..=x3_hi).contains(&x[2]) {
        return Err(PipelineError::Invalid(format!(
            "x3 must lie in [{x3_lo}, {x3_hi}], got {}",
            x[2]
        )));
    }
    let lm = load_mission(mission)?;
    let leg = lm.leg(leg_id)?.clone();
    let fac = load_facility(facility)?;
    let samples = leg.samples(&lm.mission);
    let set = MapSettings { scale, scheme };
    let ev = Evaluator::new(&fac, scale, leg.hemisphere.sign());
    let MappedLeg {
        folder,
        data: d,
        solution: _,
        check,
        validation,
    } = map_and_write(out, &leg, samples, &fac, &ev, x, set)?;
    let report = MapAtReport {
        leg: leg.id.clone(),
        x,
        scale,
        hemisphere: leg.hemisphere.sign(),
        time_scale: fac.time_scale,
        samples: d.len(),
        cost: check.cost,
        worst: check.worst.clone(),
        infeasible_samples: check.infeasible_samples,
        ik_failures: check.ik_failures,
        branch: check.branch,
        validation: validation.summary(),
        folder: folder.clone(),
    };
    write_json(&folder.join("solution.json"), &report)?;
    Ok(report)
}

/// `kin fk`: flange pose in `base_link` as JSON.
pub fn kin_fk(q: [f64; 6]) -> serde_json::Value {
    let arm = crate::kinematics::Arm::gp12();
    let f = arm.fk(&q);
    let r: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| f.r[(i, j)]).collect()).collect();
    serde_json::json!({
        "position": [f.p.x, f.p.y, f.p.z],
        "rotation": r,
        "quaternion": quat_wxyz(&matrix_to_quat(&f.r)),
    })
}

/// Validate a pose given as position and scalar-first quaternion (norm within 1e-6 of one).
pub fn pose_from_args(v: [f64; 7]) -> Result<crate::rotation::Pose, PipelineError> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(PipelineError::Invalid(format!(
            "every pose value must be a finite number, got {v:?}"
        )));
    }
    let q = nalgebra::Quaternion::new(v[3], v[4], v[5], v[6]);
    let n = q.norm();
    if (n - 1.0).abs() > crate::mission::QUAT_NORM_TOL {
        return Err(PipelineError::Invalid(format!(
            "quaternion (w, x, y, z) = ({}, {}, {}, {}) has norm {n}, not 1 (tolerance {})",
            v[3],
            v[4],
            v[5],
            v[6],
            crate::mission::QUAT_NORM_TOL
        )));
    }
    let uq = nalgebra::UnitQuaternion::from_quaternion(q);
    Ok(crate::rotation::Pose::new(
        crate::rotation::quat_to_matrix(&uq),
        nalgebra::Vector3::new(v[0], v[1], v[2]),
    ))
}

/// `kin ik`: every IK solution as JSON.
pub fn kin_ik(v: [f64; 7]) -> Result<serde_json::Value, PipelineError> {
    let pose = pose_from_args(v)?;
    let arm = crate::kinematics::Arm::gp12();
    let sols: Vec<serde_json::Value> = arm
        .ik_all(&pose)
        .iter()
        .map(|s| serde_json::json!({"branch": s.branch(), "joints": s.joints}))
        .collect();
    Ok(serde_json::json!({ "solutions": sols }))
}

/// `kin jac`: Jacobian, indicators and singularity proximity as JSON.
pub fn kin_jac(q: [f64; 6]) -> serde_json::Value {
    let arm = crate::kinematics::Arm::gp12();
    let j = arm.jacobian(&q);
    let m = crate::kinematics::manipulability(&j);
    let rows: Vec<Vec<f64>> = (0..6).map(|i| (0..6).map(|c| j[(i, c)]).collect()).collect();
    let (pv, pw) = crate::kinematics::singularity_proximity(&m);
    serde_json::json!({
        "jacobian": rows,
        "mu1_v": m.linear.mu1, "mu2_v": m.linear.mu2, "mu3_v": m.linear.mu3,
        "mu1_w": m.angular.mu1, "mu2_w": m.angular.mu2, "mu3_w": m.angular.mu3,
        "singularity_proximity": {"linear": pv, "angular": pw,
            "meaning": "1/mu1: 1 = isotropic, 0 = singular"},
    })
}

/// `mission demo`: write the built-in mission as CSV; returns the number of samples and events.
pub fn mission_demo(out: &Path, body: crate::mission::demo::Body) -> Result<(usize, usize), PipelineError> {
    let dm = crate::mission::demo::demo(body);
    crate::mission::csv::write(out, &dm.mission)?;
    Ok((dm.mission.samples.len(), dm.events.len()))
}

/// `legs`: segment a mission, write `legs.json` and `legs.png` into `out`; returns the table.
pub fn legs(mission: &Path, out: &Path) -> Result<String, PipelineError> {
    let lm = load_mission(mission)?;
    crate::io::create_dir_all(out)?;
    // Every leg, the unmappable ones included (they carry their reason).
    let mut all: Vec<Leg> = lm.legs.iter().chain(&lm.unmappable).cloned().collect();
    all.sort_by_key(|l| l.start);
    crate::mission::write_legs_json(&out.join("legs.json"), &lm.mission, &all)?;
    crate::mission::plot::legs_png(&lm.mission, &all, &out.join("legs.png"))?;
    Ok(crate::mission::legs_table(&all, &lm.mission))
}

/// What `explore` needs.
pub struct ExploreRequest {
    pub mission: PathBuf,
    pub leg: String,
    pub scales: Vec<f64>,
    pub grid: String,
    pub x2_max: f64,
    pub backend: crate::explore::Backend,
    pub downsample: Option<usize>,
    pub facility: Option<PathBuf>,
    pub out: PathBuf,
}

/// Summary of one explored scale (the `summary.json`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ExploreSummary {
    pub mission: String,
    pub leg: String,
    pub scale: f64,
    pub scale_label: String,
    pub rail_position: f64,
    pub grid: crate::explore::Grid,
    pub backend: crate::explore::BackendInfo,
    pub cells: usize,
    pub samples: usize,
    pub samples_used: usize,
    pub feasible_cells: usize,
    pub feasible_fraction: f64,
    pub best_cells: Vec<crate::explore::Seed>,
    /// Wall time of the grid evaluation [s] (the only field that differs between identical runs).
    pub seconds: f64,
    pub cell_samples_per_second: f64,
}

fn progress_bar(len: u64, msg: String) -> indicatif::ProgressBar {
    // Issue 16: a bar on a terminal, plain periodic lines on stderr when redirected.
    crate::progress::bar(len, msg, "cells")
}

/// Explore one leg at one scale and write grid.csv, summary.json and the heatmaps into `dir`.
#[allow(clippy::too_many_arguments)]
pub fn explore_one(
    engine: &mut crate::explore::Engine,
    lm: &LoadedMission,
    leg: &Leg,
    fac0: &Facility,
    scale: f64,
    grid: crate::explore::Grid,
    downsample: Option<usize>,
    dir: &Path,
) -> Result<(ExploreSummary, crate::explore::Exploration), PipelineError> {
    let fac = fac0.clone();
    let d = LegData::new(leg.samples(&lm.mission), &fac, leg.hemisphere.sign());
    let ev = Evaluator::new(&fac, scale, leg.hemisphere.sign());
    let pb = progress_bar(grid.cells() as u64, format!("leg {} at {}", leg.id, scale_label(scale)));
    let ex = crate::explore::explore(engine, &ev, &d, grid, downsample, &|done| pb.set_position(done as u64))?;
    pb.finish_and_clear();
    let best = crate::explore::seeds(&grid, &ex.cells, 4);
    crate::io::create_dir_all(dir)?;
    let header = crate::explore::Exploration::csv_header();
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_csv(&dir.join("grid.csv"), &hdr, ex.csv_rows())?;
    let feasible_cells = ex.cells.iter().filter(|c| c.feasible()).count();
    let summary = ExploreSummary {
        mission: lm.mission.name.clone(),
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
        cell_samples_per_second: (grid.cells() * ex.samples_used) as f64 / ex.seconds.max(1e-12),
    };
    write_json(&dir.join("summary.json"), &summary)?;
    for i2 in slices(&grid, &best) {
        let label = format!("leg {} at {}", leg.id, scale_label(scale));
        let (dom, cost) = ex.slice_panels(i2, &label, &best);
        // File names give the slice's x2 value [rad per facility second] (issue 16).
        let x2_name = format!("{:.4}", grid.x2(i2) + 0.0);
        crate::plot::render_heatmaps(
            &dir.join(format!("domain_x2_{x2_name}.png")),
            &[dom],
            &format!(
                "Feasible domain (thesis fig. 8) — {label}, rail at {} m",
                fac.rail.position
            ),
        )?;
        crate::plot::render_heatmaps(
            &dir.join(format!("cost_x2_{x2_name}.png")),
            &[cost],
            &format!("Cost domain (thesis fig. 9) — {label}"),
        )?;
    }
    Ok((summary, ex))
}

/// x2 slices worth drawing: the middle one (x2 = 0 for odd counts) and the best seed's.
fn slices(grid: &crate::explore::Grid, best: &[crate::explore::Seed]) -> Vec<usize> {
    let mut v = vec![grid.n2 / 2];
    if let Some(s) = best.first() {
        let (_, i2, _) = grid.unindex(s.cell);
        if !v.contains(&i2) {
            v.push(i2);
        }
    }
    v
}

/// `explore`: one scale, or several side by side with `--compare-scales`.
pub fn explore_cmd(req: &ExploreRequest) -> Result<String, PipelineError> {
    crate::explore::Grid::parse(&req.grid, req.x2_max)?;
    // Issue 16: check the inputs before probing for a GPU (no adapter noise on a bad argument).
    load_mission(&req.mission)?.leg(&req.leg)?;
    load_facility(req.facility.as_deref())?;
    let mut engine = crate::explore::Engine::new(req.backend)?;
    explore_with(&mut engine, req)
}

/// [`explore_cmd`] on an engine the caller keeps (one wgpu context for several explorations).
pub fn explore_with(engine: &mut crate::explore::Engine, req: &ExploreRequest) -> Result<String, PipelineError> {
    let grid = crate::explore::Grid::parse(&req.grid, req.x2_max)?;
    let lm = load_mission(&req.mission)?;
    let leg = lm.leg(&req.leg)?.clone();
    let fac = load_facility(req.facility.as_deref())?;
    let info = engine.info();
    let mut text = format!("backend: {info}\n");
    let mut results = Vec::new();
    for &scale in &req.scales {
        let dir = if req.scales.len() == 1 {
            req.out.clone()
        } else {
            req.out.join(format!("scale_1_{}", (1.0 / scale).round()))
        };
        let (s, ex) = explore_one(engine, &lm, &leg, &fac, scale, grid, req.downsample, &dir)?;
        text.push_str(&format!(
            "leg {} at {} (rail {} m): {} cells x {} samples in {:.2} s; feasible fraction {:.2} % ({} cells)\n",
            s.leg,
            s.scale_label,
            s.rail_position,
            s.cells,
            s.samples_used,
            s.seconds,
            100.0 * s.feasible_fraction,
            s.feasible_cells
        ));
        for b in &s.best_cells {
            text.push_str(&format!(
                "  best cell x = ({:.4}, {:.5}, {:.4}) feasible={} cost={:.4} g_max={:.4} basin={} cells\n",
                b.x[0], b.x[1], b.x[2], b.feasible, b.cost, b.g_max, b.basin_cells
            ));
        }
        text.push_str(&format!("  wrote {}\n", dir.display()));
        results.push((s, ex));
    }
    if results.len() > 1 {
        let i2 = grid.n2 / 2;
        let panels: Vec<_> = results
            .iter()
            .map(|(s, ex)| {
                let label = format!("{} (rail {} m)", s.scale_label, s.rail_position);
                ex.slice_panels(i2, &label, &s.best_cells).0
            })
            .collect();
        let path = req.out.join("compare_scales.png");
        let title = results
            .iter()
            .map(|(s, _)| format!("{}: {:.1} % feasible", s.scale_label, 100.0 * s.feasible_fraction))
            .collect::<Vec<_>>()
            .join("   vs   ");
        crate::plot::render_heatmaps(&path, &panels, &format!("Leg {}: {title}", leg.id))?;
        let cmp: Vec<serde_json::Value> = results
            .iter()
            .map(|(s, _)| serde_json::json!({"scale": s.scale_label, "rail_position": s.rail_position, "feasible_fraction": s.feasible_fraction, "feasible_cells": s.feasible_cells, "cells": s.cells}))
            .collect();
        write_json(&req.out.join("compare_scales.json"), &cmp)?;
        text.push_str(&format!("side by side: {}\n", path.display()));
    }
    Ok(text)
}

/// `solution.json` of a mapped (sub-)leg.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MapLegReport {
    pub leg: String,
    /// The leg it was cut from (itself when not sliced).
    pub parent: String,
    pub start_sample: usize,
    pub end_sample: usize,
    pub x: [f64; 3],
    pub scale: f64,
    pub hemisphere: f64,
    pub time_scale: f64,
    pub rail_position: f64,
    pub samples: usize,
    /// The verdict's outcome of the refinement (what to act on) and the SQP's own status.
    pub outcome: crate::optimize::leg::Outcome,
    pub status: crate::optimize::SqpStatus,
    /// Start branch of each robot's joint path.
    pub branch: [StartBranch; 2],
    /// Cost and worst constraint of the final joint solution (continuity IK, every sample).
    pub cost: f64,
    pub worst: WorstConstraint,
    pub feasible: bool,
    pub infeasible_samples: usize,
    pub ik_failures: usize,
    pub iterations: usize,
    pub evaluations: usize,
    pub seconds: f64,
    pub seed: crate::explore::Seed,
    pub samples_used: usize,
    pub resolved_on_all: bool,
    pub sub_legs: Vec<String>,
    pub validation: ValidationSummary,
    /// SQP iteration log of the accepted run.
    pub iteration_log: Vec<crate::optimize::IterationLog>,
}

/// Settings of `map`.
#[derive(Debug, Clone, Default)]
pub struct MapOptions {
    pub refine: crate::optimize::leg::RefineSettings,
    /// Per-leg lamp pose and rail position (`map --plan`); `None`: the facility's own setup.
    pub plan: Option<crate::plan::Plan>,
}

/// Map every leg of a loaded mission into `out`; returns the reports of the mapped pieces.
pub fn map_mission(
    lm: &LoadedMission,
    fac0: &Facility,
    scale: f64,
    engine: &mut crate::explore::Engine,
    opts: &MapOptions,
    out: &Path,
) -> Result<Vec<MapLegReport>, PipelineError> {
    if let Some(p) = &opts.plan {
        if (p.scale - scale).abs() > 1e-12 * scale {
            return Err(PipelineError::Invalid(format!(
                "the plan was made at {} but the map runs at {}",
                scale_label(p.scale),
                scale_label(scale)
            )));
        }
        if let Some(l) = lm.legs.iter().find(|l| !p.legs.iter().any(|q| q.leg == l.id)) {
            return Err(PipelineError::Invalid(format!(
                "the plan has no setup for leg {} (was it made for another mission?)",
                l.id
            )));
        }
    }
    let set = MapSettings {
        scale,
        scheme: DiffScheme::Thesis,
    };
    let mut reports = Vec::new();
    // Issue 16: a bar on a terminal, plain periodic lines on stderr when redirected.
    let pb = crate::progress::bar(lm.legs.len() as u64, "mapping".into(), "legs done");
    for leg in &lm.legs {
        pb.set_message(format!("mapping leg {}", leg.id));
        let all = leg.samples(&lm.mission);
        let hem = leg.hemisphere.sign();
        // The leg's setup: the planned lamp pose and rail position, or the facility's own.
        let fac = match &opts.plan {
            Some(p) => p.facility_for(fac0, &leg.id).expect("checked above"),
            None => fac0.clone(),
        };
        let ev = Evaluator::new(&fac, scale, hem);
        let make = |a: usize, b: usize| LegData::new(&all[a..b], &fac, hem);
        let mut nodes = Vec::new();
        let t0 = std::time::Instant::now();
        let leaves = crate::optimize::leg::slice_and_refine(
            engine,
            &ev,
            &leg.id,
            (0, all.len()),
            &make,
            &opts.refine,
            &mut nodes,
        )?;
        let _ = t0;
        for leaf in &leaves {
            let sub = Leg {
                id: leaf.id.clone(),
                start: leg.start + leaf.start,
                end: leg.start + leaf.end,
                ..leg.clone()
            };
            let samples = &all[leaf.start..leaf.end];
            let x = leaf.refinement.x;
            let MappedLeg {
                folder,
                data: d,
                solution: _,
                check,
                validation,
            } = map_and_write(out, &sub, samples, &fac, &ev, x, set)?;
            let r = &leaf.refinement;
            let sub_legs = nodes
                .iter()
                .find(|n| n.id == leg.id)
                .map(|n| n.sub_legs.clone())
                .unwrap_or_default();
            let report = MapLegReport {
                leg: sub.id.clone(),
                parent: leg.id.clone(),
                start_sample: sub.start,
                end_sample: sub.end,
                x,
                scale,
                hemisphere: hem,
                time_scale: fac.time_scale,
                rail_position: fac.rail.position,
                samples: d.len(),
                outcome: r.outcome,
                status: r.status.clone(),
                branch: check.branch,
                cost: check.cost,
                worst: check.worst.clone(),
                feasible: check.worst.value <= 0.0,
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
                iteration_log: r.log.clone(),
            };
            write_json(&folder.join("solution.json"), &report)?;
            reports.push(report);
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok(reports)
}

/// The outcome of a mapped piece as table text: the verdict's outcome, with the SQP status when
/// the SQP did not converge (`feasible (IterationLimit)`).
fn outcome_text(r: &MapLegReport) -> String {
    use crate::optimize::{leg::Outcome, SqpStatus};
    match (&r.outcome, &r.status) {
        (Outcome::Converged, _) => "converged".into(),
        (o, SqpStatus::QpFailure(_)) => format!("{} (QpFailure)", o.label()),
        (o, SqpStatus::InvalidInput(_)) => format!("{} (InvalidInput)", o.label()),
        (o, st) => format!("{} ({st:?})", o.label()),
    }
}

/// The per-leg table printed by `map` and `demo`.
pub fn map_table(reports: &[MapLegReport]) -> String {
    let mut s = format!(
        "{:<10} {:>7} {:>9} {:>9} {:>6} {:>7} {:>9}  {:<34} {:>9} {:>7}  {}\n",
        "leg", "samples", "x1[deg]", "x2[r/s]", "x3", "cost", "g_max", "status", "worst", "time[s]", "worst constraint"
    );
    for r in reports {
        s.push_str(&format!(
            "{:<10} {:>7} {:>9.2} {:>9.5} {:>6.3} {:>7.4} {:>9.2e}  {:<34} {:>9} {:>7.3}  {}\n",
            r.leg,
            r.samples,
            r.x[0].to_degrees(),
            r.x[1],
            r.x[2],
            r.cost,
            r.worst.value,
            outcome_text(r),
            if r.feasible { "feasible" } else { "VIOLATED" },
            r.seconds,
            r.worst.name
        ));
    }
    s
}

/// `map`: every leg of a mission file.
#[allow(clippy::too_many_arguments)]
pub fn map_cmd(
    mission: &Path,
    scale: f64,
    facility: Option<&Path>,
    plan: Option<&Path>,
    downsample: Option<usize>,
    backend: crate::explore::Backend,
    out: &Path,
) -> Result<String, PipelineError> {
    let lm = load_mission(mission)?;
    let fac = load_facility(facility)?;
    let mut engine = crate::explore::Engine::new(backend)?;
    let mut opts = MapOptions {
        refine: crate::optimize::leg::RefineSettings::default(),
        plan: match plan {
            Some(p) => Some(crate::plan::Plan::load(p)?),
            None => None,
        },
    };
    opts.refine.downsample = downsample;
    let t0 = std::time::Instant::now();
    let reports = map_mission(&lm, &fac, scale, &mut engine, &opts, out)?;
    let secs = t0.elapsed().as_secs_f64();
    let feasible = reports.iter().filter(|r| r.feasible).count();
    write_json(
        &out.join("summary.json"),
        &serde_json::json!({
            "mission": lm.mission.name, "scale": scale, "scale_label": scale_label(scale),
            "backend": engine.info(), "legs": lm.legs.len(), "mapped_pieces": reports.len(),
            "feasible_pieces": feasible, "seconds": secs, "pieces": pieces_without_logs(&reports),
        }),
    )?;
    let mut text = map_table(&reports);
    text.push_str(&format!(
        "{} legs -> {} mapped pieces, {} feasible on every sample; {:.2} s; wrote {}\n",
        lm.legs.len(),
        reports.len(),
        feasible,
        secs,
        out.display()
    ));
    Ok(text)
}

/// Plan the setups of every leg, with progress on stderr; returns the plan.
pub fn plan_mission(
    lm: &LoadedMission,
    fac: &Facility,
    scale: f64,
    engine: &mut crate::explore::Engine,
    set: &crate::plan::PlanSettings,
) -> Result<crate::plan::Plan, PipelineError> {
    let t0 = std::time::Instant::now();
    let p = crate::plan::plan(engine, &lm.mission, &lm.legs, fac, scale, set, &|done, total| {
        eprintln!(
            "plan: {done}/{total} legs screened ({:.1} s)",
            t0.elapsed().as_secs_f64()
        );
    })?;
    Ok(p)
}

/// Write `plan.json`, `plan.md` and `plan_top.png` into `out`.
pub fn write_plan(out: &Path, p: &crate::plan::Plan, fac: &Facility) -> Result<(), PipelineError> {
    crate::io::create_dir_all(out)?;
    write_json(&out.join("plan.json"), p)?;
    crate::io::write_atomic(&out.join("plan.md"), crate::plan::markdown(p).as_bytes())?;
    crate::plan::plot_top_view(&out.join("plan_top.png"), p, fac)?;
    Ok(())
}

/// `plan`: choose the lamp pose and the rail position of every leg.
pub fn plan_cmd(
    mission: &Path,
    scale: f64,
    facility: Option<&Path>,
    backend: crate::explore::Backend,
    audit: bool,
    out: &Path,
) -> Result<String, PipelineError> {
    let lm = load_mission(mission)?;
    let fac = load_facility(facility)?;
    let mut engine = crate::explore::Engine::new(backend)?;
    let set = crate::plan::PlanSettings {
        audit,
        ..Default::default()
    };
    let p = plan_mission(&lm, &fac, scale, &mut engine, &set)?;
    write_plan(out, &p, &fac)?;
    let o = out.display();
    Ok(format!(
        "{}\nwrote {o}/plan.json, {o}/plan.md, {o}/plan_top.png\nnext: raffaello map {} --scale {} --plan {o}/plan.json --out MAPDIR\n",
        crate::plan::markdown(&p),
        mission.display(),
        scale_label(scale),
    ))
}

/// `demo`: the built-in Itokawa mission at 1/2000 with the default facility, end to end.
pub fn demo(out: &Path, backend: &str) -> Result<String, PipelineError> {
    let t0 = std::time::Instant::now();
    crate::io::create_dir_all(out)?;
    let backend: crate::explore::Backend = backend.parse()?;
    let mission_path = out.join("mission.csv");
    mission_demo(&mission_path, crate::mission::demo::Body::Itokawa)?;
    let legs_text = legs(&mission_path, out)?;
    let lm = load_mission(&mission_path)?;
    let fac = Facility::default();
    let mut engine = crate::explore::Engine::new(backend)?;
    let scale = 1.0 / 2000.0;
    // Explorer maps (x2 = 0 slice, thesis figs. 8-9) of every leg, on 60 samples.
    let grid = crate::explore::Grid::new(72, 1, 33, 0.0)?;
    let mut explore_lines = String::new();
    for leg in &lm.legs {
        let dir = out.join("explore").join(&leg.id);
        let (s, _) = explore_one(&mut engine, &lm, leg, &fac, scale, grid, Some(60), &dir)?;
        explore_lines.push_str(&format!(
            "  leg {:<5} feasible fraction {:>5.1} %\n",
            leg.id,
            100.0 * s.feasible_fraction
        ));
    }
    // The thesis' central comparison on the longest leg.
    let longest = lm
        .legs
        .iter()
        .max_by_key(|l| (l.len(), std::cmp::Reverse(l.start)))
        .expect("legs")
        .id
        .clone();
    let cmp = explore_with(
        &mut engine,
        &ExploreRequest {
            mission: mission_path.clone(),
            leg: longest.clone(),
            scales: vec![1.0 / 2000.0, 1.0 / 669.0],
            grid: "72x1x33".into(),
            x2_max: 0.0,
            backend,
            downsample: Some(60),
            facility: None,
            out: out.join("compare").join(&longest),
        },
    )?;
    // The setup of every leg (lamp pose, rail), then the mapping on it.
    let plan = plan_mission(&lm, &fac, scale, &mut engine, &crate::plan::PlanSettings::default())?;
    write_plan(&out.join("plan"), &plan, &fac)?;
    let lamps_used = {
        let mut v: Vec<usize> = plan.legs.iter().map(|l| l.lamp).collect();
        v.sort();
        v.dedup();
        v.len()
    };
    let plan_line = format!(
        "{} of {} legs have a feasible setup; {} lamp pose(s) used, {} lamp move(s); planned in {:.1} s
",
        plan.legs.len() - plan.legs_unmappable,
        plan.legs.len(),
        lamps_used,
        plan.lamp_moves,
        plan.timing.total
    );
    let opts = MapOptions {
        refine: crate::optimize::leg::RefineSettings::default(),
        plan: Some(plan),
    };
    let map_dir = out.join("map");
    let reports = map_mission(&lm, &fac, scale, &mut engine, &opts, &map_dir)?;
    let legs_mapped = lm
        .legs
        .iter()
        .filter(|l| reports.iter().any(|r| r.leg == l.id && r.feasible))
        .count();
    let feasible = reports.iter().filter(|r| r.feasible).count();
    let secs = t0.elapsed().as_secs_f64();
    write_json(
        &map_dir.join("summary.json"),
        &serde_json::json!({"mission": lm.mission.name, "scale": scale, "scale_label": scale_label(scale),
            "backend": engine.info(), "legs": lm.legs.len(), "mapped_pieces": reports.len(),
            "feasible_pieces": feasible, "seconds": secs, "pieces": pieces_without_logs(&reports)}),
    )?;
    let info = engine.info();
    Ok(format!(
        "raffaello demo — custom mission around 25143 Itokawa at 1/2000, default facility (assumed)\n\n\
         Legs:\n{legs_text}\nExplorer ({}), feasible fraction of each leg's (x1, x3) plane at x2 = 0:\n{explore_lines}\n\
         Scale comparison on leg {longest}:\n{cmp}\nSetup plan (lamp pose and rail per leg):\n{plan_line}\n\
         Mapping (seed, SQP, slicer, continuity IK, validation) on the planned setups:\n{}\n\
         {} legs -> {} mapped pieces, {} feasible on every sample; {legs_mapped} of {} legs mapped whole; {} lamp move(s). Total {:.1} s.\n\n\
         Where everything is:\n  {}/mission.csv            the mission\n  {}/legs.json, legs.png    segmentation (fig. 2)\n  \
         {}/explore/ID/            grid.csv, summary.json, domain/cost heatmaps (figs. 8-9)\n  {}/compare/{longest}/       1/2000 vs 1/669\n  \
         {}/plan/                  plan.json, plan.md, plan_top.png (lamp pose and rail per leg)\n  \
         {}/map/legs/ID/           trajectory.csv, solution.json, validation.csv/png (fig. 6), joints_robot1/2.png (figs. 4-5), facility.toml\n",
        info,
        map_table(&reports),
        lm.legs.len(),
        reports.len(),
        feasible,
        lm.legs.len(),
        opts.plan.as_ref().map(|p| p.lamp_moves).unwrap_or(0),
        secs,
        out.display(),
        out.display(),
        out.display(),
        out.display(),
        out.display(),
        out.display()
    ))
}

/// `snapshot`: render the digital twin of a mapped leg at one sample.
pub fn snapshot(dir: &Path, leg: &str, sample: usize) -> Result<String, PipelineError> {
    crate::snapshot::render(dir, leg, sample).map_err(|e| PipelineError::Invalid(e.to_string()))
}

/// `validate-kinematics`: FK(IK) on random poses and the IVK integration check, with a plot.
pub fn validate_kinematics(out: &Path, poses: usize) -> Result<String, PipelineError> {
    crate::io::create_dir_all(out)?;
    let t0 = std::time::Instant::now();
    let fk = crate::validate::fk_ik_check(poses, 0x5EED_2026);
    let fk_s = t0.elapsed().as_secs_f64();
    let way = crate::validate::default_waypoints();
    let mut runs = Vec::new();
    for n in [250usize, 1000, 4000] {
        let c = crate::validate::ivk_integration_check(&way, n);
        runs.push(c);
    }
    let best = runs.last().expect("runs");
    let series: Vec<Series> = (0..6)
        .map(|j| Series {
            label: format!("joint {}", j + 1),
            points: best.series.iter().map(|(t, e)| (*t, e[j].abs().max(1e-20))).collect(),
            color: j,
            dashed: false,
        })
        .collect();
    render_lines(
        &out.join("ivk_integration_error.png"),
        &[LinePanel {
            title: format!(
                "|integral of IVK speeds - IK angle|, {} intervals, 5-point Gauss-Legendre",
                best.samples
            ),
            x_label: "time [s]".into(),
            y_label: "|error| [deg]".into(),
            series,
            log_y: true,
        }],
        1,
        1,
        "Jacobian validation (thesis §3.1): spline through task-space waypoints",
    )?;
    singularity_map(&out.join("singularity_proximity.png"))?;
    let ivk: Vec<serde_json::Value> = runs
        .iter()
        .map(|r| serde_json::json!({"intervals": r.samples, "max_error_deg": r.max_error_deg}))
        .collect();
    let v = serde_json::json!({
        "fk_ik": {"poses": fk.poses, "solutions_checked": fk.solutions, "position_max_m": fk.position_max,
                  "attitude_max_rad": fk.attitude_max, "target": 1e-12, "seed": "0x5EED2026"},
        "ivk_integration": {"waypoints": way.len(), "runs": ivk, "target_deg": 1e-7, "thesis_deg": 1e-5},
    });
    write_json(&out.join("kinematics.json"), &v)?;
    let mut text = format!(
        "FK(IK): {} random poses, {} solutions: worst position {:.2e} m, attitude {:.2e} rad (target 1e-12) [{:.1} s]\n",
        fk.poses, fk.solutions, fk.position_max, fk.attitude_max, fk_s
    );
    for r in &runs {
        text.push_str(&format!(
            "IVK integrated vs IK: {} intervals: max error {:.2e} deg (target 1e-7, thesis 1e-5)\n",
            r.samples, r.max_error_deg
        ));
    }
    text.push_str(&format!(
        "wrote {}/kinematics.json, ivk_integration_error.png and singularity_proximity.png\n",
        out.display()
    ));
    Ok(text)
}

/// `summary.json` of a `map` run, as the tables read it (typed: a file of another schema is
/// an error naming the file, line and field, never an empty table).
#[derive(Debug, serde::Deserialize)]
struct SummaryDoc {
    scale_label: String,
    legs: usize,
    #[serde(deserialize_with = "nullable_f64")]
    seconds: f64,
    pieces: Vec<PieceDoc>,
}

/// One mapped piece of a `summary.json`.
#[derive(Debug, serde::Deserialize)]
struct PieceDoc {
    leg: String,
    samples: usize,
    samples_used: usize,
    /// The verdict's outcome (absent in files written before it existed).
    #[serde(default)]
    outcome: Option<crate::optimize::leg::Outcome>,
    status: serde_json::Value,
    x: [f64; 3],
    #[serde(deserialize_with = "nullable_f64")]
    cost: f64,
    worst: WorstDoc,
    feasible: bool,
    #[serde(deserialize_with = "nullable_f64")]
    seconds: f64,
    rail_position: f64,
    resolved_on_all: bool,
}

#[derive(Debug, serde::Deserialize)]
struct WorstDoc {
    name: String,
    #[serde(deserialize_with = "nullable_f64")]
    value: f64,
}

/// One entry of `compare_scales.json`.
#[derive(Debug, serde::Deserialize)]
struct FractionDoc {
    scale: String,
    rail_position: f64,
    feasible_fraction: f64,
    feasible_cells: usize,
    cells: usize,
}

/// A number that JSON writes as `null` when it is not finite.
fn nullable_f64<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Read and deserialise a JSON file of a known schema.
fn read_json_doc<T: serde::de::DeserializeOwned>(p: &Path) -> Result<T, PipelineError> {
    let bytes = std::fs::read(p).map_err(|e| IoError::new(p, e))?;
    let t = crate::mission::utf8_text(bytes, p)?;
    serde_json::from_str(&t).map_err(|e| {
        PipelineError::Invalid(format!(
            "{}:{}: not a raffaello file of the expected kind: {e}",
            p.display(),
            e.line()
        ))
    })
}

fn read_summary(dir: &Path) -> Result<SummaryDoc, PipelineError> {
    read_json_doc(&dir.join("summary.json"))
}

/// A JSON number as serde_json prints it (`1.0`, not `1`), so the tables keep their text.
fn json_num(v: f64) -> serde_json::Value {
    serde_json::json!(v)
}

/// Markdown table of two `map` runs at different scales (thesis: every leg maps at 1/2000, a
/// small feasible region at 1/669).
pub fn table_scales(a: &Path, b: &Path) -> Result<String, PipelineError> {
    let (sa, sb) = (read_summary(a)?, read_summary(b)?);
    let mut s = String::new();
    for (sum, dir) in [(&sa, a), (&sb, b)] {
        let ps = &sum.pieces;
        let feasible = ps.iter().filter(|p| p.feasible).count();
        let rail = match ps.first() {
            Some(f) if ps.iter().all(|p| p.rail_position == f.rail_position) => {
                format!("rail at {} m", f.rail_position)
            }
            _ => "rail per leg".to_string(),
        };
        s.push_str(&format!(
            "\n### {} ({}; {rail})\n\n{} legs -> {} mapped pieces, {} feasible on every sample; total {:.2} s\n\n",
            sum.scale_label,
            dir.display(),
            sum.legs,
            ps.len(),
            feasible,
            sum.seconds
        ));
        s.push_str("| leg | samples | outcome (SQP status) | rail [m] | x1 [deg] | x2 [rad/s] | x3 [-] | cost mu1 [-] | worst constraint | value [m, rad or rad/s] | feasible | time [s] |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for p in ps {
            let status = match &p.outcome {
                Some(crate::optimize::leg::Outcome::Converged) => "converged".to_string(),
                Some(o) => format!("{} ({})", o.label(), status_text(&p.status)),
                None => status_text(&p.status),
            };
            s.push_str(&format!(
                "| {} | {} | {} | {:.2} | {:.2} | {:.5} | {:.3} | {:.4} | `{}` | {:.3e} | {} | {:.3} |\n",
                p.leg,
                p.samples,
                status,
                p.rail_position,
                p.x[0].to_degrees(),
                p.x[1],
                p.x[2],
                p.cost,
                p.worst.name,
                p.worst.value,
                if p.feasible { "yes" } else { "**no**" },
                p.seconds
            ));
        }
    }
    Ok(s)
}

/// Markdown table of a full and a downsampled `map` run (thesis table 2).
pub fn table_downsampling(full: &Path, ds: &Path) -> Result<String, PipelineError> {
    let (sf, sd) = (read_summary(full)?, read_summary(ds)?);
    let (pf, pd) = (&sf.pieces, &sd.pieces);
    let mut s = String::from(
        "| leg | samples (full -> DS) | time full [s] | time DS [s] | change [%] | max abs dx (x1 [deg], x2 [rad/s], x3 [-]) | full feasible | DS valid on every sample | re-solved on all |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for a in pf {
        let id = a.leg.as_str();
        let Some(b) = pd.iter().find(|p| p.leg == id) else {
            s.push_str(&format!(
                "| {id} | {} -> (sliced differently) | | | | | | | |\n",
                a.samples
            ));
            continue;
        };
        let (tf, td) = (a.seconds, b.seconds);
        let dx = |i: usize| (a.x[i] - b.x[i]).abs();
        let mut d1 = dx(0).to_degrees();
        if d1 > 180.0 {
            d1 = 360.0 - d1;
        }
        s.push_str(&format!(
            "| {id} | {} -> {} | {:.3} | {:.3} | {:+.1} % | {:.3}, {:.2e}, {:.3} | {} | {} | {} |\n",
            a.samples,
            b.samples_used,
            tf,
            td,
            100.0 * (td - tf) / tf.max(1e-12),
            d1,
            dx(1),
            dx(2),
            if a.feasible { "yes" } else { "no" },
            if b.feasible { "yes" } else { "**no**" },
            if b.resolved_on_all { "yes" } else { "no" },
        ));
    }
    Ok(s)
}

/// Markdown table of the feasible fractions written by `explore --compare-scales` into each of
/// `dirs` (one folder per leg).
pub fn table_fractions(dirs: &[PathBuf]) -> Result<String, PipelineError> {
    let mut rows = Vec::new();
    let mut scales: Vec<String> = Vec::new();
    for d in dirs {
        let v: Vec<FractionDoc> = read_json_doc(&d.join("compare_scales.json"))?;
        let leg = fraction_row_label(d);
        for e in &v {
            if !scales.contains(&e.scale) {
                scales.push(e.scale.clone());
            }
        }
        rows.push((leg, v));
    }
    let mut out = String::from("| leg (mission) |");
    for s in &scales {
        out.push_str(&format!(" feasible fraction at {s} [%] |"));
    }
    out.push_str("\n|---|");
    out.push_str(&"---|".repeat(scales.len()));
    out.push('\n');
    for (leg, v) in &rows {
        out.push_str(&format!("| {leg} |"));
        for s in &scales {
            match v.iter().find(|e| &e.scale == s) {
                Some(e) => out.push_str(&format!(
                    " {:.2} % ({} of {} cells, rail {} m) |",
                    100.0 * e.feasible_fraction,
                    e.feasible_cells,
                    e.cells,
                    json_num(e.rail_position)
                )),
                None => out.push_str(" - |"),
            }
        }
        out.push('\n');
    }
    Ok(out)
}

/// Row label of a `table fractions` folder (issue 16): `leg ID (mission M)` from the
/// `summary.json` of its first `scale_*` subfolder, else the folder name.
fn fraction_row_label(d: &Path) -> String {
    let folder = d
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut subs: Vec<PathBuf> = std::fs::read_dir(d)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("scale_")))
        .collect();
    subs.sort();
    for sub in subs {
        let Ok(text) = std::fs::read_to_string(sub.join("summary.json")) else {
            continue;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        if let (Some(leg), Some(m)) = (v["leg"].as_str(), v["mission"].as_str()) {
            return format!("leg {leg} ({m})");
        }
    }
    folder
}

/// Singularity-proximity figure: `1/mu1` of `A_v` and `A_w` over (q3, q5) with the other joints
/// at (0, 0.3, ., 0, ., 0): the elbow singularity (forearm aligned with the upper arm) and the
/// wrist singularity (q5 = 0) appear as dark bands.
pub fn singularity_map(path: &Path) -> Result<(), PipelineError> {
    use crate::plot::{Colors, HeatmapPanel};
    let arm = crate::kinematics::Arm::gp12();
    let (n3, n5) = (181usize, 181usize);
    let l3 = GP12.joints[2];
    let l5 = GP12.joints[4];
    let mut lin = Vec::with_capacity(n3 * n5);
    let mut ang = Vec::with_capacity(n3 * n5);
    for i5 in 0..n5 {
        for i3 in 0..n3 {
            let q3 = l3.lower + (l3.upper - l3.lower) * (i3 as f64 + 0.5) / n3 as f64;
            let q5 = l5.lower + (l5.upper - l5.lower) * (i5 as f64 + 0.5) / n5 as f64;
            let m = crate::kinematics::manipulability(&arm.jacobian(&[0.0, 0.3, q3, 0.0, q5, 0.0]));
            let (pv, pw) = crate::kinematics::singularity_proximity(&m);
            lin.push(pv);
            ang.push(pw);
        }
    }
    let panel = |title: &str, values: Vec<f64>| HeatmapPanel {
        title: title.into(),
        x_label: "q3 [deg]".into(),
        y_label: "q5 [deg]".into(),
        colorbar_label: "1/mu1 (0 = singular)".into(),
        nx: n3,
        ny: n5,
        x_range: (l3.lower.to_degrees(), l3.upper.to_degrees()),
        y_range: (l5.lower.to_degrees(), l5.upper.to_degrees()),
        values,
        vmin: 0.0,
        vmax: 1.0,
        palette: Colors::Viridis,
        masked: None,
        marks: vec![],
    };
    crate::plot::render_heatmaps(
        path,
        &[panel("linear: 1/mu1(A_v)", lin), panel("angular: 1/mu1(A_w)", ang)],
        "GP12 singularity proximity over (q3, q5), q2 = 0.3 rad, q1 = q4 = q6 = 0",
    )?;
    Ok(())
}

/// A serialised `SqpStatus` as short text: `Converged`, `QpFailure: message`.
fn status_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Object(m) => m
            .iter()
            .map(|(k, v)| format!("{k}: {}", v.as_str().map(String::from).unwrap_or_else(|| v.to_string())))
            .collect::<Vec<_>>()
            .join(", "),
        other => other.to_string(),
    }
}

/// Reports for `summary.json`: the iteration logs stay in each leg's `solution.json`.
fn pieces_without_logs(reports: &[MapLegReport]) -> Vec<serde_json::Value> {
    reports
        .iter()
        .map(|r| {
            let mut v = serde_json::to_value(r).unwrap_or_default();
            if let Some(o) = v.as_object_mut() {
                o.remove("iteration_log");
            }
            v
        })
        .collect()
}
