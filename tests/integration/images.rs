//! Images the lab can train on (issue 40): the default frames held byte for byte, the masks
//! against the geometry, the whole scene against the mockup-only frame, the cleaning round trip
//! without a lab photo, and `clean`'s refusals.
//!
//! Input: `tests/data/images/map_5.1`, leg 5.1 of the demo mission mapped at 1/2000 (a copy of
//! `results/reference/map_1_2000/legs/5.1` as it was when the scene renderer was written).

use nalgebra::Vector3;
use raffaello::camera::{CameraModel, LedSpec, RenderOptions, Shape};
use raffaello::clean::{clean_cmd, clean_photo, read_photo, CleanError};
use raffaello::dataset::{export_with, ExportOptions, FrameLabel};
use raffaello::products::{read_piece, MappedPiece, TrajectoryRow};
use raffaello::raster::{render_frame_shape, render_scene, scene_masks, View};
use raffaello::relabel::joint_columns;
use raffaello::scene::{Class, Part, Scene, SceneKind, SceneRays, Solid, FLAG_PART_SHADOW, FLAG_SILHOUETTE};
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/images")
}

fn map() -> PathBuf {
    data().join("map_5.1")
}

/// FNV-1a, 64 bits.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

fn grey_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let p = read_photo(path).unwrap();
    assert_eq!(p.channels, 1, "{}", path.display());
    (p.width, p.height, p.data)
}

#[test]
fn default_frames_are_held_byte_for_byte() {
    let golden: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data().join("default_frames.json")).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = ExportOptions {
        every: 60,
        ..ExportOptions::default()
    };
    let s = export_with(&map(), dir.path(), &opts).unwrap();
    assert_eq!(s.frames, 4);
    let frames = golden["frames"].as_object().unwrap();
    assert_eq!(frames.len(), 4);
    for (name, hash) in frames {
        let bytes = std::fs::read(dir.path().join("frames").join(name)).unwrap();
        assert_eq!(
            format!("{:016x}", fnv(&bytes)),
            hash.as_str().unwrap(),
            "{name} changed"
        );
        // Its mask: the same size, classes of the mockup-only scene only.
        let (w, h, m) = grey_png(&dir.path().join("masks").join(name));
        assert_eq!((w, h), (1024, 1024));
        assert!(m.iter().all(|&c| c <= Class::Dots.index()), "{name}");
    }
    let classes: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("masks/classes.json")).unwrap()).unwrap();
    let names: Vec<&str> = classes["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["background", "asteroid", "plug", "dots", "arm", "cage", "lamp"]);
}

/// The mockup, its dots and the rays of the dataset's defaults for a piece.
fn setup(p: &MappedPiece) -> (Shape, Vec<LedSpec>, SceneRays) {
    let d = ExportOptions::default();
    let shape = raffaello::scene::mockup_shape(&p.facility, p.scale, d.shape_seed, d.shape_level).unwrap();
    let a = p.facility.mockup.semi_axes.map(|x| x * p.scale);
    let leds = LedSpec::pattern_on(&shape, &LedSpec::default_pattern(a), 0.01 * a[2]);
    (shape, leds, SceneRays::new(&p.facility.camera, d.supersampling))
}

