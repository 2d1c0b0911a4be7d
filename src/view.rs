//! `raffaello view`: a self-contained HTML page that replays a mapped piece in 3-D, and an
//! animated PNG of its synthetic camera frames.
//!
//! The page (`assets/view.html`) inlines three.js (vendored under `assets/vendor/`, MIT licence,
//! turned from an ES module into a global `THREE` by [`three_as_global`]) and the replay data as
//! JSON: the cell tree of [`crate::robot::urdf::cell`] (the same links, joints, origins and axes as the
//! URDF, with the piece's mockup), the mapped joints per sample, the rail position (and, when the
//! piece's rail follows a curve, its value per sample as `rail_samples`), the lamp, the
//! cage, the camera intrinsics for the frustum, and the worst constraint per sample. It needs no
//! network and opens from `file://`. The browser walks the tree exactly as a URDF consumer does
//! (`T_child = T_parent · origin(xyz, rpy = Rz Ry Rx) · motion(q)`).
//!
//! Worst constraint per sample: the largest of the 161 rows of [`crate::constraints::Evaluator`]
//! evaluated on the mapped joints (digital twin: FK of `q` through the mounts, robot 1's base
//! where the sample's rail puts it; joint speeds from
//! the `dq` columns; the phase angle from the trajectory); margin = `-g` (>= 0: satisfied), in the
//! row's unit (m, rad or rad/s). The page shows it with the `g_max` column's value beside it.
//!
//! URL query (for scripts and tests): `k=` initial sample, `hud=0` hides the overlays, `play=1`
//! starts playing, `az=`, `el=` [rad], `r=` [m] set the view, `speed=` the playback rate.

use crate::constraints::{group_of, names, ROWS};
use crate::dataset::{file_stem, read_trajectory};
use crate::kinematics::Joints;
use crate::mapping::{Mounts, RobotState, ScenePose};
use crate::products::{read_piece, MappedPiece};
use crate::robot::urdf::{joint_names, piece_cell, MATERIALS};
use crate::roles::Robot;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// The page template.
pub const TEMPLATE: &str = include_str!("../assets/view.html");
/// three.js r160, minified ES module (MIT, see `assets/vendor/three.LICENSE`).
pub const THREE_MODULE: &str = include_str!("../assets/vendor/three.module.min.js");
/// The three.js licence text (inlined into the page as a comment too).
pub const THREE_LICENSE: &str = include_str!("../assets/vendor/three.LICENSE");

/// At most this many camera frames are embedded into one page (evenly strided).
pub const MAX_EMBEDDED_FRAMES: usize = 120;

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    #[error(transparent)]
    Piece(#[from] crate::products::PieceError),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error(transparent)]
    Product(#[from] crate::products::ProductError),
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("vendored three.js: {0}")]
    Vendor(ThreeError),
}

/// Why the vendored three.js module cannot be made a classic script ([`three_as_global`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ThreeError {
    #[error("no `export{{` in the module")]
    NoExport,
    #[error("unterminated export list")]
    Unterminated,
    /// An export item that is not `local` or `local as exported` of identifier characters.
    #[error("unexpected export item `{item}`")]
    Item { item: String },
    /// Fewer than 100 exports (not the three.js build).
    #[error("only {count} exports found")]
    TooFew { count: usize },
    #[error("the module imports other modules")]
    Imports,
}

/// Turn the minified three.js ES module into a classic script defining `window.THREE`: the final
/// `export{a as B, …};` becomes the returned object of an IIFE (strict mode, like a module).
pub fn three_as_global(module: &str) -> Result<String, ThreeError> {
    let start = module.rfind("export{").ok_or(ThreeError::NoExport)?;
    let end = module[start..].find('}').ok_or(ThreeError::Unterminated)? + start;
    let mut fields = Vec::new();
    for item in module[start + "export{".len()..end].split(',') {
        let item = item.trim();
        if item.is_empty() {
            continue;
        }
        let (local, exported) = match item.split_once(" as ") {
            Some((l, e)) => (l.trim(), e.trim()),
            None => (item, item),
        };
        if !local
            .chars()
            .chain(exported.chars())
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '$')
        {
            return Err(ThreeError::Item { item: item.to_string() });
        }
        fields.push(format!("{exported}:{local}"));
    }
    if fields.len() < 100 {
        return Err(ThreeError::TooFew { count: fields.len() });
    }
    let rest = module[end + 1..].trim_start_matches(';');
    if module[..start].contains("import ") && module[..start].contains(" from\"") {
        return Err(ThreeError::Imports);
    }
    Ok(format!(
        "window.THREE=(function(){{\"use strict\";\n{}\nreturn {{{}}};}})();{}",
        &module[..start],
        fields.join(","),
        rest
    ))
}

