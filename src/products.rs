//! The file schemas of the program's products, each defined once as a type that is both written
//! and read: `trajectory.csv` ([`TrajectoryRow`]), a mapped piece's `solution.json`
//! ([`LegReport`] from `map`, [`MapAtReport`] from `map-at`), a map run's `summary.json`
//! ([`MapSummary`]), an explored scale's `summary.json` ([`ExploreSummary`]) and
//! `compare_scales.json` ([`ScaleFraction`]).
//!
//! Units as everywhere in the crate: metres, seconds, radians; `phase_deg` in degrees. Frames:
//! camera C and target T poses in the facility frame F, quaternions Hamilton scalar-first
//! `(w, x, y, z)`. A number that is not finite is written by serde_json as `null` and read back
//! as NaN ([`nullable_f64`]). A JSON file of the wrong kind, or one that lacks a field, is an error
//! naming the file, the line and the field; nothing here reads an untyped `serde_json::Value`.
//!
//! The JSON summaries are written through `serde_json::Value`, whose map keeps its keys sorted:
//! the files list their keys alphabetically, as they always have.

use crate::curves::Curves;
use crate::explore::{BackendInfo, Grid, Seed};
use crate::facility::{Facility, FacilityError};
use crate::kinematics::Joints;
use crate::optimize::{IterationLog, SqpStatus};
use crate::refine::Outcome;
use crate::roles::{Hemisphere, Roles};
use crate::rotation::{quat_to_matrix, Pose};
use crate::validate::ValidationSummary;
use crate::verdict::StartBranch;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why a product file could not be read. Every variant names the file; those about one value
/// give the 1-based line too.
#[derive(Debug, thiserror::Error)]
pub enum ProductError {
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}:{line}: missing column `{column}`", path.display())]
    MissingColumn { path: PathBuf, line: usize, column: String },
    #[error("{}:{line}: column `{column}`: bad number `{value}`", path.display())]
    BadNumber {
        path: PathBuf,
        line: usize,
        column: String,
        value: String,
    },
    #[error("{}:{line}: {message}", path.display())]
    BadLine {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// A folder without what was asked of it (e.g. no mapped piece of that id).
    #[error("{}: {message}", path.display())]
    Missing { path: PathBuf, message: String },
    /// A JSON file of another kind, or one missing a field (serde names the field).
    #[error("{}:{line}: not a raffaello {kind}: {message}", path.display())]
    Json {
        path: PathBuf,
        line: usize,
        kind: &'static str,
        message: String,
    },
}

pub use crate::io::nullable_f64;

/// Read and deserialise a JSON product; `kind` names the schema in the error (`summary.json of
/// a map run`).
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, kind: &'static str) -> Result<T, ProductError> {
    let text = std::fs::read_to_string(path).map_err(|e| ProductError::Read {
        path: path.to_path_buf(),
        source: e,
    })?;
    serde_json::from_str(&text).map_err(|e| ProductError::Json {
        path: path.to_path_buf(),
        line: e.line(),
        kind,
        message: e.to_string(),
    })
}

/// Serialise `v` as a JSON value (keys sorted) for [`crate::io::write_json`].
pub fn sorted<T: Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).expect("products serialise to JSON")
}

/// A leg id as it appears in file names: ASCII letters, digits, `.`, `-` and `_` kept, anything
/// else replaced by `_`.
pub fn file_stem(leg: &str) -> String {
    let s: String = leg
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "leg".into()
    } else {
        s
    }
}

// ---- trajectory.csv ------------------------------------------------------------------------

/// One line of a mapped piece's `trajectory.csv`: the column names are the field names, in
/// order ([`TrajectoryRow::header`]). Joints [rad] and joint speeds [rad per facility second] of
/// lab robot 1 (`q1_*`) and lab robot 2 (`q2_*`), by the lab's numbers: the camera arm is
/// robot 1 unless the facility's `[roles] camera = 2` ([`TrajectoryRow::q`] gives them in role
/// order); the commanded camera C and target T in F (the mapping's poses, before IK); the
/// mission phase angle [deg]; the verdict's `mu1` per lab robot and worst row `g_max` (g <= 0
/// feasible); the leg's setup: lamp position and axis in F [m, -] and the rail's position [m].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrajectoryRow {
    pub t_mission: f64,
    pub t_facility: f64,
    pub q1_1: f64,
    pub q1_2: f64,
    pub q1_3: f64,
    pub q1_4: f64,
    pub q1_5: f64,
    pub q1_6: f64,
    pub q2_1: f64,
    pub q2_2: f64,
    pub q2_3: f64,
    pub q2_4: f64,
    pub q2_5: f64,
    pub q2_6: f64,
    pub dq1_1: f64,
    pub dq1_2: f64,
    pub dq1_3: f64,
    pub dq1_4: f64,
    pub dq1_5: f64,
    pub dq1_6: f64,
    pub dq2_1: f64,
    pub dq2_2: f64,
    pub dq2_3: f64,
    pub dq2_4: f64,
    pub dq2_5: f64,
    pub dq2_6: f64,
    pub cam_x: f64,
    pub cam_y: f64,
    pub cam_z: f64,
    pub cam_qw: f64,
    pub cam_qx: f64,
    pub cam_qy: f64,
    pub cam_qz: f64,
    pub tgt_x: f64,
    pub tgt_y: f64,
    pub tgt_z: f64,
    pub tgt_qw: f64,
    pub tgt_qx: f64,
    pub tgt_qy: f64,
    pub tgt_qz: f64,
    pub phase_deg: f64,
    pub mu1_r1: f64,
    pub mu1_r2: f64,
    pub g_max: f64,
    pub lamp_x: f64,
    pub lamp_y: f64,
    pub lamp_z: f64,
    pub lamp_axis_x: f64,
    pub lamp_axis_y: f64,
    pub lamp_axis_z: f64,
    pub rail: f64,
}

