//! The exposure schedule of a piece whose target distance from the lamp follows a curve
//! (docs/method.md §13, Light): the point-like lamp's irradiance at the target falls as `(d_ref / d)^2`,
//! each frame carries its exposure factor `(d / d_ref)^2` in the labels, `poses.csv` and
//! `camera.json`, and the frames, lit with the falloff and exposed with the factor, look like
//! the reference's. A piece whose distance is constant exports the same bytes as before.
//!
//! The MAPDIR is built here as in the dataset tests: IK on hand-placed poses (the target centre
//! on the lamp axis at `d(tau)`, the camera 0.45 m from it), the commanded columns from FK.

use nalgebra::{Matrix3, Vector3};
use raffaello::camera::{render_frame_traced, CameraModel, RenderOptions, Shape};
use raffaello::curves::bernstein_interior;
use raffaello::dataset::{export_with, frame_render_options, ExportOptions};
use raffaello::facility::Facility;
use raffaello::kinematics::{Arm, IkTracker};
use raffaello::mapping::payload_poses;
use raffaello::products::read_piece;
use raffaello::raster::render_frame_shape;
use raffaello::roles::Hemisphere;
use raffaello::rotation::{matrix_to_quat, quat_wxyz, rodrigues, Pose};
use std::path::{Path, PathBuf};

const SCALE: f64 = 0.0005;
/// Samples per leg and facility step [s].
const N: usize = 7;
const DT: f64 = 0.6;
/// x3 of the legs (d_ref = d(x3)).
const X3: f64 = 0.6;
/// The distance curve's coefficients [m] of the moving legs.
const E: [f64; 2] = [0.16, -0.06];

fn duration() -> f64 {
    DT * (N - 1) as f64
}

fn facility() -> Facility {
    let mut fac = Facility::default();
    let f = 64.0 / 15f64.to_radians().tan();
    fac.camera = CameraModel {
        fx: f,
        fy: f,
        cx: 63.5,
        cy: 63.5,
        width: 128,
        height: 128,
        ..CameraModel::default()
    };
    fac
}

/// Camera pose at `p` looking at `target`, image up along +z_F.
fn look_at(p: Vector3<f64>, target: Vector3<f64>) -> Pose {
    let z = (target - p).normalize();
    let y = (-Vector3::z() + z * z.z).normalize();
    let x = y.cross(&z);
    Pose::new(Matrix3::from_columns(&[x, y, z]), p)
}

/// The target centre's distance from the lamp at sample k of a leg whose distance follows the
/// curve `e` (empty: constant at d(x3)).
fn distance_at(fac: &Facility, e: &[f64], k: usize) -> f64 {
    let d_ref = fac.distance_of(X3);
    if e.is_empty() {
        return d_ref;
    }
    d_ref + bernstein_interior(e, DT * k as f64 / duration())[0]
}

