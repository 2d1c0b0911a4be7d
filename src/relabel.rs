//! Labels from what the robots did: joint states recorded at the camera triggers, turned into
//! each frame's poses by FK, against the planned labels.
//!
//! Input: a mapped piece (`MAPDIR/legs/ID/`: `trajectory.csv`, `facility.toml`, `solution.json`)
//! and a recording, a CSV of one line per trigger (`#` lines are comments):
//!
//! ```text
//! time,r1_rail,r1_joint_1_s,...,r1_joint_6_t,r2_joint_1_s,...,r2_joint_6_t
//! ```
//!
//! the form a ROS 2 `sensor_msgs/msg/JointState` recording (`/joint_states`) exports to: `time`
//! [s] since the piece's first sample (`time_from_start` of the exported trajectory; the column
//! may be named `time_from_start`), then the positions under the URDF joint names [rad; the rail
//! in m], in any order, optionally suffixed `.position`. Columns `<joint>.velocity` and
//! `<joint>.effort` are accepted and not used; any other column, a missing joint, a repeated
//! column or a bad number is an error naming the file, the line and the field. Each line is the
//! frame of the planned sample nearest in time; a line farther than a quarter of the shortest
//! sample step from every sample, or two lines on one sample, are errors.
//!
//! Math: the planned and the recorded poses are FK of the joints through the mounts of the
//! piece's setup ([`crate::mapping::payload_poses_on_rail`], the one FK): camera `C_FC`, target `C_FT` in
//! the facility frame F, and the relative pose of the dataset labels, `C_CT = C_FC^T C_FT` and
//! `r = C_FC^T (p_T - p_C)` (SPEED+ `q_vbs2tango_true`, `r_Vo2To_vbs_true`,
//! [`crate::dataset::FrameLabel`]). Differences per frame: position [mm] (facility scale; the
//! relative position also at mission scale, divided by dL) and rotation angle [deg] of
//! `R_planned^T R_recorded`.

use crate::dataset::{file_stem, FrameLabel};
use crate::io::{fmt_f64, write_csv, write_json, IoError};
use crate::kinematics::ArmSpec;
use crate::leg::LegModel;
use crate::products::{read_piece, MappedPiece, PieceError, ProductError};
use crate::roles::{Robot, Roles};
use crate::rotation::{angle_between, matrix_to_quat, quat_wxyz, Pose};
use std::path::{Path, PathBuf};