/// Columns that may hold a non-finite value (a verdict's diagnostics); every other column must
/// be a finite number.
const NON_FINITE_OK: [&str; 3] = ["mu1_r1", "mu1_r2", "g_max"];

/// The inputs of one [`TrajectoryRow`], grouped.
#[derive(Debug, Clone, Copy)]
pub struct TrajectorySample {
    pub t_mission: f64,
    pub t_facility: f64,
    /// Joints and joint speeds of the camera arm and the mockup arm (role order).
    pub q: [Joints; 2],
    pub dq: [Joints; 2],
    /// Which lab robot has which role: the columns are by lab number.
    pub roles: Roles,
    /// Camera C and target T in F: position and scalar-first quaternion.
    pub camera: ([f64; 3], [f64; 4]),
    pub target: ([f64; 3], [f64; 4]),
    pub phase_deg: f64,
    /// mu1 of the camera arm and the mockup arm (role order).
    pub mu1: [f64; 2],
    pub g_max: f64,
    pub lamp_position: [f64; 3],
    pub lamp_axis: [f64; 3],
    pub rail: f64,
}

impl TrajectoryRow {
    /// The CSV header: the field names, in order (derived from the serde schema).
    pub fn header() -> &'static [String] {
        static HEADER: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
        HEADER.get_or_init(|| {
            let mut w = csv::WriterBuilder::new().has_headers(true).from_writer(vec![]);
            w.serialize(TrajectoryRow::default()).expect("serialise a default row");
            let bytes = w.into_inner().expect("in-memory CSV");
            let text = String::from_utf8(bytes).expect("ASCII header");
            text.lines().next().unwrap_or("").split(',').map(String::from).collect()
        })
    }

    /// The row's values in header order, through the serde schema.
    pub fn values(&self) -> Vec<f64> {
        let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(vec![]);
        w.serialize(self).expect("serialise a row");
        let bytes = w.into_inner().expect("in-memory CSV");
        let text = String::from_utf8(bytes).expect("ASCII row");
        // ryu writes the shortest text that parses back to the same f64.
        text.trim_end()
            .split(',')
            .map(|s| s.parse::<f64>().expect("a number csv wrote"))
            .collect()
    }

    /// The row as CSV fields, each value in Rust's shortest round-trip `Display` form.
    pub fn fields(&self) -> Vec<String> {
        self.values().iter().map(|v| format!("{v}")).collect()
    }

    /// Build a row from its grouped parts.
    pub fn new(s: &TrajectorySample) -> Self {
        let [q1, q2] = s.roles.to_lab(s.q);
        let [d1, d2] = s.roles.to_lab(s.dq);
        let [mu1_r1, mu1_r2] = s.roles.to_lab(s.mu1);
        let (cp, cq) = s.camera;
        let (tp, tq) = s.target;
        Self {
            t_mission: s.t_mission,
            t_facility: s.t_facility,
            q1_1: q1[0],
            q1_2: q1[1],
            q1_3: q1[2],
            q1_4: q1[3],
            q1_5: q1[4],
            q1_6: q1[5],
            q2_1: q2[0],
            q2_2: q2[1],
            q2_3: q2[2],
            q2_4: q2[3],
            q2_5: q2[4],
            q2_6: q2[5],
            dq1_1: d1[0],
            dq1_2: d1[1],
            dq1_3: d1[2],
            dq1_4: d1[3],
            dq1_5: d1[4],
            dq1_6: d1[5],
            dq2_1: d2[0],
            dq2_2: d2[1],
            dq2_3: d2[2],
            dq2_4: d2[3],
            dq2_5: d2[4],
            dq2_6: d2[5],
            cam_x: cp[0],
            cam_y: cp[1],
            cam_z: cp[2],
            cam_qw: cq[0],
            cam_qx: cq[1],
            cam_qy: cq[2],
            cam_qz: cq[3],
            tgt_x: tp[0],
            tgt_y: tp[1],
            tgt_z: tp[2],
            tgt_qw: tq[0],
            tgt_qx: tq[1],
            tgt_qy: tq[2],
            tgt_qz: tq[3],
            phase_deg: s.phase_deg,
            mu1_r1,
            mu1_r2,
            g_max: s.g_max,
            lamp_x: s.lamp_position[0],
            lamp_y: s.lamp_position[1],
            lamp_z: s.lamp_position[2],
            lamp_axis_x: s.lamp_axis[0],
            lamp_axis_y: s.lamp_axis[1],
            lamp_axis_z: s.lamp_axis[2],
            rail: s.rail,
        }
    }

    /// Joints of lab robots 1 and 2 (`q1_*`, `q2_*`) [rad], in lab order.
    pub fn q_lab(&self) -> [Joints; 2] {
        [
            [self.q1_1, self.q1_2, self.q1_3, self.q1_4, self.q1_5, self.q1_6],
            [self.q2_1, self.q2_2, self.q2_3, self.q2_4, self.q2_5, self.q2_6],
        ]
    }
    /// Joints of the camera arm and the mockup arm [rad], in role order.
    pub fn q(&self, roles: Roles) -> [Joints; 2] {
        roles.from_lab(self.q_lab())
    }
    /// Joint speeds of the camera arm and the mockup arm [rad per facility second], in role
    /// order.
    pub fn dq(&self, roles: Roles) -> [Joints; 2] {
        roles.from_lab([
            [self.dq1_1, self.dq1_2, self.dq1_3, self.dq1_4, self.dq1_5, self.dq1_6],
            [self.dq2_1, self.dq2_2, self.dq2_3, self.dq2_4, self.dq2_5, self.dq2_6],
        ])
    }
    /// Commanded camera C in F.
    pub fn camera(&self) -> Pose {
        pose(
            [self.cam_x, self.cam_y, self.cam_z],
            [self.cam_qw, self.cam_qx, self.cam_qy, self.cam_qz],
        )
    }
    /// Commanded target T in F.
    pub fn target(&self) -> Pose {
        pose(
            [self.tgt_x, self.tgt_y, self.tgt_z],
            [self.tgt_qw, self.tgt_qx, self.tgt_qy, self.tgt_qz],
        )
    }

    /// Write `rows` as a `trajectory.csv` (atomically).
    pub fn write_all(path: &Path, rows: &[TrajectoryRow]) -> Result<(), crate::io::IoError> {
        let header = Self::header();
        let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
        crate::io::write_csv(path, &hdr, rows.iter().map(|r| r.fields()))
    }

    /// Read a `trajectory.csv`: every column of the schema must be present (others are ignored),
    /// every value a number (finite except the verdict columns), both quaternions of unit norm
    /// within [`QUAT_NORM_TOL`], `t_facility` strictly increasing. Errors name the file, the 1-based line and the column.
    pub fn read_all(path: &Path) -> Result<Vec<TrajectoryRow>, ProductError> {
        let text = std::fs::read_to_string(path).map_err(|e| ProductError::Read {
            path: path.to_path_buf(),
            source: e,
        })?;
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let csv_err = |e: csv::Error| ProductError::BadLine {
            path: path.to_path_buf(),
            line: e.position().map(|p| p.line() as usize).unwrap_or(1),
            message: e.to_string(),
        };
        let header = rd.headers().map_err(csv_err)?.clone();
        let names = Self::header();
        let mut idx = Vec::with_capacity(names.len());
        for col in names {
            match header.iter().position(|h| h == col) {
                Some(i) => idx.push(i),
                None => {
                    return Err(ProductError::MissingColumn {
                        path: path.to_path_buf(),
                        line: 1,
                        column: col.clone(),
                    })
                }
            }
        }
        let schema = csv::StringRecord::from(names.to_vec());
        let mut rows = Vec::new();
        for rec in rd.records() {
            let rec = rec.map_err(csv_err)?;
            let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
            if rec.len() == 1 && rec.get(0) == Some("") {
                continue;
            }
            let mut fields = Vec::with_capacity(names.len());
            for (&i, name) in idx.iter().zip(names) {
                let field = rec.get(i).ok_or_else(|| ProductError::BadLine {
                    path: path.to_path_buf(),
                    line,
                    message: format!("{} fields, column `{name}` is field {}", rec.len(), i + 1),
                })?;
                let ok = field
                    .parse::<f64>()
                    .is_ok_and(|v| v.is_finite() || NON_FINITE_OK.contains(&name.as_str()));
                if !ok {
                    return Err(ProductError::BadNumber {
                        path: path.to_path_buf(),
                        line,
                        column: name.clone(),
                        value: field.to_string(),
                    });
                }
                fields.push(field);
            }
            let row: TrajectoryRow = csv::StringRecord::from(fields)
                .deserialize(Some(&schema))
                .map_err(|e| ProductError::BadLine {
                    path: path.to_path_buf(),
                    line,
                    message: e.to_string(),
                })?;
            for (prefix, q) in [
                ("cam", [row.cam_qw, row.cam_qx, row.cam_qy, row.cam_qz]),
                ("tgt", [row.tgt_qw, row.tgt_qx, row.tgt_qy, row.tgt_qz]),
            ] {
                let n = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]).norm();
                if (n - 1.0).abs() > QUAT_NORM_TOL {
                    return Err(ProductError::BadLine {
                        path: path.to_path_buf(),
                        line,
                        message: format!("quaternion {prefix}_qw..{prefix}_qz has norm {n}, expected 1"),
                    });
                }
            }
            if let Some(prev) = rows.last().map(|r: &TrajectoryRow| r.t_facility) {
                if row.t_facility <= prev {
                    return Err(ProductError::BadLine {
                        path: path.to_path_buf(),
                        line,
                        message: format!(
                            "column `t_facility`: {} does not increase (previous {prev})",
                            row.t_facility
                        ),
                    });
                }
            }
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(ProductError::BadLine {
                path: path.to_path_buf(),
                line: 2,
                message: "no samples".into(),
            });
        }
        Ok(rows)
    }
}

