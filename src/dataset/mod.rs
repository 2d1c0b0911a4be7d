//! Dataset export: synthetic frames, labels, pose lists and robot job files.
//!
//! Export (`raffaello dataset MAPDIR --out DIR [--every K]`).
//!
//! Input: `MAPDIR/legs/<ID>/{trajectory.csv, facility.toml, solution.json}` from the mapping stage.
//! Output (all written atomically, deterministic: same input, same bytes):
//!
//! - `frames/<leg>_<k:05>.png`  synthetic frame of sample k (camera model, Lommel–Seeliger-lit
//!   mockup, LED fiducials unless `--no-leds`: see [`crate::camera`])
//! - `masks/<leg>_<k:05>.png`   its mask (8-bit class indices) and `masks/classes.json`; the label
//!   carries the asteroid's visible pixels, bounding box and `occluded_fraction` ([`ImageLabel`];
//!   `--scene full` draws the whole cell, `--max-occlusion` drops frames: see `masks`)
//! - `labels/<leg>_<k:05>.json` per-frame label (SPEED+-style keys, see [`FrameLabel`])
//! - `labels.json`              every label in one list (SPEED+ `train.json` layout)
//! - `camera.json`              OpenCV `cameraMatrix` / `distCoeffs` and the image size (and the
//!   exposure schedule, see below)
//! - `poses.csv`                one line per frame for static-pose acquisition
//! - `jobs/<leg>_R1.JBI`, `jobs/<leg>_R2.JBI`  Yaskawa INFORM jobs, one MOVJ + dwell per frame
//! - `summary.json`             [`DatasetSummary`]
//!
//! SPEED / SPEED+ pose convention (checked against the ESA/Stanford `speed-utils` `project()`:
//! `p_cam = quat2dcm(q)^T p_body + r`, where `quat2dcm` returns the transpose of the Hamilton
//! rotation matrix): `q_vbs2tango_true` is the Hamilton, scalar-first quaternion whose rotation
//! matrix maps target-body coordinates to camera coordinates, i.e. `C_CT` in this crate's notation
//! (`v_C = C_CT v_T`); equivalently `quat2dcm(q) = C_TC` is the passive rotation from the camera
//! ("vbs") frame to the target ("tango") frame. `r_Vo2To_vbs_true` is the target origin relative to
//! the camera origin, in C. So a target point projects with `p_C = C_CT p_T + r`.
//!
//! Poses are those of the digital twin: FK of both robots' mapped joints through the camera mount
//! and the mockup plug ([`crate::mapping::payload_poses_on_rail`]), not the commanded `cam_*` / `tgt_*` columns (their
//! largest difference is reported per leg as a consistency check). Units: metres and radians in
//! labels (`r_Vo2To_vbs_true` at facility scale, `r_Vo2To_vbs_mission = r_Vo2To_vbs_true / dL`),
//! degrees only in `poses.csv`, `phase_deg` and the job files; times in seconds. The Sun direction
//! is the lamp axis `s_F` (from the scene towards the lamp), taken as collimated.
//!
//! Exposure (DESIGN §13, Light). When a piece's target distance from the lamp follows a curve
//! ([`MappedPiece::distance_moves`]), the point-like lamp's irradiance at the target falls as
//! `1/d^2` and each frame needs the exposure factor `(d_k / d_ref)^2` ([`MappedPiece::exposure`];
//! `d_ref = d(x3)`, the distance at both ends of the leg) times the reference exposure for the
//! reference brightness. Such a piece's frames are rendered with the lamp's irradiance
//! `(d_ref / d)^2` (`d` the twin's target-centre distance from the lamp) and the exposure gain of
//! the factor ([`RenderOptions::irradiance`], [`RenderOptions::exposure`]), so that they keep
//! the uniform illumination of the reference; its labels carry `exposure_factor`,
//! `lamp_distance_m` (`d_k`) and `lamp_distance_ref_m`, `camera.json` an `exposure` section (per
//! such piece `d_ref`, the factors' range and every frame's factor), `poses.csv` the columns
//! `lamp_distance_m` and `exposure_factor` (for every frame, 1 on constant-distance pieces), the
//! summary the leg's [`LegExposure`] and robot 1's job the factors' range as a comment. Without
//! such a piece every file is what it was before distance curves existed (same bytes).

use crate::camera::{observe_shape, CameraModel, LedSpec, Observation, RenderOptions, Shape};
use crate::facility::{Facility, FacilityError};
pub use crate::facility::{JobConfig, JobConfigError};
use crate::io::{create_dir_all, fmt_f64, write_atomic, write_csv, write_json, IoError};
use crate::kinematics::{Joints, GP12};
use crate::mapping::payload_poses_on_rail;
use crate::products::{MappedPiece, PieceError};
use crate::robot::inform::{job_name_with_suffix, JobWriter};
use crate::roles::{Hemisphere, Robot};
use crate::rotation::{angle_between, matrix_to_quat, quat_wxyz, Pose};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

mod labels;
pub use labels::*;
mod masks;
pub use masks::{write_classes, write_mask_png, ImageLabel, ImagesSummary};

/// The warning of the summary (and, as comment lines, of every job file) when the pulse
/// calibration is a placeholder.
pub const PLACEHOLDER_WARNING: &str = "PLACEHOLDER CONVERSION: the pulses per degree and zero \
pulses used to write the INFORM job files are PLACEHOLDERS (no calibrated [controller] table in \
the facility file); they must be read from the robot controller of each GP12 unit before any job \
file is loaded or run.";

