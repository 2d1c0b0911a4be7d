//! camera integration tests.

use nalgebra::{Matrix3, Vector3};
use raffaello::camera::{
    observe, render_frame, render_frame_traced, render_frame_with, CameraModel, LedSpec, Photometry, RenderOptions,
    Shape,
};
use raffaello::raster::render_frame_shape;
use raffaello::rotation::{rodrigues, Pose};

/// The camera of the hand-computed cases.
fn hand_camera() -> CameraModel {
    CameraModel {
        fx: 800.0,
        fy: 820.0,
        cx: 320.0,
        cy: 240.0,
        width: 640,
        height: 480,
        k1: 0.1,
        k2: 0.01,
        p1: 0.001,
        p2: 0.002,
        k3: 0.001,
    }
}

#[test]
fn projection_matches_hand_computed_opencv_cases() {
    let cam = hand_camera();
    // Case 1: P = (0.2, -0.1, 1.0). x = 0.2, y = -0.1, r2 = 0.05,
    // R = 1 + 0.1*0.05 + 0.01*0.0025 + 0.001*0.000125 = 1.005025125,
    // xd = 0.2 R + 2*0.001*0.2*(-0.1) + 0.002*(0.05 + 2*0.04)  = 0.201225025,
    // yd = -0.1 R + 0.001*(0.05 + 2*0.01) + 2*0.002*0.2*(-0.1) = -0.1005125125,
    // u = 800 xd + 320 = 480.98002, v = 820 yd + 240 = 157.57973975.
    let p = cam.project(Vector3::new(0.2, -0.1, 1.0)).unwrap();
    assert!((p[0] - 480.98002).abs() < 1e-9, "{p:?}");
    assert!((p[1] - 157.57973975).abs() < 1e-9, "{p:?}");
    // Case 2: P = (0.6, 0.3, 2.0). x = 0.3, y = 0.15, r2 = 0.1125,
    // R = 1 + 0.01125 + 0.0001265625 + 0.000001423828125 = 1.011377986328125,
    // xd = 0.3 R + 2*0.001*0.045 + 0.002*(0.1125 + 0.18)  = 0.3040883958984375,
    // yd = 0.15 R + 0.001*(0.1125 + 0.045) + 2*0.002*0.045 = 0.15204419794921875,
    // u = 563.27071671875, v = 364.676_242_318_359_4.
    let p = cam.project(Vector3::new(0.6, 0.3, 2.0)).unwrap();
    assert!((p[0] - 563.27071671875).abs() < 1e-9, "{p:?}");
    assert!((p[1] - 364.676_242_318_359_4).abs() < 1e-9, "{p:?}");
    // Projection is homogeneous in depth.
    let q = cam.project(Vector3::new(0.3, 0.15, 1.0)).unwrap();
    assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
    // The optical axis hits the principal point; behind or in the camera plane: None.
    assert_eq!(cam.project(Vector3::new(0.0, 0.0, 3.0)), Some([320.0, 240.0]));
    assert_eq!(cam.project(Vector3::new(0.1, 0.1, -1.0)), None);
    assert_eq!(cam.project(Vector3::new(0.1, 0.1, 0.0)), None);
}

#[test]
fn opencv_matrices_are_in_opencv_order() {
    let cam = hand_camera();
    assert_eq!(
        cam.camera_matrix(),
        [[800.0, 0.0, 320.0], [0.0, 820.0, 240.0], [0.0, 0.0, 1.0]]
    );
    assert_eq!(cam.dist_coeffs(), [0.1, 0.01, 0.001, 0.002, 0.001]);
    assert!(cam.validate().is_ok());
    assert!(CameraModel { fx: 0.0, ..cam.clone() }.validate().is_err());
    assert!(CameraModel { width: 0, ..cam }.validate().is_err());
}

