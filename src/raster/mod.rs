//! Fast frames of a mesh mockup: a z-buffer of triangle ids in the camera's sub-pixel grid, a
//! shadow map of triangle ids from the lamp, and the reference's exact ray tests on the few
//! triangles they name.
//!
//! The image is what [`crate::camera::render_frame_traced`] (ray casting every sub-pixel ray
//! through the BVH) gives, computed by another route:
//! 1. Visibility. Every vertex (in T, [m]) is taken to C and projected by the camera model with its
//!    Brown–Conrady distortion ([`CameraModel::project`]) into the grid of sub-pixel samples
//!    (sample `(i, j)` of pixel `(u, v)` at grid `(n u + i, n v + j)`, `n` samples per axis).
//!    Triangles are rasterised there with straight edges and `1/z` interpolated linearly; each
//!    sample keeps the id of the nearest triangle covering it. On a closed mesh wound outwards
//!    ([`Mesh::is_outward`], the procedural shape) triangles facing away are skipped.
//! 2. Exact hit. The sample's own viewing ray (the ray table's, undistorted by Newton's method) is
//!    tested against that triangle with the BVH's Möller–Trumbore arithmetic
//!    ([`Mesh::triangle_ray`]), so depth, barycentrics, normals and the shading are the
//!    reference's. When it misses (the straight-edge image of a triangle differs from the exact
//!    one by far less than a sample, so only on triangle borders and the limb), the ids of the
//!    3 x 3 neighbouring samples are tested and the nearest hit kept; when they all miss, the
//!    reference's BVH ray decides.
//! 3. Shadows. The triangles facing the lamp (all of them on a mesh that is not closed and wound
//!    outwards) are binned by their bounding boxes on a grid of cells (half a mean edge length, at
//!    most 4096 a side) in the plane normal to the lamp axis `s` (collimated), each with its
//!    highest `h = p·s`, sorted by it. A lit surface point `p` (offset as in the reference) is in
//!    shadow when the reference's shadow ray `p + t s`, `t > 0`, hits one of the triangles of its
//!    cell that reach above it: every triangle the ray can cross is there, so the verdict is the
//!    reference's. The scan stops at the first triangle below `p`, and skips the triangle `p`
//!    lies on (the ray leaves its plane: the reference's test gives `t < 0` there).
//! 4. Buffers. The vertex projections, the id and depth buffers and the shadow grid are kept by
//!    the calling thread from one frame to the next (about 80 MB on the dataset's default scene),
//!    so a frame does not fault fresh pages in; the triangles' edges and normals are the mesh's,
//!    computed once ([`Mesh::face_normal`]). The visibility buffer (a serial rasteriser) and the
//!    shadow grid are built at the same time (`rayon::join`), each into its own buffers.
//!
//! 5. Scene and masks ([`render_scene`]). The same loop tests every sample's ray
//!    against the scene's other parts ([`crate::scene`]: those the pixel's tile may see, nearer
//!    than the mockup's hit), shades the nearer one, and writes each pixel's classes: its centre
//!    ray's first surface (the mockup's from the triangles its own and its neighbouring samples
//!    name, else the BVH) and the classes its rays meet. Where only the mockup is met the
//!    arithmetic is the one above, so the mockup-only scene is the same frame.
//!
//! Frames therefore differ from the reference only where a triangle that no neighbouring sample
//! names is the first one hit (features smaller than a sample); the test
//! `fast_frames_match_the_ray_tracer` bounds the difference, [`RasterStats`] counts the samples
//! that took the BVH. The path applies when the body's bounding sphere lies in front of the camera
//! within 1.25 times the image's largest ideal radius, where the distortion polynomial is
//! checked to be one to one; otherwise ([`render_mesh`] returns `None`) the caller ray-traces.

use crate::camera::{CameraModel, RayTable, RenderOptions};
use crate::rotation::Pose;
use crate::scene::{FrameMasks, Prepared};
use crate::shape::{Mesh, Shape};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use std::cell::RefCell;

mod frame;
mod shade;
mod shadow;
pub use frame::{render_frame_shape, render_scene, scene_masks, Shading, View};
use shade::{FrameGeometry, Rasterised, Shader, Traced};
use shadow::{Item, ShadowGrid};

