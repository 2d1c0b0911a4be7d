//! `raffaello clean`: the lab's photos cleaned of the plug, the landmark dots, the arm, the cage
//! and the lamp, with their masks and relabelled labels (docs/method.md §15).
//!
//! Input: a mapped piece (`MAPDIR/legs/ID/`), the recording that `relabel` reads (joint states at
//! the camera triggers, [`crate::relabel`]), a folder of the lab's photos named by frame
//! (`<leg>_<k:05>.png`, `k` the sample, as the dataset names its frames; 8 or 16-bit PNG, grey
//! or RGB, an alpha channel is dropped) and the dataset of the same map (its `camera.json`, the
//! lab camera's calibration, and its `labels/<frame>.json`). Output (every file written
//! atomically into a staging folder that is renamed into place when every photo is done):
//!
//! - `masks/<frame>.png`, `masks/classes.json`: the classes of the whole scene at the recorded
//!   joints ([`crate::scene`], FK of the recorded state through the piece's mounts,
//!   [`crate::relabel::frame_poses`]);
//! - `removal/<frame>.png`: the removal mask, 8-bit: 0 kept, [`REMOVAL_INPAINTED`] (128)
//!   removed and inpainted, [`REMOVAL_BLACK`] (255) removed and set to black;
//! - `cleaned/<frame>.png`: the cleaned photo;
//! - `labels/<frame>.json`, `labels.json`: the dataset's label relabelled from the recording
//!   ([`crate::relabel::relabel`]), its LED entries recomputed at the recorded poses (a dot
//!   behind the arm is not visible), with the masks' numbers ([`crate::dataset::ImageLabel`]:
//!   `occluded_fraction` and the flag of `[images] occlusion_threshold`);
//! - `summary.json`: per photo the removed, blackened and inpainted pixel counts.
//!
//! Removal. A pixel is lab equipment when one of its rays (its sub-pixel rays and its centre ray,
//! [`crate::scene::FrameMasks::flags`]) first meets the plug, the arm or the lamp (`O`), the
//! cage (`C`) or a landmark dot (`D`). `O` and `D` are grown by the facility's
//! `[images] removal_margin_px` (Euclidean, [`crate::inpaint::dilate`]), which covers the
//! camera's calibration and the trigger timing; the cage is not grown (it lies behind the
//! asteroid everywhere: growing it would cut a ring off the asteroid's limb, and the pixels of a
//! cage that was not where the masks say are black curtain beside black space). The removal mask
//! is `grow(O) ∪ C ∪ grow(D)`; a limb pixel one of whose rays meets the cage is in `C` (its
//! grey mixes the asteroid with the cage).
//! Cleaning: outside the removal mask the photo is kept as it is; pixels of `grow(D)` outside
//! `grow(O) ∪ C` whose surface (the first surface without the dots) is the asteroid are inpainted
//! from the surrounding asteroid pixels by harmonic inpainting ([`crate::inpaint`]: Dirichlet on
//! the photo's kept asteroid pixels, Neumann towards everything else); every other removed pixel
//! becomes the background of space, black. The asteroid hidden behind the plug or the arm cannot
//! be recovered: `occluded_fraction` says how much of its silhouette was hidden.
//!
//! Refused, naming the file, before anything is rendered: a `camera.json` (the dataset's, or one
//! in the photo folder) whose image size, `cameraMatrix` or `distCoeffs` differ from the piece's
//! camera; a photo whose size differs from it, that is not a PNG or not named by a frame of the
//! piece; a frame with no recorded joint state; a recorded joint outside its limits (the GP12's
//! joint limits, the rail's `[0, travel]`; file, line and joint named); a frame without its
//! dataset label. The masks are as good as the mockup's shape model: the dataset's (the
//! facility's OBJ, or the procedural shape of the dataset's defaults).

use crate::camera::{CameraModel, LedSpec, RenderOptions};
use crate::dataset::{file_stem, write_classes, write_mask_png, ExportOptions, FrameLabel, ImageLabel, LedLabel};
use crate::inpaint::{dilate, harmonic_fill};
use crate::io::{create_dir_all, write_atomic, write_json, IoError};
use crate::products::{read_piece, MappedPiece, PieceError, ProductError};
use crate::raster::{scene_masks, View};
use crate::relabel::{frame_poses, match_samples, read_recording, relabel, RecordedState, RelabelError};
use crate::robot::poly::robot_joint_names;
use crate::roles::Robot;
use crate::scene::{Class, FrameMasks, Scene, SceneKind, SceneRays};
use std::path::{Path, PathBuf};

