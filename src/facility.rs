//! Facility model: cage, both robots' base poses, the rail, the lamp, mounts, margins, the mockup
//! and the time scale — the TOML configuration and its validation.
//!
//! Frame F: z up, origin on the floor, fixed in the lab [m]. Robot i's `base_link` B_i sits on the
//! floor (robot 1 on a rail along `rail.axis`), rotated about z by `yaw_deg`. The lamp axis `s_F`
//! points from the scene towards the lamp; the target centre lies on it at distance `d` from the
//! lamp, `d` in `[d_min, d_max]`.
//!
//! The default facility is assumed: the lab's drawings are not public. Its numbers were picked
//! once from docs/method.md §10 (cage, bases, a lamp 60 deg from the robot-2-to-robot-1 direction at
//! 1.2 m height) and are not tuned to reproduce the thesis' results.

use crate::camera::CameraModel;
use crate::kinematics::WristPreference;
use crate::roles::{Hemisphere, Robot};
use crate::rotation::{rodrigues, rpy, Pose};
use crate::xspace::XSpace;
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};

/// Facility configuration errors name the file, the line (when the value is in the file) and
/// the field.
#[derive(Debug, thiserror::Error)]
pub enum FacilityError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}{}: {message}", path.display(), at_line(*line))]
    Parse {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    #[error("{}{}: field `{field}`: {message}", path.display(), at_line(*line))]
    Invalid {
        path: PathBuf,
        /// 1-based line of the value in the file; `None` when the field keeps its default.
        line: Option<usize>,
        field: String,
        message: String,
    },
}

fn at_line(line: Option<usize>) -> String {
    line.map(|l| format!(":{l}")).unwrap_or_default()
}

/// Physical ranges of the facility (every length in metres).
pub mod range {
    /// Largest coordinate or extent in the lab [m].
    pub const LAB: f64 = 100.0;
    /// Largest link, lamp or camera-body radius and plug or lamp length [m].
    pub const PART: f64 = 10.0;
    /// Largest |angle| [deg] of a yaw or roll-pitch-yaw entry.
    pub const ANGLE_DEG: f64 = 360.0;
    /// Largest semi-axis of the real body [m] (a body of 10 000 km).
    pub const BODY: f64 = 1e7;
    /// Largest facility-per-mission time ratio [-].
    pub const TIME_SCALE: f64 = 1e3;
    /// Largest joint speed margin [rad/s].
    pub const JOINT_SPEED: f64 = 100.0;
}

/// 1-based line of byte offset `at` in `text`.
fn line_at(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The TOML document with spans, for line numbers of fields.
struct Spans<'a> {
    text: &'a str,
    doc: Option<toml_edit::ImDocument<&'a str>>,
}

impl Spans<'_> {
    /// Line of the value of `field` (dotted path, e.g. `lamp.axis`), when the file has it.
    fn line(&self, field: &str) -> Option<usize> {
        let doc = self.doc.as_ref()?;
        let mut table: &dyn toml_edit::TableLike = doc.as_table();
        let keys: Vec<&str> = field.split('.').collect();
        let mut best = None;
        for (i, k) in keys.iter().enumerate() {
            let item = table.get(k)?;
            if let Some(sp) = item.span() {
                best = Some(line_at(self.text, sp.start));
            }
            if i + 1 < keys.len() {
                table = item.as_table_like()?;
            }
        }
        best
    }
}

/// Dotted path of the innermost key whose value spans byte `at` (for serde errors, which give
/// a span but not the field).
fn field_at(table: &dyn toml_edit::TableLike, prefix: &str, at: usize) -> Option<String> {
    for (k, item) in table.iter() {
        let field = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        if let Some(t) = item.as_table_like() {
            if let Some(f) = field_at(t, &field, at) {
                return Some(f);
            }
        }
        if item.span().is_some_and(|s| s.contains(&at)) {
            return Some(field);
        }
    }
    None
}

/// Every float in the document must be finite; names the first that is not.
fn check_finite_items(
    table: &dyn toml_edit::TableLike,
    prefix: &str,
    text: &str,
    path: &Path,
) -> Result<(), FacilityError> {
    fn value(v: &toml_edit::Value, field: &str, text: &str, path: &Path) -> Result<(), FacilityError> {
        match v {
            toml_edit::Value::Float(f) if !f.value().is_finite() => Err(FacilityError::Invalid {
                path: path.to_path_buf(),
                line: v.span().map(|s| line_at(text, s.start)),
                field: field.to_string(),
                message: format!("`{}` is not a finite number", f.value()),
            }),
            toml_edit::Value::Array(a) => a.iter().try_for_each(|x| value(x, field, text, path)),
            toml_edit::Value::InlineTable(t) => check_finite_items(t, field, text, path),
            _ => Ok(()),
        }
    }
    for (k, item) in table.iter() {
        let field = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        match item {
            toml_edit::Item::Value(v) => value(v, &field, text, path)?,
            toml_edit::Item::Table(t) => check_finite_items(t, &field, text, path)?,
            toml_edit::Item::ArrayOfTables(a) => {
                for t in a.iter() {
                    check_finite_items(t, &field, text, path)?;
                }
            }
            toml_edit::Item::None => {}
        }
    }
    Ok(())
}