/// The pulse conversion of one robot's job: the `[controller]` calibration, the robot,
/// and why the calibration is a placeholder (the job then carries [`JOB_WARNING_LINES`]).
pub struct JobPulses<'a> {
    pub calibration: &'a crate::robot::pulses::ControllerCalibration,
    pub robot: Robot,
    pub placeholder: Option<&'a str>,
}

/// Why an export failed. Every variant names the file; those about one value give the 1-based
/// line number too.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// Writing output failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// An input file or folder could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The map folder holds no leg.
    #[error("{}: no legs found (expected legs/<ID>/trajectory.csv)", path.display())]
    NoLegs { path: PathBuf },
    /// A malformed `trajectory.csv` (missing column, bad number, non-unit quaternion, CSV syntax).
    #[error(transparent)]
    Product(crate::products::ProductError),
    /// `solution.json` is not valid JSON or lacks a key.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Solution {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    /// `facility.toml` could not be loaded.
    #[error(transparent)]
    Facility(#[from] FacilityError),
    /// A configuration that cannot be exported (camera, job conversion, legs that disagree).
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    /// A leg's mockup is not the mission's body (`summary.json` `body.mission`).
    #[error("{}: field `mockup`: {message}; the frames and labels would show the wrong body (allow it with --allow-body-mismatch)", path.display())]
    BodyMismatch { path: PathBuf, message: String },
    /// The facility's `[camera]` cannot be used.
    #[error("{}: [camera]: {source}", path.display())]
    Camera {
        path: PathBuf,
        #[source]
        source: crate::camera::CameraError,
    },
    /// The facility's `[job]` cannot be used.
    #[error("{}: {source}", path.display())]
    JobConfig {
        path: PathBuf,
        #[source]
        source: JobConfigError,
    },
    /// A job file cannot be written from the `[job]` settings and the poses.
    #[error("{}: [job]: {source}", path.display())]
    Job {
        path: PathBuf,
        #[source]
        source: JobFileError,
    },
    /// `--every 0`.
    #[error("--every must be at least 1, got {0}")]
    Every(usize),
}

pub use crate::products::{read_solution, SolutionInfo, TrajectoryRow, QUAT_NORM_TOL};

impl From<crate::products::ProductError> for DatasetError {
    fn from(e: crate::products::ProductError) -> Self {
        match e {
            crate::products::ProductError::Json {
                path, line, message, ..
            } => DatasetError::Solution {
                path,
                line: Some(line),
                message,
            },
            e => DatasetError::Product(e),
        }
    }
}

impl From<PieceError> for DatasetError {
    fn from(e: PieceError) -> Self {
        match e {
            PieceError::Facility(e) => DatasetError::Facility(e),
            PieceError::Solution { path, line, message } => DatasetError::Solution { path, line, message },
            PieceError::Product(e) => DatasetError::Product(e),
        }
    }
}

/// Read a leg's `trajectory.csv` ([`TrajectoryRow::read_all`]: every column of the schema,
/// numbers checked, unit quaternions).
pub fn read_trajectory(path: &Path) -> Result<Vec<TrajectoryRow>, DatasetError> {
    Ok(TrajectoryRow::read_all(path)?)
}

pub use crate::products::file_stem;

/// INFORM job name for a leg and robot: `LEG<id>_R<i>`, upper case, characters other than
/// letters and digits replaced by `_`, at most 32 characters (the controller's limit).
pub fn job_name(leg: &str, robot: Robot) -> String {
    job_name_with_suffix(leg, &format!("_R{}", robot.number()))
}

/// Comment lines (each at most 32 characters, the INFORM comment limit) carrying the placeholder
/// warning.
pub const JOB_WARNING_LINES: [&str; 6] = [
    "!!! WARNING: PLACEHOLDERS !!!",
    "PULSES/DEG AND ZERO OFFSETS",
    "ARE PLACEHOLDERS (RAFFAELLO).",
    "READ THEM FROM THE ROBOT",
    "CONTROLLER BEFORE RUNNING.",
    "!!! DO NOT RUN AS IS !!!",
];

/// Why a dataset job cannot be written ([`job_file`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobFileError {
    /// The `[job]` settings.
    #[error(transparent)]
    Config(#[from] JobConfigError),
    /// A dwell [s] outside the TIMER range.
    #[error("dwell {0} s is outside the TIMER range [0.01, 655.35] s")]
    Dwell(f64),
    /// More positions than one job holds.
    #[error("{0} positions, at most 9999 fit in one job")]
    TooManyPositions(usize),
    /// A position whose pulses do not fit 32 bits.
    #[error("position {position}: pulses {pulses:?} overflow")]
    Overflow { position: usize, pulses: [i64; 6] },
}

/// A Yaskawa INFORM job (`.JBI`, CRLF line endings): one pulse position per joint vector, each
/// reached by `MOVJ C<n> VJ=<speed> PL=0` (exact stop) and followed by `TIMER T=<dwell_s>` for
/// the exposure. `extra_comments` are added after the warning (each cut to 32 characters).
/// The `///DATE` line is fixed (2000/01/01 00:00) so that the output is deterministic.
pub fn job_file(
    name: &str,
    joints: &[Joints],
    cfg: &JobConfig,
    pulses: &JobPulses<'_>,
    dwell_s: f64,
    extra_comments: &[String],
) -> Result<String, JobFileError> {
    cfg.validate()?;
    if !(0.01..=655.35).contains(&dwell_s) {
        return Err(JobFileError::Dwell(dwell_s));
    }
    if joints.len() > 9999 {
        return Err(JobFileError::TooManyPositions(joints.len()));
    }
    let mut l = JobWriter::new(name, [joints.len(), 0]);
    for (n, q) in joints.iter().enumerate() {
        l.position(n, &pulses.calibration.pulses(pulses.robot, q))
            .map_err(|pulses| JobFileError::Overflow { position: n, pulses })?;
    }
    l.instructions(
        if pulses.placeholder.is_some() {
            "PLACEHOLDER PULSES"
        } else {
            "RAFFAELLO DATASET JOB"
        },
        &["///GROUP1 RB1"],
    );
    let source = format!("PULSES: {}", pulses.calibration.source.trim());
    let lines: Vec<&str> = match pulses.placeholder {
        Some(_) => JOB_WARNING_LINES.to_vec(),
        None => vec![source.as_str()],
    };
    for w in lines.into_iter().chain(extra_comments.iter().map(String::as_str)) {
        l.comment(w);
    }
    for n in 0..joints.len() {
        l.line(format!("MOVJ C{n:05} VJ={:.2} PL=0", cfg.speed_percent));
        l.line(format!("TIMER T={dwell_s:.2}"));
    }
    Ok(l.finish())
}