/// Value of a removed, inpainted pixel in `removal/<frame>.png`.
pub const REMOVAL_INPAINTED: u8 = 128;
/// Value of a removed pixel set to black in `removal/<frame>.png`.
pub const REMOVAL_BLACK: u8 = 255;

/// Errors: every one names the file (and the line and field where there is one).
#[derive(Debug, thiserror::Error)]
pub enum CleanError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Product(#[from] ProductError),
    #[error(transparent)]
    Piece(#[from] PieceError),
    #[error(transparent)]
    Relabel(#[from] RelabelError),
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A photo that cannot be cleaned (not a PNG, wrong size, not a frame of the piece, no
    /// recorded joints, no dataset label).
    #[error("{}: {message}", path.display())]
    Photo { path: PathBuf, message: String },
    /// A `camera.json` that is not the piece's camera.
    #[error("{}: field `{field}`: {message}", path.display())]
    Camera {
        path: PathBuf,
        field: String,
        message: String,
    },
    /// A recorded joint outside its limits.
    #[error("{}:{line}: field `{field}`: {message}", path.display())]
    Joints {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

/// A photo: `channels` interleaved 8-bit values per pixel (1 grey, 3 RGB).
#[derive(Debug, Clone, PartialEq)]
pub struct Photo {
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    pub data: Vec<u8>,
}

fn photo_err(path: &Path, message: impl Into<String>) -> CleanError {
    CleanError::Photo {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The size of a PNG from its header.
pub fn photo_size(path: &Path) -> Result<(u32, u32), CleanError> {
    let file = std::fs::File::open(path).map_err(|e| CleanError::Read {
        path: path.to_path_buf(),
        source: e,
    })?;
    let dec = png::Decoder::new(std::io::BufReader::new(file));
    let reader = dec
        .read_info()
        .map_err(|e| photo_err(path, format!("not a readable PNG: {e}")))?;
    let info = reader.info();
    Ok((info.width, info.height))
}

/// Read a PNG photo: 16-bit samples to 8, palettes expanded, alpha dropped.
pub fn read_photo(path: &Path) -> Result<Photo, CleanError> {
    let file = std::fs::File::open(path).map_err(|e| CleanError::Read {
        path: path.to_path_buf(),
        source: e,
    })?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec
        .read_info()
        .map_err(|e| photo_err(path, format!("not a readable PNG: {e}")))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| photo_err(path, format!("cannot decode the PNG: {e}")))?;
    buf.truncate(info.buffer_size());
    let (w, h) = (info.width as usize, info.height as usize);
    let (src, keep) = match info.color_type {
        png::ColorType::Grayscale => (1, 1),
        png::ColorType::GrayscaleAlpha => (2, 1),
        png::ColorType::Rgb => (3, 3),
        png::ColorType::Rgba => (4, 3),
        png::ColorType::Indexed => return Err(photo_err(path, "palette PNG not expanded")),
    };
    let stride = info.line_size;
    let mut data = Vec::with_capacity(w * h * keep);
    for v in 0..h {
        let row = &buf[v * stride..v * stride + w * src];
        for px in row.chunks_exact(src) {
            data.extend_from_slice(&px[..keep]);
        }
    }
    Ok(Photo {
        width: info.width,
        height: info.height,
        channels: keep,
        data,
    })
}

/// Write a photo as PNG (grey or RGB, 8 bits), atomically.
pub fn write_photo(path: &Path, p: &Photo) -> Result<(), IoError> {
    let mut buf = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut buf, p.width, p.height);
        enc.set_color(if p.channels == 1 {
            png::ColorType::Grayscale
        } else {
            png::ColorType::Rgb
        });
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc
            .write_header()
            .map_err(|e| IoError::new(path, std::io::Error::other(e)))?;
        w.write_image_data(&p.data)
            .map_err(|e| IoError::new(path, std::io::Error::other(e)))?;
        w.finish().map_err(|e| IoError::new(path, std::io::Error::other(e)))?;
    }
    write_atomic(path, &buf)
}

/// A cleaned photo and its removal mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Cleaned {
    pub photo: Photo,
    /// Removed pixels (the removal mask).
    pub removal: Vec<bool>,
    /// Removed pixels inpainted from the asteroid around them.
    pub inpainted: Vec<bool>,
    /// Removed pixels set to black.
    pub blackened: usize,
    /// Inpainted pixels of holes with no kept asteroid pixel around them (set to black).
    pub unfilled: usize,
}

/// Clean `photo` with the masks of its frame and removal margin `margin_px` (module
/// documentation).
pub fn clean_photo(photo: &Photo, masks: &FrameMasks, margin_px: u32) -> Cleaned {
    let (w, h) = (masks.width as usize, masks.height as usize);
    // The plug, the arm and the lamp grown by the margin; the cage (always behind the asteroid)
    // not grown, so that the asteroid's limb is kept.
    let occ_bits = Class::Plug.bit() | Class::Arm.bit() | Class::Lamp.bit();
    let cage = masks.any_of(Class::Cage.bit());
    let grown_occ: Vec<bool> = dilate(&masks.any_of(occ_bits), w, h, margin_px)
        .into_iter()
        .zip(&cage)
        .map(|(a, b)| a || *b)
        .collect();
    let grown_dots = dilate(&masks.any_of(Class::Dots.bit()), w, h, margin_px);
    let removal: Vec<bool> = grown_occ.iter().zip(&grown_dots).map(|(a, b)| *a || *b).collect();
    let asteroid = Class::Asteroid.index();
    let hole: Vec<bool> = (0..w * h)
        .map(|i| grown_dots[i] && !grown_occ[i] && masks.surface[i] == asteroid)
        .collect();
    let known: Vec<bool> = (0..w * h).map(|i| !removal[i] && masks.class[i] == asteroid).collect();
    let mut out = photo.clone();
    let c = photo.channels;
    let mut blackened = 0;
    for i in 0..w * h {
        if removal[i] && !hole[i] {
            out.data[i * c..(i + 1) * c].fill(0);
            blackened += 1;
        }
    }
    let report = harmonic_fill(&mut out.data, w, h, c, &hole, &known);
    Cleaned {
        photo: out,
        removal,
        inpainted: hole,
        blackened: blackened + report.unreachable,
        unfilled: report.unreachable,
    }
}

/// One cleaned photo in `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CleanedFrame {
    pub frame: String,
    pub sample: usize,
    /// Line of the recording the joints come from.
    pub line: usize,
    pub removed_px: usize,
    pub blackened_px: usize,
    pub inpainted_px: usize,
    /// Hole pixels without a kept asteroid pixel around them (black).
    pub unfilled_px: usize,
    pub asteroid_visible_px: usize,
    pub occluded_fraction: f64,
    pub occlusion_flagged: bool,
}

/// `summary.json` of a cleaning.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CleanSummary {
    pub leg: String,
    pub recording: PathBuf,
    pub photos: PathBuf,
    pub dataset: PathBuf,
    /// `[images] removal_margin_px` of the piece's facility.
    pub removal_margin_px: u32,
    /// `[images] occlusion_threshold` of the piece's facility.
    pub occlusion_threshold: f64,
    pub frames: Vec<CleanedFrame>,
    pub flagged_occluded: Vec<String>,
    pub max_occluded_fraction: f64,
    pub method: String,
}

/// The joints of recorded state `r` within their limits (GP12; the rail within `[0, travel]`).
fn check_limits(p: &MappedPiece, r: &RecordedState, path: &Path) -> Result<(), CleanError> {
    let bad = |field: &str, message: String| CleanError::Joints {
        path: path.to_path_buf(),
        line: r.line,
        field: field.into(),
        message,
    };
    for (ri, q) in r.q.iter().enumerate() {
        let arm = &p.facility.arm_preset().spec;
        for (j, spec) in arm.joints.iter().enumerate() {
            if !(q[j] >= spec.lower && q[j] <= spec.upper) {
                return Err(bad(
                    robot_joint_names(arm, p.facility.roles, Robot::BOTH[ri])[j],
                    format!(
                        "{} rad ({:.4} deg) is outside the joint's limits [{:.4}, {:.4}] deg",
                        q[j],
                        q[j].to_degrees(),
                        spec.lower.to_degrees(),
                        spec.upper.to_degrees()
                    ),
                ));
            }
        }
    }
    let travel = p.facility.rail.travel;
    if !(r.rail >= 0.0 && r.rail <= travel) {
        return Err(bad(
            crate::robot::poly::rail_joint(p.facility.roles, p.facility.rail_robot()),
            format!("{} m is outside the rail's travel [0, {travel}] m", r.rail),
        ));
    }
    Ok(())
}

/// Check a `camera.json` (the dataset's layout, [`crate::dataset::camera_json`]) against `camera`.
pub fn check_camera_json(path: &Path, camera: &CameraModel) -> Result<(), CleanError> {
    let v: serde_json::Value = crate::products::read_json(path, "camera.json")?;
    let bad = |field: &str, message: String| CleanError::Camera {
        path: path.to_path_buf(),
        field: field.into(),
        message,
    };
    let want = crate::dataset::camera_json(camera, crate::dataset::DEFAULT_PIXEL_PITCH_M);
    for field in ["Nu", "Nv", "cameraMatrix", "distCoeffs"] {
        let got = v.get(field).ok_or_else(|| bad(field, "missing".into()))?;
        if got != &want[field] {
            return Err(bad(
                field,
                format!("{got} differs from the piece's camera ({})", want[field]),
            ));
        }
    }
    Ok(())
}

/// The sample of a photo named `<stem>_<k:05>.png`.
fn photo_sample(path: &Path, stem: &str) -> Result<usize, CleanError> {
    let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    name.strip_prefix(stem)
        .and_then(|r| r.strip_prefix('_'))
        .filter(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
        .and_then(|k| k.parse().ok())
        .ok_or_else(|| {
            photo_err(
                path,
                format!("not named by a frame of leg {stem} (expected {stem}_<sample:05>.png)"),
            )
        })
}

/// Write a removal map (`REMOVAL_*` values per pixel, the size of `masks`) as an 8-bit PNG,
/// atomically.
fn write_removal(rpath: &Path, masks: &FrameMasks, removal: &[u8]) -> Result<(), IoError> {
    let bytes = crate::camera::png_gray(masks.width, masks.height, removal)
        .map_err(|e| IoError::new(rpath, std::io::Error::other(e)))?;
    write_atomic(rpath, &bytes)
}

/// Every photo of `photos` (`<stem>_<sample:05>.png`, sorted) checked before anything is
/// rendered: its name, a recorded joint state at its sample (`samples`: the recording's matched
/// samples), its size (the camera's) and its dataset label. Per photo: its path, sample, index in
/// the recording and label path.
fn photo_jobs(
    photos: &Path,
    joints: &Path,
    dataset: &Path,
    stem: &str,
    samples: &[usize],
    camera: &CameraModel,
) -> Result<Vec<(PathBuf, usize, usize, PathBuf)>, CleanError> {
    let rd = std::fs::read_dir(photos).map_err(|e| CleanError::Read {
        path: photos.to_path_buf(),
        source: e,
    })?;
    let mut files = Vec::new();
    for e in rd {
        let e = e.map_err(|e| CleanError::Read {
            path: photos.to_path_buf(),
            source: e,
        })?;
        let path = e.path();
        if path.is_file() && path.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")) {
            files.push(path);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(CleanError::Invalid {
            path: photos.to_path_buf(),
            message: format!("no photo (expected {stem}_<sample:05>.png)"),
        });
    }
    let mut jobs = Vec::new();
    for path in &files {
        let k = photo_sample(path, stem)?;
        let Some(i) = samples.iter().position(|&s| s == k) else {
            return Err(photo_err(
                path,
                format!(
                    "frame {stem}_{k:05}: no recorded joint state at sample {k} in {}",
                    joints.display()
                ),
            ));
        };
        let (w, h) = photo_size(path)?;
        if (w, h) != (camera.width, camera.height) {
            return Err(photo_err(
                path,
                format!(
                    "{w} x {h} px, the camera ({}) is {} x {} px",
                    dataset.join("camera.json").display(),
                    camera.width,
                    camera.height
                ),
            ));
        }
        let label = dataset.join("labels").join(format!("{stem}_{k:05}.json"));
        if !label.is_file() {
            return Err(photo_err(
                path,
                format!("no dataset label {} for this frame", label.display()),
            ));
        }
        jobs.push((path.clone(), k, i, label));
    }
    Ok(jobs)
}

/// `clean MAPDIR --joints FILE --photos DIR --dataset DS [--leg ID] --out DIR` (module
/// documentation). `out` is written into; the caller commits it as one set.
pub fn clean_cmd(
    map_dir: &Path,
    joints: &Path,
    leg: Option<&str>,
    photos: &Path,
    dataset: &Path,
    out: &Path,
) -> Result<CleanSummary, CleanError> {
    let dirs = crate::products::piece_dirs(map_dir, leg)?;
    if dirs.len() > 1 {
        return Err(CleanError::Invalid {
            path: map_dir.join("legs"),
            message: format!("{} mapped pieces: name the photographed one with --leg", dirs.len()),
        });
    }
    let p = read_piece(&dirs[0])?;
    let camera = p.facility.camera.clone();
    let rec = read_recording(joints, &p.facility)?;
    let samples = match_samples(&p, &rec, joints)?;
    for r in &rec {
        check_limits(&p, r, joints)?;
    }
    check_camera_json(&dataset.join("camera.json"), &camera)?;
    if photos.join("camera.json").is_file() {
        check_camera_json(&photos.join("camera.json"), &camera)?;
    }
    let stem = file_stem(&p.leg);
    let jobs = photo_jobs(photos, joints, dataset, &stem, &samples, &camera)?;

    // The mockup and its dots as the dataset has them.
    let defaults = ExportOptions::default();
    let shape =
        crate::scene::mockup_shape(&p.facility, p.scale, defaults.shape_seed, defaults.shape_level).map_err(|e| {
            CleanError::Invalid {
                path: dirs[0].join("facility.toml"),
                message: format!("[mockup] shape_model: {e}"),
            }
        })?;
    let a = p.facility.mockup.semi_axes.map(|x| x * p.scale);
    let pattern = LedSpec::pattern_on(&shape, &LedSpec::default_pattern(a), 0.01 * a[2]);
    let rays = SceneRays::new(&camera, defaults.supersampling);
    let s_f = p.facility.lamp_axis();
    let margin = p.facility.images.removal_margin_px;
    let threshold = p.facility.images.occlusion_threshold;
    for sub in ["masks", "removal", "cleaned", "labels"] {
        create_dir_all(&out.join(sub))?;
    }
    write_classes(out)?;
    let mut frames = Vec::new();
    let mut labels = Vec::new();
    let mut flagged = Vec::new();
    let mut max_occ = 0.0f64;
    let model = p.model();
    for (path, k, i, label_path) in jobs {
        let r = &rec[i];
        let name = format!("{stem}_{k:05}");
        let base: FrameLabel = crate::products::read_json(&label_path, "dataset label")?;
        // A dataset exported without LEDs has no dots on its mockup.
        let leds: &[LedSpec] = if base.leds.is_empty() { &[] } else { &pattern };
        let photo = read_photo(&path)?;
        let poses = frame_poses(&model, r.rail, &r.q[0], &r.q[1]);
        let scene = Scene::build(SceneKind::Full, &model, &r.q[1], r.rail, &poses.target);
        let opts = RenderOptions::default();
        let view = View {
            camera_pose: &poses.camera,
            target_pose: &poses.target,
            sun_dir: &s_f,
        };
        let (f, masks) = scene_masks(&rays, &opts, &view, &shape, leds, &scene);
        let cleaned = clean_photo(&photo, &masks, margin);
        let st = masks.stats();
        write_mask_png(&out.join("masks").join(format!("{name}.png")), &masks)?;
        let removal: Vec<u8> = cleaned
            .removal
            .iter()
            .zip(&cleaned.inpainted)
            .map(|(&r, &i)| match (r, i) {
                (_, true) => REMOVAL_INPAINTED,
                (true, false) => REMOVAL_BLACK,
                _ => 0,
            })
            .collect();
        write_removal(&out.join("removal").join(format!("{name}.png")), &masks, &removal)?;
        write_photo(&out.join("cleaned").join(format!("{name}.png")), &cleaned.photo)?;
        let mut l = relabel(&base, &p, &model, r, &camera);
        l.leds = f
            .leds
            .iter()
            .map(|o| LedLabel {
                index: o.index,
                px: o.pixel,
                visible: o.visible,
            })
            .collect();
        let il = ImageLabel::new(SceneKind::Full, format!("{name}.png"), &st, threshold);
        if il.occlusion_flagged {
            flagged.push(name.clone());
        }
        max_occ = max_occ.max(st.occluded_fraction);
        l.image = Some(il);
        write_json(&out.join("labels").join(format!("{name}.json")), &l)?;
        labels.push(l);
        frames.push(CleanedFrame {
            frame: name,
            sample: k,
            line: r.line,
            removed_px: cleaned.removal.iter().filter(|&&r| r).count(),
            blackened_px: cleaned.blackened,
            inpainted_px: cleaned.inpainted.iter().filter(|&&r| r).count() - cleaned.unfilled,
            unfilled_px: cleaned.unfilled,
            asteroid_visible_px: st.asteroid_visible_px,
            occluded_fraction: st.occluded_fraction,
            occlusion_flagged: st.occluded_fraction > threshold,
        });
    }
    write_json(&out.join("labels.json"), &labels)?;
    let summary = CleanSummary {
        leg: p.leg.clone(),
        recording: joints.to_path_buf(),
        photos: photos.to_path_buf(),
        dataset: dataset.to_path_buf(),
        removal_margin_px: margin,
        occlusion_threshold: threshold,
        frames,
        flagged_occluded: flagged,
        max_occluded_fraction: max_occ,
        method: "masks of the whole scene at the recorded joints; removal = (plug, arm, lamp pixels) and (dot pixels), each grown by removal_margin_px, and the cage pixels; grown dots on the asteroid inpainted by harmonic inpainting (Dirichlet on the kept asteroid pixels, Neumann elsewhere), every other removed pixel black".into(),
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