/// Worst constraint of one sample.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Worst {
    pub name: String,
    /// `-g` of the row (>= 0 satisfied).
    pub margin: f64,
    /// `m`, `rad` or `rad/s`.
    pub unit: &'static str,
}

fn unit_of(row: usize) -> &'static str {
    crate::constraints::ALL_LAYOUT[group_of(row)].unit
}

/// Every row of every sample on the mapped joints (see the module comment), numbered as
/// [`crate::constraints::all_names`]: the 161 with the between-samples reserve, then the path rows of the
/// segment ending there (when judged), as the map's verdict ([`crate::path_rows`]), so that
/// their worst is `trajectory.csv`'s `g_max` to rounding. `phase_deg` per sample.
pub fn piece_rows(p: &MappedPiece, phase_deg: &[f64]) -> Vec<Vec<f64>> {
    let model = p.model();
    let (ev, arm) = (model.evaluator(), model.arm());
    let mut fac = p.facility.clone();
    fac.rail.position = p.rail;
    let mounts = Mounts::new(&fac, p.scale, p.hemisphere);
    let n = p.len();
    let states: Vec<[RobotState; 2]> = (0..n)
        .map(|k| {
            std::array::from_fn(|r| {
                let frames = arm.fk_frames(&p.q[r][k]);
                RobotState::new(frames, p.q[r][k], p.dq[r][k], &frames.wrist_centre(), None)
            })
        })
        .collect();
    let scenes: Vec<ScenePose> = (0..n)
        .map(|k| {
            // The rail robot's base where the rail puts it at sample k (the piece's position
            // unless the rail follows a curve): the offset from the facility's `rail.position`,
            // as the map.
            let [rail, rail_rate] = if p.rail_moves() {
                let [x, v, _] = p.rail_state(k);
                [x - p.facility.rail.position, v]
            } else {
                [0.0, 0.0]
            };
            let base = ev.mounts.bases_at_rail(rail);
            let e1 = base[0].compose(&states[k][0].frames.flange);
            let e2 = base[1].compose(&states[k][1].frames.flange);
            ScenePose::at_rest(
                e1.compose(&mounts.camera_in_flange),
                e2.compose(&mounts.flange_in_target.inverse()),
                rail,
                rail_rate,
            )
        })
        .collect();
    let qs: Vec<[Joints; 2]> = states.iter().map(|s| [s[0].q, s[1].q]).collect();
    let qds: Vec<[Joints; 2]> = states.iter().map(|s| [s[0].qd, s[1].qd]).collect();
    let rel: Vec<Vector3<f64>> = scenes.iter().map(|s| s.camera.p - s.target.p).collect();
    let rails: Vec<f64> = scenes.iter().map(|s| s.rail).collect();
    let extra = crate::path_rows::of_piece(ev, &p.t_facility, &qs, &qds, &rel, &rails);
    let mut g = [0.0; ROWS];
    (0..n)
        .map(|k| {
            // The verdict's speed rows include the chord speed since the previous sample.
            let chord: Option<[Joints; 2]> = (k > 0).then(|| {
                let dt = p.t_facility[k] - p.t_facility[k - 1];
                std::array::from_fn(|r| crate::verdict::chord_speed(&p.q[r][k], &p.q[r][k - 1], dt))
            });
            ev.rows(
                &scenes[k],
                &states[k],
                phase_deg[k].to_radians(),
                chord.as_ref(),
                &mut g,
            );
            let mut rows: Vec<f64> = g.to_vec();
            if let Some((res, path)) = &extra {
                for (i, v) in rows.iter_mut().enumerate() {
                    *v += res[k][group_of(i)];
                }
                rows.extend(path[k]);
            }
            rows
        })
        .collect()
}

