//! The masks of the dataset's frames (docs/method.md §15, [`crate::scene`]): `masks/<frame>.png` (8-bit
//! class indices, pixel-aligned with `frames/<frame>.png` through the same camera model and
//! distortion), `masks/classes.json`, and per frame in its label the asteroid's visible pixel
//! count, its bounding box and the fraction of its silhouette hidden by the plug, the dots or the
//! arm ([`ImageLabel`]).
//!
//! A frame whose `occluded_fraction` exceeds the leg's facility threshold
//! (`[images] occlusion_threshold`, default 0.1) is flagged (`occlusion_flagged` in its label,
//! listed in the summary); with `--max-occlusion F` a frame above `F` is dropped: no frame, mask,
//! label, `poses.csv` line or job position is written for it, and the summary lists it.

use super::DatasetError;
use crate::camera::{Frame, Observation};
use crate::io::{create_dir_all, write_atomic, write_json, IoError};
use crate::scene::{classes_json, FrameMasks, MaskStats, OccludedBy, SceneKind};
use std::path::Path;

/// What a frame's masks say, in its label (flattened into the label's keys).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImageLabel {
    /// The scene of the frame: `mockup` (the mockup and its dots) or `full`.
    pub scene: SceneKind,
    /// The frame's mask file (in `masks/`).
    pub mask: String,
    /// Pixels of class `asteroid`.
    pub asteroid_visible_px: usize,
    /// Pixels whose centre ray meets the mockup, hidden or not.
    pub asteroid_silhouette_px: usize,
    /// `[u_min, v_min, u_max, v_max]` of the asteroid pixels [px, inclusive], `null` when none.
    pub asteroid_bbox: Option<[u32; 4]>,
    /// Fraction of the silhouette hidden by something in front of it (plug, dots, arm).
    pub occluded_fraction: f64,
    /// `occluded_fraction` above the facility's `[images] occlusion_threshold`.
    pub occlusion_flagged: bool,
    /// Silhouette pixels hidden per class.
    pub occluded_by: OccludedBy,
    /// Asteroid pixels in the shadow of the arm or the plug (lit by the lamp otherwise).
    pub asteroid_part_shadow_px: usize,
}

impl ImageLabel {
    /// The label of masks with statistics `st` at occlusion threshold `threshold`.
    pub fn new(scene: SceneKind, mask: String, st: &MaskStats, threshold: f64) -> ImageLabel {
        ImageLabel {
            scene,
            mask,
            asteroid_visible_px: st.asteroid_visible_px,
            asteroid_silhouette_px: st.asteroid_silhouette_px,
            asteroid_bbox: st.asteroid_bbox,
            occluded_fraction: st.occluded_fraction,
            occlusion_flagged: st.occluded_fraction > threshold,
            occluded_by: st.occluded_by,
            asteroid_part_shadow_px: st.asteroid_part_shadow_px,
        }
    }
}

/// The images part of `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ImagesSummary {
    pub scene: SceneKind,
    /// `masks/<frame>.png` and `masks/classes.json`.
    pub masks: String,
    /// `--max-occlusion` (frames above it dropped), if given.
    pub max_occlusion: Option<f64>,
    /// Frames above their leg's `[images] occlusion_threshold` (exported, flagged).
    pub flagged_occluded: Vec<String>,
    /// Frames above `--max-occlusion` (not exported).
    pub dropped_occluded: Vec<String>,
    /// Largest `occluded_fraction` over the frames rendered (dropped ones included).
    pub max_occluded_fraction: f64,
}

/// One frame's images as the export takes them.
pub(super) enum FrameImages {
    /// Frame and mask written: the observation and the label's image part.
    Written(Box<Observation>, ImageLabel),
    /// Above `--max-occlusion`: nothing written.
    Dropped(ImageLabel),
}

/// Write frame `name` (`f`, rendered with its masks `m` of a scene of kind `kind`) as
/// `frames/<name>.png` and `masks/<name>.png` under `out`, unless its `occluded_fraction` is
/// above `max_occlusion`; `threshold` is the leg's `[images] occlusion_threshold`.
pub(super) fn frame_images(
    out: &Path,
    name: &str,
    f: Frame,
    m: &FrameMasks,
    kind: SceneKind,
    threshold: f64,
    max_occlusion: Option<f64>,
) -> Result<FrameImages, DatasetError> {
    let st = m.stats();
    let label = ImageLabel::new(kind, format!("{name}.png"), &st, threshold);
    if max_occlusion.is_some_and(|x| st.occluded_fraction > x) {
        return Ok(FrameImages::Dropped(label));
    }
    f.write_png(&out.join("frames").join(format!("{name}.png")))?;
    write_mask_png(&out.join("masks").join(format!("{name}.png")), m)?;
    Ok(FrameImages::Written(
        Box::new(Observation {
            centre_px: f.centre_px,
            pointing_error_px: f.pointing_error_px,
            boresight_angle: f.boresight_angle,
            leds: f.leds,
        }),
        label,
    ))
}

/// Write a mask as 8-bit class indices, atomically.
pub fn write_mask_png(path: &Path, m: &FrameMasks) -> Result<(), IoError> {
    let bytes = m
        .png_bytes()
        .map_err(|e| IoError::new(path, std::io::Error::other(e)))?;
    write_atomic(path, &bytes)
}

/// Write `masks/classes.json` under `out`.
pub fn write_classes(out: &Path) -> Result<(), IoError> {
    create_dir_all(&out.join("masks"))?;
    write_json(&out.join("masks").join("classes.json"), &classes_json())
}
