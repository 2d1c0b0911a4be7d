//! The dataset's label and summary schemas: one label per frame (SPEED/SPEED+ keys and
//! conventions, see the parent module), the per-leg and whole-export summaries.

use super::*;

/// An LED in a label.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LedLabel {
    pub index: usize,
    /// Projected pixel (distorted, OpenCV pixel convention), `null` behind the camera.
    pub px: Option<[f64; 2]>,
    pub visible: bool,
}

/// Per-frame label. Keys `filename`, `q_vbs2tango_true`, `r_Vo2To_vbs_true` follow SPEED/SPEED+
/// (see the module comment for the exact convention).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameLabel {
    /// Image file name (in `frames/`).
    pub filename: String,
    /// Hamilton, scalar-first quaternion of `C_CT` (target-body to camera coordinates).
    pub q_vbs2tango_true: [f64; 4],
    /// Target origin relative to the camera, in C [m, facility scale].
    #[serde(rename = "r_Vo2To_vbs_true")]
    pub r_vo2to_vbs_true: [f64; 3],
    /// The same at mission scale (`r_Vo2To_vbs_true / dL`) [m].
    #[serde(rename = "r_Vo2To_vbs_mission")]
    pub r_vo2to_vbs_mission: [f64; 3],
    pub leg: String,
    /// The piece's verdict from `map` / `map-at` (`false`: some sample violates a constraint, or
    /// solution.json carries no verdict; only exported with `--include-infeasible`).
    pub feasible: bool,
    /// Sample index in the leg (0-based, the `k` of the file name).
    pub sample: usize,
    /// Mission time [s] and facility time [s].
    pub t_mission: f64,
    pub t_facility: f64,
    /// Unit direction from the target towards the lamp (the Sun), in C.
    pub sun_dir_cam: [f64; 3],
    /// Phase angle [deg] of the digital-twin poses (angle between target-to-camera and the lamp
    /// axis).
    pub phase_deg: f64,
    /// Phase angle [deg] of the mission sample (trajectory.csv).
    pub phase_deg_mission: f64,
    /// Joint angles [rad] of lab robot 1 and lab robot 2 (by the lab's numbers: the camera arm is
    /// robot 1 unless the facility's `[roles] camera = 2`), axes S, L, U, R, B, T.
    pub joints_robot1: [f64; 6],
    pub joints_robot2: [f64; 6],
    /// Digital-twin poses in the facility frame F: origin [m] and scalar-first quaternion of
    /// `C_FC` / `C_FT`.
    pub camera_position_facility: [f64; 3],
    pub camera_quaternion_facility: [f64; 4],
    pub target_position_facility: [f64; 3],
    pub target_quaternion_facility: [f64; 4],
    /// Length scale dL.
    pub length_scale: f64,
    /// The leg's setup (from its `facility.toml`, e.g. chosen by `raffaello plan`): lamp position
    /// [m] and unit axis in F, robot 1's rail position [m].
    pub lamp_position_facility: [f64; 3],
    pub lamp_axis_facility: [f64; 3],
    pub rail_position: f64,
    /// The exposure of the frame relative to the reference exposure, `(d_k / d_ref)^2`: what
    /// gives the frame the brightness it has at `d_ref` (docs/method.md §13, Light). This and the two
    /// distances below are written only on a piece whose target distance from the lamp follows
    /// a curve (absent otherwise: the reference exposure).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposure_factor: Option<f64>,
    /// The target centre's distance `d_k` from the lamp at this sample (the schedule's) [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lamp_distance_m: Option<f64>,
    /// The leg's reference distance `d_ref = d(x3)` [m], the distance at both ends of the leg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lamp_distance_ref_m: Option<f64>,
    /// Projected target centre [px] and its distance from the principal point [px].
    pub centre_px: Option<[f64; 2]>,
    pub pointing_error_px: Option<f64>,
    pub leds: Vec<LedLabel>,
    /// The frame's masks: scene, mask file, the asteroid's visible pixels, bounding box and
    /// `occluded_fraction` ([`ImageLabel`], its keys written inline); absent without frames.
    #[serde(flatten, default)]
    pub image: Option<ImageLabel>,
}