/// The largest constraint row per sample on the mapped joints ([`piece_rows`]).
pub fn worst_per_sample(p: &MappedPiece, phase_deg: &[f64]) -> Vec<Worst> {
    let all = crate::constraints::all_names(p.facility.roles);
    piece_rows(p, phase_deg)
        .into_iter()
        .map(|rows| {
            let (i, v) = rows
                .iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |a, (i, v)| if *v > a.1 { (i, *v) } else { a });
            Worst {
                name: all[i].clone(),
                margin: -v,
                unit: unit_of(i),
            }
        })
        .collect()
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding.
pub fn base64(data: &[u8]) -> String {
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(B64[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Frames of a piece found in `dataset/frames/<stem>_<k:05>.png`, sorted by sample.
pub fn dataset_frames(dataset: &Path, stem: &str, n: usize) -> Vec<(usize, PathBuf)> {
    (0..n)
        .map(|k| (k, dataset.join("frames").join(format!("{stem}_{k:05}.png"))))
        .filter(|(_, p)| p.is_file())
        .collect()
}

/// What [`write_view`] wrote for one piece.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ViewReport {
    pub leg: String,
    pub page: PathBuf,
    pub samples: usize,
    pub embedded_frames: usize,
    /// The animated PNG of the synthetic frames, when the dataset has frames of this piece.
    pub replay_png: Option<PathBuf>,
    /// The MP4 of the same, when `ffmpeg` is on the PATH.
    pub replay_mp4: Option<PathBuf>,
    /// Largest |worst-row value - g_max column| over the samples (consistency with the map).
    pub g_max_difference: Option<f64>,
}

/// The added parts of the piece's runnable run ([`crate::robot::motion::plan_run`], as `robot`
/// exports it): park -> approach -> lead-in before the mapped span, lead-out -> return after
/// it, one step per exported point, each with its part, facility time [s] (the mapped span's
/// own clock, negative before it), rail [m], joints [rad] and its worst row of the rows that
/// apply outside the mapped span (all but the no-shadow row, as the run's verdict). `{"error":
/// why}` when no run can be planned.
fn run_steps(p: &MappedPiece) -> serde_json::Value {
    use crate::constraints::{Group, GROUP_RANGES};
    use crate::robot::motion::{plan_run, rows_on_rail, secs, split, PartKind};
    let run = match plan_run(p, 1) {
        Ok(r) => r,
        Err(e) => return serde_json::json!({ "error": e.to_string() }),
    };
    let model = p.model();
    let ev = model.evaluator();
    let t0 = run
        .points
        .iter()
        .find(|pt| pt.sample == Some(0))
        .map_or(0, |pt| pt.t_ns);
    let shadow = GROUP_RANGES[Group::NoShadow.index()];
    let all = names(p.facility.roles);
    let steps: Vec<serde_json::Value> = run
        .points
        .iter()
        .filter(|pt| pt.part != PartKind::Mapped)
        .map(|pt| {
            let (q, qd) = split(&pt.pos, &pt.vel);
            // The rail robot's base where the step's rail puts it.
            let (g, _) = rows_on_rail(ev, pt.pos[0], pt.vel[0], &q, &qd, None);
            let (i, v) = g
                .iter()
                .enumerate()
                .filter(|(i, _)| !(shadow.0..shadow.1).contains(i))
                .fold((0, f64::NEG_INFINITY), |a, (i, v)| if *v > a.1 { (i, *v) } else { a });
            serde_json::json!({
                "part": pt.part.name(),
                "t": p.t_facility[0] + secs(pt.t_ns - t0),
                "rail": pt.pos[0],
                "q": [q[0], q[1]],
                "worst": Worst { name: all[i].clone(), margin: -v, unit: unit_of(i) },
            })
        })
        .collect();
    let dur = |k: PartKind| {
        let part = run.part(k);
        secs(part.t1_ns - part.t0_ns)
    };
    serde_json::json!({
        "steps": steps,
        "durations": {
            "approach": dur(PartKind::Approach),
            "lead_in": dur(PartKind::LeadIn),
            "lead_out": dur(PartKind::LeadOut),
            "return": dur(PartKind::Return),
        },
    })
}

/// The page's replay data (JSON) for one piece.
pub fn replay_data(
    p: &MappedPiece,
    frames: &[(usize, PathBuf)],
) -> Result<(serde_json::Value, Option<f64>), ViewError> {
    let rows = read_trajectory(&p.dir.join("trajectory.csv"))?;
    let phase: Vec<f64> = rows.iter().map(|r| r.phase_deg).collect();
    let worst = worst_per_sample(p, &phase);
    let g_diff = p.g_max.as_ref().map(|g| {
        g.iter()
            .zip(&worst)
            .map(|(a, w)| (a + w.margin).abs())
            .fold(0.0, f64::max)
    });
    let fac = &p.facility;
    // The leg's own cell (its mockup mount; the rail joint carries the rail position).
    let c = piece_cell(p);
    let stride = frames.len().div_ceil(MAX_EMBEDDED_FRAMES).max(1);
    let mut fmap = serde_json::Map::new();
    for (k, path) in frames.iter().step_by(stride) {
        let bytes = std::fs::read(path).map_err(|e| ViewError::Read {
            path: path.clone(),
            source: e,
        })?;
        fmap.insert(
            k.to_string(),
            format!("data:image/png;base64,{}", base64(&bytes)).into(),
        );
    }
    let duration = p.time_from_start(p.len() - 1);
    let b1 = fac.base_position(Robot::Camera, p.rail);
    let b2 = fac.base_position(Robot::Mockup, p.rail);
    let centre = (b1 + b2) * 0.5;
    let a = fac.mockup.semi_axes;
    let worst_piece = worst
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.margin.total_cmp(&y.1.margin))
        .map(|(k, w)| (k, w.clone()))
        .expect("non-empty");
    // One sign convention on every surface: the row's g = -margin (g <= 0 holds).
    let g = -worst_piece.1.margin;
    let least = match worst_piece.1.unit {
        "m" => format!("{:+.1} mm", g * 1000.0),
        "rad" => format!("{:+.2} deg", g.to_degrees()),
        u => format!("{g:+.4} {u}"),
    };
    // The rail per sample when it follows a curve (`rail_samples`; `rail` stays the piece's
    // rail position, where the rail is at park).
    let rail_samples: Option<Vec<f64>> = p
        .rail_moves()
        .then(|| (0..p.len()).map(|k| p.rail_state(k)[0]).collect());
    let rail_text = match &rail_samples {
        Some(r) => {
            let (lo, hi) = r
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
            format!("rail {:.3} m (curve {lo:.3}..{hi:.3} m)", p.rail)
        }
        None => format!("rail {:.3} m", p.rail),
    };
    let summary = format!(
        "scale 1/{:.0}, {} samples, {:.1} s facility time, {rail_text}; largest g_max {least} ({}) at sample {}",
        1.0 / p.scale,
        p.len(),
        duration,
        worst_piece.1.name,
        worst_piece.0
    );
    let run = run_steps(p);
    let mut data = serde_json::json!({
        "leg": p.leg,
        "summary": summary,
        "run": run,
        "t": p.t_facility,
        "t_mission": rows.iter().map(|r| r.t_mission).collect::<Vec<_>>(),
        "q": [p.q[0], p.q[1]],
        "rail": p.rail,
        "rail_joint": crate::robot::poly::rail_joint(fac.roles, fac.rail_robot()),
        // In the order of `q` (role order: the camera arm's, then the mockup arm's).
        "joint_names": fac.roles.from_lab(joint_names(&fac.arm_preset().spec)),
        "worst": worst,
        "g_max": p.g_max,
        "cell": c,
        "materials": MATERIALS,
        "cage": fac.cage,
        "lamp": {
            "axis": fac.lamp_axis().as_slice(),
            "radius": fac.lamp.radius,
            "cone_length": fac.target_distance[1],
        },
        "mockup": { "semi_axes": [a[0] * p.scale, a[1] * p.scale, a[2] * p.scale] },
        "camera": {
            "fx": fac.camera.fx, "fy": fac.camera.fy, "cx": fac.camera.cx, "cy": fac.camera.cy,
            "width": fac.camera.width, "height": fac.camera.height,
        },
        "view": {
            "target": [centre.x, centre.y, 0.8],
            "azimuth": -1.2,
            "elevation": 0.42,
            "distance": 5.2,
            "speed": (duration / 20.0).max(1.0),
        },
        "frames": fmap,
    });
    if let Some(r) = rail_samples {
        data["rail_samples"] = r.into();
    }
    Ok((data, g_diff))
}

/// The page text of a piece.
pub fn page(p: &MappedPiece, frames: &[(usize, PathBuf)]) -> Result<(String, Option<f64>), ViewError> {
    let three = three_as_global(THREE_MODULE).map_err(ViewError::Vendor)?;
    let (data, g_diff) = replay_data(p, frames)?;
    // `</` must not appear inside a script element.
    let json = serde_json::to_string(&data)
        .expect("replay data serialises")
        .replace("</", "<\\/");
    let licence = format!("/*! three.js r160 — {} */\n", THREE_LICENSE.replace("*/", "* /"));
    let title = format!("leg {}", p.leg).replace('<', "&lt;").replace('&', "&amp;");
    // The cell's link names (by the lab numbers of the facility's roles) before the data go in.
    let roles = p.facility.roles;
    let html = TEMPLATE
        .replace("@@CAMERA_LINK@@", &crate::robot::urdf::camera_link(roles))
        .replace("@@MOCKUP_LINK@@", &crate::robot::urdf::mockup_links(roles)[1])
        .replace("@@MOCKUP_PREFIX@@", roles.prefix(crate::roles::Robot::Mockup))
        .replacen("@@THREE_JS@@", &(licence + &three), 1)
        .replacen("@@DATA_JSON@@", &json, 1)
        .replace("@@TITLE@@", &title);
    Ok((html, g_diff))
}

/// Animated PNG of frames (each decoded, halved in size, grey or RGB kept), `delay_ms` per frame.
pub fn write_apng(frames: &[PathBuf], out: &Path, delay_ms: u16) -> Result<(), ViewError> {
    let bad = |path: &Path, message: String| ViewError::Invalid {
        path: path.to_path_buf(),
        message,
    };
    let mut images = Vec::new();
    let mut size = None;
    for f in frames {
        let file = std::fs::File::open(f).map_err(|e| ViewError::Read {
            path: f.clone(),
            source: e,
        })?;
        let mut dec = png::Decoder::new(std::io::BufReader::new(file));
        dec.set_transformations(png::Transformations::normalize_to_color8());
        let mut rd = dec.read_info().map_err(|e| bad(f, e.to_string()))?;
        let mut buf = vec![0; rd.output_buffer_size()];
        let info = rd.next_frame(&mut buf).map_err(|e| bad(f, e.to_string()))?;
        let ch = match info.color_type {
            png::ColorType::Grayscale => 1,
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            png::ColorType::GrayscaleAlpha => 2,
            other => return Err(bad(f, format!("unsupported colour type {other:?}"))),
        };
        let (w, h) = (info.width as usize, info.height as usize);
        // Halve by 2x2 averaging, output RGB.
        let (w2, h2) = ((w / 2).max(1), (h / 2).max(1));
        let mut rgb = vec![0u8; w2 * h2 * 3];
        for y in 0..h2 {
            for x in 0..w2 {
                for c in 0..3 {
                    let cc = if ch >= 3 { c } else { 0 };
                    let mut s = 0u32;
                    for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        let (yy, xx) = ((2 * y + dy).min(h - 1), (2 * x + dx).min(w - 1));
                        s += buf[(yy * w + xx) * ch + cc] as u32;
                    }
                    rgb[(y * w2 + x) * 3 + c] = (s / 4) as u8;
                }
            }
        }
        match size {
            None => size = Some((w2, h2)),
            Some(s) if s != (w2, h2) => {
                return Err(bad(f, format!("frame size {w} x {h} differs from the first frame's")))
            }
            _ => {}
        }
        images.push(rgb);
    }
    let (w, h) = size.ok_or_else(|| bad(out, "no frames".into()))?;
    crate::io::write_atomic_with(out, |wr| {
        let mut enc = png::Encoder::new(wr, w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let io = |e: png::EncodingError| std::io::Error::other(e.to_string());
        enc.set_animated(images.len() as u32, 0).map_err(io)?;
        enc.set_frame_delay(delay_ms, 1000).map_err(io)?;
        let mut writer = enc.write_header().map_err(io)?;
        for img in &images {
            writer.write_image_data(img).map_err(io)?;
        }
        writer.finish().map_err(io)?;
        Ok(())
    })?;
    Ok(())
}

/// MP4 of the frames with `ffmpeg` (when it is on the PATH); `None` when it is not.
pub fn write_mp4(frames: &[PathBuf], out: &Path, fps: f64) -> Option<PathBuf> {
    let probe = std::process::Command::new("ffmpeg").arg("-version").output().ok()?;
    if !probe.status.success() {
        return None;
    }
    let dir = tempfile_dir(out)?;
    let tmp = out.with_extension("tmp.mp4");
    for (i, f) in frames.iter().enumerate() {
        std::fs::copy(f, dir.join(format!("{i:05}.png"))).ok()?;
    }
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-framerate"])
        .arg(format!("{fps}"))
        .arg("-i")
        .arg(dir.join("%05d.png"))
        .args([
            "-vf",
            "scale=trunc(iw/4)*2:trunc(ih/4)*2",
            "-pix_fmt",
            "yuv420p",
            "-c:v",
            "libx264",
        ])
        .arg(&tmp)
        .status()
        .ok();
    let _ = std::fs::remove_dir_all(&dir);
    // Temp file + rename, like every other output.
    let ok = status.is_some_and(|s| s.success()) && std::fs::rename(&tmp, out).is_ok();
    if !ok {
        let _ = std::fs::remove_file(&tmp);
    }
    ok.then(|| out.to_path_buf())
}

fn tempfile_dir(out: &Path) -> Option<PathBuf> {
    let d = out.with_extension("frames.tmp");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).ok()?;
    Some(d)
}