/// Pixel pitch assumed for camera.json's metric focal lengths [m] (5.86 µm, SPEED+'s sensor);
/// only the metric form depends on it.
pub const DEFAULT_PIXEL_PITCH_M: f64 = 5.86e-6;

/// `camera.json` in two forms side by side.
///
/// SPEED+'s own (`camera.json` of the ESA/Stanford dataset): `Nu`, `Nv` image size [px], `ppx`,
/// `ppy` pixel pitch [m], `fx`, `fy` focal lengths [m] (= focal length in pixels times the
/// pitch), `ccx`, `ccy` principal point [px], `cameraMatrix` [[fx/ppx, 0, ccx], [0, fy/ppy, ccy],
/// [0, 0, 1]] in pixels and `distCoeffs` (k1, k2, p1, p2, k3). OpenCV's (`opencv`): `K` (the same
/// matrix), `dist` in the same order, `image_size` [width, height]: what `cv2.projectPoints`
/// takes.
pub fn camera_json(camera: &CameraModel, pixel_pitch_m: f64) -> serde_json::Value {
    serde_json::json!({
        "Nu": camera.width,
        "Nv": camera.height,
        "ppx": pixel_pitch_m,
        "ppy": pixel_pitch_m,
        "fx": camera.fx * pixel_pitch_m,
        "fy": camera.fy * pixel_pitch_m,
        "ccx": camera.cx,
        "ccy": camera.cy,
        "cameraMatrix": camera.camera_matrix(),
        "distCoeffs": camera.dist_coeffs(),
        "opencv": {
            "K": camera.camera_matrix(),
            "dist": camera.dist_coeffs(),
            "image_size": [camera.width, camera.height],
        },
        "units": "Nu, Nv, ccx, ccy, cameraMatrix in pixels; fx, fy, ppx, ppy in metres (SPEED+); opencv.K in pixels; distCoeffs and opencv.dist in OpenCV order k1, k2, p1, p2, k3",
        "frame": "OpenCV: x right, y down, z along the boresight; pixel (0, 0) is the centre of the top-left pixel",
    })
}

/// Export settings beyond the folders.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// Export every K-th sample of each leg (samples 0, K, 2K, ...).
    pub every: usize,
    /// LED pattern in T [m, facility scale]; `None`: [`LedSpec::default_pattern`] of each leg's
    /// scaled mockup.
    pub leds: Option<Vec<LedSpec>>,
    pub render: RenderOptions,
    /// Render and write the PNG frames (labels, poses and jobs are written either way).
    pub frames: bool,
    /// Dwell at each capture pose in the job files [s].
    pub dwell_s: f64,
    /// Export pieces whose solution.json says `"feasible": false` (or carries no verdict) too,
    /// flagged in the labels; by default they are skipped and listed in the summary.
    pub include_infeasible: bool,
    /// Pixel pitch of the sensor [m], for SPEED+'s metric `fx`/`fy` in camera.json.
    pub pixel_pitch_m: f64,
    /// Anti-aliasing: `n x n` rays per pixel.
    pub supersampling: u32,
    /// Seed of the procedural mockup shape (used when the facility names no shape model).
    pub shape_seed: u64,
    /// Subdivision level of the procedural shape ([`crate::shape::PROCEDURAL_LEVEL`]).
    pub shape_level: u32,
    /// Export legs whose mockup (`facility.toml` `[mockup]`) is not the mission's body that the
    /// map run's `summary.json` records; refused by default ([`DatasetError::BodyMismatch`]).
    pub allow_body_mismatch: bool,
    /// The notice of an assumed body (the mission names none: `dataset --assume-body`), written
    /// into the summary (`body_assumed`, `body_notice`); `None`: the body is the mission's.
    pub body_assumed: Option<String>,
    /// The scene of the frames (`--scene`): the mockup alone (default) or the whole cell
    /// ([`crate::scene`]). Masks are written for either.
    pub scene: crate::scene::SceneKind,
    /// Drop frames whose `occluded_fraction` exceeds this (`--max-occlusion`, [`masks`]).
    pub max_occlusion: Option<f64>,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            every: 1,
            leds: None,
            render: RenderOptions::default(),
            frames: true,
            dwell_s: 2.0,
            include_infeasible: false,
            pixel_pitch_m: DEFAULT_PIXEL_PITCH_M,
            supersampling: 2,
            shape_seed: 16,
            shape_level: crate::shape::PROCEDURAL_LEVEL,
            allow_body_mismatch: false,
            body_assumed: None,
            scene: crate::scene::SceneKind::Mockup,
            max_occlusion: None,
        }
    }
}