/// Fixed-size arrays must have exactly the length of the configuration type (serde would
/// silently drop extra entries): compared with the shape of the default configuration.
/// The facility's lists of any length (every other array has a fixed length).
const VARIABLE_LENGTH: [&str; 2] = ["rail.candidates", "lamp_poses.stands"];

fn check_array_lengths(
    table: &dyn toml_edit::TableLike,
    shape: &toml::Table,
    prefix: &str,
    text: &str,
    path: &Path,
) -> Result<(), FacilityError> {
    for (k, item) in table.iter() {
        let field = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        match (shape.get(k), item) {
            (Some(toml::Value::Array(want)), toml_edit::Item::Value(toml_edit::Value::Array(got)))
                if got.len() != want.len() && !VARIABLE_LENGTH.contains(&field.as_str()) =>
            {
                return Err(FacilityError::Invalid {
                    path: path.to_path_buf(),
                    line: item.span().map(|s| line_at(text, s.start)),
                    field,
                    message: format!("expected exactly {} numbers, got {}", want.len(), got.len()),
                });
            }
            (Some(toml::Value::Table(sub)), _) => {
                if let Some(t) = item.as_table_like() {
                    check_array_lengths(t, sub, &field, text, path)?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Unit vector of `a`, normalised with a relative test (divided by its largest component
/// first, so tiny and huge finite vectors normalise without underflow or overflow); `None`
/// when `a` is zero or not finite.
pub fn unit_vector(a: [f64; 3]) -> Option<Vector3<f64>> {
    let m = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !(m.is_finite() && m > 0.0) || a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let v = v3(a) / m;
    Some(v / v.norm())
}

/// Axis-aligned safety cage [m] (six planes: floor, ceiling, four walls).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Cage {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub z: [f64; 2],
}

impl Default for Cage {
    fn default() -> Self {
        Self {
            x: [-3.5, 2.5],
            y: [-2.0, 2.0],
            z: [0.0, 3.0],
        }
    }
}

/// Names of the six cage planes in constraint order.
pub const CAGE_PLANES: [&str; 6] = ["floor", "ceiling", "wall_xmin", "wall_xmax", "wall_ymin", "wall_ymax"];

impl Cage {
    /// Inward unit normals `n` and offsets `c` with signed distance `n . p - c` (>= 0 inside).
    pub fn planes(&self) -> [(Vector3<f64>, f64); 6] {
        [
            (Vector3::z(), self.z[0]),
            (-Vector3::z(), -self.z[1]),
            (Vector3::x(), self.x[0]),
            (-Vector3::x(), -self.x[1]),
            (Vector3::y(), self.y[0]),
            (-Vector3::y(), -self.y[1]),
        ]
    }
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        self.planes().iter().all(|(n, c)| n.dot(p) - c >= 0.0)
    }
}

/// A robot base on the floor.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotBase {
    /// Origin of `base_link` in F [m] (robot 1: with the rail at position 0).
    pub position: [f64; 3],
    /// Rotation of `base_link` about F's z axis [deg] (0: the robot faces +x).
    pub yaw_deg: f64,
}

impl Default for RobotBase {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            yaw_deg: 0.0,
        }
    }
}

/// Robot 1's linear rail: a machine axis, so its position is a per-leg decision of the setup
/// planner (`raffaello plan`, [`crate::plan`]) within `[0, travel]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rail {
    /// Direction of travel in F (unit after normalisation).
    pub axis: [f64; 3],
    /// Travel [m]: positions in `[0, travel]`.
    pub travel: f64,
    /// Rail position used when no plan chooses one (`map`, `explore`, `map-at` without `--plan`)
    /// [m].
    pub position: f64,
    /// Rail positions the planner tries for every leg [m] (default: both ends of the travel
    /// and its middle, [`Rail::candidate_positions`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub candidates: Option<Vec<f64>>,
}

impl Rail {
    /// The rail positions the planner tries [m].
    pub fn candidate_positions(&self) -> Vec<f64> {
        match &self.candidates {
            Some(c) => c.clone(),
            None => vec![0.0, 0.5 * self.travel, self.travel],
        }
    }
}

impl Default for Rail {
    fn default() -> Self {
        Self {
            axis: [-1.0, 0.0, 0.0],
            travel: 2.0,
            position: 0.0,
            candidates: None,
        }
    }
}

/// One possible lamp pose: where the lamp stands and the point it is aimed at.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LampStand {
    pub name: String,
    /// Centre of the emitting face in F [m].
    pub position: [f64; 3],
    /// The point the lamp axis passes through [m] (the axis `s_F` points from it to the lamp).
    pub aim: [f64; 3],
}

/// A parametric family of lamp poses (DESIGN §12): azimuth `phi` about a vertical line through
/// `centre`, horizontal distance from that line and height above the floor, each
/// `[first, last, step]`; every pose aimed at `aim`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LampFamily {
    /// Foot of the vertical line [m] (default: midway between the robot bases, on the floor).
    #[serde(default)]
    pub centre: Option<[f64; 3]>,
    /// Azimuth from +x towards +y [deg]: first, last, step.
    pub azimuth_deg: [f64; 3],
    /// Horizontal distance from the line [m]: first, last, step.
    pub distance: [f64; 3],
    /// Height of the lamp [m]: first, last, step.
    pub height: [f64; 3],
    /// Aim point [m] (default: on the line at the lamp's own height, so the axis is horizontal).
    #[serde(default)]
    pub aim: Option<[f64; 3]>,
}