/// Write `legs/<id>/`: the target centre at `p_L - d(tau) s_F` (`d` following the curve
/// `geometry`, constant when empty), turned by 0.1 rad per sample about z_F, the camera 0.45 m
/// from it on an arc, aimed at it. `curves`: the `curves` value of solution.json, if any.
fn write_leg(map: &Path, id: &str, geometry: &[f64], curves: Option<&str>) {
    let fac = facility();
    let arm = Arm::gp12();
    let hemisphere = Hemisphere::North;
    let mounts = raffaello::mapping::Mounts::new(&fac, SCALE, hemisphere);
    let mut tr = [IkTracker::new(fac.wrist), IkTracker::new(fac.wrist)];
    let mut text = raffaello::products::TrajectoryRow::header().join(",") + "\n";
    for k in 0..N {
        let p_t = fac.target_centre(distance_at(&fac, geometry, k));
        let th = -0.15 + 0.07 * k as f64;
        let p_c = p_t + rodrigues(&Vector3::z(), th) * Vector3::new(-0.45, 0.0, 0.03 * k as f64);
        let cam = look_at(p_c, p_t);
        let tgt = Pose::new(rodrigues(&Vector3::z(), 0.1 * k as f64), p_t);
        let e1 = mounts.base_inv[0].compose(&cam.compose(&mounts.camera_in_flange.inverse()));
        let e2 = mounts.base_inv[1].compose(&tgt.compose(&mounts.flange_in_target));
        let (q1, f1) = tr[0].next(&arm, &e1);
        let (q2, f2) = tr[1].next(&arm, &e2);
        assert!(
            f1.is_none() && f2.is_none(),
            "test scene out of reach at {k}: {f1:?} {f2:?}"
        );
        let (c, t) = payload_poses(&fac, SCALE, hemisphere, &q1, &q2);
        assert!((t.p - tgt.p).norm() < 1e-9);
        let phase = (c.p - t.p).normalize().dot(&fac.lamp_axis()).acos().to_degrees();
        let mut row: Vec<f64> = vec![60.0 * k as f64, DT * k as f64];
        row.extend(q1.iter().chain(&q2));
        row.extend([0.0; 12]);
        for p in [&c, &t] {
            row.extend([p.p.x, p.p.y, p.p.z]);
            row.extend(quat_wxyz(&matrix_to_quat(&p.r)));
        }
        row.extend([phase, 1.5, 1.7, -0.1]);
        let axis = fac.lamp_axis();
        row.extend(fac.lamp.position);
        row.extend([axis.x, axis.y, axis.z, fac.rail.position]);
        text += &row.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(",");
        text += "\n";
    }
    let dir = map.join("legs").join(id);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("trajectory.csv"), text).unwrap();
    std::fs::write(dir.join("facility.toml"), fac.to_toml()).unwrap();
    let curves = curves.map(|c| format!(", \"curves\": {c}")).unwrap_or_default();
    std::fs::write(
        dir.join("solution.json"),
        format!(
            "{{\"leg\": \"{id}\", \"x\": [0.3, 0.0, {X3}], \"scale\": {SCALE}, \"hemisphere\": 1.0, \"status\": \"converged\", \"feasible\": true{curves}}}\n"
        ),
    )
    .unwrap();
}

/// Every file under `root` (relative path, bytes), sorted.
fn all_files(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.strip_prefix(root).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// An 8-bit RGB PNG's pixels.
fn read_png(p: &Path) -> Vec<u8> {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(
        (info.color_type, info.bit_depth),
        (png::ColorType::Rgb, png::BitDepth::Eight)
    );
    buf.truncate(info.buffer_size());
    buf
}

/// Equal up to JSON's float parsing (serde_json without `float_roundtrip` may miss by an ulp).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 4.0 * f64::EPSILON * b.abs()
}

fn opts() -> ExportOptions {
    ExportOptions {
        leds: Some(Vec::new()),
        ..ExportOptions::default()
    }
}

/// The distance curve's curves value of solution.json.
fn distance_curves() -> String {
    format!("{{\"duration\": {}, \"distance\": [{}, {}]}}", duration(), E[0], E[1])
}