#[test]
fn distort_undistort_round_trip_on_a_grid() {
    for cam in [hand_camera(), CameraModel::default()] {
        // Ideal normalised grid covering the field of view (and beyond its corners).
        let (hx, hy) = (0.6 * cam.width as f64 / cam.fx, 0.6 * cam.height as f64 / cam.fy);
        let mut worst = 0.0f64;
        for i in 0..=40 {
            for j in 0..=40 {
                let x = -hx + 2.0 * hx * i as f64 / 40.0;
                let y = -hy + 2.0 * hy * j as f64 / 40.0;
                let d = cam.distort(x, y);
                let u = cam.undistort(d[0], d[1]);
                assert!(u.converged, "({x}, {y}): {u:?}");
                worst = worst.max((u.x - x).abs()).max((u.y - y).abs());
            }
        }
        assert!(worst < 1e-9, "worst ideal-coordinate error {worst}");
        // Every pixel centre: pixel -> ray -> project back to the same pixel.
        let mut worst_px = 0.0f64;
        for v in (0..cam.height).step_by(7) {
            for u in (0..cam.width).step_by(7) {
                let (ray, und) = cam.pixel_ray(u as f64, v as f64);
                assert!(und.converged, "pixel ({u}, {v}): {und:?}");
                assert!(und.residual < 1e-12);
                let p = cam.project(ray).unwrap();
                worst_px = worst_px.max((p[0] - u as f64).abs()).max((p[1] - v as f64).abs());
            }
        }
        assert!(worst_px < 1e-9, "worst pixel error {worst_px}");
    }
}

#[test]
fn undistort_reports_points_outside_the_invertible_region() {
    // Strong barrel: xd = x (1 - 0.5 x^2) on y = 0 never exceeds sqrt(2/3) (1 - 1/3) = 0.544.
    let cam = CameraModel {
        k1: -0.5,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        k3: 0.0,
        ..hand_camera()
    };
    let bad = cam.undistort(0.7, 0.0);
    assert!(!bad.converged, "{bad:?}");
    let good = cam.undistort(0.3, 0.1);
    assert!(
        good.converged && good.iterations > 0 && good.residual < 1e-14,
        "{good:?}"
    );
    let d = cam.distort(good.x, good.y);
    assert!((d[0] - 0.3).abs() < 1e-14 && (d[1] - 0.1).abs() < 1e-14);
}

/// 128 x 128 camera with the principal point on pixel (64, 64).
fn small_camera() -> CameraModel {
    CameraModel {
        fx: 200.0,
        fy: 200.0,
        cx: 64.0,
        cy: 64.0,
        width: 128,
        height: 128,
        ..CameraModel::default()
    }
}

/// Camera at the origin of F looking along +x_F, image "up" = +z_F; target at (1, 0, 0) with
/// T = F.
fn scene() -> (Pose, Pose, [f64; 3]) {
    let c_fc = Matrix3::from_columns(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
    (
        Pose::new(c_fc, Vector3::zeros()),
        Pose::new(Matrix3::identity(), Vector3::new(1.0, 0.0, 0.0)),
        [0.1, 0.08, 0.06],
    )
}

fn no_marker() -> RenderOptions {
    RenderOptions {
        centre_marker: false,
        photometry: Photometry::Lambert,
        ..RenderOptions::default()
    }
}

#[test]
fn rendered_frame_is_lambert_lit_and_reports_pointing() {
    let cam = small_camera();
    let rays = cam.ray_table();
    assert_eq!(rays.failures, 0);
    let (c, t, a) = scene();
    // Lamp behind the camera (phase 0): the pixel on the axis sees the normal -x_T head on.
    let f = render_frame_with(&rays, &no_marker(), &c, &t, a, &-Vector3::x(), &[]);
    assert!(f.pointing_error_px.unwrap() < 1e-9);
    assert!(f.boresight_angle < 1e-12);
    let full = (0.85f64 * 255.0).round() as u8;
    assert_eq!(f.pixel(64, 64), [full; 3]);
    for (u, v) in [(0, 0), (127, 0), (0, 127), (127, 127)] {
        assert_eq!(f.pixel(u, v), [0, 0, 0], "background at ({u}, {v})");
    }
    // Silhouette of the ellipsoid seen along its x axis from distance 1: semi-axes
    // b / sqrt(1 - a^2) and c / sqrt(1 - a^2), about pi * 16.1 * 12.1 px.
    let k = 200.0 / (1.0f64 - 0.01).sqrt();
    let expect = std::f64::consts::PI * (k * 0.08) * (k * 0.06);
    assert!(
        (f.target_pixels as f64 / expect - 1.0).abs() < 0.1,
        "{} vs {expect}",
        f.target_pixels
    );
    // Lamp at 45 deg above the camera side: the axis pixel gets albedo cos(45 deg).
    let s = Vector3::new(-1.0, 0.0, 1.0).normalize();
    let f = render_frame_with(&rays, &no_marker(), &c, &t, a, &s, &[]);
    let g = (0.85f64 * 255.0 / 2f64.sqrt()).round() as u8;
    assert_eq!(f.pixel(64, 64), [g; 3]);
    // Lamp overhead (phase 90 deg): the upper half (smaller v, +z_F) is lit, the lower is dark.
    let f = render_frame_with(&rays, &no_marker(), &c, &t, a, &Vector3::z(), &[]);
    assert!(f.pixel(64, 56)[0] > 0);
    assert_eq!(f.pixel(64, 72), [0, 0, 0]);
    // Grey copy and PNG output.
    assert_eq!(f.gray().len(), 128 * 128);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.png");
    f.write_png(&path).unwrap();
    let dec = png::Decoder::new(std::fs::File::open(&path).unwrap());
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (128, 128));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(&buf[..info.buffer_size()], &f.rgb[..]);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "temporary file left behind"
    );
}