/// Errors: every one names the file, and a line and a field where there is one.
#[derive(Debug, thiserror::Error)]
pub enum RelabelError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Product(#[from] ProductError),
    #[error(transparent)]
    Piece(#[from] PieceError),
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}:{line}: field `{field}`: {message}", path.display())]
    Bad {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

/// One recorded trigger: its line, time [s since the piece's first sample], the rail [m] and
/// both robots' joints [rad].
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedState {
    pub line: usize,
    pub time: f64,
    pub rail: f64,
    pub q: [[f64; 6]; 2],
}

/// The joint columns of a recording, in the order of [`RecordedState`]: the rail (under robot
/// `rail`), then the camera arm's and the mockup arm's joints, under the URDF names of `arm`'s
/// joints by the lab's numbers of `roles`: the run's axes ([`crate::robot::poly::axis_names`]).
pub fn joint_columns(arm: &ArmSpec, roles: Roles, rail: Robot) -> Vec<&'static str> {
    crate::robot::poly::axis_names(arm, roles, rail).to_vec()
}

/// What a header column is.
enum Column {
    Time,
    /// Index into [`joint_columns`].
    Joint(usize),
    Unused,
}

fn column_of(name: &str, joints: &[&str]) -> Option<Column> {
    if name == "time" || name == "time_from_start" {
        return Some(Column::Time);
    }
    let (base, suffix) = match name.rsplit_once('.') {
        Some((b, s)) => (b, Some(s)),
        None => (name, None),
    };
    let j = joints.iter().position(|n| *n == base)?;
    match suffix {
        None | Some("position") => Some(Column::Joint(j)),
        Some("velocity") | Some("effort") => Some(Column::Unused),
        Some(_) => None,
    }
}

/// Read a recording of `facility`'s cell: its arm's joint names, its robots numbered by its
/// roles, the rail under its rail robot (module doc).
pub fn read_recording(path: &Path, facility: &crate::facility::Facility) -> Result<Vec<RecordedState>, RelabelError> {
    let columns = joint_columns(&facility.arm_preset().spec, facility.roles, facility.rail_robot());
    let text = std::fs::read_to_string(path).map_err(|e| RelabelError::Read {
        path: path.to_path_buf(),
        source: e,
    })?;
    let bad = |line: usize, field: &str, message: String| RelabelError::Bad {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message,
    };
    let mut header: Option<(Vec<String>, Vec<Column>)> = None;
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let t = raw.trim().trim_start_matches('\u{feff}');
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split(',').map(str::trim).collect();
        let Some((names, cols)) = &header else {
            let mut cols = Vec::new();
            let mut seen = std::collections::HashSet::new();
            for f in &fields {
                let c = column_of(f, &columns).ok_or_else(|| {
                    bad(
                        line,
                        f,
                        format!(
                            "unknown column (expected `time`, the URDF joint names {}, each optionally `.position`, or `.velocity` / `.effort` columns)",
                            columns.join(", ")
                        ),
                    )
                })?;
                let key = match c {
                    Column::Time => "time".to_string(),
                    Column::Joint(j) => columns[j].to_string(),
                    Column::Unused => f.to_string(),
                };
                if !seen.insert(key.clone()) {
                    return Err(bad(line, f, format!("a second column for `{key}`")));
                }
                cols.push(c);
            }
            if !seen.contains("time") {
                return Err(bad(line, "time", "missing column `time`".into()));
            }
            for &j in &columns {
                if !seen.contains(j) {
                    return Err(bad(line, j, format!("missing joint column `{j}`")));
                }
            }
            header = Some((fields.iter().map(|s| s.to_string()).collect(), cols));
            continue;
        };
        if fields.len() != names.len() {
            return Err(bad(
                line,
                names.get(fields.len()).map_or("", |s| s.as_str()),
                format!("{} values, the header has {} columns", fields.len(), names.len()),
            ));
        }
        let mut st = RecordedState {
            line,
            time: f64::NAN,
            rail: f64::NAN,
            q: [[f64::NAN; 6]; 2],
        };
        for ((f, name), c) in fields.iter().zip(names).zip(cols) {
            if matches!(c, Column::Unused) {
                continue;
            }
            let v: f64 = f
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| bad(line, name, format!("`{f}` is not a finite number")))?;
            match c {
                Column::Time => st.time = v,
                Column::Joint(0) => st.rail = v,
                Column::Joint(j) => st.q[(j - 1) / 6][(j - 1) % 6] = v,
                Column::Unused => {}
            }
        }
        out.push(st);
    }
    if header.is_none() {
        return Err(bad(1, "time", "no header line".into()));
    }
    if out.is_empty() {
        return Err(RelabelError::Invalid {
            path: path.to_path_buf(),
            message: "no recorded states".into(),
        });
    }
    Ok(out)
}

/// The poses of one frame: camera and target in F, the relative pose `C_CT` (target origin in C).
#[derive(Debug, Clone, Copy)]
pub struct FramePoses {
    pub camera: Pose,
    pub target: Pose,
    pub relative: Pose,
}

/// FK poses of a piece's frame (its model) for joints `q1`, `q2` with robot 1's rail at `rail`.
pub fn frame_poses(model: &LegModel, rail: f64, q1: &[f64; 6], q2: &[f64; 6]) -> FramePoses {
    let (camera, target) = model.payload_poses(q1, q2, rail);
    FramePoses {
        camera,
        target,
        relative: camera.inverse().compose(&target),
    }
}

/// One frame's difference, recorded against planned.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrameDiff {
    pub sample: usize,
    /// Planned time since the piece's first sample and the recorded line's time [s].
    pub time_planned: f64,
    pub time_recorded: f64,
    pub line: usize,
    /// Camera and target position [mm] and rotation [deg] differences in F.
    pub camera_mm: f64,
    pub camera_deg: f64,
    pub target_mm: f64,
    pub target_deg: f64,
    /// Relative pose (the label): position [mm, facility scale], the same at mission scale [m],
    /// rotation [deg].
    pub relative_mm: f64,
    pub relative_mission_m: f64,
    pub relative_deg: f64,
}

/// Worst and mean of each difference over the frames.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Stat {
    pub max: f64,
    pub mean: f64,
    /// Sample of the worst frame.
    pub worst_sample: usize,
}

fn stat(d: &[FrameDiff], f: impl Fn(&FrameDiff) -> f64) -> Stat {
    let (mut max, mut at, mut sum) = (f64::NEG_INFINITY, 0, 0.0);
    for x in d {
        let v = f(x);
        sum += v;
        if v > max {
            max = v;
            at = x.sample;
        }
    }
    Stat {
        max,
        mean: sum / d.len() as f64,
        worst_sample: at,
    }
}