#[test]
fn a_constant_distance_exports_the_same_bytes_with_or_without_curves() {
    let dir = tempfile::tempdir().unwrap();
    let t = duration();
    // The lines; curves with no distance term (none, zero coefficients, or a rotation curve:
    // the dataset takes the mapped joints, so the rotation only changes what was mapped, here
    // nothing).
    let variants = [
        None,
        Some(format!("{{\"duration\": {t}}}")),
        Some(format!("{{\"duration\": {t}, \"distance\": []}}")),
        Some(format!("{{\"duration\": {t}, \"distance\": [0.0, 0.0]}}")),
        Some(format!("{{\"duration\": {t}, \"rotation\": [0.1]}}")),
    ];
    let mut outputs = Vec::new();
    for (i, c) in variants.iter().enumerate() {
        let map = dir.path().join(format!("map{i}"));
        write_leg(&map, "3.1", &[], c.as_deref());
        let p = read_piece(&map.join("legs/3.1")).unwrap();
        assert!(!p.distance_moves());
        assert!((0..N).all(|k| p.exposure(k) == 1.0));
        let out = dir.path().join(format!("out{i}"));
        export_with(&map, &out, &opts()).unwrap();
        outputs.push(all_files(&out));
    }
    let first = &outputs[0];
    // N frames, N masks and masks/classes.json (issue 40), N labels, 2 jobs, 4 files.
    assert_eq!(
        first.len(),
        N + N + 1 + N + 2 + 4,
        "{:?}",
        first.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for other in &outputs[1..] {
        assert_eq!(other.len(), first.len());
        for (a, b) in first.iter().zip(other) {
            assert_eq!(a.0, b.0);
            assert!(a.1 == b.1, "{} differs", a.0.display());
        }
    }
    // And none of them speaks of exposure.
    for (name, bytes) in first {
        let text = String::from_utf8_lossy(bytes);
        if !name.to_string_lossy().ends_with(".png") {
            assert!(!text.contains("exposure"), "{}", name.display());
            assert!(!text.contains("lamp_distance"), "{}", name.display());
        }
    }
}

#[test]
fn a_moving_distance_gives_every_frame_its_exposure_factor() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("map");
    write_leg(&map, "4.1", &E, Some(&distance_curves()));
    // A constant-distance leg beside it: factor 1 in poses.csv, no keys in its labels.
    write_leg(&map, "4.2", &[], None);
    let p = read_piece(&map.join("legs/4.1")).unwrap();
    assert!(p.distance_moves());
    let fac = facility();
    let d_ref = fac.distance_of(X3);
    let out = dir.path().join("out");
    let s = export_with(&map, &out, &opts()).unwrap();

    // The schedule: p.exposure(k) = (d_k / d_ref)^2, 1 at both ends, varying in between.
    let factors: Vec<f64> = (0..N).map(|k| p.exposure(k)).collect();
    assert_eq!(factors[0], 1.0);
    assert!((factors[N - 1] - 1.0).abs() < 1e-15, "{factors:?}");
    for (k, f) in factors.iter().enumerate() {
        let d = distance_at(&fac, &E, k);
        assert!((f - (d / d_ref).powi(2)).abs() < 1e-12, "{k}: {f} vs {d} / {d_ref}");
    }
    let (lo, hi) = factors
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), f| (a.min(*f), b.max(*f)));
    assert!(hi > 1.05 && lo < 0.995, "{factors:?}");

    // Labels.
    let mut from_labels = Vec::new();
    for (k, want) in factors.iter().enumerate() {
        let l = read_json(&out.join(format!("labels/4.1_{k:05}.json")));
        let f = l["exposure_factor"].as_f64().unwrap();
        assert!(close(f, *want), "label {k}: {f} vs {want}");
        assert!(close(l["lamp_distance_m"].as_f64().unwrap(), p.distance(k).unwrap()));
        assert!(close(l["lamp_distance_ref_m"].as_f64().unwrap(), d_ref));
        from_labels.push(f);
        let other = read_json(&out.join(format!("labels/4.2_{k:05}.json")));
        assert!(other.get("exposure_factor").is_none() && other.get("lamp_distance_m").is_none());
    }
    let all = read_json(&out.join("labels.json"));
    let listed: Vec<f64> = all
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["leg"] == "4.1")
        .map(|l| l["exposure_factor"].as_f64().unwrap())
        .collect();
    assert_eq!(listed.len(), N);
    assert!(listed.iter().zip(&factors).all(|(a, b)| close(*a, *b)));

    // poses.csv: two more columns, on every row.
    let mut rd = csv::Reader::from_path(out.join("poses.csv")).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let (ci, di) = (
        header.iter().position(|h| h == "exposure_factor").unwrap(),
        header.iter().position(|h| h == "lamp_distance_m").unwrap(),
    );
    assert_eq!(ci, header.len() - 1);
    let mut seen = 0;
    for r in rd.records() {
        let r = r.unwrap();
        let k: usize = r[2].parse().unwrap();
        let f: f64 = r[ci].parse().unwrap();
        let d: f64 = r[di].parse().unwrap();
        if &r[1] == "4.1" {
            // Written and read as shortest round-trip decimals: the same numbers.
            assert_eq!(f, factors[k]);
            assert_eq!(Some(d), p.distance(k));
            seen += 1;
        } else {
            assert_eq!((f, d), (1.0, d_ref));
        }
    }
    assert_eq!(seen, N);

    // camera.json: d_ref, the range and every frame's factor, for the moving leg only.
    let cam = read_json(&out.join("camera.json"));
    let legs = cam["exposure"]["legs"].as_array().unwrap();
    assert_eq!(legs.len(), 1);
    assert_eq!(legs[0]["leg"], "4.1");
    assert!(close(legs[0]["lamp_distance_ref_m"].as_f64().unwrap(), d_ref));
    assert!(close(legs[0]["exposure_factor_min"].as_f64().unwrap(), lo));
    assert!(close(legs[0]["exposure_factor_max"].as_f64().unwrap(), hi));
    let frames = legs[0]["frames"].as_array().unwrap();
    assert_eq!(frames.len(), N);
    for (k, fr) in frames.iter().enumerate() {
        assert_eq!(fr["filename"], format!("4.1_{k:05}.png"));
        assert_eq!(fr["sample"], k);
        assert!(close(fr["exposure_factor"].as_f64().unwrap(), factors[k]));
        assert!(close(fr["lamp_distance_m"].as_f64().unwrap(), p.distance(k).unwrap()));
    }
    assert!(cam["cameraMatrix"].is_array(), "the calibration stays");

    // The summary and robot 1's job.
    let e = s.legs[0].exposure.as_ref().unwrap();
    assert_eq!((e.exposure_factor_min, e.exposure_factor_max), (lo, hi));
    assert!(e.max_lamp_distance_diff_m < 1e-9, "{e:?}");
    assert!(s.legs[1].exposure.is_none());
    let job = std::fs::read_to_string(out.join(&s.legs[0].jobs[0])).unwrap();
    assert!(job.contains(&format!("EXPOSURE X {lo:.3} TO {hi:.3}")), "{job}");
    assert!(from_labels.iter().any(|f| (f - 1.0).abs() > 0.05));
}