#[test]
fn labels_carry_the_masks_numbers_and_max_occlusion_drops_frames() {
    let dir = tempfile::tempdir().unwrap();
    let full = ExportOptions {
        every: 60,
        scene: SceneKind::Full,
        ..ExportOptions::default()
    };
    let s = export_with(&map(), &dir.path().join("a"), &full).unwrap();
    let images = s.images.as_ref().unwrap();
    assert_eq!(images.scene, SceneKind::Full);
    let mut fractions = Vec::new();
    for k in [0, 60, 120, 180] {
        let name = format!("5.1_{k:05}");
        let l: FrameLabel =
            raffaello::products::read_json(&dir.path().join(format!("a/labels/{name}.json")), "label").unwrap();
        let im = l.image.clone().expect("image fields");
        let (_, _, m) = grey_png(&dir.path().join(format!("a/masks/{name}.png")));
        let count = |c: Class| m.iter().filter(|&&x| x == c.index()).count();
        assert_eq!(im.asteroid_visible_px, count(Class::Asteroid), "{name}");
        assert!(count(Class::Arm) > 0 && count(Class::Cage) > 0, "{name}");
        assert!(im.asteroid_silhouette_px >= im.asteroid_visible_px);
        let hidden =
            im.occluded_by.plug + im.occluded_by.dots + im.occluded_by.arm + im.occluded_by.cage + im.occluded_by.lamp;
        assert_eq!(hidden, im.asteroid_silhouette_px - im.asteroid_visible_px);
        assert!((im.occluded_fraction - hidden as f64 / im.asteroid_silhouette_px as f64).abs() < 1e-12);
        assert_eq!(im.occlusion_flagged, im.occluded_fraction > 0.1);
        // The bounding box holds every asteroid pixel and touches one on each side.
        let [u0, v0, u1, v1] = im.asteroid_bbox.unwrap();
        let inside = |i: usize| {
            let (u, v) = ((i % 1024) as u32, (i / 1024) as u32);
            u >= u0 && u <= u1 && v >= v0 && v <= v1
        };
        assert!(m
            .iter()
            .enumerate()
            .all(|(i, &c)| c != Class::Asteroid.index() || inside(i)));
        // The label round-trips through its own schema (relabel and clean read it).
        let back: FrameLabel = serde_json::from_str(&serde_json::to_string(&l).unwrap()).unwrap();
        assert_eq!(back, l);
        fractions.push(im.occluded_fraction);
    }
    // --max-occlusion: frames above it are neither written nor labelled, and are listed.
    fractions.sort_by(f64::total_cmp);
    let cut = fractions[1];
    let above = fractions.iter().filter(|&&f| f > cut).count();
    assert!(above > 0, "{fractions:?}");
    let dropped = ExportOptions {
        max_occlusion: Some(cut),
        ..full
    };
    let s = export_with(&map(), &dir.path().join("b"), &dropped).unwrap();
    let images = s.images.unwrap();
    assert_eq!((s.frames, images.dropped_occluded.len()), (4 - above, above));
    for name in &images.dropped_occluded {
        assert!(!dir.path().join(format!("b/frames/{name}.png")).exists());
        assert!(!dir.path().join(format!("b/masks/{name}.png")).exists());
        assert!(!dir.path().join(format!("b/labels/{name}.json")).exists());
    }
    let poses = std::fs::read_to_string(dir.path().join("b/poses.csv")).unwrap();
    assert_eq!(poses.lines().count(), 1 + s.frames);
}

/// The class of the first surface along the pixel centre's ray, by direct ray casting of the
/// mockup (BVH) and of the scene's parts.
fn cast_class(
    cam: &CameraModel,
    camera: &raffaello::rotation::Pose,
    target: &raffaello::rotation::Pose,
    shape: &Shape,
    scene: &Scene,
    u: u32,
    v: u32,
) -> (Class, bool) {
    let (ray_c, und) = cam.pixel_ray(u as f64, v as f64);
    assert!(und.converged);
    let o = camera.p;
    let d = camera.r * ray_c;
    // The mockup in T.
    let inv = target.inverse();
    let t_m = shape.intersect(&inv.apply(&o), &(inv.r * d), 0.0).map(|h| h.t);
    let mut best = (
        t_m.unwrap_or(f64::INFINITY),
        if t_m.is_some() {
            Class::Asteroid
        } else {
            Class::Background
        },
    );
    for p in &scene.parts {
        if let Some(h) = p.solid.first_hit(&o, &d, 0.0) {
            if h.t < best.0 {
                best = (h.t, p.class);
            }
        }
    }
    (best.1, t_m.is_some())
}