impl Default for LampFamily {
    fn default() -> Self {
        Self {
            centre: None,
            azimuth_deg: [0.0, 330.0, 30.0],
            distance: [1.6, 2.2, 0.3],
            height: [0.9, 1.5, 0.3],
            aim: None,
        }
    }
}

/// Where the lamp may stand (`[lamp_poses]`): named stands, a family, or both. A facility file
/// that sets `[lamp]` and no `[lamp_poses]` offers its single lamp (a family of one); the
/// built-in facility offers [`LampFamily::default`]. The `[lamp]` pose is always a candidate.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LampPoses {
    pub stands: Vec<LampStand>,
    pub family: Option<LampFamily>,
}

/// A resolved lamp pose: position and axis `s_F` (from the scene towards the lamp; unit for
/// generated poses, as configured for `[lamp]`, normalised where used).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LampPose {
    pub name: String,
    pub position: [f64; 3],
    pub axis: [f64; 3],
}

/// The static lamp (the Sun).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Lamp {
    /// Centre of the emitting face in F [m].
    pub position: [f64; 3],
    /// Axis `s_F` from the scene towards the lamp (normalised on load).
    pub axis: [f64; 3],
    /// Body radius [m].
    pub radius: f64,
    /// Body length behind the emitting face, along `axis` [m].
    pub length: f64,
}

impl Default for Lamp {
    fn default() -> Self {
        let s = [-0.5, 3f64.sqrt() / 2.0, 0.0];
        // Nominal target (0.35, 0, 1.2) at 1.6 m from the lamp.
        Self {
            position: [0.35 + 1.6 * s[0], 1.6 * s[1], 1.2],
            axis: s,
            radius: 0.25,
            length: 0.3,
        }
    }
}

/// Safety margins of thesis table 1.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Margins {
    /// Joint angle margin [deg].
    pub joint_angle_deg: f64,
    /// Joint speed margin [rad/s].
    pub joint_speed: f64,
    /// Distance margin for reach, cage and lamp [m].
    pub distance: f64,
    /// Robot-robot distance margin [m].
    pub robot: f64,
    /// Minimum phase angle (no-shadow condition) [deg].
    pub phase_deg: f64,
}

impl Default for Margins {
    fn default() -> Self {
        Self {
            joint_angle_deg: 5.0,
            joint_speed: 1.0,
            distance: 0.2,
            robot: 0.3,
            phase_deg: 20.0,
        }
    }
}

/// The camera on robot 1's flange.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraMount {
    /// Camera frame C origin in the flange frame E1 (`tool0`) [m].
    pub translation: [f64; 3],
    /// C in E1 as roll, pitch, yaw [deg] (zero: boresight along the flange z axis).
    pub rpy_deg: [f64; 3],
    /// Radius of the camera body capsule (flange to lens) [m].
    pub body_radius: f64,
}

impl Default for CameraMount {
    fn default() -> Self {
        Self {
            translation: [0.0, 0.0, 0.12],
            rpy_deg: [0.0, 0.0, 0.0],
            body_radius: 0.05,
        }
    }
}

/// The mockup and its plug on robot 2's flange.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Mockup {
    /// Body name (for reports).
    pub body: String,
    /// Semi-axes of the real body along T's x, y, z [m] (scaled by dL in the facility).
    pub semi_axes: [f64; 3],
    /// Plug length from the pole to the flange [m].
    pub plug_length: f64,
    /// Optional Wavefront OBJ shape model of the mockup (in T, centred on the body's centre),
    /// used for the synthetic frames only; scaled uniformly to the scaled semi-axes (see
    /// `camera::Shape::from_obj`). Relative paths are taken from the working directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape_model: Option<PathBuf>,
}

impl Default for Mockup {
    fn default() -> Self {
        Self {
            body: "itokawa".into(),
            semi_axes: [267.0, 147.0, 104.0],
            plug_length: 0.10,
            shape_model: None,
        }
    }
}

/// Collision capsule radii of the GP12 links [m]. The URDF collision meshes are not available
/// here: these are estimates from the GP12 outline (base about 0.36 m wide, upper arm about
/// 0.2 m, wrist about 0.13 m), rounded up.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinkRadii {
    pub base: f64,
    pub turret: f64,
    pub upper_arm: f64,
    pub forearm: f64,
    pub wrist: f64,
}

impl Default for LinkRadii {
    fn default() -> Self {
        Self {
            base: 0.18,
            turret: 0.17,
            upper_arm: 0.11,
            forearm: 0.09,
            wrist: 0.07,
        }
    }
}

/// Which manipulability matrix the cost `mu1` is taken of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CostKind {
    /// `mu1(A_v)`, `A_v = J_v J_v^T`.
    Linear,
    /// `mu1(A_w)`, `A_w = J_w J_w^T`.
    Angular,
    /// Mean of the two.
    Both,
}

