//! Frames as the dataset draws them: [`render_frame_shape`] (the mockup alone, the fast path of
//! [`super`] where it applies, else the reference ray tracer of [`crate::camera`]) and
//! [`render_scene`] / [`scene_masks`] (the whole scene of [`crate::scene`] with its masks).
//!
//! Frames: the camera C and the target T are given in F (`C_FC` with the camera origin, `C_FT`),
//! the lamp direction in F (unit, from the scene towards the lamp, collimated); the mockup and its
//! LEDs are in T [m, already scaled]. Images are row-major 8-bit RGB of the camera model's size,
//! masks pixel-aligned with them ([`FrameMasks`]).

use crate::camera::{
    disc_pixels, draw_cross, finish_frame, observe_shape, put, render_frame_traced, Frame, LedSpec, RayTable,
    RenderOptions,
};
use crate::rotation::Pose;
use crate::scene::{Class, FrameMasks, Prepared, Scene, SceneRays};
use crate::shape::Shape;
use nalgebra::Vector3;

/// The geometry of one frame, in F: the camera C (`C_FC`, camera origin), the target T and the
/// unit lamp direction (from the scene towards the lamp, collimated).
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    pub camera_pose: &'a Pose,
    pub target_pose: &'a Pose,
    pub sun_dir: &'a Vector3<f64>,
}

/// What a scene frame computes: the image and the masks, or the masks alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shading {
    /// Shade the image (and write the masks).
    Image,
    /// The masks only: the image stays black.
    MasksOnly,
}

impl Shading {
    /// Whether the image is shaded.
    #[inline]
    pub fn shades(self) -> bool {
        self == Shading::Image
    }
}

/// Render a synthetic frame: the image of [`render_frame_traced`], computed for a mesh mockup by
/// the z-buffer and shadow-grid path of [`crate::raster`] (the same exact ray tests on the
/// triangles its buffers name; the ray tracer where that path does not apply) and by ray casting
/// for the analytic ellipsoid.
///
/// `camera_pose` is C in F (`C_FC`, camera origin), `target_pose` is T in F, `sun_dir` is in F.
pub fn render_frame_shape(
    rays: &RayTable,
    opts: &RenderOptions,
    camera_pose: &Pose,
    target_pose: &Pose,
    shape: &Shape,
    sun_dir: &Vector3<f64>,
    leds: &[LedSpec],
) -> Frame {
    if let Shape::Mesh(mesh) = shape {
        if let Some((rgb, hits, _)) = super::render_mesh(rays, opts, camera_pose, target_pose, mesh, sun_dir) {
            let obs = observe_shape(&rays.camera, camera_pose, target_pose, shape, leds);
            return finish_frame(rays, opts, obs, leds, rgb, hits);
        }
    }
    render_frame_traced(rays, opts, camera_pose, target_pose, shape, sun_dir, leds)
}

/// Render a frame of `scene` ([`Scene::build`], in F) and its masks ([`FrameMasks`]): the
/// mockup as [`render_frame_shape`] draws it (the same bytes where nothing else is seen), the
/// parts of the scene with their finish, light and shadows ([`crate::scene`]), the landmark dots
/// where they are visible and nothing is in front of them along the pixel's ray. The LED
/// observations of the frame count a dot hidden by a part as not visible. `view` holds the poses
/// and the lamp direction of [`render_frame_shape`]; `rays` gives the sub-pixel rays, the pixel
/// centres' rays (the masks) and the tiles' cones.
pub fn render_scene(
    rays: &SceneRays,
    opts: &RenderOptions,
    view: &View<'_>,
    shape: &Shape,
    leds: &[LedSpec],
    scene: &Scene,
) -> (Frame, FrameMasks) {
    scene_frame(rays, opts, view, shape, leds, scene, Shading::Image)
}

