//! Frames, masks, the whole scene and cleaning per second (issue 40), per body: the dataset's
//! default scene (1024 x 1024 camera, 2 x 2 rays per pixel, the procedural level-7 mockup of seed
//! 16, self-shadowing) on the poses of mapped leg 5.1 at 1/2000
//! (`results/reference/map_1_2000/legs/5.1`), with the leg's mockup (Itokawa) and with a
//! Bennu-sized one (semi-axes 282.5 x 267.5 x 254 m: the facility's `[mockup]` changed, so the
//! plug offset and the target pose follow FK as they do in a Bennu map).
//!
//! Per body, interleaved frame by frame: `frame` ([`render_frame_shape`], today's frame),
//! `frame_masks` ([`render_scene`] of the mockup-only scene: the same frame and its masks),
//! `full` ([`render_scene`] of the whole scene), `clean` (what `raffaello clean` does per photo:
//! decode the PNG, [`scene_masks`] at the frame's joints, [`clean_photo`], encode the mask, the
//! removal mask and the cleaned photo), and the PNG encoding of a frame and of a mask.
//!
//! `cargo bench --bench images` (add `--profile dev` for the opt-level-2 build) writes
//! `results/bench/images.json`: wall and process CPU seconds per call (mean, median), the load
//! average, and per body the mask overhead `frame_masks / frame - 1`. `IMAGES_FRAMES` (default
//! 12) frames per body, every `IMAGES_EVERY` (default 15) samples.

mod common;

use raffaello::camera::{LedSpec, RenderOptions, Shape};
use raffaello::clean::{clean_photo, read_photo, Photo};
use raffaello::mapping::payload_poses;
use raffaello::products::read_piece;
use raffaello::raster::{render_frame_shape, render_scene, scene_masks, View};
use raffaello::scene::{Scene, SceneKind, SceneRays};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Default)]
struct Times {
    wall: Vec<f64>,
    cpu: f64,
}