/// Write the replay page (and, with a dataset, the frame animation) of one piece into `out`.
pub fn write_view(p: &MappedPiece, dataset: Option<&Path>, out: &Path) -> Result<ViewReport, ViewError> {
    let stem = file_stem(&p.leg);
    let frames = dataset.map(|d| dataset_frames(d, &stem, p.len())).unwrap_or_default();
    if let (Some(d), true) = (dataset, frames.is_empty()) {
        return Err(ViewError::Invalid {
            path: d.join("frames"),
            message: format!(
                "no frames {stem}_NNNNN.png of leg {} (run `raffaello dataset` first)",
                p.leg
            ),
        });
    }
    crate::io::create_dir_all(out)?;
    let (html, g_diff) = page(p, &frames)?;
    let page_path = out.join(format!("{stem}.html"));
    crate::io::write_atomic(&page_path, html.as_bytes())?;
    let (mut apng, mut mp4) = (None, None);
    if !frames.is_empty() {
        let paths: Vec<PathBuf> = frames.iter().map(|(_, p)| p.clone()).collect();
        // The whole piece in about 10 s, at most 25 frames per second.
        let delay = (10_000 / paths.len()).clamp(40, 1000) as u16;
        let a = out.join(format!("{stem}_frames.png"));
        write_apng(&paths, &a, delay)?;
        apng = Some(a);
        mp4 = write_mp4(&paths, &out.join(format!("{stem}_frames.mp4")), 1000.0 / delay as f64);
    }
    Ok(ViewReport {
        leg: p.leg.clone(),
        page: page_path,
        samples: p.len(),
        embedded_frames: frames.len().min(MAX_EMBEDDED_FRAMES),
        replay_png: apng,
        replay_mp4: mp4,
        g_max_difference: g_diff,
    })
}