#[test]
fn exported_frames_keep_the_reference_brightness_along_the_curve() {
    // The same trajectory (the target moving along the lamp axis) exported twice: with its
    // distance curve (falloff and exposure factor per frame) and without (the curve unknown:
    // the reference irradiance and exposure on every frame). The frames agree within a grey level.
    let dir = tempfile::tempdir().unwrap();
    let (with, without) = (dir.path().join("with"), dir.path().join("without"));
    write_leg(&with, "5.1", &E, Some(&distance_curves()));
    write_leg(&without, "5.1", &E, None);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    export_with(&with, &a, &opts()).unwrap();
    export_with(&without, &b, &opts()).unwrap();
    let mut lit = 0;
    for k in 0..N {
        let name = format!("frames/5.1_{k:05}.png");
        let (x, y) = (read_png(&a.join(&name)), read_png(&b.join(&name)));
        let worst = x.iter().zip(&y).map(|(p, q)| p.abs_diff(*q)).max().unwrap();
        let differ = x.iter().zip(&y).filter(|(p, q)| p != q).count();
        eprintln!("frame {k}: {differ} channel values differ, by at most {worst}");
        assert!(worst <= 1, "{name}: {worst} grey levels");
        lit += x.iter().filter(|v| **v > 0).count();
    }
    assert!(lit > 1000, "the mockup is in the frames ({lit} lit channel values)");

    // The lamp lights the twin, the exposure follows the schedule: a solution whose distance
    // curve the trajectory does not follow (the target stays at d_ref) gives frames brighter by
    // the factor, and the summary reports the mismatch.
    let (stale, c) = (dir.path().join("stale"), dir.path().join("c"));
    let (flat, d) = (dir.path().join("flat"), dir.path().join("d"));
    write_leg(&stale, "5.1", &[], Some(&distance_curves()));
    write_leg(&flat, "5.1", &[], None);
    let s = export_with(&stale, &c, &opts()).unwrap();
    export_with(&flat, &d, &opts()).unwrap();
    let p = read_piece(&stale.join("legs/5.1")).unwrap();
    let d_ref = facility().distance_of(X3);
    let e = s.legs[0].exposure.as_ref().unwrap();
    let most = (0..N)
        .map(|k| (p.distance(k).unwrap() - d_ref).abs())
        .fold(0.0, f64::max);
    assert!((e.max_lamp_distance_diff_m - most).abs() < 1e-9 && most > 0.05, "{e:?}");
    for k in 0..N {
        let name = format!("frames/5.1_{k:05}.png");
        let sum = |v: Vec<u8>| v.iter().map(|x| *x as f64).sum::<f64>();
        let ratio = sum(read_png(&c.join(&name))) / sum(read_png(&d.join(&name)));
        eprintln!(
            "frame {k}: brightness ratio {ratio:.4}, exposure factor {:.4}",
            p.exposure(k)
        );
        assert!(
            (ratio - p.exposure(k)).abs() < 0.01,
            "{k}: {ratio} vs {}",
            p.exposure(k)
        );
    }
}