/// Largest accepted deviation of a pose quaternion's norm from 1.
pub const QUAT_NORM_TOL: f64 = 1e-6;

fn pose(p: [f64; 3], q: [f64; 4]) -> Pose {
    let q = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    Pose::new(
        quat_to_matrix(&UnitQuaternion::from_quaternion(q)),
        Vector3::new(p[0], p[1], p[2]),
    )
}

// ---- solution.json and summary.json of map / map-at ----------------------------------------

/// The worst constraint of a mapped leg: its name, value (g <= 0 feasible; m, rad or rad/s) and
/// sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorstConstraint {
    pub name: String,
    #[serde(deserialize_with = "nullable_f64")]
    pub value: f64,
    pub sample: usize,
}

/// `solution.json` of a piece mapped by `map` (the pieces of its `summary.json` are the same
/// reports without their iteration logs).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LegReport {
    pub leg: String,
    /// The leg it was cut from (itself when not sliced).
    pub parent: String,
    pub start_sample: usize,
    pub end_sample: usize,
    pub x: [f64; 3],
    pub scale: f64,
    /// Camera hemisphere of the leg, written +1 north, -1 south.
    #[serde(with = "crate::roles::hemisphere_sign")]
    pub hemisphere: Hemisphere,
    pub time_scale: f64,
    pub rail_position: f64,
    pub samples: usize,
    /// The verdict's outcome of the refinement (what to act on) and the SQP's own status.
    pub outcome: Outcome,
    pub status: SqpStatus,
    /// Start branch of each robot's joint path.
    pub branch: [StartBranch; 2],
    /// Cost and worst constraint of the final joint solution (continuity IK, every sample).
    #[serde(deserialize_with = "nullable_f64")]
    pub cost: f64,
    pub worst: WorstConstraint,
    pub feasible: bool,
    pub infeasible_samples: usize,
    pub ik_failures: usize,
    pub iterations: usize,
    pub evaluations: usize,
    /// Wall time of the refinement [s].
    #[serde(deserialize_with = "nullable_f64")]
    pub seconds: f64,
    pub seed: Seed,
    pub samples_used: usize,
    pub resolved_on_all: bool,
    pub sub_legs: Vec<String>,
    pub validation: ValidationSummary,
    /// The curves of the free DOFs (absent: the lines; [`crate::curves`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves: Option<Curves>,
    /// The lines' result on this piece, when the curves mapped it better (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lines: Option<crate::refine::AttemptSummary>,
    /// The curves' result on this piece, when they were tried and did no better than the lines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves_attempt: Option<crate::refine::AttemptSummary>,
    /// SQP iteration log of the accepted run (absent from `summary.json`).
    #[serde(default)]
    pub iteration_log: Vec<IterationLog>,
}