/// Pages of every piece of `map_dir/legs/*` (or only `leg`). The runs on the pages start from
/// the park the robot export uses ([`crate::robot::motion::apply_park`] over every piece of the
/// map).
pub fn view_cmd(
    map_dir: &Path,
    leg: Option<&str>,
    dataset: Option<&Path>,
    out: &Path,
) -> Result<Vec<ViewReport>, ViewError> {
    let shown = crate::products::piece_dirs(map_dir, leg)?;
    let mut pieces: Vec<MappedPiece> = crate::products::piece_dirs(map_dir, None)?
        .iter()
        .map(|d| read_piece(d))
        .collect::<Result<_, _>>()?;
    crate::robot::motion::apply_park(&mut pieces);
    pieces
        .iter()
        .filter(|p| shown.contains(&p.dir))
        .map(|p| write_view(p, dataset, out))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn three_becomes_a_global() {
        let s = three_as_global(THREE_MODULE).unwrap();
        assert!(s.starts_with("window.THREE=(function(){"));
        assert!(s.contains("WebGLRenderer:") && s.contains("MeshLambertMaterial:"));
        assert!(!s.contains("export{"));
        let m = "const a=1;function b(){}export{a as A,b};";
        assert_eq!(three_as_global(m).unwrap_err().to_string(), "only 2 exports found");
        assert_eq!(
            three_as_global("x").unwrap_err().to_string(),
            "no `export{` in the module"
        );
    }
}
