//! The export of a mapped folder ([`export_with`]) as four phases on one state ([`Export`]):
//! load (every leg's files, each checked as it is read), check (what the legs must agree on,
//! the mission's body, the verdicts), render (per leg its frames, masks, labels and job files)
//! and write (`camera.json`, `labels.json`, `poses.csv`, `summary.json`).
//!
//! Nothing is written before load and check have passed; an error later leaves what was written
//! so far (the same files, in the same order, as before the phases were split). Units and frames
//! are those of [`super`]: metres and radians in the labels, degrees in `poses.csv` and the
//! jobs, poses in the facility frame F from the digital twin.

use super::load::LegInput;
use super::{
    camera_json, DatasetError, DatasetSummary, ExportOptions, FrameLabel, ImagesSummary, LegSummary,
    PLACEHOLDER_WARNING,
};
use crate::camera::{CameraModel, Shape};
use crate::io::{write_csv, write_json};
use crate::scene::{SceneKind, SceneRays};
use std::path::Path;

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
    let mut export = Export::load(map_dir, out, opts)?;
    export.check()?;
    export.load_shapes()?;
    export.render()?;
    export.write()
}

/// The state of one export between its phases ([`Export::load`], [`Export::check`],
/// [`Export::load_shapes`], [`Export::render`], [`Export::write`]).
pub(super) struct Export<'a> {
    pub(super) map_dir: &'a Path,
    pub(super) out: &'a Path,
    pub(super) opts: &'a ExportOptions,
    /// The legs, sorted by folder (load); the infeasible ones dropped unless
    /// `opts.include_infeasible` (check).
    pub(super) legs: Vec<LegInput>,
    /// The first leg's camera, which every leg must share (check).
    pub(super) camera: CameraModel,
    /// Pieces whose solution.json carries no verdict (check).
    pub(super) missing_verdict: Vec<String>,
    /// Pieces skipped as infeasible (check).
    pub(super) skipped_infeasible: Vec<String>,
    /// Each leg's mockup shape (in T, [m] at facility scale) and the summary's description of
    /// the last one loaded (load_shapes).
    pub(super) shapes: Vec<Shape>,
    pub(super) shape_desc: String,
    /// The camera's sub-pixel, pixel-centre and tile rays when frames are rendered (render).
    pub(super) rays: Option<SceneRays>,
    /// Whether some leg's lamp distance follows a curve: the exposure columns and sections
    /// appear only then (render).
    pub(super) any_moves: bool,
    /// What the frames add up to (render).
    pub(super) frames: Collected,
    pub(super) progress: Option<indicatif::ProgressBar>,
}

/// What the render phase collects over every leg, for the write phase.
#[derive(Default)]
pub(super) struct Collected {
    /// Every frame's label, in export order.
    pub(super) labels: Vec<FrameLabel>,
    /// Every frame's line of `poses.csv`.
    pub(super) pose_rows: Vec<Vec<String>>,
    pub(super) legs: Vec<LegSummary>,
    /// Some leg's job carries placeholder pulses.
    pub(super) any_placeholder: bool,
    /// The `exposure.legs` entries of camera.json.
    pub(super) exposure_legs: Vec<serde_json::Value>,
    /// Frames over the occlusion threshold (flagged) and over --max-occlusion (dropped).
    pub(super) flagged_occluded: Vec<String>,
    pub(super) dropped_occluded: Vec<String>,
    /// Largest `occluded_fraction` of the frames rendered (dropped ones included).
    pub(super) max_occluded: f64,
}

/// The header of `poses.csv`: frame, leg, sample, times, both robots' joints [deg], the camera
/// and target poses in F (position [m], quaternion wxyz) and, when some leg's lamp distance
/// moves, the distance [m] and the exposure factor.
fn poses_header(any_moves: bool) -> Vec<String> {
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
    header
}

/// The summary's `lighting` sentence.
fn lighting(opts: &ExportOptions, any_moves: bool) -> String {
    format!(
        "collimated lamp along s_F (lamp axis), {:?} photometry, self-shadowing {}, {}x{} rays per pixel, no ambient unless configured, {}{}",
        opts.render.photometry,
        if opts.render.shadows { "on" } else { "off" },
        opts.supersampling.max(1),
        opts.supersampling.max(1),
        match opts.scene {
            SceneKind::Mockup => "black background, no shadows from the robots",
            SceneKind::Full => "the whole cell (robot 2's links, the plug, the cage and the lamp, crate::scene), shadows of robot 2's links and the plug",
        },
        if any_moves {
            "; on legs whose lamp distance d follows a curve the lamp's irradiance falls as (d_ref/d)^2 and each frame's exposure factor (d/d_ref)^2 compensates it (camera.json exposure)"
        } else {
            ""
        }
    )
}

impl Export<'_> {
    /// Write phase: `camera.json` (with the exposure section when some distance moves),
    /// `labels.json`, `poses.csv` and `summary.json`, and return the summary.
    fn write(self) -> Result<DatasetSummary, DatasetError> {
        let (out, opts) = (self.out, self.opts);
        let mut camera_file = camera_json(&self.camera, opts.pixel_pitch_m);
        if self.any_moves {
            camera_file["exposure"] = super::render::exposure_json(&self.frames.exposure_legs);
        }
        write_json(&out.join("camera.json"), &camera_file)?;
        if let Some(pb) = &self.progress {
            pb.finish_and_clear();
        }
        let frames = self.frames;
        write_json(&out.join("labels.json"), &frames.labels)?;
        let header = poses_header(self.any_moves);
        let header_ref: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
        write_csv(&out.join("poses.csv"), &header_ref, frames.pose_rows)?;

        let leg_summaries = frames.legs;
        let fold = |f: fn(&LegSummary) -> f64| leg_summaries.iter().map(f).fold(0.0, f64::max);
        let summary = DatasetSummary {
            warning: if frames.any_placeholder {
                PLACEHOLDER_WARNING.into()
            } else {
                String::new()
            },
            every: opts.every,
            frames: frames.labels.len(),
            image_size: [self.camera.width, self.camera.height],
            max_position_diff_m: fold(|l| l.camera_position_diff_m.max(l.target_position_diff_m)),
            max_attitude_diff_rad: fold(|l| l.camera_attitude_diff_rad.max(l.target_attitude_diff_rad)),
            max_pointing_error_px: leg_summaries
                .iter()
                .try_fold(0.0f64, |m, l| l.max_pointing_error_px.map(|e| m.max(e))),
            joint_limit_violations: leg_summaries.iter().map(|l| l.joint_limit_violations.len()).sum(),
            undistort_failures: self.rays.as_ref().map(|r| r.rays.failures).unwrap_or(0),
            lighting: lighting(opts, self.any_moves),
            shape: self.shape_desc,
            include_infeasible: opts.include_infeasible,
            skipped_infeasible: self.skipped_infeasible,
            missing_verdict: self.missing_verdict,
            body_assumed: opts.body_assumed.is_some(),
            body_notice: opts.body_assumed.clone(),
            legs: leg_summaries,
            images: self.rays.as_ref().map(|_| ImagesSummary {
                scene: opts.scene,
                masks: "masks/<frame>.png, masks/classes.json".into(),
                max_occlusion: opts.max_occlusion,
                flagged_occluded: frames.flagged_occluded,
                dropped_occluded: frames.dropped_occluded,
                max_occluded_fraction: frames.max_occluded,
            }),
        };
        write_json(&out.join("summary.json"), &summary)?;
        Ok(summary)
    }
}