/// `solution.json` of a leg mapped by `map-at` (no optimisation).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapAtReport {
    pub leg: String,
    pub x: [f64; 3],
    pub scale: f64,
    /// Camera hemisphere of the leg, written +1 north, -1 south.
    #[serde(with = "crate::roles::hemisphere_sign")]
    pub hemisphere: Hemisphere,
    pub time_scale: f64,
    pub samples: usize,
    #[serde(deserialize_with = "nullable_f64")]
    pub cost: f64,
    pub worst: WorstConstraint,
    /// The verdict: every sample satisfies every constraint (`worst.value <= 0`). Required in
    /// every `solution.json` written since; a file without it reads as infeasible.
    pub feasible: bool,
    pub infeasible_samples: usize,
    pub ik_failures: usize,
    /// Start branch of each robot's joint path (the verdict's choice).
    pub branch: [StartBranch; 2],
    pub validation: ValidationSummary,
    pub folder: PathBuf,
    /// The target body (absent from files written before `map-at` recorded it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<BodyRecord>,
    /// The mission named no body: the leg was mapped with the facility's mockup, an assumption.
    #[serde(default)]
    pub body_assumed: bool,
}

/// The `body` of a mission that names none.
pub const UNSPECIFIED_BODY: &str = "unspecified";

/// The target body of a `map` run: the mission's (its name, or [`UNSPECIFIED_BODY`]) and the
/// mockup the legs were mapped with (the facility's `[mockup]` after the mission's body was
/// applied). Semi-axes in T [m].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyRecord {
    pub mission: String,
    pub mockup: String,
    pub semi_axes: [f64; 3],
    #[serde(default)]
    pub shape_model: Option<PathBuf>,
}