/// The whole facility configuration.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Facility {
    pub note: String,
    pub cage: Cage,
    /// Robot 1 carries the camera (on the rail).
    pub robot1: RobotBase,
    /// Robot 2 carries the mockup.
    pub robot2: RobotBase,
    pub rail: Rail,
    pub lamp: Lamp,
    /// The lamp poses the setup planner may choose from (`None`: only `[lamp]`).
    pub lamp_poses: Option<LampPoses>,
    /// Target distance from the lamp `[d_min, d_max]` [m].
    pub target_distance: [f64; 2],
    pub margins: Margins,
    pub camera_mount: CameraMount,
    pub mockup: Mockup,
    pub links: LinkRadii,
    /// Facility seconds per mission second (dT).
    pub time_scale: f64,
    /// The cost: mean over samples and both robots of mu1 of this matrix.
    pub cost: CostKind,
    /// Wrist branch preference of the IK.
    pub wrist: WristPreference,
    pub camera: CameraModel,
    pub job: JobConfig,
    /// Robot-controller pulse calibration and I/O for the coordinated INFORM job (optional).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<crate::facility_pulses::ControllerCalibration>,
}

impl Default for Facility {
    fn default() -> Self {
        Self {
            note: "assumed: the lab's drawings are not public".into(),
            cage: Cage::default(),
            robot1: RobotBase {
                position: [-1.0, 0.0, 0.0],
                yaw_deg: 0.0,
            },
            robot2: RobotBase {
                position: [1.0, 0.0, 0.0],
                yaw_deg: 180.0,
            },
            rail: Rail::default(),
            lamp: Lamp::default(),
            lamp_poses: Some(LampPoses {
                stands: Vec::new(),
                family: Some(LampFamily::default()),
            }),
            target_distance: [1.2, 2.0],
            margins: Margins::default(),
            camera_mount: CameraMount::default(),
            mockup: Mockup::default(),
            links: LinkRadii::default(),
            time_scale: 0.01,
            cost: CostKind::Both,
            wrist: WristPreference::default(),
            camera: CameraModel::default(),
            job: JobConfig::default(),
            controller: None,
        }
    }
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Facility {
    /// Load a TOML file; every field not given keeps its default.
    pub fn load(path: &Path) -> Result<Self, FacilityError> {
        let bytes = std::fs::read(path).map_err(|e| FacilityError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            FacilityError::Parse {
                path: path.to_path_buf(),
                line: Some(line_at(&String::from_utf8_lossy(&e.as_bytes()[..at]), at)),
                message: format!("invalid UTF-8 at byte {at}; the file must be UTF-8 text"),
            }
        })?;
        Self::from_toml(&text, path)
    }