#[test]
fn pointing_error_is_the_distance_from_the_principal_point() {
    let cam = small_camera();
    let (c, t, a) = scene();
    // Turn the camera by a small yaw: the centre moves off the principal point.
    let yaw = rodrigues(&Vector3::z(), 0.05);
    let c2 = Pose::new(yaw * c.r, c.p);
    let obs = observe(&cam, &c2, &t, a, &[]);
    let p_c = c2.inverse().apply(&t.p);
    let px = cam.project(p_c).unwrap();
    let e = ((px[0] - 64.0).powi(2) + (px[1] - 64.0).powi(2)).sqrt();
    assert!((obs.pointing_error_px.unwrap() - e).abs() < 1e-12);
    assert!(e > 5.0);
    assert!((obs.boresight_angle - 0.05).abs() < 1e-12);
    // Target behind the camera: no pointing error.
    let behind = Pose::new(t.r, Vector3::new(-1.0, 0.0, 0.0));
    assert_eq!(observe(&cam, &c, &behind, a, &[]).pointing_error_px, None);
}

#[test]
fn leds_on_the_far_side_are_hidden_and_markers_are_drawn() {
    let cam = small_camera();
    let (c, t, a) = scene();
    let leds = LedSpec::default_pattern(a);
    assert!((4..=6).contains(&leds.len()));
    // Every LED sits just outside the ellipsoid.
    for l in &leds {
        let p = Vector3::from(l.position);
        let s = p.component_div(&Vector3::from(a)).norm();
        assert!(s > 1.0 && s < 1.05, "{l:?}");
    }
    // The camera looks along +x_T: the -x LEDs face it, the +x LEDs are behind the body.
    let f = render_frame(&cam, &c, &t, a, &-Vector3::x(), &leds);
    for o in &f.leds {
        let minus_x = leds[o.index].position[0] < 0.0;
        assert_eq!(o.visible, minus_x, "{o:?}");
        if o.visible {
            let px = o.pixel.unwrap();
            assert_eq!(f.pixel(px[0].round() as u32, px[1].round() as u32), [255, 255, 255]);
        }
    }
    assert_eq!(f.visible_leds(), leds.iter().filter(|l| l.position[0] < 0.0).count());
    // An omnidirectional LED right behind the body is hidden; one beside it is seen.
    let hidden = LedSpec {
        position: [0.2, 0.0, 0.0],
        ..LedSpec::default()
    };
    let beside = LedSpec {
        position: [0.0, 0.0, 0.1],
        ..LedSpec::default()
    };
    let obs = observe(&cam, &c, &t, a, &[hidden, beside]);
    assert!(!obs.leds[0].visible && obs.leds[1].visible, "{:?}", obs.leds);
    // The default options draw no marker (training frames); the overlay draws the red cross on
    // the principal point.
    assert_ne!(f.pixel(64, 64), [255, 0, 0]);
    let overlay = RenderOptions {
        centre_marker: true,
        ..RenderOptions::default()
    };
    let f = render_frame_with(&cam.ray_table(), &overlay, &c, &t, a, &-Vector3::x(), &leds);
    assert_eq!(f.pixel(64, 64), [255, 0, 0]);
    assert_eq!(f.pixel(70, 64), [255, 0, 0]);
}