/// `summary.json` of a `map` run (and of the demo's `map/`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapSummary {
    pub mission: String,
    /// The target body (absent from runs before the mission named it).
    #[serde(default)]
    pub body: Option<BodyRecord>,
    /// The mission named no body: the legs were mapped with the facility's mockup, an
    /// assumption every product that depends on it repeats.
    #[serde(default)]
    pub body_assumed: bool,
    pub scale: f64,
    pub scale_label: String,
    pub backend: BackendInfo,
    pub legs: usize,
    pub mapped_pieces: usize,
    pub feasible_pieces: usize,
    /// Wall time of the whole run [s].
    #[serde(deserialize_with = "nullable_f64")]
    pub seconds: f64,
    /// The mapped pieces (their iteration logs stay in each piece's `solution.json`).
    #[serde(serialize_with = "pieces_without_logs")]
    pub pieces: Vec<LegReport>,
}

fn pieces_without_logs<S: serde::Serializer>(pieces: &[LegReport], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(pieces.len()))?;
    for p in pieces {
        let mut v = serde_json::to_value(p).map_err(serde::ser::Error::custom)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("iteration_log");
        }
        seq.serialize_element(&v)?;
    }
    seq.end()
}

impl MapSummary {
    /// Read `dir/summary.json`.
    pub fn read(dir: &Path) -> Result<Self, ProductError> {
        read_json(&dir.join("summary.json"), "summary.json of a map run")
    }
}

/// The fields that every `solution.json` ([`LegReport`], [`MapAtReport`]) carries and that the
/// exporters (dataset, robot jobs, views, snapshot) read back; other fields are ignored.
#[derive(Debug, Clone, PartialEq)]
pub struct SolutionHead {
    /// Leg id (the folder name when absent).
    pub leg: Option<String>,
    /// Decision vector, when given.
    pub x: Option<[f64; 3]>,
    /// Length scale dL.
    pub scale: f64,
    /// Camera hemisphere (written +1 / -1, or `"north"` / `"south"`).
    pub hemisphere: Hemisphere,
    /// The piece's verdict (`feasible`): `false` when the file says so **or does not say**
    /// (a missing verdict never passes as feasible; see `verdict_written`).
    pub feasible: bool,
    /// Whether the file has a `feasible` field (files written before `map-at` wrote one lack
    /// it; they read as infeasible and the readers warn).
    pub verdict_written: bool,
    /// The worst constraint, when written (every `map` and `map-at` product has it).
    pub worst: Option<WorstConstraint>,
    /// The curves of the free DOFs, when the piece has them.
    pub curves: Option<Curves>,
    /// The target body, where the file records it (`map-at`; `map` records it in the map's
    /// `summary.json`).
    pub body: Option<BodyRecord>,
}

/// [`SolutionHead`] as written, before its checks.
#[derive(Debug, Clone, PartialEq, Deserialize)]
struct SolutionHeadWritten {
    #[serde(default)]
    leg: Option<String>,
    #[serde(default)]
    x: Option<[f64; 3]>,
    scale: f64,
    hemisphere: HemisphereField,
    #[serde(default)]
    feasible: Option<bool>,
    #[serde(default)]
    worst: Option<WorstConstraint>,
    #[serde(default)]
    curves: Option<Curves>,
    #[serde(default)]
    body: Option<BodyRecord>,
}

/// The `hemisphere` of a `solution.json`: a sign or a name.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum HemisphereField {
    Sign(f64),
    Name(String),
}

