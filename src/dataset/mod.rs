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
//! Exposure (docs/method.md §13, Light). When a piece's target distance from the lamp follows a curve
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

use crate::camera::{CameraModel, LedSpec, RenderOptions};
use crate::facility::FacilityError;
pub use crate::facility::{JobConfig, JobConfigError};
use crate::io::IoError;
use crate::kinematics::Joints;
use crate::products::PieceError;
use crate::robot::inform::{job_name_with_suffix, JobWriter};
use crate::roles::{Hemisphere, Robot};
use std::path::{Path, PathBuf};

mod export;
mod labels;
mod load;
mod masks;
mod render;
pub use export::export_with;
pub use labels::*;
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
    /// The facility's roles: the calibration's tables are by lab number.
    pub roles: crate::roles::Roles,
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

/// INFORM job name for a leg and lab robot `number` (1 or 2, [`crate::roles::Roles::number`]):
/// `LEG<id>_R<i>`, upper case, characters other than letters and digits replaced by `_`, at
/// most 32 characters (the controller's limit).
pub fn job_name(leg: &str, number: u8) -> String {
    job_name_with_suffix(leg, &format!("_R{number}"))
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
        l.position(n, &pulses.calibration.pulses(pulses.roles, pulses.robot, q))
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

#[cfg(test)]
mod tests {
    use super::render::frame_exposure;
    use super::*;
    use crate::facility::Facility;
    use crate::products::MappedPiece;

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