struct LegInput {
    folder: String,
    facility: Facility,
    facility_path: PathBuf,
    solution: SolutionInfo,
    rows: Vec<TrajectoryRow>,
    /// The same folder as a mapped piece: the distance schedule and the exposure factors.
    piece: MappedPiece,
}

/// The exposure of frame `k` of a piece whose target distance from the lamp follows a curve:
/// `(factor, d_k, d_ref)` ([`MappedPiece::exposure`], [`MappedPiece::distance`], `d(x3)`);
/// `None` on a constant-distance piece.
fn frame_exposure(p: &MappedPiece, k: usize) -> Option<(f64, f64, f64)> {
    if !p.distance_moves() {
        return None;
    }
    let x = p.x?;
    Some((p.exposure(k), p.distance(k)?, p.facility.distance_of(x[2])))
}

/// The render settings of a frame: `base` itself at the reference distance; for a frame at
/// twin distance `d` from the lamp on a piece with reference distance `d_ref` and exposure
/// factor `factor`, the lamp's irradiance `(d_ref / d)^2` and the exposure `factor` (each on top
/// of `base`'s own).
pub fn frame_render_options(base: &RenderOptions, d: f64, d_ref: f64, factor: f64) -> RenderOptions {
    RenderOptions {
        irradiance: base.irradiance * (d_ref / d).powi(2),
        exposure: base.exposure * factor,
        ..base.clone()
    }
}

/// The `exposure` section of camera.json: the model and, per piece whose distance follows a
/// curve, `d_ref`, the factors' range and every exported frame's factor.
fn exposure_json(legs: &[serde_json::Value]) -> serde_json::Value {
    serde_json::json!({
        "model": "point-like lamp: the irradiance at the target falls as 1/d^2 with its distance d from the lamp; a frame at d needs exposure_factor = (d / d_ref)^2 times the reference exposure (the one at d_ref) for the reference brightness; d_ref = d(x3), the distance at both ends of the leg; legs not listed keep the reference exposure",
        "units": "lamp distances in metres (facility scale); exposure factors relative to the reference exposure",
        "legs": legs,
    })
}

fn list_legs(map_dir: &Path) -> Result<Vec<(String, PathBuf)>, DatasetError> {
    let legs_dir = map_dir.join("legs");
    let rd = std::fs::read_dir(&legs_dir).map_err(|e| DatasetError::Read {
        path: legs_dir.clone(),
        source: e,
    })?;
    let mut out = Vec::new();
    for e in rd {
        let e = e.map_err(|e| DatasetError::Read {
            path: legs_dir.clone(),
            source: e,
        })?;
        let p = e.path();
        if p.is_dir() && p.join("trajectory.csv").is_file() {
            out.push((e.file_name().to_string_lossy().into_owned(), p));
        }
    }
    out.sort();
    if out.is_empty() {
        return Err(DatasetError::NoLegs { path: legs_dir });
    }
    Ok(out)
}