/// No triangle at this sample or texel.
const NONE: u32 = u32::MAX;
/// Rows of a rasterisation band (the unit of parallel work).
const BAND_ROWS: usize = 16;
/// Largest side of the shadow map [texels].
const SHADOW_MAX_SIDE: f64 = 4096.0;
/// Cells of the shadow grid per mean edge length.
const SHADOW_CELLS_PER_EDGE: f64 = 2.0;
/// Bands of rows in which the shadow grid is filled in parallel.
const SHADOW_BANDS: usize = 8;
/// Height levels of the shadow grid's sort.
const SHADOW_LEVELS: usize = 4096;
/// Margin of the ideal radius within which the projection is used, over the image's largest.
const RADIUS_MARGIN: f64 = 1.25;

/// `v.floor() as i64` (saturating, NaN to 0) without the library call that `floor` compiles to
/// on the baseline x86-64 target.
#[inline]
fn floor_i(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) > v {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `v.ceil() as i64`, as [`floor_i`].
#[inline]
fn ceil_i(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) < v {
        t.saturating_add(1)
    } else {
        t
    }
}

/// The buffers of one frame, kept by the calling thread between frames: a frame of the
/// dataset's default scene fills about 80 MB of them, which the allocator would otherwise hand
/// back to the system and fault in again (zeroed) on the next frame.
#[derive(Default)]
struct Scratch {
    xy: Vec<[f64; 2]>,
    inv_z: Vec<f64>,
    keep: Vec<bool>,
    id: Vec<u32>,
    depth: Vec<f64>,
    bins: Vec<Vec<u32>>,
    abh: Vec<[f64; 3]>,
    boxes: Vec<Option<([u32; 4], Item)>>,
    first: Vec<u32>,
    live: Vec<([u32; 4], Item)>,
    count: Vec<u32>,
    start: Vec<u32>,
    items: Vec<Item>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl Scratch {
    /// The shadow grid's buffers, moved into a scratch of their own (the rest left empty).
    fn take_grid(&mut self) -> Scratch {
        Scratch {
            abh: std::mem::take(&mut self.abh),
            boxes: std::mem::take(&mut self.boxes),
            first: std::mem::take(&mut self.first),
            live: std::mem::take(&mut self.live),
            count: std::mem::take(&mut self.count),
            start: std::mem::take(&mut self.start),
            items: std::mem::take(&mut self.items),
            ..Scratch::default()
        }
    }

    /// Give back what [`Scratch::take_grid`] took (the grid's own buffers come back with
    /// [`ShadowGrid::recycle`]).
    fn put_grid(&mut self, g: Scratch) {
        (self.abh, self.boxes, self.first, self.live, self.count) = (g.abh, g.boxes, g.first, g.live, g.count);
        (self.start, self.items) = (g.start, g.items);
    }
}

/// `v` emptied and refilled with `n` copies of `x`, keeping its allocation.
fn refill<T: Clone>(v: &mut Vec<T>, n: usize, x: T) {
    v.clear();
    v.resize(n, x);
}

/// Counts of one fast frame: how often the exact tests named by the buffers did not decide.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RasterStats {
    /// Sub-pixel samples whose own triangle was hit (the common case).
    pub direct: usize,
    /// Samples resolved by a neighbouring sample's triangle.
    pub neighbour: usize,
    /// Samples given to the BVH ray (no named triangle was hit).
    pub bvh_primary: usize,
    /// Shadow rays (tested on the shadow grid's triangles).
    pub shadow_rays: usize,
    /// Exact triangle tests made by the shadow rays (the grid's candidates that reach above
    /// the point and whose box holds it).
    pub shadow_tests: usize,
}

/// Triangle ids with the largest depth value per sample over a window of a grid.
struct IdBuffer {
    x0: i64,
    y0: i64,
    w: usize,
    h: usize,
    id: Vec<u32>,
    depth: Vec<f64>,
}

impl IdBuffer {
    #[inline]
    fn at(&self, x: i64, y: i64) -> Option<(u32, f64)> {
        let (i, j) = (x - self.x0, y - self.y0);
        if i < 0 || j < 0 || i as usize >= self.w || j as usize >= self.h {
            return None;
        }
        let k = j as usize * self.w + i as usize;
        let id = self.id[k];
        (id != NONE).then(|| (id, self.depth[k]))
    }
}