impl Times {
    fn time<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let (t, c) = (Instant::now(), common::cpu_seconds());
        let r = f();
        self.wall.push(t.elapsed().as_secs_f64());
        self.cpu += common::cpu_seconds() - c;
        r
    }
    fn json(&self) -> serde_json::Value {
        let n = self.wall.len().max(1) as f64;
        let mean = self.wall.iter().sum::<f64>() / n;
        let mut w = self.wall.clone();
        w.sort_by(f64::total_cmp);
        let median = w.get(w.len() / 2).copied().unwrap_or(f64::NAN);
        serde_json::json!({
            "calls": self.wall.len(),
            "mean_s": mean,
            "median_s": median,
            "per_second": 1.0 / mean,
            "per_second_median": 1.0 / median,
            "cpu_s_per_call": self.cpu / n,
        })
    }
    fn mean(&self) -> f64 {
        self.wall.iter().sum::<f64>() / self.wall.len().max(1) as f64
    }
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let piece =
        read_piece(&root.join("results/reference/map_1_2000/legs/5.1")).expect("mapped leg 5.1 (results/reference)");
    let n_frames = common::env_usize("IMAGES_FRAMES", 12).max(1);
    let every = common::env_usize("IMAGES_EVERY", 15).max(1);
    let opts = RenderOptions::default();
    let tmp = std::env::temp_dir().join(format!("raffaello_images_bench_{}", std::process::id()));
    raffaello::io::create_dir_all(&tmp).expect("temp folder");
    let mut bodies = serde_json::Map::new();
    for (body, semi) in [("itokawa", None), ("bennu", Some([282.5, 267.5, 254.0]))] {
        let mut fac = piece.facility.clone();
        if let Some(a) = semi {
            fac.mockup.semi_axes = a;
            fac.mockup.body = body.into();
        }
        let model = raffaello::leg::LegModel::new(&fac, piece.scale, piece.hemisphere);
        let a = fac.mockup.semi_axes.map(|x| x * piece.scale);
        let t = Instant::now();
        let shape = Shape::procedural(a, 16, raffaello::shape::PROCEDURAL_LEVEL);
        let shape_s = t.elapsed().as_secs_f64();
        let leds = LedSpec::pattern_on(&shape, &LedSpec::default_pattern(a), 0.01 * a[2]);
        let t = Instant::now();
        let rays = SceneRays::new(&fac.camera, 2);
        let rays_s = t.elapsed().as_secs_f64();
        let s_f = fac.lamp_axis();
        let margin = fac.images.removal_margin_px;
        let samples: Vec<usize> = (0..piece.len()).step_by(every).take(n_frames).collect();
        let (mut frame, mut masks, mut full, mut clean, mut png_frame, mut png_mask) = Default::default();
        let (mut body_px, mut occ) = (0usize, Vec::new());
        // Warm-up.
        let (c0, t0) = payload_poses(&fac, piece.scale, piece.hemisphere, &piece.q[0][0], &piece.q[1][0]);
        let _ = render_frame_shape(&rays.rays, &opts, &c0, &t0, &shape, &s_f, &leds);
        for &k in &samples {
            let (cam, tgt) = payload_poses(&fac, piece.scale, piece.hemisphere, &piece.q[0][k], &piece.q[1][k]);
            let f = Times::time(&mut frame, || {
                render_frame_shape(&rays.rays, &opts, &cam, &tgt, &shape, &s_f, &leds)
            });
            body_px += f.target_pixels;
            let alone = Scene::mockup_only(&fac);
            let (g, m) = Times::time(&mut masks, || {
                render_scene(
                    &rays,
                    &opts,
                    &View {
                        camera_pose: &cam,
                        target_pose: &tgt,
                        sun_dir: &s_f,
                    },
                    &shape,
                    &leds,
                    &alone,
                )
            });
            assert_eq!(g.rgb, f.rgb, "the mockup-only scene is today's frame");
            let scene = Scene::build(SceneKind::Full, &model, &piece.q[1][k], piece.rail_state(k)[0], &tgt);
            let (photo, fm) = Times::time(&mut full, || {
                render_scene(
                    &rays,
                    &opts,
                    &View {
                        camera_pose: &cam,
                        target_pose: &tgt,
                        sun_dir: &s_f,
                    },
                    &shape,
                    &leds,
                    &scene,
                )
            });
            occ.push(fm.stats().occluded_fraction);
            let bytes = Times::time(&mut png_frame, || photo.png_bytes().expect("png"));
            let _ = Times::time(&mut png_mask, || m.png_bytes().expect("png"));
            let path = tmp.join(format!("{k}.png"));
            std::fs::write(&path, &bytes).expect("photo");
            Times::time(&mut clean, || {
                let p: Photo = read_photo(&path).expect("read");
                let (_, mk) = scene_masks(
                    &rays,
                    &opts,
                    &View {
                        camera_pose: &cam,
                        target_pose: &tgt,
                        sun_dir: &s_f,
                    },
                    &shape,
                    &leds,
                    &scene,
                );
                let c = clean_photo(&p, &mk, margin);
                let rm: Vec<u8> = c.removal.iter().map(|&r| if r { 255 } else { 0 }).collect();
                let _ = raffaello::camera::png_gray(mk.width, mk.height, &rm).expect("png");
                let _ = mk.png_bytes().expect("png");
                let mut buf = Vec::new();
                {
                    let mut enc = png::Encoder::new(&mut buf, c.photo.width, c.photo.height);
                    enc.set_color(png::ColorType::Rgb);
                    enc.set_depth(png::BitDepth::Eight);
                    let mut w = enc.write_header().expect("png");
                    w.write_image_data(&c.photo.data).expect("png");
                }
                buf.len()
            });
            println!(
                "{body} sample {k:4}: frame {:.3} s, +masks {:.3} s, full {:.3} s, clean {:.3} s",
                frame.wall.last().unwrap(),
                masks.wall.last().unwrap(),
                full.wall.last().unwrap(),
                clean.wall.last().unwrap()
            );
        }
        let overhead = masks.mean() / frame.mean() - 1.0;
        let overhead_cpu = masks.cpu / frame.cpu - 1.0;
        println!(
            "{body}: frame {:.1}/s, with masks {:.1}/s (+{:.0} % wall, +{:.0} % CPU), full {:.1}/s, clean {:.1} photos/s",
            1.0 / frame.mean(),
            1.0 / masks.mean(),
            100.0 * overhead,
            100.0 * overhead_cpu,
            1.0 / full.mean(),
            1.0 / clean.mean()
        );
        bodies.insert(
            body.into(),
            serde_json::json!({
                "semi_axes_m": fac.mockup.semi_axes,
                "mean_body_pixels": body_px / samples.len(),
                "setup_s": {"procedural_shape": shape_s, "rays_centres_and_cones": rays_s},
                "frame": frame.json(),
                "frame_masks": masks.json(),
                "mask_overhead_wall": overhead,
                "mask_overhead_cpu": overhead_cpu,
                "full": full.json(),
                "clean": clean.json(),
                "png_frame": png_frame.json(),
                "png_mask": png_mask.json(),
                "full_occluded_fraction": occ,
            }),
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let out = serde_json::json!({
        "machine": common::machine(),
        "load_average_at_end": load.trim(),
        "profile": if cfg!(debug_assertions) { "dev (opt-level 2, debug assertions)" } else { "release" },
        "command": "cargo bench --bench images [--profile dev]",
        "scene": {
            "leg": "results/reference/map_1_2000/legs/5.1 (1/2000)",
            "camera": "1024 x 1024",
            "rays_per_pixel": 4,
            "shape": "procedural seed 16 level 7 (327 680 triangles)",
            "frames_per_body": n_frames,
            "every": every,
        },
        "note": "wall times on a shared machine (the load average is recorded); cpu_s_per_call is the process CPU time (all threads) per call: an idle 2-core machine runs at most 2 / cpu_s_per_call calls per second",
        "bodies": bodies,
    });
    common::write("images", &out);
}
