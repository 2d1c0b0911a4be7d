//! Facility model: cage, both robots' base poses, the rail, the lamp, mounts, margins, the mockup
//! and the time scale — the TOML configuration and its validation.
//!
//! Frame F: z up, origin on the floor, fixed in the lab [m]. Lab robot i's `base_link` B_i sits
//! on the floor (robot `rail.robot` on a rail along `rail.axis`), rotated about z by `yaw_deg`.
//! The file numbers the robots as the lab does (`[robot1]`, `[robot2]`, `rail.robot`, the parks);
//! `[roles] camera` says which of them carries the camera ([`Roles`]), and the model reads them
//! by role ([`Robot`]) through [`Facility::robot_base`], [`Facility::rail_robot`] and
//! [`Facility::parks`]. The lamp axis `s_F`
//! points from the scene towards the lamp; the target centre lies on it at distance `d` from the
//! lamp, `d` in `[d_min, d_max]`.
//!
//! The default facility is assumed: the lab's drawings are not public. Its numbers were picked
//! once from docs/method.md §10 (cage, bases, a lamp 60 deg from the robot-2-to-robot-1 direction at
//! 1.2 m height) and are not tuned to reproduce the thesis' results.
//!
//! Here: the schema (every table of the file, its defaults) and the geometry it defines (base
//! poses, lamp axis, target centre, mounts). Beside it: `validation` (the TOML span diagnostics
//! and the range and geometry checks), [`lamp_poses`] (`[lamp_poses]` and the candidate lamp
//! poses), [`job`] (`[job]`, [`JobConfig`]) and [`motion`] (`[motion]`, [`MotionConfig`]: limits
//! and park pose of the motion outside the mapped span).

pub use crate::arms::LinkRadii;
use crate::arms::Preset;
use crate::camera::CameraModel;
use crate::kinematics::WristPreference;
use crate::roles::{Hemisphere, Robot, Roles};
use crate::rotation::{rodrigues, rpy, Pose};
use crate::xspace::XSpace;
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};
use validation::{check_array_lengths, check_finite_items, field_at, line_at, Spans};

pub mod cells;
pub mod controller;
pub mod job;
pub mod lamp_poses;
pub mod motion;
mod validation;

pub use job::{JobConfig, JobConfigError};
pub use lamp_poses::{LampFamily, LampPose, LampPoses, LampStand};
pub use motion::MotionConfig;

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

/// A robot base on the floor, and the arm on it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotBase {
    /// Origin of `base_link` in F [m] (robot 1: with the rail at position 0).
    pub position: [f64; 3],
    /// Rotation of `base_link` about F's z axis [deg] (0: the robot faces +x).
    pub yaw_deg: f64,
    /// The arm: a built-in preset's key ([`crate::arms::PRESETS`], `raffaello kin arms`) or
    /// the key of an arm the file describes (`[arms.<key>]`). Both robots name the same arm (a cell of two different arms is not built). Written only
    /// when not the GP12.
    #[serde(skip_serializing_if = "RobotBase::is_default_arm")]
    pub arm: String,
}

impl RobotBase {
    /// The default arm's key.
    pub const DEFAULT_ARM: &'static str = "gp12";
    fn is_default_arm(v: &str) -> bool {
        v == Self::DEFAULT_ARM
    }
}

impl Default for RobotBase {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            yaw_deg: 0.0,
            arm: Self::DEFAULT_ARM.into(),
        }
    }
}

/// The linear rail under one robot (robot 1 unless `robot = 2`): a machine axis, so its
/// position is a per-leg decision of the setup planner (`raffaello plan`, [`crate::plan`])
/// within `[0, travel]`. The robot it carries stands at `robotN.position + position * axis`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rail {
    /// Direction of travel in F (unit after normalisation), horizontal: F's z is up and the
    /// rail lies on the floor (any direction in the x-y plane; a tilted axis is refused).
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
    /// The robot the rail carries: 1 (the camera arm, the default) or 2 (the mockup arm)
    /// (written only when 2).
    #[serde(skip_serializing_if = "Rail::is_default_robot")]
    pub robot: u8,
}