/// Rasterise `tris` over grid points (integer coordinates in `[0, grid_w) x [0, grid_h)`,
/// clipped further to the vertices' bounding box grown by one point): each point inside a
/// triangle (edge functions `>= 0`, either winding) keeps the id whose linearly interpolated
/// `depth` is largest (the lower id on a tie: bands are filled in id order, deterministic for
/// any thread count).
fn rasterise(
    xy: &[[f64; 2]],
    depth: &[f64],
    tris: &[[u32; 3]],
    keep: Option<&[bool]>,
    grid_w: usize,
    grid_h: usize,
    sc: &mut Scratch,
) -> IdBuffer {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in xy {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let x0 = (floor_i(lo[0]) - 1).max(0);
    let y0 = (floor_i(lo[1]) - 1).max(0);
    let x1 = (ceil_i(hi[0]) + 1).min(grid_w as i64 - 1);
    let y1 = (ceil_i(hi[1]) + 1).min(grid_h as i64 - 1);
    if x1 < x0 || y1 < y0 || !lo[0].is_finite() {
        return IdBuffer {
            x0: 0,
            y0: 0,
            w: 0,
            h: 0,
            id: Vec::new(),
            depth: Vec::new(),
        };
    }
    let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
    let bands = h.div_ceil(BAND_ROWS);
    let mut bins = std::mem::take(&mut sc.bins);
    bins.iter_mut().for_each(Vec::clear);
    bins.resize_with(bands, Vec::new);
    for (ti, t) in tris.iter().enumerate() {
        if keep.is_some_and(|k| !k[ti]) {
            continue;
        }
        let [a, b, c] = t.map(|i| xy[i as usize]);
        let ymin = ceil_i(a[1].min(b[1]).min(c[1]));
        let ymax = floor_i(a[1].max(b[1]).max(c[1]));
        let xmin = ceil_i(a[0].min(b[0]).min(c[0]));
        let xmax = floor_i(a[0].max(b[0]).max(c[0]));
        let (r0, r1) = (ymin.max(y0), ymax.min(y1));
        if r1 < r0 || xmax.min(x1) < xmin.max(x0) {
            continue;
        }
        let (b0, b1) = ((r0 - y0) as usize / BAND_ROWS, (r1 - y0) as usize / BAND_ROWS);
        for bin in &mut bins[b0..=b1] {
            bin.push(ti as u32);
        }
    }
    let mut id = std::mem::take(&mut sc.id);
    let mut dep = std::mem::take(&mut sc.depth);
    refill(&mut id, w * h, NONE);
    refill(&mut dep, w * h, f64::NEG_INFINITY);
    id.par_chunks_mut(w * BAND_ROWS)
        .zip(dep.par_chunks_mut(w * BAND_ROWS))
        .zip(bins.par_iter())
        .enumerate()
        .for_each(|(band, ((ids, deps), bin))| {
            let by0 = y0 + (band * BAND_ROWS) as i64;
            let by1 = by0 + (ids.len() / w) as i64 - 1;
            for &ti in bin {
                let t = tris[ti as usize];
                let [a, b, c] = t.map(|i| xy[i as usize]);
                let [da, db, dc] = t.map(|i| depth[i as usize]);
                let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                if area == 0.0 || !area.is_finite() {
                    continue;
                }
                let inv = 1.0 / area;
                let r0 = ceil_i(a[1].min(b[1]).min(c[1])).max(by0);
                let r1 = floor_i(a[1].max(b[1]).max(c[1])).min(by1);
                let c0 = ceil_i(a[0].min(b[0]).min(c[0])).max(x0);
                let c1 = floor_i(a[0].max(b[0]).max(c[0])).min(x1);
                // Barycentric weights of a and b (signed areas over the whole) are affine in the
                // point: value at (c0, y) plus a step per column.
                let (sa, sb) = ((b[1] - c[1]) * inv, (c[1] - a[1]) * inv);
                for y in r0..=r1 {
                    let py = y as f64;
                    let px0 = c0 as f64;
                    let row = (y - by0) as usize * w;
                    let la0 = ((b[0] - px0) * (c[1] - py) - (b[1] - py) * (c[0] - px0)) * inv;
                    let lb0 = ((c[0] - px0) * (a[1] - py) - (c[1] - py) * (a[0] - px0)) * inv;
                    for x in c0..=c1 {
                        let i = (x - c0) as f64;
                        let la = la0 + sa * i;
                        let lb = lb0 + sb * i;
                        let lc = 1.0 - la - lb;
                        if la < 0.0 || lb < 0.0 || lc < 0.0 {
                            continue;
                        }
                        let d = la * da + lb * db + lc * dc;
                        let k = row + (x - x0) as usize;
                        if d > deps[k] {
                            deps[k] = d;
                            ids[k] = ti;
                        }
                    }
                }
            }
        });
    sc.bins = bins;
    IdBuffer {
        x0,
        y0,
        w,
        h,
        id,
        depth: dep,
    }
}

/// Whether the projection is one to one up to ideal radius `r` (the distortion's Jacobian keeps
/// a positive determinant and trace on a polar grid of radii up to `r`).
fn projection_is_regular(cam: &CameraModel, r: f64) -> bool {
    (1..=24).all(|i| {
        let rr = r * i as f64 / 24.0;
        (0..32).all(|k| {
            let a = k as f64 * std::f64::consts::TAU / 32.0;
            let (x, y) = (rr * a.cos(), rr * a.sin());
            let e = 1e-7 * r.max(1e-3);
            let d0 = cam.distort(x, y);
            let dx = cam.distort(x + e, y);
            let dy = cam.distort(x, y + e);
            let j = [
                [(dx[0] - d0[0]) / e, (dy[0] - d0[0]) / e],
                [(dx[1] - d0[1]) / e, (dy[1] - d0[1]) / e],
            ];
            j[0][0] * j[1][1] - j[0][1] * j[1][0] > 0.0 && j[0][0] + j[1][1] > 0.0
        })
    })
}

/// Render the mesh mockup the fast way (see the module documentation): row-major RGB, the count of
/// pixels showing the body and the [`RasterStats`]; `None` when the scene is outside what the
/// path covers (the caller then ray-traces). Arguments as in [`crate::camera::render_frame_traced`].
pub fn render_mesh(
    rays: &RayTable,
    opts: &RenderOptions,
    camera_pose: &Pose,
    target_pose: &Pose,
    mesh: &Mesh,
    sun_dir: &Vector3<f64>,
) -> Option<(Vec<u8>, usize, RasterStats)> {
    let r = render_mesh_scene(rays, opts, camera_pose, target_pose, mesh, sun_dir, None)?;
    Some((r.rgb, r.hits, r.stats))
}

/// What the frame's loop takes besides the mockup: the other parts (in T, ready for the rays),
/// the pixel-centre rays of the masks, and whether to shade ([`Shading::MasksOnly`]: masks only).
pub(crate) struct SceneArgs<'a> {
    pub prepared: &'a Prepared,
    pub centre: &'a RayTable,
    pub shading: Shading,
}