#[test]
fn lommel_seeliger_and_supersampling() {
    let cam = small_camera();
    let (c, t, a) = scene();
    let ls = RenderOptions::default();
    assert_eq!(ls.photometry, Photometry::LommelSeeliger);
    // Phase 0, normal incidence and emission: albedo mu0 / (mu0 + mu) = albedo / 2.
    let f = render_frame_with(&cam.ray_table(), &ls, &c, &t, a, &-Vector3::x(), &[]);
    assert_eq!(f.pixel(64, 64), [(0.85f64 * 255.0 / 2.0).round() as u8; 3]);
    // No limb darkening (unlike Lambert): along the central column no body pixel is darker
    // than the centre; towards the limb (emission more grazing than incidence, the camera being
    // nearer than the lamp) it brightens.
    let centre = f.pixel(64, 64)[0];
    let column: Vec<u8> = (0..128).map(|v| f.pixel(64, v)[0]).filter(|&g| g > 0).collect();
    assert!(column.iter().all(|&g| g >= centre), "{column:?}");
    assert!(column.iter().any(|&g| g > centre + 10), "{column:?}");
    // Supersampled (3x3): same interior, intermediate levels on the silhouette.
    let rays = cam.ray_table_supersampled(3);
    assert_eq!(rays.rays.len(), 128 * 128 * 9);
    let g = render_frame_with(&rays, &ls, &c, &t, a, &-Vector3::x(), &[]);
    assert_eq!(g.pixel(64, 64), f.pixel(64, 64));
    let inner = f.pixel(64, 64)[0];
    let partial = g.rgb.chunks_exact(3).filter(|p| p[0] > 0 && p[0] < inner).count();
    assert!(partial > 20, "{partial} edge pixels with partial coverage");
}

#[test]
fn cratered_shape_renders_with_relief_and_shadows() {
    let cam = small_camera();
    let (c, t, a) = scene();
    let shape = Shape::procedural(a, 16, 5);
    let s = Vector3::new(-1.0, 0.0, 1.0).normalize();
    let opts = RenderOptions::default();
    let f = render_frame_shape(&cam.ray_table(), &opts, &c, &t, &shape, &s, &[]);
    let smooth = render_frame_with(&cam.ray_table(), &opts, &c, &t, a, &s, &[]);
    // The same body size within the relief, but a different (textured) picture.
    let ratio = f.target_pixels as f64 / smooth.target_pixels as f64;
    assert!((ratio - 1.0).abs() < 0.25, "{ratio}");
    let differ = f.rgb.iter().zip(&smooth.rgb).filter(|(x, y)| x != y).count();
    assert!(differ > 300, "{differ}");
    // Shadows: with shadows off, no lit-side pixel is darker than with them on.
    let no_shadow = RenderOptions {
        shadows: false,
        ..opts.clone()
    };
    let g = render_frame_shape(&cam.ray_table(), &no_shadow, &c, &t, &shape, &s, &[]);
    assert!(f.rgb.iter().zip(&g.rgb).all(|(x, y)| x <= y));
    assert!(
        f.rgb.iter().zip(&g.rgb).any(|(x, y)| x < y),
        "no cast shadow at 45 deg incidence"
    );
}