impl HemisphereField {
    /// The hemisphere it names (a sign of 0, or another word, names none).
    pub fn hemisphere(&self) -> Option<Hemisphere> {
        match self {
            HemisphereField::Sign(h) => Hemisphere::of_written_sign(*h),
            HemisphereField::Name(s) => Hemisphere::of_name(s),
        }
    }
}

impl SolutionHead {
    /// Read a `solution.json`; also checks that the scale is a positive number and the
    /// hemisphere names one.
    pub fn read(path: &Path) -> Result<Self, ProductError> {
        let h: SolutionHeadWritten = read_json(path, "solution.json")?;
        let bad = |message: String| ProductError::Json {
            path: path.to_path_buf(),
            line: 1,
            kind: "solution.json",
            message,
        };
        if !(h.scale.is_finite() && h.scale > 0.0) {
            return Err(bad(format!("field `scale`: must be > 0, got {}", h.scale)));
        }
        let Some(hemisphere) = h.hemisphere.hemisphere() else {
            return Err(bad(format!(
                "field `hemisphere`: must be +1 (north) or -1 (south), got {:?}",
                h.hemisphere
            )));
        };
        if let Some(c) = &h.curves {
            c.check().map_err(|m| bad(format!("field `{m}")))?;
            if h.x.is_none() {
                return Err(bad("field `curves`: a piece with curves must give `x`".into()));
            }
        }
        Ok(SolutionHead {
            leg: h.leg,
            x: h.x,
            scale: h.scale,
            hemisphere,
            feasible: h.feasible == Some(true),
            verdict_written: h.feasible.is_some(),
            worst: h.worst,
            curves: h.curves,
            body: h.body,
        })
    }
}

/// The target body a map's pieces were mapped with, as the map records it: `summary.json`'s
/// `body` (a `map` run), else the `body` of every leg's `solution.json` (`map-at`; the first
/// one, where every leg has one). `None`: the map does not say (older products, hand-made
/// folders).
pub fn map_body(map_dir: &Path) -> Result<Option<BodyRecord>, ProductError> {
    if map_dir.join("summary.json").is_file() {
        return Ok(MapSummary::read(map_dir)?.body);
    }
    let mut first = None;
    for d in piece_dirs(map_dir, None)? {
        match SolutionHead::read(&d.join("solution.json"))?.body {
            Some(b) => {
                first.get_or_insert(b);
            }
            None => return Ok(None),
        }
    }
    Ok(first)
}

// ---- a mapped piece's folder ---------------------------------------------------------------

/// What the exporters need from a leg's `solution.json` ([`SolutionHead`] with the leg id
/// defaulted to the folder name).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolutionInfo {
    /// Leg id (`"leg"`; the folder name when absent).
    pub leg: String,
    /// Decision vector, when given.
    pub x: Option<[f64; 3]>,
    /// Length scale dL.
    pub scale: f64,
    /// Camera hemisphere of the leg (written +1 north, -1 south): decides the plug side.
    #[serde(with = "crate::roles::hemisphere_sign")]
    pub hemisphere: Hemisphere,
    /// The piece's verdict (`feasible` of the solution.json: every sample satisfies every
    /// constraint); `false` when the file does not say ([`SolutionHead::feasible`]).
    pub feasible: bool,
    /// Whether the file has a `feasible` field ([`SolutionHead::verdict_written`]).
    pub verdict_written: bool,
    /// The curves of the free DOFs ([`crate::curves`]; `None`: the lines).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub curves: Option<Curves>,
}

/// Read `solution.json` (`leg`, `x`, `scale`, `hemisphere` = +1/-1 or "north"/"south";
/// [`SolutionHead`]).
pub fn read_solution(path: &Path, default_leg: &str) -> Result<SolutionInfo, ProductError> {
    let h = SolutionHead::read(path)?;
    Ok(SolutionInfo {
        hemisphere: h.hemisphere,
        leg: h.leg.unwrap_or_else(|| default_leg.to_string()),
        x: h.x,
        scale: h.scale,
        feasible: h.feasible,
        verdict_written: h.verdict_written,
        curves: h.curves,
    })
}

/// Why a mapped piece's folder could not be read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PieceError {
    /// `facility.toml` could not be loaded.
    #[error(transparent)]
    Facility(#[from] FacilityError),
    /// `solution.json` is not valid JSON, lacks a key or holds a bad value.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Solution {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    /// A file that cannot be read, or a malformed `trajectory.csv`.
    #[error(transparent)]
    Product(ProductError),
}

impl From<ProductError> for PieceError {
    /// A JSON error is the `solution.json`'s (the folder's only JSON file); the rest keep their
    /// own message.
    fn from(e: ProductError) -> Self {
        match e {
            ProductError::Json {
                path, line, message, ..
            } => PieceError::Solution {
                path,
                line: Some(line),
                message,
            },
            e => PieceError::Product(e),
        }
    }
}