/// One rendered frame before its dots: RGB, the pixels showing the mockup, the counts and the
/// masks (with [`SceneArgs`]).
pub(crate) struct Rendered {
    pub rgb: Vec<u8>,
    pub hits: usize,
    pub stats: RasterStats,
    pub masks: Option<FrameMasks>,
}

/// [`render_mesh`] with the scene's other parts and the masks ([`SceneArgs`]); the same image
/// where the parts are not seen (the same arithmetic on every sample whose first surface is the
/// mockup).
pub(crate) fn render_mesh_scene(
    rays: &RayTable,
    opts: &RenderOptions,
    camera_pose: &Pose,
    target_pose: &Pose,
    mesh: &Mesh,
    sun_dir: &Vector3<f64>,
    scene: Option<&SceneArgs<'_>>,
) -> Option<Rendered> {
    let model = &rays.camera;
    let (w, h) = (model.width as usize, model.height as usize);
    let n = rays.samples.max(1) as usize;
    let t_c = target_pose.inverse().compose(camera_pose);
    let c_tc: Matrix3<f64> = t_c.r;
    let o = t_c.p;
    let c_ct = c_tc.transpose();
    let s_t = (target_pose.r.transpose() * sun_dir).normalize();
    let bound = mesh.bound();

    // Where the path applies: the bounding sphere in front of the camera, inside the radius where
    // the projection is checked to be one to one.
    let r_lim = RADIUS_MARGIN * rays.max_ideal_radius;
    let centre = c_ct * -o;
    let dist = centre.norm();
    if dist.is_nan() || dist <= bound * (1.0 + crate::tolerance::RELATIVE) || !r_lim.is_finite() || r_lim <= 0.0 {
        return None;
    }
    let off_axis = (centre.z / dist).clamp(-1.0, 1.0).acos();
    let cone = off_axis + (bound / dist).asin();
    if cone >= r_lim.atan() || !projection_is_regular(model, r_lim) {
        return None;
    }

    // 1. Visibility: ids of the nearest triangle per sub-pixel sample.
    let mut sc = SCRATCH.with(|c| c.take());
    let nf = n as f64;
    let (mut xy, mut inv_z) = (std::mem::take(&mut sc.xy), std::mem::take(&mut sc.inv_z));
    mesh.vertices
        .par_iter()
        .map(|p| {
            let q = c_ct * (p - o);
            let d = model.distort(q.x / q.z, q.y / q.z);
            let px = model.to_pixel(d[0], d[1]);
            ([(px[0] + 0.5) * nf - 0.5, (px[1] + 0.5) * nf - 0.5], 1.0 / q.z)
        })
        .unzip_into_vecs(&mut xy, &mut inv_z);
    // On a closed outward mesh only faces towards the camera can be hit first.
    let mut keep = std::mem::take(&mut sc.keep);
    keep.clear();
    if mesh.is_outward() {
        mesh.triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
                (b - a).cross(&(c - a)).dot(&(o - a)) > 0.0
            })
            .collect_into_vec(&mut keep);
    }
    let culled = mesh.is_outward().then_some(keep.as_slice());
    let shading = scene.is_none_or(|s| s.shading.shades());
    // The visibility buffer (one thread: the rasteriser is serial) and the shadow grid (from the
    // lamp; independent of the camera) are built at the same time, each in its own scratch.
    let mut gsc = sc.take_grid();
    let (vis, shadow) = rayon::join(
        || rasterise(&xy, &inv_z, &mesh.triangles, culled, w * n, h * n, &mut sc),
        || (opts.shadows && shading).then(|| ShadowGrid::new(mesh, &s_t, &mut gsc)),
    );
    sc.put_grid(gsc);
    (sc.xy, sc.inv_z, sc.keep) = (xy, inv_z, keep);

    // 2.-3. Exact hits, shading and shadows, summed per pixel in the reference's order.
    let mut rgb = vec![0u8; w * h * 3];
    let mut masks = scene.map(|_| FrameMasks::background(model.width, model.height));
    let whole = scene.is_some_and(|s| !s.prepared.scene.is_empty());
    let (stats, hits) = if vis.w == 0 && !whole {
        (RasterStats::default(), 0)
    } else {
        let m = Rasterised {
            mesh,
            vis: &vis,
            grid: shadow.as_ref(),
            n,
        };
        let region = if whole || vis.w == 0 {
            [0, w - 1, 0, h - 1]
        } else {
            [
                vis.x0 as usize / n,
                ((vis.x0 as usize + vis.w - 1) / n).min(w - 1),
                vis.y0 as usize / n,
                ((vis.y0 as usize + vis.h - 1) / n).min(h - 1),
            ]
        };
        let shader = Shader {
            rays,
            opts,
            mockup: &m,
            geometry: FrameGeometry {
                c_tc: &c_tc,
                o: &o,
                s_t: &s_t,
                bound,
            },
            scene,
        };
        shader.shade(region, &mut rgb, masks.as_mut())
    };
    (sc.id, sc.depth) = (vis.id, vis.depth);
    if let Some(g) = shadow {
        g.recycle(&mut sc);
    }
    SCRATCH.with(|c| *c.borrow_mut() = sc);
    Some(Rendered {
        rgb,
        hits,
        stats,
        masks,
    })
}