#[test]
fn obj_shape_model_is_loaded_and_scaled() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.obj");
    // A cube of half-size 500 (units do not matter): scaled to the largest semi-axis.
    let mut text = String::new();
    for z in [-500, 500] {
        for y in [-500, 500] {
            for x in [-500, 500] {
                text.push_str(&format!("v {x} {y} {z}\n"));
            }
        }
    }
    for f in ["1 3 4 2", "5 6 8 7", "1 2 6 5", "3 7 8 4", "1 5 7 3", "2 4 8 6"] {
        text.push_str(&format!("f {f}\n"));
    }
    std::fs::write(&path, text).unwrap();
    let shape = Shape::from_obj(&path, [0.1, 0.05, 0.02]).unwrap();
    assert!((shape.radius_bound() - 0.1 * 3f64.sqrt()).abs() < 1e-12);
    let (p, n) = shape.surface_point(&Vector3::x()).unwrap();
    // Smooth (vertex-averaged) normals: outward, mostly along +x on the +x face.
    assert!((p.x - 0.1).abs() < 1e-12 && n.x > 0.9, "{p:?} {n:?}");
    let bad = dir.path().join("missing.obj");
    let e = Shape::from_obj(&bad, [0.1; 3]).unwrap_err().to_string();
    assert!(e.contains("missing.obj"), "{e}");
}

/// The default camera renders a whole 1024 x 1024 frame of the body (its speed is measured by
/// `benches/frames.rs`, not here).
#[test]
fn default_size_frame_covers_the_image() {
    let cam = CameraModel::default();
    let (c, t, a) = scene();
    let f = render_frame(&cam, &c, &t, a, &-Vector3::x(), &LedSpec::default_pattern(a));
    assert_eq!(f.rgb.len(), 1024 * 1024 * 3);
    assert_eq!(f.undistort_failures, 0);
    assert!(f.target_pixels > 1000);
}