/// A mapped piece as the robot exports and the views need it: `dir/{trajectory.csv,
/// facility.toml, solution.json}` read back. Joints [rad], joint speeds [rad per facility
/// second], facility time [s], rail position [m].
#[derive(Debug, Clone)]
pub struct MappedPiece {
    /// Leg id (from `solution.json`).
    pub leg: String,
    /// Folder it was read from.
    pub dir: PathBuf,
    pub facility: Facility,
    /// Length scale and camera hemisphere of the piece.
    pub scale: f64,
    pub hemisphere: Hemisphere,
    /// Facility time of every sample [s] (strictly increasing).
    pub t_facility: Vec<f64>,
    /// Joints [rad] and joint speeds [rad/s] of robot 1 and robot 2 per sample.
    pub q: [Vec<Joints>; 2],
    pub dq: [Vec<Joints>; 2],
    /// `g_max` per sample (largest constraint value; <= 0 feasible), when the column is present.
    pub g_max: Option<Vec<f64>>,
    /// Robot 1's planned rail position for the piece [m] (at park; the rail curve, when there
    /// is one, is an offset from it).
    pub rail: f64,
    /// Decision vector of the piece, when its `solution.json` gives one.
    pub x: Option<[f64; 3]>,
    /// The curves of the free DOFs (`None`: the lines; the rail stands at `rail` and the
    /// distance is constant).
    pub curves: Option<Curves>,
}

impl MappedPiece {
    /// The piece's model: its facility (as mapped), scale and hemisphere compiled once
    /// ([`crate::leg::LegModel`]).
    pub fn model(&self) -> crate::leg::LegModel {
        crate::leg::LegModel::new(&self.facility, self.scale, self.hemisphere)
    }
    pub fn len(&self) -> usize {
        self.t_facility.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t_facility.is_empty()
    }
    /// `time_from_start` of sample k [s].
    pub fn time_from_start(&self, k: usize) -> f64 {
        self.t_facility[k] - self.t_facility[0]
    }

    /// Whether robot 1's rail moves during the mapped span.
    pub fn rail_moves(&self) -> bool {
        self.curves.as_ref().is_some_and(|c| c.rail.iter().any(|v| *v != 0.0))
    }

    /// Whether the target's distance from the lamp changes during the mapped span (then the
    /// frames need the exposure factors of [`MappedPiece::exposure`]).
    pub fn distance_moves(&self) -> bool {
        self.curves
            .as_ref()
            .is_some_and(|c| c.distance.iter().any(|v| *v != 0.0))
    }

    /// Robot 1's rail at sample k: position [m], speed [m/s], acceleration [m/s^2] (facility
    /// time). Constant at `rail` unless the rail follows a curve.
    pub fn rail_state(&self, k: usize) -> [f64; 3] {
        match &self.curves {
            Some(c) if self.rail_moves() => {
                let [p, v, a] = c.eval_form().at(crate::curves::Dof::Rail, self.time_from_start(k));
                [self.rail + p, v, a]
            }
            _ => [self.rail, 0.0, 0.0],
        }
    }

    /// The target's distance from the lamp at sample k [m] (the line's `d(x3)` unless the
    /// distance follows a curve; `None` without `x`).
    pub fn distance(&self, k: usize) -> Option<f64> {
        let x = self.x?;
        let d_ref = self.facility.distance_of(x[2]);
        Some(match &self.curves {
            Some(c) if !c.distance.is_empty() => {
                d_ref + c.eval_form().at(crate::curves::Dof::Distance, self.time_from_start(k))[0]
            }
            _ => d_ref,
        })
    }

    /// The exposure factor of a frame at sample k: `(d_k / d_ref)^2` with `d_ref = d(x3)`, the
    /// distance at both ends of the leg (1 when the distance is constant or `x` is unknown).
    pub fn exposure(&self, k: usize) -> f64 {
        match (self.x, self.distance_moves()) {
            (Some(x), true) => {
                let d_ref = self.facility.distance_of(x[2]);
                crate::curves::exposure_factor(self.distance(k).unwrap_or(d_ref), d_ref)
            }
            _ => 1.0,
        }
    }
}

/// Per-row pairs (role order) as one column per role.
fn by_role(pairs: impl Iterator<Item = [Joints; 2]>) -> [Vec<Joints>; 2] {
    let mut out: [Vec<Joints>; 2] = [Vec::new(), Vec::new()];
    for [a, b] in pairs {
        out[0].push(a);
        out[1].push(b);
    }
    out
}

