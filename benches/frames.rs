//! Synthetic frames per second: the dataset's renderer (`camera::render_frame_shape`, the
//! z-buffer / shadow-grid path of `raster`) against the reference ray tracer
//! (`camera::render_frame_traced`) on the dataset's default scene: the 1024 x 1024 camera, 2 x 2
//! rays per pixel, the procedural level-7 mockup (327 680 triangles, seed 16), self-shadowing,
//! the poses of mapped leg 5.1 at 1/2000 (`results/reference/map_1_2000/legs/5.1`, FK of its
//! joints as the dataset takes them).
//!
//! `cargo bench --bench frames` (add `--profile dev` for the opt-level-2 build) writes
//! `results/bench/frames.json` (times per frame of both renderers, interleaved frame by frame,
//! PNG encoding, the pixel differences and the path's counts) and `results/frames/old_vs_new.png`
//! (reference | fast | |difference| x 16, cropped to the body) for three frames.
//! `FRAMES_EVERY` (default 10) picks every K-th sample, `FRAMES_REFERENCE` (default 6) how many
//! of them are also ray traced.

mod common;

use raffaello::camera::{render_frame_traced, Frame, LedSpec, RenderOptions, Shape};
use raffaello::mapping::payload_poses;
use raffaello::products::read_piece;
use raffaello::raster::render_frame_shape;
use std::path::PathBuf;
use std::time::Instant;

/// Grey-level differences of two frames: mean |a - b|, the largest, and the fractions of pixels
/// differing by more than 2, 8 and 32 grey levels.
fn diff(a: &Frame, b: &Frame) -> serde_json::Value {
    let d: Vec<u8> = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .step_by(3)
        .map(|(x, y)| x.abs_diff(*y))
        .collect();
    let n = d.len() as f64;
    let frac = |t: u8| d.iter().filter(|&&x| x > t).count() as f64 / n;
    serde_json::json!({
        "mean_abs": d.iter().map(|&x| x as f64).sum::<f64>() / n,
        "max_abs": d.iter().copied().max().unwrap_or(0),
        "fraction_gt_2": frac(2),
        "fraction_gt_8": frac(8),
        "fraction_gt_32": frac(32),
        "pixels_differing": d.iter().filter(|&&x| x > 0).count(),
        "body_pixels_reference": a.target_pixels,
        "body_pixels_fast": b.target_pixels,
    })
}