#[test]
fn masks_are_the_first_surface_along_each_pixels_ray() {
    let p = read_piece(&map().join("legs/5.1")).unwrap();
    let (shape, _, rays) = setup(&p);
    let cam = p.facility.camera.clone();
    let mut checked = 0;
    let mut differ = Vec::new();
    for k in [30, 150] {
        let (camera, target) =
            raffaello::mapping::payload_poses(&p.facility, p.scale, p.hemisphere, &p.q[0][k], &p.q[1][k]);
        let scene = Scene::build(SceneKind::Full, &p.model(), &p.q[1][k], p.rail_state(k)[0], &target);
        let (_, m) = scene_masks(
            &rays,
            &RenderOptions::default(),
            &View {
                camera_pose: &camera,
                target_pose: &target,
                sun_dir: &p.facility.lamp_axis(),
            },
            &shape,
            &[],
            &scene,
        );
        // Every 7th pixel of every 7th row, and every pixel of a band across the mockup's limb.
        let mut pixels: Vec<(u32, u32)> = (0..1024)
            .step_by(7)
            .flat_map(|v| (0..1024).step_by(7).map(move |u| (u, v)))
            .collect();
        pixels.extend((0..1024).map(|u| (u, 512)));
        for (u, v) in pixels {
            let i = (v * 1024 + u) as usize;
            let (c, sil) = cast_class(&cam, &camera, &target, &shape, &scene, u, v);
            checked += 1;
            if m.class[i] != c.index() || (m.flags[i] & FLAG_SILHOUETTE != 0) != sil {
                differ.push((k, u, v, m.class[i], c));
            }
        }
    }
    // The raster names the mockup's triangles; the BVH is the reference: the same class on all
    // but the rarest sub-pixel slivers.
    assert!(
        differ.len() * 2000 <= checked,
        "{} of {checked}: {:?}",
        differ.len(),
        &differ[..differ.len().min(10)]
    );
}

#[test]
fn analytic_scene_masks_are_exact_and_the_arm_hides_a_dot() {
    // An ellipsoid mockup 1 m ahead, a capsule crossing in front of its left half, the cage around.
    let cam = CameraModel {
        width: 160,
        height: 120,
        fx: 150.0,
        fy: 150.0,
        cx: 79.5,
        cy: 59.5,
        ..CameraModel::default()
    };
    let camera = raffaello::rotation::Pose::new(nalgebra::Matrix3::identity(), Vector3::zeros());
    let target = raffaello::rotation::Pose::new(nalgebra::Matrix3::identity(), Vector3::new(0.0, 0.0, 1.0));
    let shape = Shape::Ellipsoid([0.3, 0.2, 0.2]);
    let arm = Part {
        name: "arm".into(),
        class: Class::Arm,
        solid: Solid::Capsule {
            a: Vector3::new(-0.075, -0.5, 0.6),
            b: Vector3::new(-0.075, 0.5, 0.6),
            r: 0.04,
        },
        albedo: 0.3,
        casts_shadow: true,
    };
    let cage = Part {
        name: "cage".into(),
        class: Class::Cage,
        solid: Solid::Interior {
            c: Vector3::new(0.0, 0.0, 1.0),
            axes: [Vector3::x(), Vector3::y(), Vector3::z()],
            half: [3.0, 3.0, 2.0],
        },
        albedo: 0.05,
        casts_shadow: false,
    };
    let s_f = Vector3::new(0.3, -0.2, -1.0).normalize();
    let scene = Scene {
        kind: SceneKind::Full,
        parts: vec![arm, cage],
        lamp_point: Vector3::new(0.0, 0.0, 1.0) + s_f * 1.5,
        lamp_axis: s_f,
    };
    // One dot on the near face behind the arm, one in the open.
    let dot = |x: f64, y: f64| LedSpec {
        position: [x, y, -0.199],
        normal: [0.0, 0.0, -1.0],
        ..LedSpec::default()
    };
    let leds = [dot(-0.1, 0.0), dot(0.1, 0.0)];
    let rays = SceneRays::new(&cam, 2);
    let opts = RenderOptions::default();
    let (f, m) = render_scene(
        &rays,
        &opts,
        &View {
            camera_pose: &camera,
            target_pose: &target,
            sun_dir: &s_f,
        },
        &shape,
        &leds,
        &scene,
    );
    let mut dots = 0;
    for v in 0..120 {
        for u in 0..160 {
            let i = (v * 160 + u) as usize;
            let (c, sil) = cast_class(&cam, &camera, &target, &shape, &scene, u, v);
            assert_eq!(m.surface[i], c.index(), "({u}, {v})");
            assert_eq!(m.flags[i] & FLAG_SILHOUETTE != 0, sil, "({u}, {v})");
            if m.class[i] == Class::Dots.index() {
                dots += 1;
                assert_eq!(f.rgb[3 * i], 255);
            }
        }
    }
    // The dot behind the arm is hidden (its segment to the camera crosses the capsule).
    assert!(!f.leds[0].visible && f.leds[1].visible, "{:?}", f.leds);
    assert!(dots > 0);
    // The mockup-only scene is the reference's frame, and the whole scene shows it wherever
    // only the mockup is seen and nothing shadows it.
    let bare = Scene {
        kind: SceneKind::Mockup,
        parts: Vec::new(),
        ..scene.clone()
    };
    let (alone, alone_m) = render_scene(
        &rays,
        &opts,
        &View {
            camera_pose: &camera,
            target_pose: &target,
            sun_dir: &s_f,
        },
        &shape,
        &leds,
        &bare,
    );
    let reference = render_frame_shape(&rays.rays, &opts, &camera, &target, &shape, &s_f, &leds);
    assert_eq!(alone.rgb, reference.rgb);
    assert!(alone.leds.iter().all(|l| l.visible));
    let mut same = 0;
    for i in 0..160 * 120 {
        let only_mockup = m.flags[i] & !(Class::Asteroid.bit() | FLAG_SILHOUETTE) == 0;
        if only_mockup && m.class[i] == Class::Asteroid.index() && alone_m.class[i] == Class::Asteroid.index() {
            assert_eq!(f.rgb[3 * i], alone.rgb[3 * i], "pixel {i}");
            same += 1;
        }
    }
    assert!(same > 1000, "{same}");
    let st = m.stats();
    assert!(st.occluded_by.arm > 0 && st.occluded_fraction > 0.0);
}