impl Rail {
    /// The robot a rail carries when the file does not say.
    pub const DEFAULT_ROBOT: u8 = 1;
    fn is_default_robot(v: &u8) -> bool {
        *v == Self::DEFAULT_ROBOT
    }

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
            robot: Self::DEFAULT_ROBOT,
        }
    }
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
    /// Largest exposure ratio `(max d / min d)^2` allowed over a leg whose distance from the
    /// lamp follows a curve (docs/method.md §13; default 2). Written only when changed.
    #[serde(skip_serializing_if = "Lamp::is_default_exposure_ratio")]
    pub max_exposure_ratio: f64,
}

impl Lamp {
    /// Default of [`Lamp::max_exposure_ratio`].
    pub const DEFAULT_EXPOSURE_RATIO: f64 = 2.0;
    fn is_default_exposure_ratio(v: &f64) -> bool {
        *v == Self::DEFAULT_EXPOSURE_RATIO
    }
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
            max_exposure_ratio: Lamp::DEFAULT_EXPOSURE_RATIO,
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
    /// Plug radius [m] (a cylinder along the flange's z axis, [`crate::robot::urdf`]; assumed,
    /// the lab's drawings are not public). Written only when changed.
    #[serde(skip_serializing_if = "Mockup::is_default_plug_radius")]
    pub plug_radius: f64,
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
            plug_radius: Mockup::DEFAULT_PLUG_RADIUS,
            shape_model: None,
        }
    }
}

impl Mockup {
    /// Default of [`Mockup::plug_radius`] [m].
    pub const DEFAULT_PLUG_RADIUS: f64 = 0.03;
    fn is_default_plug_radius(v: &f64) -> bool {
        *v == Self::DEFAULT_PLUG_RADIUS
    }
}

/// The images of the dataset and of the cleaned lab photos (`[images]`, docs/method.md §15).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImageConfig {
    /// A frame whose asteroid silhouette is hidden by more than this fraction (plug, dots, arm)
    /// is flagged in its label (`occlusion_flagged`) [-, 0..1].
    pub occlusion_threshold: f64,
    /// The removal mask of `clean` is the plug, arm, lamp and dot pixels grown by this many
    /// pixels (Euclidean; the cage, behind everything, is not grown), to cover calibration and
    /// timing: at the default camera (f = 1911 px)
    /// and 1.4 m, a 0.1 deg attitude error is 3.3 px and 1 mm of position 1.4 px; a calibration's
    /// reprojection error is about 0.5 px. Default 4 px [px].
    pub removal_margin_px: u32,
}

impl Default for ImageConfig {
    fn default() -> Self {
        Self {
            occlusion_threshold: 0.1,
            removal_margin_px: 4,
        }
    }
}