/// Reference | fast | |difference| x 16 side by side, cropped to the body's box (grown by 16 px).
fn side_by_side(pairs: &[(Frame, Frame)]) -> (u32, u32, Vec<u8>) {
    let crops: Vec<(usize, usize, usize, usize)> = pairs
        .iter()
        .map(|(a, _)| {
            let (w, h) = (a.width as usize, a.height as usize);
            let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
            for y in 0..h {
                for x in 0..w {
                    if a.rgb[3 * (y * w + x)] > 0 {
                        x0 = x0.min(x);
                        y0 = y0.min(y);
                        x1 = x1.max(x);
                        y1 = y1.max(y);
                    }
                }
            }
            if x1 < x0 {
                return (0, 0, w, h);
            }
            let g = 16;
            (
                x0.saturating_sub(g),
                y0.saturating_sub(g),
                (x1 + g).min(w - 1),
                (y1 + g).min(h - 1),
            )
        })
        .collect();
    let side = crops
        .iter()
        .map(|c| (c.2 - c.0 + 1).max(c.3 - c.1 + 1))
        .max()
        .unwrap_or(1);
    let gap = 8;
    let (w, h) = (3 * side + 2 * gap, pairs.len() * (side + gap) - gap);
    let mut img = vec![40u8; w * h * 3];
    for (r, ((a, b), c)) in pairs.iter().zip(&crops).enumerate() {
        let fw = a.width as usize;
        for y in c.1..=c.3 {
            for x in c.0..=c.2 {
                let i = 3 * (y * fw + x);
                let (ga, gb) = (a.rgb[i], b.rgb[i]);
                let dd = (ga.abs_diff(gb) as u32 * 16).min(255) as u8;
                for (col, px) in [[ga; 3], [gb; 3], [dd, 0, 0]].into_iter().enumerate() {
                    let (ox, oy) = (col * (side + gap) + x - c.0, r * (side + gap) + y - c.1);
                    let j = 3 * (oy * w + ox);
                    img[j..j + 3].copy_from_slice(&px);
                }
            }
        }
    }
    (w as u32, h as u32, img)
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let leg_dir = root.join("results/reference/map_1_2000/legs/5.1");
    let piece = read_piece(&leg_dir).expect("mapped leg 5.1 (results/reference)");
    let every = common::env_usize("FRAMES_EVERY", 10).max(1);
    let n_ref = common::env_usize("FRAMES_REFERENCE", 6);
    let fac = &piece.facility;
    let a = fac.mockup.semi_axes.map(|x| x * piece.scale);
    let t = Instant::now();
    let shape = Shape::procedural(a, 16, raffaello::shape::PROCEDURAL_LEVEL);
    let shape_s = t.elapsed().as_secs_f64();
    let leds = LedSpec::pattern_on(&shape, &LedSpec::default_pattern(a), 0.01 * a[2]);
    let t = Instant::now();
    let rays = fac.camera.ray_table_supersampled(2);
    let rays_s = t.elapsed().as_secs_f64();
    let opts = RenderOptions::default();
    let s_f = fac.lamp_axis();
    let samples: Vec<usize> = (0..piece.len()).step_by(every).collect();
    let poses: Vec<_> = samples
        .iter()
        .map(|&k| payload_poses(fac, piece.scale, piece.hemisphere, &piece.q[0][k], &piece.q[1][k]))
        .collect();
    // The reference frames: spread over the leg.
    let ref_idx: Vec<usize> = (0..n_ref.min(poses.len()))
        .map(|i| i * poses.len() / n_ref.min(poses.len()).max(1))
        .collect();

    // Warm-up (page in the ray table and the mesh).
    let _ = render_frame_shape(&rays, &opts, &poses[0].0, &poses[0].1, &shape, &s_f, &leds);

    let mut fast_s = Vec::new();
    let mut ref_s = Vec::new();
    let mut png_s = Vec::new();
    let mut per_frame = Vec::new();
    let mut pairs = Vec::new();
    let (mut cpu_fast, mut cpu_ref) = (0.0, 0.0);
    for (i, (cam, tgt)) in poses.iter().enumerate() {
        let t = Instant::now();
        let c0 = common::cpu_seconds();
        let f = render_frame_shape(&rays, &opts, cam, tgt, &shape, &s_f, &leds);
        let dt_fast = t.elapsed().as_secs_f64();
        cpu_fast += common::cpu_seconds() - c0;
        fast_s.push(dt_fast);
        let t = Instant::now();
        let bytes = f.png_bytes().expect("png");
        png_s.push(t.elapsed().as_secs_f64());
        let stats = raffaello::raster::render_mesh(&rays, &opts, cam, tgt, shape_mesh(&shape), &s_f).map(|r| r.2);
        let mut entry = serde_json::json!({
            "sample": samples[i],
            "fast_s": dt_fast,
            "png_bytes": bytes.len(),
            "body_pixels": f.target_pixels,
            "stats": stats,
        });
        if ref_idx.contains(&i) {
            let t = Instant::now();
            let c0 = common::cpu_seconds();
            let g = render_frame_traced(&rays, &opts, cam, tgt, &shape, &s_f, &leds);
            let dt_ref = t.elapsed().as_secs_f64();
            cpu_ref += common::cpu_seconds() - c0;
            ref_s.push(dt_ref);
            entry["reference_s"] = dt_ref.into();
            entry["difference"] = diff(&g, &f);
            println!(
                "sample {:4}: fast {:.4} s, reference {:.3} s, {}",
                samples[i], dt_fast, dt_ref, entry["difference"]
            );
            if pairs.len() < 3 {
                pairs.push((g, f));
            }
        } else {
            println!("sample {:4}: fast {:.4} s", samples[i], dt_fast);
        }
        per_frame.push(entry);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let median = |v: &[f64]| {
        let mut w = v.to_vec();
        w.sort_by(f64::total_cmp);
        w.get(w.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let fast_ref: Vec<f64> = ref_idx.iter().map(|&i| fast_s[i]).collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let out = serde_json::json!({
        "machine": common::machine(),
        "load_average_at_end": load.trim(),
        "profile": if cfg!(debug_assertions) { "dev (opt-level 2, debug assertions)" } else { "release" },
        "command": "cargo bench --bench frames [--profile dev]",
        "scene": {
            "leg": "results/reference/map_1_2000/legs/5.1 (1/2000)",
            "camera": format!("{} x {}", fac.camera.width, fac.camera.height),
            "rays_per_pixel": 4,
            "shape": format!("procedural seed 16 level {} (327 680 triangles)", raffaello::shape::PROCEDURAL_LEVEL),
            "shadows": opts.shadows,
            "photometry": format!("{:?}", opts.photometry),
            "every": every,
        },
        "setup_s": {"procedural_shape": shape_s, "ray_table": rays_s},
        "frames": poses.len(),
        "fast": {
            "mean_s": mean(&fast_s),
            "median_s": median(&fast_s),
            "frames_per_second": 1.0 / mean(&fast_s),
            "frames_per_second_with_png": 1.0 / (mean(&fast_s) + mean(&png_s)),
            "cpu_s_per_frame": cpu_fast / fast_s.len().max(1) as f64,
        },
        "png_encode_mean_s": mean(&png_s),
        "reference": {
            "frames": ref_s.len(),
            "mean_s": mean(&ref_s),
            "fast_mean_s_same_frames": mean(&fast_ref),
            "speedup_same_frames": mean(&ref_s) / mean(&fast_ref),
            "cpu_s_per_frame": cpu_ref / ref_s.len().max(1) as f64,
        },
        "note": "wall times on a shared machine: the load average is recorded; cpu_s_per_frame is the process CPU time (all threads) per frame, about twice the wall time of an idle 2-core machine",
        "per_frame": per_frame,
    });
    common::write("frames", &out);
    let (w, h, img) = side_by_side(&pairs);
    let frame = Frame {
        width: w,
        height: h,
        rgb: img,
        centre_px: None,
        pointing_error_px: None,
        boresight_angle: 0.0,
        leds: Vec::new(),
        target_pixels: 0,
        undistort_failures: 0,
    };
    let path = root.join("results/frames/old_vs_new.png");
    raffaello::io::create_dir_all(path.parent().unwrap()).expect("results/frames");
    frame.write_png(&path).expect("write old_vs_new.png");
    println!("wrote {}", path.display());
    println!(
        "fast: {:.1} frames/s ({:.4} s, {:.3} CPU s), with PNG {:.1} frames/s; reference {:.3} s ({:.3} CPU s), {:.1}x",
        1.0 / mean(&fast_s),
        mean(&fast_s),
        cpu_fast / fast_s.len().max(1) as f64,
        1.0 / (mean(&fast_s) + mean(&png_s)),
        mean(&ref_s),
        cpu_ref / ref_s.len().max(1) as f64,
        mean(&ref_s) / mean(&fast_ref)
    );
}

fn shape_mesh(s: &Shape) -> &raffaello::shape::Mesh {
    match s {
        Shape::Mesh(m) => m,
        Shape::Ellipsoid(_) => panic!("mesh expected"),
    }
}