/// `(u, v)` pixels where `a` and `b` differ.
fn differing(a: &[u8], b: &[u8], channels: usize) -> Vec<usize> {
    (0..a.len() / channels)
        .filter(|&i| a[i * channels..(i + 1) * channels] != b[i * channels..(i + 1) * channels])
        .collect()
}

#[test]
fn cleaning_a_full_scene_frame_gives_the_mockup_only_frame() {
    let p = read_piece(&map().join("legs/5.1")).unwrap();
    let (shape, leds, rays) = setup(&p);
    let opts = RenderOptions::default();
    let s_f = p.facility.lamp_axis();
    let margin = p.facility.images.removal_margin_px;
    let (mut maes, mut shadowed) = (Vec::new(), 0);
    let model = p.model();
    for k in [0, 120] {
        let (camera, target) = model.payload_poses(&p.q[0][k], &p.q[1][k], p.facility.rail.position);
        let view = View {
            camera_pose: &camera,
            target_pose: &target,
            sun_dir: &s_f,
        };
        let full = Scene::build(SceneKind::Full, &model, &p.q[1][k], p.rail_state(k)[0], &target);
        let (photo, full_masks) = render_scene(&rays, &opts, &view, &shape, &leds, &full);
        let (alone, _) = render_scene(&rays, &opts, &view, &shape, &leds, &Scene::mockup_only(&p.facility));
        let no_dots = RenderOptions {
            draw_leds: false,
            ..opts.clone()
        };
        let dot_free = render_frame_shape(&rays.rays, &no_dots, &camera, &target, &shape, &s_f, &leds);
        // The masks `clean` renders (no shading) are the shaded frame's.
        let (_, masks) = scene_masks(&rays, &opts, &view, &shape, &leds, &full);
        assert_eq!((&masks.class, &masks.surface), (&full_masks.class, &full_masks.surface));
        let as_photo = raffaello::clean::Photo {
            width: photo.width,
            height: photo.height,
            channels: 3,
            data: photo.rgb.clone(),
        };
        let c = clean_photo(&as_photo, &masks, margin);
        // Outside the removal mask: the mockup-only frame, except where the arm or the plug
        // shadows the asteroid (the lab's own shadow, kept as the photo has it).
        for i in differing(&c.photo.data, &alone.rgb, 3) {
            if !c.removal[i] {
                assert!(full_masks.flags[i] & FLAG_PART_SHADOW != 0, "sample {k} pixel {i}");
                shadowed += 1;
            }
        }
        // Inside: black or inpainted.
        let mut err = (0.0, 0usize);
        for i in 0..c.removal.len() {
            if c.removal[i] {
                if c.inpainted[i] {
                    err.0 += (c.photo.data[3 * i] as f64 - dot_free.rgb[3 * i] as f64).abs();
                    err.1 += 1;
                } else {
                    assert_eq!(&c.photo.data[3 * i..3 * i + 3], &[0, 0, 0], "sample {k} pixel {i}");
                }
            }
        }
        // The asteroid the removal mask does not touch is the mockup-only frame's.
        let kept_asteroid = (0..c.removal.len())
            .filter(|&i| !c.removal[i] && masks.class[i] == Class::Asteroid.index())
            .count();
        assert!(kept_asteroid > 50_000, "{kept_asteroid}");
        assert!(err.1 > 50, "inpainted {}", err.1);
        maes.push(err.0 / err.1 as f64);
    }
    println!("inpainting MAE of the dot pixels against the dot-free frame: {maes:?} grey levels; {shadowed} px in the arm's or plug's shadow");
    // Harmonic filling of 3 px dots (grown by the margin) on the shaded regolith: a few grey levels.
    assert!(maes.iter().all(|&e| e < 12.0), "{maes:?}");
}