/// `summary.json` of a relabelling.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RelabelSummary {
    pub leg: String,
    pub recording: PathBuf,
    pub frames: usize,
    pub camera_mm: Stat,
    pub camera_deg: Stat,
    pub target_mm: Stat,
    pub target_deg: Stat,
    pub relative_mm: Stat,
    pub relative_mission_m: Stat,
    pub relative_deg: Stat,
    /// Relabelled dataset labels written (with `--dataset`), and where.
    pub relabelled: usize,
    pub labels_dir: Option<PathBuf>,
    pub note: String,
}

/// Match each recorded state to its planned sample (module doc).
pub fn match_samples(p: &MappedPiece, rec: &[RecordedState], path: &Path) -> Result<Vec<usize>, RelabelError> {
    let n = p.len();
    let step = (1..n)
        .map(|k| p.t_facility[k] - p.t_facility[k - 1])
        .fold(f64::INFINITY, f64::min);
    let tol = 0.25 * step;
    let mut used = vec![None::<usize>; n];
    rec.iter()
        .map(|r| {
            let k = (0..n)
                .min_by(|&a, &b| {
                    (p.time_from_start(a) - r.time)
                        .abs()
                        .total_cmp(&(p.time_from_start(b) - r.time).abs())
                })
                .unwrap_or(0);
            let dt = (p.time_from_start(k) - r.time).abs();
            let bad = |message: String| RelabelError::Bad {
                path: path.to_path_buf(),
                line: r.line,
                field: "time".into(),
                message,
            };
            if dt > tol {
                return Err(bad(format!(
                    "time {} s is {} s from the nearest sample ({k} at {} s): more than a quarter step ({} s)",
                    r.time,
                    dt,
                    p.time_from_start(k),
                    tol
                )));
            }
            if let Some(prev) = used[k].replace(r.line) {
                return Err(bad(format!("sample {k} was already recorded on line {prev}")));
            }
            Ok(k)
        })
        .collect()
}

/// The differences of every recorded frame of piece `p` against its planned joints.
pub fn differences(p: &MappedPiece, rec: &[RecordedState], samples: &[usize]) -> Vec<FrameDiff> {
    let model = p.model();
    rec.iter()
        .zip(samples)
        .map(|(r, &k)| {
            let plan = frame_poses(&model, p.rail_state(k)[0], &p.q[0][k], &p.q[1][k]);
            let got = frame_poses(&model, r.rail, &r.q[0], &r.q[1]);
            let rel_m = (got.relative.p - plan.relative.p).norm();
            FrameDiff {
                sample: k,
                time_planned: p.time_from_start(k),
                time_recorded: r.time,
                line: r.line,
                camera_mm: 1e3 * (got.camera.p - plan.camera.p).norm(),
                camera_deg: angle_between(&got.camera.r, &plan.camera.r).to_degrees(),
                target_mm: 1e3 * (got.target.p - plan.target.p).norm(),
                target_deg: angle_between(&got.target.r, &plan.target.r).to_degrees(),
                relative_mm: 1e3 * rel_m,
                relative_mission_m: rel_m / p.scale,
                relative_deg: angle_between(&got.relative.r, &plan.relative.r).to_degrees(),
            }
        })
        .collect()
}

fn v3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// A dataset label with its pose fields recomputed from the recorded state (module doc); the
/// LED pixels are not recomputed and are dropped (the label says so through `leds: []`), and so
/// are the planned frame's mask numbers (`occluded_fraction` and the rest: `raffaello clean`
/// renders the masks at the recorded joints and writes them).
pub fn relabel(
    label: &FrameLabel,
    p: &MappedPiece,
    model: &LegModel,
    r: &RecordedState,
    camera: &crate::camera::CameraModel,
) -> FrameLabel {
    let f = frame_poses(model, r.rail, &r.q[0], &r.q[1]);
    let s_f = p.facility.lamp_axis();
    let los = (f.camera.p - f.target.p).normalize();
    let centre_px = camera.project(f.relative.p);
    let mut l = label.clone();
    l.q_vbs2tango_true = quat_wxyz(&matrix_to_quat(&f.relative.r));
    l.r_vo2to_vbs_true = v3(&f.relative.p);
    l.r_vo2to_vbs_mission = v3(&(f.relative.p / p.scale));
    l.sun_dir_cam = v3(&(f.camera.r.transpose() * s_f));
    l.phase_deg = los.cross(&s_f).norm().atan2(los.dot(&s_f)).to_degrees();
    l.joints_robot1 = r.q[0];
    l.joints_robot2 = r.q[1];
    l.camera_position_facility = v3(&f.camera.p);
    l.camera_quaternion_facility = quat_wxyz(&matrix_to_quat(&f.camera.r));
    l.target_position_facility = v3(&f.target.p);
    l.target_quaternion_facility = quat_wxyz(&matrix_to_quat(&f.target.r));
    l.rail_position = r.rail;
    l.centre_px = centre_px;
    l.pointing_error_px = centre_px.map(|c| ((c[0] - camera.cx).powi(2) + (c[1] - camera.cy).powi(2)).sqrt());
    l.leds = Vec::new();
    l.image = None;
    l
}