/// The reference's ray tracing of any [`Shape`] with the scene's parts and the masks (the path
/// [`render_mesh_scene`] hands over): the image of [`crate::camera::render_frame_traced`] where
/// the parts are not seen.
pub(crate) fn render_traced_scene(
    rays: &RayTable,
    opts: &RenderOptions,
    camera_pose: &Pose,
    target_pose: &Pose,
    shape: &Shape,
    sun_dir: &Vector3<f64>,
    scene: &SceneArgs<'_>,
) -> Rendered {
    let model = &rays.camera;
    let (w, h) = (model.width as usize, model.height as usize);
    let t_c = target_pose.inverse().compose(camera_pose);
    let c_tc: Matrix3<f64> = t_c.r;
    let o = t_c.p;
    let s_t = (target_pose.r.transpose() * sun_dir).normalize();
    let bound = shape.radius_bound();
    let m = Traced {
        shape,
        bound,
        self_shadow: opts.shadows && matches!(shape, Shape::Mesh(_)) && scene.shading.shades(),
    };
    let mut rgb = vec![0u8; w * h * 3];
    let mut masks = FrameMasks::background(model.width, model.height);
    let shader = Shader {
        rays,
        opts,
        mockup: &m,
        geometry: FrameGeometry {
            c_tc: &c_tc,
            o: &o,
            s_t: &s_t,
            bound,
        },
        scene: Some(scene),
    };
    let (stats, hits) = shader.shade([0, w - 1, 0, h - 1], &mut rgb, Some(&mut masks));
    Rendered {
        rgb,
        hits,
        stats,
        masks: Some(masks),
    }
}