    /// Parse and validate TOML text (`path` is used in messages). Every error names the file,
    /// the line of the value (toml spans) and the field.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, FacilityError> {
        let parse_err = |span: Option<std::ops::Range<usize>>, message: &str| FacilityError::Parse {
            path: path.to_path_buf(),
            line: span.map(|s| line_at(text, s.start)),
            message: message.trim_end().to_string(),
        };
        let doc = toml_edit::ImDocument::parse(text).map_err(|e| parse_err(e.span(), e.message()))?;
        check_finite_items(doc.as_table(), "", text, path)?;
        let shape = toml::Table::try_from(Facility::default()).expect("default facility serialises");
        check_array_lengths(doc.as_table(), &shape, "", text, path)?;
        let mut f: Facility = toml::from_str(text).map_err(|e| {
            let field = e.span().and_then(|sp| field_at(doc.as_table(), "", sp.start));
            match field {
                Some(f) => parse_err(e.span(), &format!("field `{f}`: {}", e.message())),
                None => parse_err(e.span(), e.message()),
            }
        })?;
        // A file that places its own lamp and names no lamp poses offers that lamp alone.
        if doc.as_table().contains_key("lamp") && !doc.as_table().contains_key("lamp_poses") {
            f.lamp_poses = None;
        }
        f.validate_spans(path, &Spans { text, doc: Some(doc) })?;
        Ok(f)
    }

    /// The TOML text of this configuration.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("facility serialises")
    }

    /// Check the geometry; `path` names the source in the error.
    pub fn validate(&self, path: &Path) -> Result<(), FacilityError> {
        self.validate_spans(path, &Spans { text: "", doc: None })
    }

    /// Every number finite and in its physical range ([`range`]), vectors normalisable, the
    /// geometry consistent (bases, lamp and targets inside the cage).
    fn validate_spans(&self, path: &Path, spans: &Spans) -> Result<(), FacilityError> {
        let bad = |field: &str, message: String| FacilityError::Invalid {
            path: path.to_path_buf(),
            line: spans.line(field),
            field: field.into(),
            message,
        };
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        // `lo <= v <= hi` (NaN fails).
        let within = |field: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(bad(field, format!("{v} {unit} is outside [{lo}, {hi}] {unit}")))
            }
        };
        let coords = |field: &str, a: &[f64]| {
            if a.iter().all(|x| x.is_finite() && x.abs() <= range::LAB) {
                Ok(())
            } else {
                Err(bad(
                    field,
                    format!(
                        "{a:?}: every coordinate must be a finite number within ±{} m",
                        range::LAB
                    ),
                ))
            }
        };
        for (name, a) in [
            ("cage.x", self.cage.x),
            ("cage.y", self.cage.y),
            ("cage.z", self.cage.z),
        ] {
            coords(name, &a)?;
            if a[0] >= a[1] {
                return Err(bad(name, format!("needs min < max, got {a:?}")));
            }
        }
        for (name, b) in [("robot1", &self.robot1), ("robot2", &self.robot2)] {
            coords(&format!("{name}.position"), &b.position)?;
            within(
                &format!("{name}.yaw_deg"),
                b.yaw_deg,
                -range::ANGLE_DEG,
                range::ANGLE_DEG,
                "deg",
            )?;
        }
        let m = &self.margins;
        within("margins.joint_angle_deg", m.joint_angle_deg, 0.0, 90.0, "deg")?;
        within("margins.joint_speed", m.joint_speed, 0.0, range::JOINT_SPEED, "rad/s")?;
        within("margins.distance", m.distance, 0.0, range::PART, "m")?;
        within("margins.robot", m.robot, 0.0, range::PART, "m")?;
        within("margins.phase_deg", m.phase_deg, 0.0, 180.0, "deg")?;
        let l = &self.links;
        for (name, v) in [
            ("links.base", l.base),
            ("links.turret", l.turret),
            ("links.upper_arm", l.upper_arm),
            ("links.forearm", l.forearm),
            ("links.wrist", l.wrist),
        ] {
            if !(v > 0.0 && v <= range::PART) {
                return Err(bad(name, format!("radius {v} m must lie in (0, {}] m", range::PART)));
            }
        }
        let r = &self.rail;
        if unit_vector(r.axis).is_none() {
            return Err(bad(
                "rail.axis",
                format!("must be a finite non-zero vector, got {:?}", r.axis),
            ));
        }
        within("rail.travel", r.travel, 0.0, range::LAB, "m")?;
        if r.candidates.as_ref().is_some_and(|c| c.is_empty()) {
            return Err(bad("rail.candidates", "needs at least one rail position".into()));
        }
        let mut positions = vec![("rail.position".to_string(), r.position)];
        positions.extend(
            r.candidate_positions()
                .iter()
                .map(|p| ("rail.candidates".to_string(), *p)),
        );
        for (name, p) in &positions {
            if !(0.0..=r.travel).contains(p) {
                return Err(bad(
                    name,
                    format!("{p} m is outside the rail travel [0, {}] m", r.travel),
                ));
            }
        }
        for (_, rail_pos) in positions {
            let name = "robot1.position";
            let p = self.base_position(Robot::Camera, rail_pos);
            if !self.cage.contains(&p) {
                return Err(bad(
                    name,
                    format!("base at {:?} (rail at {rail_pos} m) is outside the cage", p.as_slice()),
                ));
            }
        }
        let p2 = self.base_position(Robot::Mockup, 0.0);
        if !self.cage.contains(&p2) {
            return Err(bad(
                "robot2.position",
                format!("base at {:?} is outside the cage", p2.as_slice()),
            ));
        }
        for rail_pos in [0.0, r.travel] {
            let d = (self.base_position(Robot::Camera, rail_pos) - p2).norm();
            if d < 2.0 * self.links.base {
                return Err(bad(
                    "robot1.position",
                    format!(
                        "bases overlap: {d:.3} m apart (rail at {rail_pos} m), need at least {:.3} m",
                        2.0 * self.links.base
                    ),
                ));
            }
        }
        if unit_vector(self.lamp.axis).is_none() {
            return Err(bad(
                "lamp.axis",
                format!("must be a finite non-zero vector, got {:?}", self.lamp.axis),
            ));
        }
        if !finite(&self.lamp.position) || !self.cage.contains(&v3(self.lamp.position)) {
            return Err(bad(
                "lamp.position",
                format!("{:?} is outside the cage", self.lamp.position),
            ));
        }
        within("lamp.radius", self.lamp.radius, 0.0, range::PART, "m")?;
        within("lamp.length", self.lamp.length, 0.0, range::PART, "m")?;
        let [dmin, dmax] = self.target_distance;
        if !(dmin > 0.0 && dmin < dmax && dmax <= range::LAB) {
            return Err(bad(
                "target_distance",
                format!("needs 0 < d_min < d_max <= {} m, got [{dmin}, {dmax}]", range::LAB),
            ));
        }
        for d in [dmin, dmax] {
            let p = self.target_centre(d);
            if !self.cage.contains(&p) {
                return Err(bad(
                    "target_distance",
                    format!("target at d = {d} m, {:?}, is outside the cage", p.as_slice()),
                ));
            }
        }
        if !(self.time_scale > 0.0 && self.time_scale <= range::TIME_SCALE) {
            return Err(bad(
                "time_scale",
                format!("must lie in (0, {}], got {}", range::TIME_SCALE, self.time_scale),
            ));
        }
        if !(self.mockup.semi_axes.iter().all(|a| *a > 0.0 && *a <= range::BODY)) {
            return Err(bad(
                "mockup.semi_axes",
                format!(
                    "must be positive and at most {} m, got {:?}",
                    range::BODY,
                    self.mockup.semi_axes
                ),
            ));
        }
        within("mockup.plug_length", self.mockup.plug_length, 0.0, range::PART, "m")?;
        let cm = &self.camera_mount;
        if !cm.translation.iter().all(|x| x.is_finite() && x.abs() <= range::PART) {
            return Err(bad(
                "camera_mount.translation",
                format!("{:?}: must be finite and within ±{} m", cm.translation, range::PART),
            ));
        }
        if !cm.rpy_deg.iter().all(|x| x.is_finite() && x.abs() <= range::ANGLE_DEG) {
            return Err(bad(
                "camera_mount.rpy_deg",
                format!("{:?}: must be finite and within ±{} deg", cm.rpy_deg, range::ANGLE_DEG),
            ));
        }
        within("camera_mount.body_radius", cm.body_radius, 0.0, range::PART, "m")?;
        if self.wrist.q5_sign.abs() != 1.0 || self.wrist.direction.abs() != 1.0 {
            return Err(bad("wrist", "q5_sign and direction must be +1 or -1".into()));
        }
        for (name, v) in [
            ("camera.width", self.camera.width),
            ("camera.height", self.camera.height),
        ] {
            if v == 0 || v as u64 > crate::limits::MAX_IMAGE_SIDE {
                return Err(bad(
                    name,
                    format!("{v} px must lie in 1..={}", crate::limits::MAX_IMAGE_SIDE),
                ));
            }
        }
        self.camera.validate().map_err(|m| bad("camera", m))?;
        self.job.validate().map_err(|m| bad("job", m))?;
        // Every stand must fit and the family's ranges be valid: the errors carry the line of
        // the field in the file.
        let (all, dropped) = self.lamp_candidates(path).map_err(|e| match e {
            FacilityError::Invalid { field, message, .. } => {
                let key = field.split('[').next().unwrap_or(&field).to_string();
                FacilityError::Invalid {
                    path: path.to_path_buf(),
                    line: spans.line(&field).or_else(|| spans.line(&key)),
                    field,
                    message,
                }
            }
            other => other,
        })?;
        if let Some(LampPoses {
            stands,
            family: Some(_),
        }) = &self.lamp_poses
        {
            if all.len() == 1 + stands.len() && dropped > 0 {
                return Err(bad(
                    "lamp_poses.family",
                    format!("none of its {dropped} poses fits the facility (cage, robot bases, target range)"),
                ));
            }
        }
        Ok(())
    }

    /// A copy with the lamp at `lamp` and the rail at `rail` [m]: the setup of one leg.
    pub fn with_setup(&self, lamp: &LampPose, rail: f64) -> Facility {
        let mut f = self.clone();
        f.lamp.position = lamp.position;
        f.lamp.axis = lamp.axis;
        f.rail.position = rail;
        f
    }

    /// Why a lamp pose does not fit this facility (`None`: it fits): the lamp body inside the
    /// cage, clear of both robot bases (robot 1 over its whole rail travel), and the target
    /// centre inside the cage over the whole target-distance range.
    pub fn lamp_pose_problem(&self, l: &LampPose) -> Option<String> {
        let p = v3(l.position);
        let a = v3(l.axis);
        let r = self.lamp.radius;
        let c = &self.cage;
        let inside = |q: &Vector3<f64>, m: f64| {
            q.x >= c.x[0] + m
                && q.x <= c.x[1] - m
                && q.y >= c.y[0] + m
                && q.y <= c.y[1] - m
                && q.z >= c.z[0]
                && q.z <= c.z[1] - m
        };
        for q in [p, p + a * self.lamp.length] {
            if !inside(&q, r) {
                return Some(format!("the lamp body at {:?} leaves the cage", [q.x, q.y, q.z]));
            }
        }
        let clear = self.links.base + r;
        let seg_dist = |a0: Vector3<f64>, b0: Vector3<f64>| {
            let (a2, b2, p2) = (a0.xy(), b0.xy(), p.xy());
            let d = b2 - a2;
            let t = if d.norm_squared() > 0.0 {
                ((p2 - a2).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p2 - (a2 + d * t)).norm()
        };
        let r1 = seg_dist(
            self.base_position(Robot::Camera, 0.0),
            self.base_position(Robot::Camera, self.rail.travel),
        );
        let r2 = seg_dist(
            self.base_position(Robot::Mockup, 0.0),
            self.base_position(Robot::Mockup, 0.0),
        );
        if r1.min(r2) < clear {
            return Some(format!(
                "the lamp stands {:.2} m from a robot base (needs {clear:.2} m)",
                r1.min(r2)
            ));
        }
        for d in self.target_distance {
            let t = p - a * d;
            if !inside(&t, 0.0) {
                return Some(format!(
                    "the target at d = {d} m from the lamp, {:?}, leaves the cage",
                    [t.x, t.y, t.z]
                ));
            }
        }
        None
    }

    /// Every lamp pose the planner may choose: `[lamp]` first, then the named stands (each must
    /// fit, else an error naming its field), then the family's poses that fit (the number dropped
    /// is returned too).
    pub fn lamp_candidates(&self, path: &Path) -> Result<(Vec<LampPose>, usize), FacilityError> {
        let bad = |field: String, message: String| FacilityError::Invalid {
            path: path.to_path_buf(),
            line: None,
            field,
            message,
        };
        let mut out = vec![self.lamp_pose()];
        let mut dropped = 0;
        let Some(lp) = &self.lamp_poses else {
            return Ok((out, 0));
        };
        let pose = |name: String, position: [f64; 3], aim: [f64; 3]| -> Option<LampPose> {
            let d = v3(position) - v3(aim);
            let n = d.norm();
            if !(n.is_finite() && n > 1e-9 * (1.0 + v3(position).norm())) {
                return None;
            }
            Some(LampPose {
                name,
                position,
                axis: (d / n).into(),
            })
        };
        for (i, st) in lp.stands.iter().enumerate() {
            let field = format!("lamp_poses.stands[{i}]");
            if !(st.position.iter().chain(&st.aim).all(|v| v.is_finite())) {
                return Err(bad(field, "position and aim must be finite".into()));
            }
            let Some(l) = pose(st.name.clone(), st.position, st.aim) else {
                return Err(bad(
                    format!("{field}.aim"),
                    "the aim point coincides with the position".into(),
                ));
            };
            if let Some(why) = self.lamp_pose_problem(&l) {
                return Err(bad(format!("{field}.position"), format!("stand `{}`: {why}", st.name)));
            }
            out.push(l);
        }
        if let Some(f) = &lp.family {
            let range = |field: &str, r: [f64; 3]| -> Result<Vec<f64>, FacilityError> {
                let [a, b, step] = r;
                if !(a.is_finite() && b.is_finite() && step.is_finite() && step > 0.0 && a <= b) {
                    return Err(bad(
                        format!("lamp_poses.family.{field}"),
                        format!("needs [first, last, step] with first <= last and step > 0, got {r:?}"),
                    ));
                }
                let n = ((b - a) / step + 1e-9).floor() as usize;
                if n > 10_000 {
                    return Err(bad(
                        format!("lamp_poses.family.{field}"),
                        format!("{} values is too many", n + 1),
                    ));
                }
                Ok((0..=n).map(|k| a + step * k as f64).collect())
            };
            let az = range("azimuth_deg", f.azimuth_deg)?;
            let dist = range("distance", f.distance)?;
            let height = range("height", f.height)?;
            let centre = f.centre.unwrap_or_else(|| {
                let m = (self.base_position(Robot::Camera, self.rail.position)
                    + self.base_position(Robot::Mockup, 0.0))
                    * 0.5;
                [m.x, m.y, 0.0]
            });
            for (field, v) in [("centre", Some(centre)), ("aim", f.aim)] {
                if let Some(v) = v {
                    if !v.iter().all(|x| x.is_finite()) {
                        return Err(bad(
                            format!("lamp_poses.family.{field}"),
                            format!("must be finite, got {v:?}"),
                        ));
                    }
                }
            }
            for &h in &height {
                for &d in &dist {
                    for &phi in &az {
                        let (sn, cs) = phi.to_radians().sin_cos();
                        let position = [centre[0] + d * cs, centre[1] + d * sn, h];
                        let aim = f.aim.unwrap_or([centre[0], centre[1], h]);
                        let name = format!("az{phi:.0}-d{d:.2}-h{h:.2}");
                        match pose(name, position, aim) {
                            Some(l) if self.lamp_pose_problem(&l).is_none() => out.push(l),
                            _ => dropped += 1,
                        }
                    }
                }
            }
        }
        Ok((out, dropped))
    }

    /// The lamp pose of `[lamp]`.
    pub fn lamp_pose(&self) -> LampPose {
        // The axis as configured (normalised where it is used, [`Facility::lamp_axis`]), so
        // that a plan keeping this pose reproduces the facility exactly.
        LampPose {
            name: "lamp".into(),
            position: self.lamp.position,
            axis: self.lamp.axis,
        }
    }

    /// Base origin of `robot` with robot 1's rail at `rail_pos` (robot 2 ignores it).
    pub fn base_position(&self, robot: Robot, rail_pos: f64) -> Vector3<f64> {
        match robot {
            Robot::Camera => {
                v3(self.robot1.position) + unit_vector(self.rail.axis).unwrap_or_else(Vector3::zeros) * rail_pos
            }
            Robot::Mockup => v3(self.robot2.position),
        }
    }

    /// Pose of `base_link` of `robot` in F (robot 1 with the configured `rail.position`).
    pub fn base_pose(&self, robot: Robot) -> Pose {
        let yaw = match robot {
            Robot::Camera => self.robot1.yaw_deg,
            Robot::Mockup => self.robot2.yaw_deg,
        };
        Pose::new(
            rodrigues(&Vector3::z(), yaw.to_radians()),
            self.base_position(robot, self.rail.position),
        )
    }

    /// Unit lamp axis `s_F`.
    pub fn lamp_axis(&self) -> Vector3<f64> {
        unit_vector(self.lamp.axis).unwrap_or_else(Vector3::z)
    }

    /// Lamp position `p_L`.
    pub fn lamp_position(&self) -> Vector3<f64> {
        v3(self.lamp.position)
    }

    /// Target distance from the lamp for `x3` ([`XSpace::distance_of`] over this facility's
    /// `target_distance`).
    pub fn distance_of(&self, x3: f64) -> f64 {
        let [dmin, dmax] = self.target_distance;
        XSpace::distance_of(x3, dmin, dmax)
    }

    /// Target centre `p_L - d s_F`.
    pub fn target_centre(&self, d: f64) -> Vector3<f64> {
        self.lamp_position() - self.lamp_axis() * d
    }

    /// Camera frame C in robot 1's flange frame E1.
    pub fn camera_in_flange(&self) -> Pose {
        let r = self.camera_mount.rpy_deg;
        Pose::new(
            rpy(r[0].to_radians(), r[1].to_radians(), r[2].to_radians()),
            v3(self.camera_mount.translation),
        )
    }

    /// Robot 2's flange E2 in the target frame T. `hemisphere` is the camera's side: over the
    /// north the plug is on the south pole and the flange z axis is +z_T; vice versa.
    pub fn flange_in_target(&self, hemisphere: Hemisphere, scale: f64) -> Pose {
        let c = self.mockup.semi_axes[2] * scale + self.mockup.plug_length;
        match hemisphere {
            Hemisphere::North => Pose::new(Matrix3::identity(), Vector3::new(0.0, 0.0, -c)),
            Hemisphere::South => Pose::new(
                Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)),
                Vector3::new(0.0, 0.0, c),
            ),
        }
    }
}