/// A recording of `samples` with the planned joints; robot 2's joint 1 of sample `bad` set to
/// `value` when given.
fn recording(rows: &[TrajectoryRow], samples: &[usize], bad: Option<(usize, f64)>) -> String {
    let mut s = joint_columns(
        &raffaello::kinematics::GP12,
        raffaello::roles::Roles::BUILT_IN,
        raffaello::roles::Robot::Camera,
    )
    .join(",");
    s.insert_str(0, "time,");
    s.push('\n');
    for &k in samples {
        let r = &rows[k];
        let [q1, mut q2] = r.q_lab();
        if let Some((b, v)) = bad {
            if b == k {
                q2[0] = v;
            }
        }
        let vals: Vec<String> = std::iter::once(r.rail)
            .chain(q1)
            .chain(q2)
            .map(|v| format!("{v:?}"))
            .collect();
        s.push_str(&format!("{:?},{}\n", r.t_facility - rows[0].t_facility, vals.join(",")));
    }
    s
}

#[test]
fn clean_writes_every_file_and_refuses_bad_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let rows = TrajectoryRow::read_all(&map().join("legs/5.1/trajectory.csv")).unwrap();
    // The dataset (camera.json, labels) and full-scene frames standing in for the lab's photos.
    let ds = root.join("ds");
    export_with(
        &map(),
        &ds,
        &ExportOptions {
            every: 120,
            ..ExportOptions::default()
        },
    )
    .unwrap();
    let full = root.join("full");
    export_with(
        &map(),
        &full,
        &ExportOptions {
            every: 120,
            scene: SceneKind::Full,
            ..ExportOptions::default()
        },
    )
    .unwrap();
    let photos = root.join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    std::fs::copy(full.join("frames/5.1_00120.png"), photos.join("5.1_00120.png")).unwrap();
    let rec = root.join("rec.csv");
    std::fs::write(&rec, recording(&rows, &[0, 120], None)).unwrap();
    let out = root.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let s = clean_cmd(&map(), &rec, None, &photos, &ds, &out).unwrap();
    assert_eq!(s.frames.len(), 1);
    let f = &s.frames[0];
    assert!(f.removed_px > 0 && f.inpainted_px > 0 && f.removed_px == f.blackened_px + f.inpainted_px);
    for sub in [
        "masks/5.1_00120.png",
        "removal/5.1_00120.png",
        "cleaned/5.1_00120.png",
        "labels/5.1_00120.json",
        "masks/classes.json",
        "labels.json",
        "summary.json",
    ] {
        assert!(out.join(sub).is_file(), "{sub}");
    }
    let l: FrameLabel = raffaello::products::read_json(&out.join("labels/5.1_00120.json"), "label").unwrap();
    let im = l.image.unwrap();
    assert_eq!(
        (im.scene, im.asteroid_visible_px),
        (SceneKind::Full, f.asteroid_visible_px)
    );
    assert_eq!(l.leds.len(), 6);
    // The cleaned photo, read back, is the dataset's mockup-only frame outside the removal mask.
    let cleaned = read_photo(&out.join("cleaned/5.1_00120.png")).unwrap();
    let alone = read_photo(&ds.join("frames/5.1_00120.png")).unwrap();
    let (_, _, removal) = grey_png(&out.join("removal/5.1_00120.png"));
    assert!(differing(&cleaned.data, &alone.data, 3)
        .iter()
        .all(|&i| removal[i] != 0 || im.asteroid_part_shadow_px > 0));
    assert_eq!(
        removal
            .iter()
            .filter(|&&r| r == raffaello::clean::REMOVAL_INPAINTED)
            .count(),
        f.inpainted_px
    );

    // Refusals, each naming the file, each before anything is written.
    let fresh = |name: &str| {
        let o = root.join(name);
        std::fs::create_dir_all(&o).unwrap();
        o
    };
    let empty = |o: &Path| std::fs::read_dir(o).unwrap().next().is_none();
    // A photo of another size.
    let small = root.join("small");
    std::fs::create_dir_all(&small).unwrap();
    let bytes = raffaello::camera::png_gray(64, 48, &[0; 64 * 48]).unwrap();
    std::fs::write(small.join("5.1_00000.png"), bytes).unwrap();
    let o = fresh("o1");
    let e = clean_cmd(&map(), &rec, None, &small, &ds, &o).unwrap_err();
    assert!(
        matches!(e, CleanError::Photo { .. })
            && e.to_string().contains("5.1_00000.png")
            && e.to_string().contains("64 x 48"),
        "{e}"
    );
    assert!(empty(&o));
    // A frame with no recorded joints.
    let rec0 = root.join("rec0.csv");
    std::fs::write(&rec0, recording(&rows, &[0], None)).unwrap();
    let o = fresh("o2");
    let e = clean_cmd(&map(), &rec0, None, &photos, &ds, &o)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("5.1_00120.png") && e.contains("no recorded joint state"),
        "{e}"
    );
    assert!(empty(&o));
    // Joints outside their limits: file, line and joint.
    let rec_bad = root.join("bad.csv");
    std::fs::write(&rec_bad, recording(&rows, &[0, 120], Some((120, 4.0)))).unwrap();
    let o = fresh("o3");
    let e = clean_cmd(&map(), &rec_bad, None, &photos, &ds, &o)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.csv:3: field `r2_joint_1_s`") && e.contains("outside"),
        "{e}"
    );
    assert!(empty(&o));
    // A camera.json that is not the piece's camera.
    let other = root.join("other_ds");
    std::fs::create_dir_all(other.join("labels")).unwrap();
    let mut cam: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ds.join("camera.json")).unwrap()).unwrap();
    cam["distCoeffs"][0] = serde_json::json!(-0.2);
    std::fs::write(other.join("camera.json"), serde_json::to_string(&cam).unwrap()).unwrap();
    let o = fresh("o4");
    let e = clean_cmd(&map(), &rec, None, &photos, &other, &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("camera.json") && e.contains("distCoeffs"), "{e}");
    assert!(empty(&o));
    // A photo not named by a frame of the piece.
    let stray = root.join("stray");
    std::fs::create_dir_all(&stray).unwrap();
    std::fs::copy(photos.join("5.1_00120.png"), stray.join("IMG_0001.png")).unwrap();
    let o = fresh("o5");
    let e = clean_cmd(&map(), &rec, None, &stray, &ds, &o).unwrap_err().to_string();
    assert!(e.contains("IMG_0001.png") && e.contains("not named by a frame"), "{e}");
    assert!(empty(&o));
}

#[test]
fn clean_through_the_binary_leaves_nothing_on_refusal() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let rows = TrajectoryRow::read_all(&map().join("legs/5.1/trajectory.csv")).unwrap();
    let ds = root.join("ds");
    export_with(
        &map(),
        &ds,
        &ExportOptions {
            every: 180,
            frames: false,
            ..ExportOptions::default()
        },
    )
    .unwrap();
    let photos = root.join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    let bytes = raffaello::camera::png_gray(1024, 1000, &vec![0; 1024 * 1000]).unwrap();
    std::fs::write(photos.join("5.1_00000.png"), bytes).unwrap();
    std::fs::write(root.join("rec.csv"), recording(&rows, &[0], None)).unwrap();
    let map_s = map().display().to_string();
    let o = crate::common::run_in(
        root,
        &[
            "clean",
            &map_s,
            "--joints",
            "rec.csv",
            "--photos",
            "photos",
            "--dataset",
            "ds",
            "--out",
            "cleaned",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("5.1_00000.png") && err.contains("1024 x 1000"), "{err}");
    assert!(!root.join("cleaned").exists());
}