/// Per-leg results of an export.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LegSummary {
    pub leg: String,
    /// Folder name under `legs/`.
    pub folder: String,
    pub samples: usize,
    pub frames: usize,
    pub scale: f64,
    /// Camera hemisphere of the leg, written +1 north, -1 south.
    #[serde(with = "crate::roles::hemisphere_sign")]
    pub hemisphere: Hemisphere,
    pub x: Option<[f64; 3]>,
    /// Consistency check over every sample: FK of the mapped joints (digital twin) against the
    /// commanded `cam_*` / `tgt_*` columns — largest position [m] and attitude [rad] difference.
    pub camera_position_diff_m: f64,
    pub camera_attitude_diff_rad: f64,
    pub target_position_diff_m: f64,
    pub target_attitude_diff_rad: f64,
    /// Largest pointing error over the exported frames [px] (`null` if the target centre was
    /// behind the camera in any of them).
    pub max_pointing_error_px: Option<f64>,
    /// Fewest and most LEDs visible in one frame.
    pub min_visible_leds: usize,
    pub max_visible_leds: usize,
    /// Exported joint vectors outside the arm's URDF limits ("sample k robot i joint j: ...").
    pub joint_limit_violations: Vec<String>,
    /// Job files written (relative to the output folder; empty for a cell whose arms are not
    /// Yaskawa's, which run no INFORM).
    pub jobs: [String; 2],
    /// The exposure schedule over the exported frames, only when the leg's target distance from
    /// the lamp follows a curve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exposure: Option<LegExposure>,
}

/// The exposure schedule of a leg whose target distance from the lamp follows a curve, over its
/// exported frames (each frame's factor is in its label, `poses.csv` and `camera.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LegExposure {
    /// Reference distance `d_ref = d(x3)` [m]: the distance at both ends of the leg, where the
    /// factor is 1.
    pub lamp_distance_ref_m: f64,
    /// Smallest and largest exposure factor `(d_k / d_ref)^2`; their ratio is what the lab's
    /// exposure control must span.
    pub exposure_factor_min: f64,
    pub exposure_factor_max: f64,
    /// Consistency check: largest difference between the schedule's distance `d_k` and the
    /// digital twin's target-centre distance from the lamp (the one the frames are lit by) [m].
    pub max_lamp_distance_diff_m: f64,
}

/// What [`export`] wrote and checked (also written to `summary.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DatasetSummary {
    /// [`PLACEHOLDER_WARNING`] when a job file's pulse calibration is a placeholder, else empty.
    pub warning: String,
    pub every: usize,
    pub frames: usize,
    pub image_size: [u32; 2],
    pub legs: Vec<LegSummary>,
    /// Largest FK-vs-commanded differences over all legs (position [m], attitude [rad]).
    pub max_position_diff_m: f64,
    pub max_attitude_diff_rad: f64,
    pub max_pointing_error_px: Option<f64>,
    pub joint_limit_violations: usize,
    /// Pixels of the camera whose undistortion did not converge (rendered black).
    pub undistort_failures: usize,
    /// Lighting model of the frames.
    pub lighting: String,
    /// Mockup shape of the frames (procedural with its seed, or the OBJ file).
    pub shape: String,
    /// Whether pieces that failed the constraint verdict were exported.
    pub include_infeasible: bool,
    /// Pieces not exported because they failed the constraint verdict (or carry none).
    pub skipped_infeasible: Vec<String>,
    /// Pieces whose solution.json has no `feasible` field (an older product): treated as
    /// infeasible, so skipped unless `include_infeasible`.
    pub missing_verdict: Vec<String>,
    /// The mission named no target body and the frames show the facility's mockup, an
    /// assumption (`dataset --assume-body`); `body_notice` says which.
    pub body_assumed: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub body_notice: Option<String>,
    /// The frames' scene, masks and occlusion (with frames).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub images: Option<ImagesSummary>,
}