/// The per-robot stop-and-dwell INFORM jobs of the dataset (`[job]`). Their pulses come from
/// the `[controller]` calibration ([`crate::facility_pulses::ControllerCalibration`]), the one
/// pulse setting of both robots that the coordinated job uses too.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JobConfig {
    /// Joint speed used between capture poses, percent of the maximum (VJ). Default 5.
    pub speed_percent: f64,
    /// The old `[job]` pulse keys, read only to say where they went.
    #[serde(rename = "pulses_per_degree", skip_serializing)]
    moved_pulses_per_degree: Option<serde::de::IgnoredAny>,
    #[serde(rename = "zero_offset_pulses", skip_serializing)]
    moved_zero_offset_pulses: Option<serde::de::IgnoredAny>,
}

impl Default for JobConfig {
    fn default() -> Self {
        Self::new(5.0)
    }
}

impl JobConfig {
    /// Jobs moving at `speed_percent` of the maximum joint speed.
    pub fn new(speed_percent: f64) -> Self {
        Self {
            speed_percent,
            moved_pulses_per_degree: None,
            moved_zero_offset_pulses: None,
        }
    }

    /// Check the settings (and refuse the old pulse keys, naming their new home).
    pub fn validate(&self) -> Result<(), String> {
        if self.moved_pulses_per_degree.is_some() || self.moved_zero_offset_pulses.is_some() {
            return Err(
                "job.pulses_per_degree and job.zero_offset_pulses moved to the [controller] table \
                 (r1_pulses_per_degree, r1_zero_pulses, r2_pulses_per_degree, r2_zero_pulses, with `source`): \
                 one pulse calibration per robot, for the dataset's jobs and the coordinated job alike; \
                 remove them from [job]"
                    .into(),
            );
        }
        if !(0.01..=100.0).contains(&self.speed_percent) {
            return Err(format!(
                "job.speed_percent must be in [0.01, 100], got {}",
                self.speed_percent
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_round_trips() {
        let f = Facility::default();
        f.validate(Path::new("default")).unwrap();
        let back = Facility::from_toml(&f.to_toml(), Path::new("x.toml")).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn partial_file_overrides_only_what_it_names() {
        let f = Facility::from_toml("time_scale = 0.02\n[lamp]\nradius = 0.3\n", Path::new("p.toml")).unwrap();
        assert_eq!(f.time_scale, 0.02);
        assert_eq!(f.lamp.radius, 0.3);
        assert_eq!(f.lamp.axis, Facility::default().lamp.axis);
    }

    #[test]
    fn impossible_geometry_is_rejected_with_the_field() {
        let cases = [
            ("[robot2]\nposition = [9.0, 0.0, 0.0]\n", "robot2.position"),
            ("[robot2]\nposition = [-1.1, 0.0, 0.0]\n", "bases overlap"),
            ("[lamp]\naxis = [0.0, 0.0, 0.0]\n", "lamp.axis"),
            ("target_distance = [2.0, 1.0]\n", "target_distance"),
            ("[margins]\nrobot = -0.1\n", "margins.robot"),
            ("[rail]\nposition = 3.0\n", "rail.position"),
            ("bogus = 1\n", "bogus"),
        ];
        for (text, needle) in cases {
            let e = Facility::from_toml(text, Path::new("fac.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("fac.toml") && e.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn errors_name_the_line_and_arrays_have_their_exact_length() {
        let cases = [
            (
                "note = \"a\"\n\n[lamp]\nradius = nan\n",
                "fac.toml:4: field `lamp.radius`",
            ),
            (
                "target_distance = [1.2, 1.5, 2.0]\n",
                "fac.toml:1: field `target_distance`: expected exactly 2",
            ),
            ("[cage]\nx = [1.0]\n", "fac.toml:2: field `cage.x`: expected exactly 2"),
            ("links = { base = -0.2 }\n", "fac.toml:1: field `links.base`"),
            (
                "[mockup]\nsemi_axes = [1, 2, \"x\"]\n",
                "fac.toml:2: field `mockup.semi_axes`",
            ),
            (
                "[camera_mount]\n\nbody_radius = -0.3\n",
                "fac.toml:3: field `camera_mount.body_radius`",
            ),
            (
                "[rail]\ncandidates = [0.0, 5.0]\n",
                "fac.toml:2: field `rail.candidates`",
            ),
        ];
        for (text, needle) in cases {
            let e = Facility::from_toml(text, Path::new("fac.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn axes_normalise_with_a_relative_test() {
        for a in [[1e-10, 0.0, 0.0], [1e200, 1e200, 0.0], [5e-324, 0.0, 0.0]] {
            let u = unit_vector(a).unwrap();
            assert!((u.norm() - 1.0).abs() < 1e-15, "{a:?}");
        }
        for a in [[0.0; 3], [f64::NAN, 0.0, 1.0], [f64::INFINITY, 0.0, 0.0]] {
            assert!(unit_vector(a).is_none(), "{a:?}");
        }
        let f = Facility::from_toml(
            "[lamp]\naxis = [-1e-10, 1.7320508075688772e-10, 0]\n",
            Path::new("f.toml"),
        )
        .unwrap();
        assert!((f.lamp_axis() - Facility::default().lamp_axis()).norm() < 1e-12);
    }
}