/// Read `dir/{trajectory.csv, facility.toml, solution.json}`.
pub fn read_piece(dir: &Path) -> Result<MappedPiece, PieceError> {
    let folder = dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let facility = Facility::load(&dir.join("facility.toml"))?;
    let sol = read_solution(&dir.join("solution.json"), &folder)?;
    let rows = TrajectoryRow::read_all(&dir.join("trajectory.csv")).map_err(PieceError::Product)?;
    let roles = facility.roles;
    Ok(MappedPiece {
        leg: sol.leg,
        dir: dir.to_path_buf(),
        rail: facility.rail.position,
        facility,
        scale: sol.scale,
        hemisphere: sol.hemisphere,
        t_facility: rows.iter().map(|r| r.t_facility).collect(),
        q: by_role(rows.iter().map(|w| w.q(roles))),
        dq: by_role(rows.iter().map(|w| w.dq(roles))),
        g_max: Some(rows.iter().map(|r| r.g_max).collect()),
        x: sol.x,
        curves: sol.curves,
    })
}

/// The mapped pieces' folders of a `map` / `map-at` folder: `map_dir/legs/<ID>/` holding a
/// `trajectory.csv`, sorted; with `leg`, that piece's folder only. An error names `legs/` when
/// it cannot be read or holds no (such) piece.
pub fn piece_dirs(map_dir: &Path, leg: Option<&str>) -> Result<Vec<PathBuf>, ProductError> {
    let legs = map_dir.join("legs");
    let rd = std::fs::read_dir(&legs).map_err(|e| ProductError::Read {
        path: legs.clone(),
        source: e,
    })?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("trajectory.csv").is_file())
        .filter(|p| leg.is_none_or(|l| p.file_name().is_some_and(|n| n == l)))
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(ProductError::Missing {
            path: legs,
            message: match leg {
                Some(l) => format!("no mapped piece `{l}` (expected legs/{l}/trajectory.csv)"),
                None => "no mapped pieces (expected legs/<ID>/trajectory.csv)".into(),
            },
        });
    }
    Ok(dirs)
}

// ---- explore ---------------------------------------------------------------------------------

/// `summary.json` of one explored scale.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExploreSummary {
    pub mission: String,
    pub leg: String,
    pub scale: f64,
    pub scale_label: String,
    pub rail_position: f64,
    pub grid: Grid,
    pub backend: BackendInfo,
    pub cells: usize,
    pub samples: usize,
    pub samples_used: usize,
    pub feasible_cells: usize,
    pub feasible_fraction: f64,
    pub best_cells: Vec<Seed>,
    /// Wall time of the grid evaluation [s] (the only field that differs between identical runs).
    pub seconds: f64,
    pub cell_samples_per_second: f64,
    /// `explore --adaptive`: the settings and the cells evaluated (absent for a dense grid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<AdaptiveReport>,
}

/// What an adaptive exploration evaluated ([`crate::explore::adaptive`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveReport {
    pub settings: crate::explore::adaptive::AdaptiveSettings,
    /// Cells evaluated in all, and per level (level 0 = the coarse lattice).
    pub evaluations: usize,
    pub evaluations_per_level: Vec<usize>,
}

impl ExploreSummary {
    /// Read `dir/summary.json`.
    pub fn read(dir: &Path) -> Result<Self, ProductError> {
        read_json(&dir.join("summary.json"), "summary.json of an explored scale")
    }
}

/// One entry of `compare_scales.json` (`explore --compare-scales`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScaleFraction {
    /// Scale label, e.g. `1/2000`.
    pub scale: String,
    pub rail_position: f64,
    pub feasible_fraction: f64,
    pub feasible_cells: usize,
    pub cells: usize,
}

impl ScaleFraction {
    /// Read `dir/compare_scales.json`.
    pub fn read_all(dir: &Path) -> Result<Vec<Self>, ProductError> {
        read_json(&dir.join("compare_scales.json"), "compare_scales.json")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_header_is_the_documented_column_list() {
        let h = TrajectoryRow::header();
        assert_eq!(h.len(), 51);
        assert_eq!(&h[..4], ["t_mission", "t_facility", "q1_1", "q1_2"]);
        assert_eq!(h[26], "cam_x");
        assert_eq!(h.last().map(String::as_str), Some("rail"));
    }

    #[test]
    fn fields_are_display_text_in_header_order() {
        let mut r = TrajectoryRow {
            t_mission: 1.0,
            q1_1: 1e-7,
            dq2_6: -0.0,
            g_max: f64::INFINITY,
            mu1_r1: f64::NAN,
            rail: 0.1 + 0.2,
            ..Default::default()
        };
        r.cam_qw = 1.0;
        let f = r.fields();
        assert_eq!(f.len(), TrajectoryRow::header().len());
        assert_eq!(f[0], "1");
        assert_eq!(f[2], "0.0000001");
        assert_eq!(f[25], "-0");
        assert_eq!(f[29], "1");
        assert_eq!(f[41], "NaN");
        assert_eq!(f[43], "inf");
        assert_eq!(f[50], format!("{}", 0.1 + 0.2));
    }
}