/// The masks of [`render_scene`] without shading anything (the frame's image stays black; its
/// observations are those of [`render_scene`]).
pub fn scene_masks(
    rays: &SceneRays,
    opts: &RenderOptions,
    view: &View<'_>,
    shape: &Shape,
    leds: &[LedSpec],
    scene: &Scene,
) -> (Frame, FrameMasks) {
    scene_frame(rays, opts, view, shape, leds, scene, Shading::MasksOnly)
}

/// [`render_scene`] (`Shading::Image`) or [`scene_masks`] (`Shading::MasksOnly`).
fn scene_frame(
    rays: &SceneRays,
    opts: &RenderOptions,
    view: &View<'_>,
    shape: &Shape,
    leds: &[LedSpec],
    scene: &Scene,
    shading: Shading,
) -> (Frame, FrameMasks) {
    let View {
        camera_pose,
        target_pose,
        sun_dir,
    } = *view;
    let model = &rays.rays.camera;
    let (w, h) = (model.width as usize, model.height as usize);
    let s_t = (target_pose.r.transpose() * sun_dir).normalize();
    let prepared = Prepared::new(scene, camera_pose, target_pose, shape.radius_bound(), &s_t, &rays.cones);
    let args = super::SceneArgs {
        prepared: &prepared,
        centre: &rays.centre,
        shading,
    };
    let rendered = match shape {
        Shape::Mesh(mesh) => {
            super::render_mesh_scene(&rays.rays, opts, camera_pose, target_pose, mesh, sun_dir, Some(&args))
        }
        Shape::Ellipsoid(_) => None,
    }
    .unwrap_or_else(|| super::render_traced_scene(&rays.rays, opts, camera_pose, target_pose, shape, sun_dir, &args));
    let mut masks = rendered
        .masks
        .unwrap_or_else(|| FrameMasks::background(model.width, model.height));
    let mut obs = observe_shape(model, camera_pose, target_pose, shape, leds);
    let t_c = target_pose.inverse().compose(camera_pose);
    let o = t_c.p;
    let parts = &prepared.scene;
    // A dot behind the arm or the plug is not visible.
    if !parts.is_empty() {
        for (ob, led) in obs.leds.iter_mut().zip(leds) {
            let seg = Vector3::from(led.position) - o;
            let dist = seg.norm();
            if ob.visible && dist > 0.0 && parts.blocks_segment(&o, &(seg / dist), dist) {
                ob.visible = false;
            }
        }
    }
    let mut frame = Frame {
        width: model.width,
        height: model.height,
        rgb: rendered.rgb,
        centre_px: obs.centre_px,
        pointing_error_px: obs.pointing_error_px,
        boresight_angle: obs.boresight_angle,
        leds: obs.leds,
        target_pixels: rendered.hits,
        undistort_failures: rays.rays.failures,
    };
    if opts.draw_leds {
        let all = if parts.parts.len() >= 32 {
            u32::MAX
        } else {
            (1u32 << parts.parts.len()) - 1
        };
        for (led, ob) in leds.iter().zip(&frame.leds.clone()) {
            let (true, Some(px)) = (ob.visible, ob.pixel) else {
                continue;
            };
            let dist = (Vector3::from(led.position) - o).norm();
            for (u, v) in disc_pixels(px, led.radius_px) {
                if u < 0 || v < 0 || u as usize >= w || v as usize >= h {
                    continue;
                }
                let i = v as usize * w + u as usize;
                if all != 0 {
                    // Nothing of the scene in front of the dot along this pixel's ray.
                    let ray = rays.centre.rays[i];
                    if ray.z != 0.0 && prepared.first_hit(&o, &(t_c.r * ray), dist, all).is_some() {
                        continue;
                    }
                }
                if shading.shades() {
                    put(&mut frame, u, v, led.color);
                }
                masks.class[i] = Class::Dots.index();
                masks.flags[i] |= Class::Dots.bit();
            }
        }
    }
    if opts.centre_marker && shading.shades() {
        if let Some(px) = frame.centre_px {
            draw_cross(&mut frame, px, opts.marker_px as i64, [255, 0, 0]);
        }
    }
    (frame, masks)
}