fn v3a(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Export the dataset of a mapped mission with default options (see [`export_with`]).
pub fn export(map_dir: &Path, out: &Path, every: usize) -> Result<DatasetSummary, DatasetError> {
    export_with(
        map_dir,
        out,
        &ExportOptions {
            every,
            ..ExportOptions::default()
        },
    )
}

/// Export frames, labels, camera calibration, pose list and job files of every leg in
/// `map_dir/legs/` (sorted by folder name) to `out`.
///
/// Poses come from the digital twin — FK of both robots' mapped joints through the camera mount
/// and the mockup plug ([`crate::mapping::payload_poses_on_rail`]) with each leg's resolved `facility.toml`, scale and
/// hemisphere — not from the commanded `cam_*` / `tgt_*` columns; the largest difference between
/// the two is reported per leg. The Sun is the lamp axis `s_F` (collimated). Files of an earlier
/// export into the same folder that this export does not write are left in place.
pub fn export_with(map_dir: &Path, out: &Path, opts: &ExportOptions) -> Result<DatasetSummary, DatasetError> {
    if opts.every == 0 {
        return Err(DatasetError::Every(0));
    }
    // Read and check everything before writing anything.
    let mut legs = Vec::new();
    for (folder, dir) in list_legs(map_dir)? {
        let facility_path = dir.join("facility.toml");
        let facility = Facility::load(&facility_path)?;
        facility.camera.validate().map_err(|e| DatasetError::Camera {
            path: facility_path.clone(),
            source: e,
        })?;
        facility.job.validate().map_err(|e| DatasetError::JobConfig {
            path: facility_path.clone(),
            source: e,
        })?;
        let solution = read_solution(&dir.join("solution.json"), &folder).map_err(PieceError::from)?;
        let rows = read_trajectory(&dir.join("trajectory.csv"))?;
        let piece = crate::products::read_piece(&dir)?;
        if piece.distance_moves() && piece.x.is_none() {
            return Err(DatasetError::Invalid {
                path: dir.join("solution.json"),
                message: "the distance follows a curve but `x` is missing: the exposure factors need d(x3)".into(),
            });
        }
        legs.push(LegInput {
            folder,
            facility,
            facility_path,
            solution,
            rows,
            piece,
        });
    }
    let camera: CameraModel = legs[0].facility.camera.clone();
    for l in &legs[1..] {
        if l.facility.camera != camera {
            return Err(DatasetError::Invalid {
                path: l.facility_path.clone(),
                message: format!(
                    "[camera] differs from the one of leg `{}`: one dataset needs one camera",
                    legs[0].folder
                ),
            });
        }
    }
    let mut stems: Vec<String> = legs.iter().map(|l| file_stem(&l.solution.leg)).collect();
    stems.sort();
    if let Some(w) = stems.windows(2).find(|w| w[0] == w[1]) {
        return Err(DatasetError::Invalid {
            path: map_dir.join("legs"),
            message: format!("two legs share the id `{}`", w[0]),
        });
    }

    // The mission's body against every leg's mockup (a `map` run records it; `map-at` does not).
    let summary_path = map_dir.join("summary.json");
    if summary_path.is_file() && !opts.allow_body_mismatch {
        let s = crate::products::MapSummary::read(map_dir).map_err(DatasetError::Product)?;
        if let Some(b) = s.body.filter(|b| b.mission != crate::products::UNSPECIFIED_BODY) {
            let want = crate::mission::body::TargetBody {
                name: b.mockup.clone(),
                semi_axes: b.semi_axes,
                shape_model: b.shape_model.clone(),
            };
            if let Some(l) = legs.iter().find(|l| !want.matches(&l.facility.mockup)) {
                // Name the shape model where the two differ only by it (same name, same axes).
                let shape = |m: &Option<std::path::PathBuf>| {
                    m.as_ref().map_or_else(
                        || "no shape model".to_string(),
                        |p| format!("shape model {}", p.display()),
                    )
                };
                let model = if l.facility.mockup.shape_model != b.shape_model {
                    (
                        format!(", {}", shape(&l.facility.mockup.shape_model)),
                        format!(", {}", shape(&b.shape_model)),
                    )
                } else {
                    Default::default()
                };
                return Err(DatasetError::BodyMismatch {
                    path: l.facility_path.clone(),
                    message: format!(
                        "the mockup is {} (semi-axes {:?} m{}) but the mission's body is {} (semi-axes {:?} m{}, {})",
                        l.facility.mockup.body,
                        l.facility.mockup.semi_axes,
                        model.0,
                        b.mission,
                        b.semi_axes,
                        model.1,
                        summary_path.display()
                    ),
                });
            }
        }
    }

    // A missing verdict never passes as feasible (issue 30): such pieces are listed apart so
    // that the caller can warn, and skipped like the infeasible ones.
    let missing_verdict: Vec<String> = legs
        .iter()
        .filter(|l| !l.solution.verdict_written)
        .map(|l| l.solution.leg.clone())
        .collect();
    let mut skipped_infeasible = Vec::new();
    if !opts.include_infeasible {
        legs.retain(|l| {
            let keep = l.solution.feasible;
            if !keep {
                skipped_infeasible.push(l.solution.leg.clone());
            }
            keep
        });
    }
    // Shapes, loaded before anything is written (an unreadable OBJ stops the export here).
    let mut shapes: Vec<Shape> = Vec::new();
    let mut shape_desc = String::new();
    for l in &legs {
        let a = l.facility.mockup.semi_axes;
        let semi = [
            a[0] * l.solution.scale,
            a[1] * l.solution.scale,
            a[2] * l.solution.scale,
        ];
        let same = shapes.last().filter(|_| {
            let p = &legs[shapes.len() - 1];
            p.solution.scale == l.solution.scale && p.facility.mockup == l.facility.mockup
        });
        let shape = match (same, &l.facility.mockup.shape_model) {
            (Some(s), _) => s.clone(),
            (None, Some(path)) => {
                shape_desc = format!("OBJ shape model {}", path.display());
                Shape::from_obj(path, semi).map_err(|e| DatasetError::Invalid {
                    path: l.facility_path.clone(),
                    message: format!("[mockup] shape_model: {e}"),
                })?
            }
            (None, None) => {
                shape_desc = format!(
                    "procedural cratered shape on the semi-axes (seed {}, level {})",
                    opts.shape_seed, opts.shape_level
                );
                if opts.frames {
                    Shape::procedural(semi, opts.shape_seed, opts.shape_level)
                } else {
                    Shape::Ellipsoid(semi)
                }
            }
        };
        shapes.push(shape);
    }

    for sub in ["frames", "labels", "jobs"] {
        create_dir_all(&out.join(sub))?;
    }
    let rays = if opts.frames {
        write_classes(out)?;
        Some(crate::scene::SceneRays::new(&camera, opts.supersampling))
    } else {
        None
    };
    // Frames over the occlusion threshold (flagged) and over --max-occlusion (dropped).
    let (mut flagged_occluded, mut dropped_occluded) = (Vec::new(), Vec::new());
    let mut max_occluded = 0.0f64;
    let total: usize = legs.iter().map(|l| l.rows.len().div_ceil(opts.every)).sum();
    let pb = crate::progress::bar(total as u64, "dataset".into(), "frames");
    let mut all_labels = Vec::new();
    let mut pose_rows: Vec<Vec<String>> = Vec::new();
    let mut leg_summaries = Vec::new();
    let mut any_placeholder = false;
    // The exposure columns, section and notes appear only when some piece's distance moves.
    let any_moves = legs.iter().any(|l| l.piece.distance_moves());
    let mut exposure_legs = Vec::new();

    for (leg, shape) in legs.iter().zip(&shapes) {
        let fac = &leg.facility;
        let sol = &leg.solution;
        let stem = file_stem(&sol.leg);
        let s_f = fac.lamp_axis();
        let a = fac.mockup.semi_axes;
        let semi = [a[0] * sol.scale, a[1] * sol.scale, a[2] * sol.scale];
        let leds = opts
            .leds
            .clone()
            .unwrap_or_else(|| LedSpec::pattern_on(shape, &LedSpec::default_pattern(semi), 0.01 * semi[2]));

        let twin: Vec<(Pose, Pose)> = leg
            .rows
            .iter()
            // Robot 1's base at the row's rail position (it moves when the rail follows a curve).
            .map(|r| payload_poses_on_rail(fac, sol.scale, sol.hemisphere, &r.q1(), &r.q2(), r.rail))
            .collect();
        let (mut dpc, mut dac, mut dpt, mut dat) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (r, (c, t)) in leg.rows.iter().zip(&twin) {
            let (rc, rt) = (r.camera(), r.target());
            dpc = dpc.max((c.p - rc.p).norm());
            dac = dac.max(angle_between(&c.r, &rc.r));
            dpt = dpt.max((t.p - rt.p).norm());
            dat = dat.max(angle_between(&t.r, &rt.r));
        }

        let mut q1s = Vec::new();
        let mut q2s = Vec::new();
        let mut violations = Vec::new();
        let mut max_pe: Option<f64> = Some(0.0);
        let (mut min_leds, mut max_leds) = (usize::MAX, 0usize);
        let mut n_frames = 0;
        let piece = &leg.piece;
        let mut leg_exposure: Option<LegExposure> = None;
        let mut exposure_frames = Vec::new();
        for (k, (row, (cam, tgt))) in leg.rows.iter().zip(&twin).enumerate().step_by(opts.every) {
            let name = format!("{stem}_{k:05}");
            let exposure = frame_exposure(piece, k);
            // A moving distance: the lamp's irradiance at the twin's target centre, and the
            // factor's exposure (a constant distance renders with `opts.render` as it is).
            let mut frame_render = None;
            if let Some((factor, d_k, d_ref)) = exposure {
                let d = (fac.lamp_position() - tgt.p).norm();
                let e = leg_exposure.get_or_insert(LegExposure {
                    lamp_distance_ref_m: d_ref,
                    exposure_factor_min: factor,
                    exposure_factor_max: factor,
                    max_lamp_distance_diff_m: 0.0,
                });
                e.exposure_factor_min = e.exposure_factor_min.min(factor);
                e.exposure_factor_max = e.exposure_factor_max.max(factor);
                e.max_lamp_distance_diff_m = e.max_lamp_distance_diff_m.max((d - d_k).abs());
                exposure_frames.push(serde_json::json!({
                    "filename": format!("{name}.png"),
                    "sample": k,
                    "lamp_distance_m": d_k,
                    "exposure_factor": factor,
                }));
                frame_render = Some(frame_render_options(&opts.render, d, d_ref, factor));
            }
            let mut image = None;
            let obs: Observation = if let Some(rays) = &rays {
                let render = frame_render.as_ref().unwrap_or(&opts.render);
                // Frame and masks of the scene (the mockup alone unless --scene full).
                let scene = crate::scene::Scene::build(opts.scene, fac, sol.scale, sol.hemisphere, &row.q2(), tgt);
                let threshold = fac.images.occlusion_threshold;
                match masks::frame_images(
                    out,
                    &name,
                    rays,
                    render,
                    cam,
                    tgt,
                    shape,
                    &s_f,
                    &leds,
                    &scene,
                    threshold,
                    opts.max_occlusion,
                )? {
                    masks::FrameImages::Written(obs, il) => {
                        max_occluded = max_occluded.max(il.occluded_fraction);
                        if il.occlusion_flagged {
                            flagged_occluded.push(name.clone());
                        }
                        image = Some(il);
                        *obs
                    }
                    masks::FrameImages::Dropped(il) => {
                        max_occluded = max_occluded.max(il.occluded_fraction);
                        dropped_occluded.push(name.clone());
                        pb.inc(1);
                        continue;
                    }
                }
            } else {
                observe_shape(&camera, cam, tgt, shape, &leds)
            };
            max_pe = match (max_pe, obs.pointing_error_px) {
                (Some(m), Some(e)) => Some(m.max(e)),
                _ => None,
            };
            let nv = obs.leds.iter().filter(|l| l.visible).count();
            min_leds = min_leds.min(nv);
            max_leds = max_leds.max(nv);

            let c_t = cam.inverse().compose(tgt);
            let r_c = c_t.p;
            let sun_c = cam.r.transpose() * s_f;
            let los = (cam.p - tgt.p).normalize();
            let phase = los.cross(&s_f).norm().atan2(los.dot(&s_f)).to_degrees();
            for (robot, q) in [(Robot::Camera, &row.q1()), (Robot::Mockup, &row.q2())] {
                for (j, spec) in GP12.joints.iter().enumerate() {
                    if q[j] < spec.lower || q[j] > spec.upper {
                        violations.push(format!(
                            "sample {k} robot {} joint {}: {:.4} deg outside [{:.4}, {:.4}] deg",
                            robot.number(),
                            j + 1,
                            q[j].to_degrees(),
                            spec.lower.to_degrees(),
                            spec.upper.to_degrees()
                        ));
                    }
                }
            }
            let label = FrameLabel {
                filename: format!("{name}.png"),
                q_vbs2tango_true: quat_wxyz(&matrix_to_quat(&c_t.r)),
                r_vo2to_vbs_true: v3a(&r_c),
                r_vo2to_vbs_mission: v3a(&(r_c / sol.scale)),
                leg: sol.leg.clone(),
                feasible: sol.feasible,
                sample: k,
                t_mission: row.t_mission,
                t_facility: row.t_facility,
                sun_dir_cam: v3a(&sun_c),
                phase_deg: phase,
                phase_deg_mission: row.phase_deg,
                joints_robot1: row.q1(),
                joints_robot2: row.q2(),
                camera_position_facility: v3a(&cam.p),
                camera_quaternion_facility: quat_wxyz(&matrix_to_quat(&cam.r)),
                target_position_facility: v3a(&tgt.p),
                target_quaternion_facility: quat_wxyz(&matrix_to_quat(&tgt.r)),
                length_scale: sol.scale,
                lamp_position_facility: fac.lamp.position,
                lamp_axis_facility: fac.lamp_axis().into(),
                rail_position: fac.rail.position,
                exposure_factor: exposure.map(|e| e.0),
                lamp_distance_m: exposure.map(|e| e.1),
                lamp_distance_ref_m: exposure.map(|e| e.2),
                centre_px: obs.centre_px,
                pointing_error_px: obs.pointing_error_px,
                leds: obs
                    .leds
                    .iter()
                    .map(|l| LedLabel {
                        index: l.index,
                        px: l.pixel,
                        visible: l.visible,
                    })
                    .collect(),
                image,
            };
            write_json(&out.join("labels").join(format!("{name}.json")), &label)?;
            let mut pr = vec![
                label.filename.clone(),
                sol.leg.clone(),
                k.to_string(),
                fmt_f64(row.t_mission),
                fmt_f64(row.t_facility),
            ];
            pr.extend(row.q1().iter().chain(&row.q2()).map(|q| fmt_f64(q.to_degrees())));
            pr.extend(
                label
                    .camera_position_facility
                    .iter()
                    .chain(&label.camera_quaternion_facility)
                    .map(|v| fmt_f64(*v)),
            );
            pr.extend(
                label
                    .target_position_facility
                    .iter()
                    .chain(&label.target_quaternion_facility)
                    .map(|v| fmt_f64(*v)),
            );
            if any_moves {
                let (d, factor) = match exposure {
                    Some((factor, d_k, _)) => (Some(d_k), factor),
                    None => (piece.distance(k), 1.0),
                };
                pr.push(d.map(fmt_f64).unwrap_or_default());
                pr.push(fmt_f64(factor));
            }
            pose_rows.push(pr);
            all_labels.push(label);
            q1s.push(row.q1());
            q2s.push(row.q2());
            n_frames += 1;
            pb.inc(1);
        }

        // The one pulse setting: the facility's [controller] table (placeholders marked).
        let (calibration, placeholder) =
            crate::robot::pulses::check(fac.controller.as_ref(), true).map_err(|e| DatasetError::Invalid {
                path: leg.facility_path.clone(),
                message: e.to_string(),
            })?;
        any_placeholder |= placeholder.is_some();
        let mut jobs = [String::new(), String::new()];
        for (i, qs) in [&q1s, &q2s].into_iter().enumerate() {
            let robot = Robot::BOTH[i];
            let mut comments = vec![
                format!("LEG {} ROBOT {}", sol.leg, robot.number()),
                format!("{} POSES, EVERY {}", qs.len(), opts.every),
                format!("FRAMES {stem}_NNNNN (K=SAMPLE)"),
            ];
            if robot == Robot::Camera {
                comments.push(format!("RAIL AT {:.4} M (NOT IN JOB)", fac.rail.position));
                comments.push("CARRIES THE CAMERA".into());
                if let Some(e) = &leg_exposure {
                    comments.push(format!(
                        "EXPOSURE X {:.3} TO {:.3}",
                        e.exposure_factor_min, e.exposure_factor_max
                    ));
                    comments.push("PER FRAME: POSES.CSV".into());
                }
            } else {
                comments.push("CARRIES THE MOCKUP".into());
                comments.push(format!(
                    "PLUG ON {} POLE",
                    match sol.hemisphere {
                        Hemisphere::North => "SOUTH",
                        Hemisphere::South => "NORTH",
                    }
                ));
            }
            let pulses = JobPulses {
                calibration: &calibration,
                robot,
                placeholder: placeholder.as_deref(),
            };
            let text = job_file(
                &job_name(&sol.leg, robot),
                qs,
                &fac.job,
                &pulses,
                opts.dwell_s,
                &comments,
            )
            .map_err(|e| DatasetError::Job {
                path: leg.facility_path.clone(),
                source: e,
            })?;
            let rel = format!("jobs/{stem}_R{}.JBI", robot.number());
            write_atomic(&out.join(&rel), text.as_bytes())?;
            jobs[i] = rel;
        }

        leg_summaries.push(LegSummary {
            leg: sol.leg.clone(),
            folder: leg.folder.clone(),
            samples: leg.rows.len(),
            frames: n_frames,
            scale: sol.scale,
            hemisphere: sol.hemisphere,
            x: sol.x,
            camera_position_diff_m: dpc,
            camera_attitude_diff_rad: dac,
            target_position_diff_m: dpt,
            target_attitude_diff_rad: dat,
            max_pointing_error_px: max_pe,
            min_visible_leds: if n_frames == 0 { 0 } else { min_leds },
            max_visible_leds: max_leds,
            joint_limit_violations: violations,
            jobs,
            exposure: leg_exposure.clone(),
        });
        if let Some(e) = leg_exposure {
            exposure_legs.push(serde_json::json!({
                "leg": sol.leg,
                "lamp_distance_ref_m": e.lamp_distance_ref_m,
                "exposure_factor_min": e.exposure_factor_min,
                "exposure_factor_max": e.exposure_factor_max,
                "frames": exposure_frames,
            }));
        }
    }

    let mut camera_file = camera_json(&camera, opts.pixel_pitch_m);
    if any_moves {
        camera_file["exposure"] = exposure_json(&exposure_legs);
    }
    write_json(&out.join("camera.json"), &camera_file)?;
    pb.finish_and_clear();
    write_json(&out.join("labels.json"), &all_labels)?;
    let mut header: Vec<String> = ["frame", "leg", "k", "t_mission", "t_facility"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for r in 1..=2 {
        for j in ["s", "l", "u", "r", "b", "t"] {
            header.push(format!("r{r}_{j}_deg"));
        }
    }
    for p in ["cam", "tgt"] {
        for s in ["x", "y", "z", "qw", "qx", "qy", "qz"] {
            header.push(format!("{p}_{s}"));
        }
    }
    if any_moves {
        header.push("lamp_distance_m".into());
        header.push("exposure_factor".into());
    }
    let header_ref: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_csv(&out.join("poses.csv"), &header_ref, pose_rows)?;

    let fold = |f: fn(&LegSummary) -> f64| leg_summaries.iter().map(f).fold(0.0, f64::max);
    let summary = DatasetSummary {
        warning: if any_placeholder {
            PLACEHOLDER_WARNING.into()
        } else {
            String::new()
        },
        every: opts.every,
        frames: all_labels.len(),
        image_size: [camera.width, camera.height],
        max_position_diff_m: fold(|l| l.camera_position_diff_m.max(l.target_position_diff_m)),
        max_attitude_diff_rad: fold(|l| l.camera_attitude_diff_rad.max(l.target_attitude_diff_rad)),
        max_pointing_error_px: leg_summaries
            .iter()
            .try_fold(0.0f64, |m, l| l.max_pointing_error_px.map(|e| m.max(e))),
        joint_limit_violations: leg_summaries.iter().map(|l| l.joint_limit_violations.len()).sum(),
        undistort_failures: rays.as_ref().map(|r| r.rays.failures).unwrap_or(0),
        lighting: format!(
            "collimated lamp along s_F (lamp axis), {:?} photometry, self-shadowing {}, {}x{} rays per pixel, no ambient unless configured, {}{}",
            opts.render.photometry,
            if opts.render.shadows { "on" } else { "off" },
            opts.supersampling.max(1),
            opts.supersampling.max(1),
            match opts.scene {
                crate::scene::SceneKind::Mockup => "black background, no shadows from the robots",
                crate::scene::SceneKind::Full => "the whole cell (robot 2's links, the plug, the cage and the lamp, crate::scene), shadows of robot 2's links and the plug",
            },
            if any_moves {
                "; on legs whose lamp distance d follows a curve the lamp's irradiance falls as (d_ref/d)^2 and each frame's exposure factor (d/d_ref)^2 compensates it (camera.json exposure)"
            } else {
                ""
            }
        ),
        shape: shape_desc,
        include_infeasible: opts.include_infeasible,
        skipped_infeasible,
        missing_verdict,
        body_assumed: opts.body_assumed.is_some(),
        body_notice: opts.body_assumed.clone(),
        legs: leg_summaries,
        images: rays.as_ref().map(|_| ImagesSummary {
            scene: opts.scene,
            masks: "masks/<frame>.png, masks/classes.json".into(),
            max_occlusion: opts.max_occlusion,
            flagged_occluded,
            dropped_occluded,
            max_occluded_fraction: max_occluded,
        }),
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A piece of `n` samples 0.5 s apart at x3 = 0.6, with `curves`.
    fn piece(n: usize, curves: Option<crate::curves::Curves>) -> MappedPiece {
        let facility = Facility::default();
        MappedPiece {
            leg: "1".into(),
            dir: PathBuf::new(),
            rail: facility.rail.position,
            facility,
            scale: 1e-3,
            hemisphere: Hemisphere::North,
            t_facility: (0..n).map(|k| 0.5 * k as f64).collect(),
            q: [vec![[0.0; 6]; n], vec![[0.0; 6]; n]],
            dq: [vec![[0.0; 6]; n], vec![[0.0; 6]; n]],
            g_max: None,
            x: Some([0.1, 0.0, 0.6]),
            curves,
        }
    }

    #[test]
    fn only_a_moving_distance_has_an_exposure() {
        let lines = piece(5, None);
        let rotation = piece(
            5,
            Some(crate::curves::Curves {
                duration: 2.0,
                rotation: vec![0.2],
                ..Default::default()
            }),
        );
        for p in [&lines, &rotation] {
            assert!((0..5).all(|k| frame_exposure(p, k).is_none()));
        }
        let moving = piece(
            5,
            Some(crate::curves::Curves {
                duration: 2.0,
                distance: vec![0.2, -0.1],
                ..Default::default()
            }),
        );
        let d_ref = moving.facility.distance_of(0.6);
        for k in 0..5 {
            let (f, d, r) = frame_exposure(&moving, k).unwrap();
            assert_eq!((f, Some(d), r), (moving.exposure(k), moving.distance(k), d_ref));
            assert!((f - (d / d_ref).powi(2)).abs() < 1e-15);
        }
        assert_eq!(frame_exposure(&moving, 0).unwrap().0, 1.0);
        assert!((frame_exposure(&moving, 4).unwrap().0 - 1.0).abs() < 1e-15);
        assert!(frame_exposure(&moving, 1).unwrap().0 > 1.05);
    }

    #[test]
    fn frame_render_options_carry_the_falloff_and_the_factor() {
        let base = RenderOptions::default();
        let o = frame_render_options(&base, 2.0, 1.6, crate::curves::exposure_factor(2.0, 1.6));
        assert!((o.irradiance - 0.64).abs() < 1e-15 && (o.exposure - 1.5625).abs() < 1e-15);
        assert!((o.irradiance * o.exposure - 1.0).abs() < 1e-15);
        assert_eq!(
            RenderOptions {
                irradiance: 1.0,
                exposure: 1.0,
                ..o
            },
            base
        );
        // On top of the export's own settings.
        let dim = RenderOptions {
            exposure: 0.5,
            ..base.clone()
        };
        assert!((frame_render_options(&dim, 2.0, 1.6, 1.5625).exposure - 0.78125).abs() < 1e-15);
    }
}