/// Header of `relabel.csv`.
pub const CSV_HEADER: [&str; 14] = [
    "leg",
    "sample",
    "line",
    "time_planned",
    "time_recorded",
    "camera_mm",
    "camera_deg",
    "target_mm",
    "target_deg",
    "relative_mm",
    "relative_mission_m",
    "relative_deg",
    "frame",
    "relabelled",
];

/// `relabel MAPDIR --joints FILE [--leg ID] [--dataset DS] --out DIR`: `relabel.csv` (one line
/// per recorded frame), `summary.json`, and with `dataset` the relabelled labels in
/// `DIR/labels/<frame>.json` beside `DIR/labels.json` (the dataset's own labels are never
/// touched).
pub fn relabel_cmd(
    map_dir: &Path,
    joints: &Path,
    leg: Option<&str>,
    dataset: Option<&Path>,
    out: &Path,
) -> Result<RelabelSummary, RelabelError> {
    let dirs = crate::products::piece_dirs(map_dir, leg)?;
    if dirs.len() > 1 {
        return Err(RelabelError::Invalid {
            path: map_dir.join("legs"),
            message: format!(
                "{} mapped pieces: name the recorded one with --leg ({})",
                dirs.len(),
                dirs.iter()
                    .filter_map(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    let p = read_piece(&dirs[0])?;
    let rec = read_recording(joints, &p.facility)?;
    let samples = match_samples(&p, &rec, joints)?;
    let diffs = differences(&p, &rec, &samples);
    crate::io::create_dir_all(out)?;
    let stem = file_stem(&p.leg);
    // Relabelled dataset labels.
    let mut relabelled = vec![false; rec.len()];
    let mut labels_dir = None;
    if let Some(ds) = dataset {
        let camera = p.facility.camera.clone();
        let model = p.model();
        let dir = out.join("labels");
        crate::io::create_dir_all(&dir)?;
        let mut all = Vec::new();
        for (i, (r, &k)) in rec.iter().zip(&samples).enumerate() {
            let src = ds.join("labels").join(format!("{stem}_{k:05}.json"));
            if !src.is_file() {
                continue;
            }
            let label: FrameLabel = crate::products::read_json(&src, "dataset label")?;
            let l = relabel(&label, &p, &model, r, &camera);
            write_json(&dir.join(format!("{stem}_{k:05}.json")), &l)?;
            all.push(l);
            relabelled[i] = true;
        }
        if all.is_empty() {
            return Err(RelabelError::Invalid {
                path: ds.join("labels"),
                message: format!("no label of leg {} at the recorded samples", p.leg),
            });
        }
        write_json(&out.join("labels.json"), &all)?;
        labels_dir = Some(dir);
    }
    let rows = diffs.iter().zip(&relabelled).map(|(d, &rl)| {
        vec![
            p.leg.clone(),
            d.sample.to_string(),
            d.line.to_string(),
            fmt_f64(d.time_planned),
            fmt_f64(d.time_recorded),
            fmt_f64(d.camera_mm),
            fmt_f64(d.camera_deg),
            fmt_f64(d.target_mm),
            fmt_f64(d.target_deg),
            fmt_f64(d.relative_mm),
            fmt_f64(d.relative_mission_m),
            fmt_f64(d.relative_deg),
            format!("{stem}_{:05}", d.sample),
            rl.to_string(),
        ]
    });
    write_csv(&out.join("relabel.csv"), &CSV_HEADER, rows)?;
    let summary = RelabelSummary {
        leg: p.leg.clone(),
        recording: joints.to_path_buf(),
        frames: diffs.len(),
        camera_mm: stat(&diffs, |d| d.camera_mm),
        camera_deg: stat(&diffs, |d| d.camera_deg),
        target_mm: stat(&diffs, |d| d.target_mm),
        target_deg: stat(&diffs, |d| d.target_deg),
        relative_mm: stat(&diffs, |d| d.relative_mm),
        relative_mission_m: stat(&diffs, |d| d.relative_mission_m),
        relative_deg: stat(&diffs, |d| d.relative_deg),
        relabelled: relabelled.iter().filter(|x| **x).count(),
        labels_dir: labels_dir.map(|_| PathBuf::from("labels")),
        note: "planned: FK of trajectory.csv's joints; recorded: FK of the recording's joints, through the piece's \
               mounts. Relabelled labels carry the recorded poses, joints, rail, Sun direction, phase and target-centre \
               pixel; their LED pixels are not recomputed (leds: [])."
            .into(),
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