/// A seeded view of a body at the origin of F: camera at `dist` [m] along a random direction,
/// looking at the centre turned off it by `off` [rad], lamp at phase angle `phase` [rad] from the
/// camera direction, body attitude random.
fn seeded_view(seed: u64, dist: f64, phase: f64, off: f64) -> (Pose, Pose, Vector3<f64>) {
    let mut rng = raffaello::rng::XorShift64::new(seed);
    let mut unit = || {
        let z: f64 = rng.uniform(-1.0, 1.0);
        let phi = rng.uniform(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        Vector3::new(r * phi.cos(), r * phi.sin(), z)
    };
    let (axis, dir, side) = (unit(), unit(), unit());
    let t = Pose::new(rodrigues(&axis, 2.0), Vector3::zeros());
    let cam_p = dir * dist;
    let perp = side.cross(&dir).normalize();
    let look = rodrigues(&perp, off) * -dir;
    let x = look.cross(&side).normalize();
    let y = look.cross(&x);
    let c = Pose::new(Matrix3::from_columns(&[x, y, look]), cam_p);
    let s = rodrigues(&perp, phase) * dir;
    (c, t, s)
}

/// Grey-level differences: (mean |a - b| over the image, pixels differing by more than 8).
fn grey_diff(a: &[u8], b: &[u8]) -> (f64, usize) {
    let d: Vec<u8> = a.iter().zip(b).step_by(3).map(|(x, y)| x.abs_diff(*y)).collect();
    (
        d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64,
        d.iter().filter(|&&x| x > 8).count(),
    )
}

/// The dataset's renderer (z-buffer and shadow map, `raster`) against the ray tracer it
/// replaces, on seeded views of the cratered mockup: limb and terminator in every view (phase
/// 30 to 150 deg), one view off-centre. Tolerance: the same body pixel count within 0.1 %,
/// mean |difference| below 0.005 grey levels over the image, at most 1e-4 of the pixels (26 of
/// 512 x 512) differing by more than 8 grey levels.
#[test]
fn fast_frames_match_the_ray_tracer() {
    let f = 256.0 / 15f64.to_radians().tan();
    let cam = CameraModel {
        fx: f,
        fy: f,
        cx: 255.5,
        cy: 255.5,
        width: 512,
        height: 512,
        ..CameraModel::default()
    };
    let rays = cam.ray_table_supersampled(2);
    let a = [0.14, 0.075, 0.06];
    let shape = Shape::procedural(a, 16, 6);
    let Shape::Mesh(mesh) = &shape else { panic!("mesh") };
    let opts = RenderOptions::default();
    let mut worst = (0.0f64, 0usize);
    for (seed, dist, phase_deg, off_deg) in [
        (1, 0.9, 30.0, 0.0),
        (2, 0.7, 60.0, 0.0),
        (3, 1.1, 90.0, 0.0),
        (4, 0.8, 110.0, 0.0),
        (5, 1.0, 150.0, 0.0),
        (6, 0.9, 75.0, 9.0),
    ] {
        let (c, t, s) = seeded_view(seed, dist, f64::to_radians(phase_deg), f64::to_radians(off_deg));
        let (rgb, hits, stats) =
            raffaello::raster::render_mesh(&rays, &opts, &c, &t, mesh, &s).expect("the fast path applies");
        let reference = render_frame_traced(&rays, &opts, &c, &t, &shape, &s, &[]);
        let (mean, big) = grey_diff(&reference.rgb, &rgb);
        println!(
            "seed {seed}: body {} vs {hits} px, mean |diff| {mean:.5}, {big} px > 8 levels, {stats:?}",
            reference.target_pixels
        );
        assert!(reference.target_pixels > 5000, "the body is in view");
        let lit = rgb.iter().step_by(3).filter(|&&g| g > 0).count();
        assert!(
            lit > 1000 && lit < hits,
            "limb and terminator in view: {lit} lit of {hits}"
        );
        assert!(
            (hits as f64 / reference.target_pixels as f64 - 1.0).abs() < 1e-3,
            "{hits} vs {}",
            reference.target_pixels
        );
        assert!(mean < 0.005, "mean |diff| {mean}");
        assert!(
            big as f64 <= 1e-4 * (512.0 * 512.0),
            "{big} pixels differ by > 8 levels"
        );
        worst = (worst.0.max(mean), worst.1.max(big));
        // The frame the dataset writes is this image with the LEDs and labels of the reference.
        let leds = LedSpec::pattern_on(&shape, &LedSpec::default_pattern(a), 0.01 * a[2]);
        let frame = render_frame_shape(&rays, &opts, &c, &t, &shape, &s, &leds);
        let traced = render_frame_traced(&rays, &opts, &c, &t, &shape, &s, &leds);
        assert_eq!(frame.leds, traced.leds);
        assert_eq!(frame.centre_px, traced.centre_px);
    }
    println!("worst: mean |diff| {:.5}, {} px > 8 levels", worst.0, worst.1);
}

#[test]
fn fast_frames_are_deterministic_and_fall_back_when_the_body_fills_the_view() {
    let cam = CameraModel {
        width: 256,
        height: 256,
        cx: 127.5,
        cy: 127.5,
        fx: 128.0 / 15f64.to_radians().tan(),
        fy: 128.0 / 15f64.to_radians().tan(),
        ..CameraModel::default()
    };
    let rays = cam.ray_table_supersampled(2);
    let a = [0.14, 0.075, 0.06];
    let shape = Shape::procedural(a, 3, 5);
    let Shape::Mesh(mesh) = &shape else { panic!("mesh") };
    let opts = RenderOptions::default();
    let (c, t, s) = seeded_view(11, 0.8, 1.2, 0.0);
    let (rgb, _, _) = raffaello::raster::render_mesh(&rays, &opts, &c, &t, mesh, &s).unwrap();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let (rgb1, _, _) = one
        .install(|| raffaello::raster::render_mesh(&rays, &opts, &c, &t, mesh, &s))
        .unwrap();
    assert_eq!(rgb, rgb1, "one thread and the pool give the same image");
    // 0.15 m from the centre the body overflows the field of view: the ray tracer renders it.
    let (c, t, s) = seeded_view(12, 0.15, 1.2, 0.0);
    assert!(raffaello::raster::render_mesh(&rays, &opts, &c, &t, mesh, &s).is_none());
    let f = render_frame_shape(&rays, &opts, &c, &t, &shape, &s, &[]);
    let g = render_frame_traced(&rays, &opts, &c, &t, &shape, &s, &[]);
    assert_eq!(f.rgb, g.rgb);
    assert!(f.target_pixels > 30000, "{}", f.target_pixels);
}