impl ImageConfig {
    /// Largest removal margin [px].
    pub const MAX_MARGIN_PX: u32 = 256;
    fn is_default(v: &ImageConfig) -> bool {
        *v == ImageConfig::default()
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
    /// Which lab robot carries the camera (`[roles]`; written only when not robot 1).
    #[serde(skip_serializing_if = "Roles::is_built_in")]
    pub roles: Roles,
    /// Lab robot 1 (the camera arm unless `[roles] camera = 2`).
    pub robot1: RobotBase,
    /// Lab robot 2 (the mockup arm unless `[roles] camera = 2`).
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
    /// The link capsule radii of both robots (default: the arm preset's, [`Preset::links`]).
    pub links: LinkRadii,
    /// Facility seconds per mission second (dT).
    pub time_scale: f64,
    /// The cost: mean over samples and both robots of mu1 of this matrix.
    pub cost: CostKind,
    /// Wrist branch preference of the IK.
    pub wrist: WristPreference,
    pub camera: CameraModel,
    pub job: JobConfig,
    /// Motion outside the mapped span: limits, park pose, check step (`[motion]`).
    pub motion: MotionConfig,
    /// Robot-controller pulse calibration and I/O for the coordinated INFORM job (optional).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<controller::ControllerCalibration>,
    /// Occlusion flag and cleaning margin of the images (`[images]`; written only when changed).
    #[serde(skip_serializing_if = "ImageConfig::is_default")]
    pub images: ImageConfig,
    /// Arms the file describes in OPW terms (`[arms.<key>]`, [`crate::arms::OpwArm`]), which
    /// `robotN.arm` may name like a built-in key (written only when there are any).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub arms: std::collections::BTreeMap<String, crate::arms::OpwArm>,
}

impl Default for Facility {
    fn default() -> Self {
        Self {
            note: "assumed: the lab's drawings are not public".into(),
            cage: Cage::default(),
            roles: Roles::BUILT_IN,
            robot1: RobotBase {
                position: [-1.0, 0.0, 0.0],
                ..RobotBase::default()
            },
            robot2: RobotBase {
                position: [1.0, 0.0, 0.0],
                yaw_deg: 180.0,
                ..RobotBase::default()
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
            motion: MotionConfig::default(),
            controller: None,
            images: ImageConfig::default(),
            arms: Default::default(),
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
        // A `[robotN]` table that leaves out a key keeps the built-in cell's value for that robot
        // (its struct default would put every base at the origin, facing +x).
        let d = Facility::default();
        for (key, r, dr) in [
            ("robot1", &mut f.robot1, &d.robot1),
            ("robot2", &mut f.robot2, &d.robot2),
        ] {
            if let Some(t) = doc.as_table().get(key).and_then(|t| t.as_table_like()) {
                if !t.contains_key("position") {
                    r.position = dr.position;
                }
                if !t.contains_key("yaw_deg") {
                    r.yaw_deg = dr.yaw_deg;
                }
            }
        }
        // A file that names an arm and no link radii takes the arm's.
        if !doc.as_table().contains_key("links") {
            if let Some(a) = f.arms.get(&f.robot1.arm) {
                f.links = a.links;
            } else if let Ok(p) = crate::arms::preset(&f.robot1.arm) {
                f.links = p.links;
            }
        }
        f.validate_spans(path, &Spans { text, doc: Some(doc) })?;
        Ok(f)
    }

    /// The arm preset both robots carry: the file's own description of that key
    /// (`[arms.<key>]`, interned once per process by [`crate::arms::opw::intern`]) or the
    /// built-in one. A facility from [`Facility::load`] or [`Facility::from_toml`] is validated;
    /// panics on a facility built in code with an unknown key or a refused description.
    pub fn arm_preset(&self) -> &'static Preset {
        let key = &self.robot1.arm;
        match self.arms.get(key) {
            Some(a) => {
                crate::arms::opw::intern(key, a).unwrap_or_else(|e| panic!("facility arms.{key}.{}: {e}", e.field))
            }
            None => crate::arms::preset(key).unwrap_or_else(|e| panic!("facility robot1.arm: {e}")),
        }
    }

    /// The kinematic model of both robots' arm ([`Facility::arm_preset`]).
    pub fn arm(&self) -> crate::kinematics::Arm {
        self.arm_preset()
            .arm()
            .expect("every preset has the closed-form IK's structure (unit test in arms)")
    }

    /// The TOML text of this configuration.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("facility serialises")
    }

    /// Check the geometry; `path` names the source in the error.
    pub fn validate(&self, path: &Path) -> Result<(), FacilityError> {
        self.validate_spans(path, &Spans { text: "", doc: None })
    }

    /// A copy with the lamp at `lamp` and the rail at `rail` [m]: the setup of one leg.
    pub fn with_setup(&self, lamp: &LampPose, rail: f64) -> Facility {
        let mut f = self.clone();
        f.lamp.position = lamp.position;
        f.lamp.axis = lamp.axis;
        f.rail.position = rail;
        f
    }

    /// Unit rail axis in F (zero when the axis is not a direction).
    pub fn rail_axis(&self) -> Vector3<f64> {
        unit_vector(self.rail.axis).unwrap_or_else(Vector3::zeros)
    }

    /// The robot the rail carries ([`Rail::robot`], a lab number, through [`Facility::roles`];
    /// lab robot 1 for any number validation refuses).
    pub fn rail_robot(&self) -> Robot {
        let r = self.roles;
        r.robot(self.rail.robot).unwrap_or(r.lab_order()[0])
    }

    /// The table (`[robot1]` or `[robot2]`) of the lab robot that has role `robot`.
    pub fn robot_base(&self, robot: Robot) -> &RobotBase {
        match self.roles.number(robot) {
            1 => &self.robot1,
            _ => &self.robot2,
        }
    }

    /// The park pose of both arms in role order (`[motion] park_r1, park_r2` are by lab number).
    pub fn parks(&self) -> [[f64; 6]; 2] {
        self.roles.from_lab([self.motion.park_r1, self.motion.park_r2])
    }

