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
use crate::dataset::JobConfig;
use crate::kinematics::WristPreference;
use crate::rotation::{rodrigues, rpy, Pose};
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};

/// Facility configuration errors name the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum FacilityError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: field `{field}`: {message}")]
    Invalid {
        path: PathBuf,
        field: String,
        message: String,
    },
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

/// Robot 1's linear rail.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rail {
    /// Direction of travel in F (unit after normalisation).
    pub axis: [f64; 3],
    /// Travel [m]: positions in `[0, travel]`.
    pub travel: f64,
    /// Rail position used for scales at or below `large_scale_threshold` [m].
    pub position: f64,
    /// Rail position used for coarser length scales (e.g. 1/669) [m].
    pub large_scale_position: f64,
    /// Length scales strictly greater than this use `large_scale_position`.
    pub large_scale_threshold: f64,
}

impl Default for Rail {
    fn default() -> Self {
        Self {
            axis: [-1.0, 0.0, 0.0],
            travel: 2.0,
            position: 0.0,
            large_scale_position: 1.0,
            large_scale_threshold: 1.0 / 1000.0,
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
        }
    }
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Facility {
    /// Load a TOML file; every field not given keeps its default.
    pub fn load(path: &Path) -> Result<Self, FacilityError> {
        let text = std::fs::read_to_string(path).map_err(|e| FacilityError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parse and validate TOML text (`path` is used in messages).
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, FacilityError> {
        let f: Facility = toml::from_str(text).map_err(|e| FacilityError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        f.validate(path)?;
        Ok(f)
    }

    /// The TOML text of this configuration.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("facility serialises")
    }

    /// Check the geometry; `path` names the source in the error.
    pub fn validate(&self, path: &Path) -> Result<(), FacilityError> {
        let bad = |field: &str, message: String| FacilityError::Invalid {
            path: path.to_path_buf(),
            field: field.into(),
            message,
        };
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        for (name, a) in [
            ("cage.x", self.cage.x),
            ("cage.y", self.cage.y),
            ("cage.z", self.cage.z),
        ] {
            if !finite(&a) || a[0] >= a[1] {
                return Err(bad(name, format!("needs min < max, got {a:?}")));
            }
        }
        let m = &self.margins;
        for (name, v) in [
            ("margins.joint_angle_deg", m.joint_angle_deg),
            ("margins.joint_speed", m.joint_speed),
            ("margins.distance", m.distance),
            ("margins.robot", m.robot),
            ("margins.phase_deg", m.phase_deg),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(name, format!("must be a non-negative number, got {v}")));
            }
        }
        let r = &self.rail;
        if !finite(&r.axis) || v3(r.axis).norm() < 1e-9 {
            return Err(bad("rail.axis", format!("must be a non-zero vector, got {:?}", r.axis)));
        }
        if r.travel.is_nan() || r.travel < 0.0 {
            return Err(bad("rail.travel", format!("must be >= 0, got {}", r.travel)));
        }
        for (name, p) in [
            ("rail.position", r.position),
            ("rail.large_scale_position", r.large_scale_position),
        ] {
            if !(0.0..=r.travel).contains(&p) {
                return Err(bad(
                    name,
                    format!("{p} m is outside the rail travel [0, {}] m", r.travel),
                ));
            }
        }
        for (name, rail_pos) in [
            ("robot1.position", r.position),
            ("robot1.position", r.large_scale_position),
        ] {
            let p = self.base_position(1, rail_pos);
            if !self.cage.contains(&p) {
                return Err(bad(
                    name,
                    format!("base at {:?} (rail at {rail_pos} m) is outside the cage", p.as_slice()),
                ));
            }
        }
        let p2 = self.base_position(2, 0.0);
        if !self.cage.contains(&p2) {
            return Err(bad(
                "robot2.position",
                format!("base at {:?} is outside the cage", p2.as_slice()),
            ));
        }
        for rail_pos in [0.0, r.travel] {
            let d = (self.base_position(1, rail_pos) - p2).norm();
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
        if !finite(&self.lamp.axis) || v3(self.lamp.axis).norm() < 1e-9 {
            return Err(bad(
                "lamp.axis",
                format!("must be a non-zero vector, got {:?}", self.lamp.axis),
            ));
        }
        if !finite(&self.lamp.position) || !self.cage.contains(&v3(self.lamp.position)) {
            return Err(bad(
                "lamp.position",
                format!("{:?} is outside the cage", self.lamp.position),
            ));
        }
        if !(self.lamp.radius >= 0.0 && self.lamp.length >= 0.0) {
            return Err(bad("lamp.radius", "radius and length must be >= 0".into()));
        }
        let [dmin, dmax] = self.target_distance;
        if !(dmin > 0.0 && dmin < dmax && dmax.is_finite()) {
            return Err(bad(
                "target_distance",
                format!("needs 0 < d_min < d_max, got [{dmin}, {dmax}]"),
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
        if !(self.time_scale > 0.0 && self.time_scale.is_finite()) {
            return Err(bad("time_scale", format!("must be > 0, got {}", self.time_scale)));
        }
        if !(self.mockup.semi_axes.iter().all(|a| *a > 0.0 && a.is_finite())) {
            return Err(bad(
                "mockup.semi_axes",
                format!("must be positive, got {:?}", self.mockup.semi_axes),
            ));
        }
        if self.mockup.plug_length.is_nan() || self.mockup.plug_length < 0.0 {
            return Err(bad("mockup.plug_length", "must be >= 0".into()));
        }
        if self.wrist.q5_sign.abs() != 1.0 || self.wrist.direction.abs() != 1.0 {
            return Err(bad("wrist", "q5_sign and direction must be +1 or -1".into()));
        }
        self.camera.validate().map_err(|m| bad("camera", m))?;
        self.job.validate().map_err(|m| bad("job", m))?;
        Ok(())
    }

    /// Rail position used at length scale `scale`.
    pub fn rail_position_for(&self, scale: f64) -> f64 {
        if scale > self.rail.large_scale_threshold {
            self.rail.large_scale_position
        } else {
            self.rail.position
        }
    }

    /// A copy whose `rail.position` is the one used at `scale` (the resolved configuration).
    pub fn resolved_for(&self, scale: f64) -> Facility {
        let mut f = self.clone();
        f.rail.position = self.rail_position_for(scale);
        f
    }

    /// Base origin of robot `i` (1 or 2) with robot 1's rail at `rail_pos`.
    pub fn base_position(&self, robot: usize, rail_pos: f64) -> Vector3<f64> {
        if robot == 1 {
            v3(self.robot1.position) + v3(self.rail.axis).normalize() * rail_pos
        } else {
            v3(self.robot2.position)
        }
    }

    /// Pose of `base_link` of robot `i` in F (robot 1 with the configured `rail.position`).
    pub fn base_pose(&self, robot: usize) -> Pose {
        let yaw = if robot == 1 {
            self.robot1.yaw_deg
        } else {
            self.robot2.yaw_deg
        };
        Pose::new(
            rodrigues(&Vector3::z(), yaw.to_radians()),
            self.base_position(robot, self.rail.position),
        )
    }

    /// Unit lamp axis `s_F`.
    pub fn lamp_axis(&self) -> Vector3<f64> {
        v3(self.lamp.axis).normalize()
    }

    /// Lamp position `p_L`.
    pub fn lamp_position(&self) -> Vector3<f64> {
        v3(self.lamp.position)
    }

    /// Target distance from the lamp for `x3` in [0.2, 1] (thesis: `d_min + (x3 - 0.2)/0.8 (d_max - d_min)`).
    pub fn distance_of(&self, x3: f64) -> f64 {
        let [dmin, dmax] = self.target_distance;
        dmin + (x3 - 0.2) / 0.8 * (dmax - dmin)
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

    /// Robot 2's flange E2 in the target frame T. `hemisphere` is the camera's side (+1 north):
    /// over the north the plug is on the south pole and the flange z axis is +z_T; vice versa.
    pub fn flange_in_target(&self, hemisphere: f64, scale: f64) -> Pose {
        let c = self.mockup.semi_axes[2] * scale + self.mockup.plug_length;
        if hemisphere >= 0.0 {
            Pose::new(Matrix3::identity(), Vector3::new(0.0, 0.0, -c))
        } else {
            Pose::new(
                Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)),
                Vector3::new(0.0, 0.0, c),
            )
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
        ];
        for (text, needle) in cases {
            let e = Facility::from_toml(text, Path::new("fac.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("fac.toml") && e.contains(needle), "{text:?}: {e}");
        }
    }
}