/// Grey-level sums and the largest per-pixel difference of two frames' RGB.
fn compare(a: &[u8], b: &[u8]) -> (u64, u64, u8) {
    let sum = |v: &[u8]| v.iter().map(|x| *x as u64).sum::<u64>();
    let worst = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
    (sum(a), sum(b), worst)
}

#[test]
fn falloff_and_exposure_gain_cancel_and_the_falloff_alone_darkens() {
    let cam = CameraModel {
        fx: 200.0,
        fy: 200.0,
        cx: 63.5,
        cy: 63.5,
        width: 128,
        height: 128,
        ..CameraModel::default()
    };
    let rays = cam.ray_table_supersampled(2);
    // Camera 1 m from the target along -x_F, lamp at 60 deg phase; the target moved along the
    // lamp axis from d_ref = 1.6 m to d = 1.9 m (the camera with it: the view is the same).
    let s = Vector3::new(-0.5, 0.0, 0.75f64.sqrt());
    let a = [0.1, 0.08, 0.06];
    let c_fc = Matrix3::from_columns(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
    let (d_ref, d) = (1.6, 1.9);
    let lamp = Vector3::new(1.0, 0.0, 0.0) + s * d_ref;
    let at = |dist: f64| {
        let p_t = lamp - s * dist;
        (
            Pose::new(c_fc, p_t - Vector3::x()),
            Pose::new(rodrigues(&Vector3::z(), 0.3), p_t),
        )
    };
    let ((c0, t0), (c1, t1)) = (at(d_ref), at(d));
    let factor = raffaello::curves::exposure_factor(d, d_ref);
    let base = RenderOptions {
        draw_leds: false,
        ..RenderOptions::default()
    };
    let both = frame_render_options(&base, d, d_ref, factor);
    assert!((both.irradiance - (d_ref / d).powi(2)).abs() < 1e-15 && both.exposure == factor);
    let falloff = RenderOptions {
        exposure: 1.0,
        ..both.clone()
    };
    for shape in [Shape::procedural(a, 16, 5), Shape::Ellipsoid(a)] {
        let reference = render_frame_shape(&rays, &base, &c0, &t0, &shape, &s, &[]);
        // Falloff and gain: the reference within a grey level.
        let f = render_frame_shape(&rays, &both, &c1, &t1, &shape, &s, &[]);
        let (s0, s1, worst) = compare(&reference.rgb, &f.rgb);
        let differ = reference.rgb.iter().zip(&f.rgb).filter(|(x, y)| x != y).count();
        eprintln!(
            "{} px on the body: {differ} channel values differ, by at most {worst}",
            f.target_pixels
        );
        assert!(worst <= 1, "{worst} grey levels");
        assert!((s1 as f64 / s0 as f64 - 1.0).abs() < 1e-3, "{s0} {s1}");
        assert_eq!(f.target_pixels, reference.target_pixels);
        // The falloff alone: darker by (d_ref / d)^2 = 0.709 (rounding to grey levels aside).
        let g = render_frame_shape(&rays, &falloff, &c1, &t1, &shape, &s, &[]);
        let (_, s2, _) = compare(&reference.rgb, &g.rgb);
        let ratio = s2 as f64 / s0 as f64;
        eprintln!(
            "falloff alone: brightness ratio {ratio:.5} (d_ref/d)^2 = {:.5}",
            (d_ref / d).powi(2)
        );
        assert!((ratio - (d_ref / d).powi(2)).abs() < 0.01, "brightness ratio {ratio}");
        assert!(reference.rgb.iter().zip(&g.rgb).all(|(x, y)| y <= x));
        // The gain alone (the exposure at d, the lamp at d_ref): brighter, as far as it clips.
        let gain = RenderOptions {
            irradiance: 1.0,
            ..both.clone()
        };
        let h = render_frame_shape(&rays, &gain, &c0, &t0, &shape, &s, &[]);
        assert!(h.rgb.iter().map(|x| *x as u64).sum::<u64>() > s0);
        // The reference renderer (ray casting) applies them the same way.
        let traced = render_frame_traced(&rays, &both, &c1, &t1, &shape, &s, &[]);
        let traced_ref = render_frame_traced(&rays, &base, &c0, &t0, &shape, &s, &[]);
        let (_, _, worst) = compare(&traced_ref.rgb, &traced.rgb);
        assert!(worst <= 1, "traced: {worst} grey levels");
    }
}