    /// Base origin of `robot` with the rail at `rail_pos` (the robot the rail does not carry
    /// ignores it).
    pub fn base_position(&self, robot: Robot, rail_pos: f64) -> Vector3<f64> {
        let p = v3(self.robot_base(robot).position);
        if robot == self.rail_robot() {
            p + unit_vector(self.rail.axis).unwrap_or_else(Vector3::zeros) * rail_pos
        } else {
            p
        }
    }

    /// Pose of `base_link` of `robot` in F (the rail robot at the configured `rail.position`).
    pub fn base_pose(&self, robot: Robot) -> Pose {
        Pose::new(
            rodrigues(&Vector3::z(), self.robot_base(robot).yaw_deg.to_radians()),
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
            ("[robot1]\narm = \"ur5\"\n", "robot1.arm"),
            (
                "[robot1]\narm = \"kuka_kr16_2\"\n[robot2]\narm = \"gp12\"\n",
                "robot2.arm",
            ),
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
            (
                "[rail]\naxis = [-1.0, 0.0, 0.1]\n",
                "fac.toml:2: field `rail.axis`: must be horizontal",
            ),
            (
                "[rail]\naxis = [0.0, 0.0, 1.0]\ntravel = 0.5\n",
                "fac.toml:2: field `rail.axis`: must be horizontal",
            ),
            // Every listed position in the cage, the end of the travel (base at x = -4 m) not.
            (
                "[robot1]\nposition = [-1.5, 0.0, 0.0]\n[rail]\ntravel = 2.5\ncandidates = [0.0, 1.0]\n",
                "fac.toml:2: field `robot1.position`: base at [-4.0, 0.0, 0.0] (rail at 2.5 m, the end of its \
                 travel) is outside the cage",
            ),
            (
                "[rail]\nrobot = 3\n",
                "fac.toml:2: field `rail.robot`: must be lab robot 1 (the camera arm) or 2 (the mockup arm), got 3",
            ),
            (
                "[roles]\ncamera = 3\n",
                "fac.toml:2: field `roles.camera`: must be 1 or 2 (the lab robot that carries the camera; the other \
                 carries the mockup), got 3",
            ),
            (
                "[roles]\ncamera = 2\n[rail]\nrobot = 3\n",
                "fac.toml:4: field `rail.robot`: must be lab robot 1 (the mockup arm) or 2 (the camera arm), got 3",
            ),
            (
                "[roles]\ncamera = 2\nmockup = 1\n",
                "fac.toml:3: field `roles`: unknown field `mockup`, expected `camera`",
            ),
            // The rail under robot 2: its base moves (along -x by default, onto robot 1 at 2 m)
            // and robot 1 stands still.
            (
                "[rail]\nrobot = 2\n",
                "fac.toml: field `robot2.position`: bases overlap: 0.000 m apart (rail at 2 m)",
            ),
            (
                "[rail]\nrobot = 2\naxis = [1.0, 0.0, 0.0]\n",
                "fac.toml: field `robot2.position`: base at [3.0, 0.0, 0.0] (rail at 2 m, the end of its \
                 travel) is outside the cage",
            ),
            // Inside the cage, but the base capsule (radius links.base = 0.18 m) reaches a wall.
            (
                "[rail]\nrobot = 2\naxis = [0.0, -1.0, 0.0]\ntravel = 1.9\n",
                "fac.toml: field `robot2.position`: base at [1.0, -1.9, 0.0] (rail at 1.9 m, the end of its travel) \
                 stands 0.100 m from the cage's wall_ymin, inside its radius links.base = 0.18 m",
            ),
            (
                "[robot1]\nposition = [-3.4, 0.0, 0.0]\n",
                "fac.toml:2: field `robot1.position`: base at [-3.4, 0.0, 0.0] (rail at 0 m, its zero end) stands \
                 0.100 m from the cage's wall_xmin",
            ),
            (
                "[robot1]\nposition = [-4.0, 0.0, 0.0]\n[rail]\nrobot = 2\naxis = [0.0, 1.0, 0.0]\n",
                "fac.toml:2: field `robot1.position`: base at [-4.0, 0.0, 0.0] is outside the cage",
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
    fn an_arm_named_by_key_brings_its_capsules_unless_the_file_gives_them() {
        let kuka = "[robot1]\narm = \"kuka_kr16_2\"\n[robot2]\narm = \"kuka_kr16_2\"\n";
        let f = Facility::from_toml(kuka, Path::new("k.toml")).unwrap();
        assert_eq!(f.arm().spec.name, "KUKA KR 16-2");
        assert_eq!(f.links, crate::arms::preset("kuka_kr16_2").unwrap().links);
        let f = Facility::from_toml(&format!("{kuka}[links]\nwrist = 0.2\n"), Path::new("k.toml")).unwrap();
        assert_eq!(f.links.wrist, 0.2);
        assert_eq!(f.links.base, LinkRadii::default().base);
        // The default cell's TOML names no arm (its products stay as they were).
        assert!(!Facility::default().to_toml().contains("\narm ="));
        let e = Facility::from_toml("[robot2]\narm = \"ur5\"\n", Path::new("k.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("k.toml:2: field `robot2.arm`") && e.contains("kuka_kr16_2"),
            "{e}"
        );
    }

    /// An arm the file describes in OPW terms: robots name its key, it brings its capsules,
    /// survives the TOML round trip, and a refused description names its line and field.
    #[test]
    fn an_arm_the_file_describes_is_named_like_a_preset() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/facility_opw_kr16.toml")).unwrap();
        let f = Facility::from_toml(&text, Path::new("opw.toml")).unwrap();
        let p = f.arm_preset();
        assert_eq!(
            (p.key, p.vendor, p.spec.name),
            ("lab_kr16", "KUKA", "KUKA KR 16-2 (OPW)")
        );
        assert_eq!(p.spec.joints[0].name, "joint_a1");
        assert!(
            p.description.label().contains("kuka_kr16_support"),
            "{}",
            p.description.label()
        );
        let back = Facility::from_toml(&f.to_toml(), Path::new("back.toml")).unwrap();
        assert_eq!(back, f);
        // Without `[links]` the description's capsules are taken.
        let no_links = text.replace("[links]\n", "[unused]\n");
        let cut =
            no_links.split("[unused]").next().unwrap().to_string() + &no_links[no_links.find("[wrist]").unwrap()..];
        let g = Facility::from_toml(&cut, Path::new("opw.toml")).unwrap();
        assert_eq!(g.links, f.arms["lab_kr16"].links);
        for (from, to, field) in [
            ("b = 0.0", "b = 0.05", "arms.lab_kr16.b"),
            (
                "sign_corrections = [-1, 1, 1, -1, 1, -1]",
                "sign_corrections = [-1, 1, 2, -1, 1, -1]",
                "arms.lab_kr16.sign_corrections",
            ),
            (
                "offsets = [0.0, -1.5707963267948966, 0.0,",
                "offsets = [0.0, -1.5707963267948966, 0.4,",
                "arms.lab_kr16.offsets",
            ),
            (
                "forearm = 0.37\nwrist = 0.12\n",
                "forearm = -0.37\nwrist = 0.12\n",
                "arms.lab_kr16.links.forearm",
            ),
        ] {
            // In the `[arms]` table (the cell's own `[links]` come before it).
            let at = text.find("[arms.lab_kr16]").unwrap();
            let bad = text[..at].to_string() + &text[at..].replacen(from, to, 1);
            assert_ne!(bad, text, "{from}");
            let e = Facility::from_toml(&bad, Path::new("opw.toml"))
                .unwrap_err()
                .to_string();
            let key = to.split(" =").next().unwrap();
            let start = bad[..bad.find("[arms.lab_kr16]").unwrap()].lines().count();
            let line = start + bad.lines().skip(start).position(|l| l.starts_with(key)).unwrap() + 1;
            assert!(e.contains(&format!("opw.toml:{line}: field `{field}`")), "{field}: {e}");
        }
        // A key of its own, and the robots must name one that exists.
        let e = Facility::from_toml(&text.replace("lab_kr16", "gp12"), Path::new("opw.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("field `arms.gp12`") && e.contains("built-in"), "{e}");
        let e = Facility::from_toml(
            &text.replacen("arm = \"lab_kr16\"", "arm = \"lab_kr61\"", 1),
            Path::new("opw.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("robot1.arm") && e.contains("the file describes lab_kr16"),
            "{e}"
        );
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
