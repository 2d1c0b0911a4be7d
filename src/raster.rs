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
//! 5. Scene and masks ([`crate::camera::render_scene`]). The same loop tests every sample's ray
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

use crate::camera::{radiance, recorded, CameraModel, RayTable, RenderOptions};
use crate::rotation::Pose;
use crate::scene::{Class, FrameMasks, Prepared, SolidHit, FLAG_PART_SHADOW, FLAG_SILHOUETTE};
use crate::shape::{Hit, Mesh, Shape};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use std::cell::RefCell;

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

/// The shadow grid: the lamp-facing triangles binned by their bounding boxes on a grid of cells in
/// the plane normal to `s` (a uniform grid seen from the lamp), each with its largest height
/// `h = p·s` over its vertices.
struct ShadowGrid {
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Items of cell `i` are `items[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    items: Vec<Item>,
}

/// A triangle in the shadow grid with conservative (outward-rounded) bounds: its box in cell
/// units and its highest `h` (filters only: the exact test decides).
#[derive(Debug, Clone, Copy)]
struct Item {
    tri: u32,
    hmax: f32,
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
}

impl ShadowGrid {
    fn new(mesh: &Mesh, s: &Vector3<f64>, sc: &mut Scratch) -> ShadowGrid {
        let helper = if s.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let e1 = s.cross(&helper).normalize();
        let e2 = s.cross(&e1);
        let mut abh = std::mem::take(&mut sc.abh);
        mesh.vertices
            .par_iter()
            .map(|p| [p.dot(&e1), p.dot(&e2), p.dot(s)])
            .collect_into_vec(&mut abh);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &abh {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
        let cell = (mesh.mean_edge() / SHADOW_CELLS_PER_EDGE).max(extent / SHADOW_MAX_SIDE);
        let origin = [lo[0] - cell, lo[1] - cell];
        let nx = ((hi[0] - origin[0]) / cell).ceil() as usize + 2;
        let ny = ((hi[1] - origin[1]) / cell).ceil() as usize + 2;
        // Cell ranges of every triangle that can be the last one crossed towards the lamp (on a
        // closed outward mesh the faces towards the lamp; otherwise all), grown by 1e-9 cell.
        let mut boxes = std::mem::take(&mut sc.boxes);
        mesh.triangles
            .par_iter()
            .enumerate()
            .map(|(ti, t)| {
                let [a, b, c] = t.map(|i| abh[i as usize]);
                if mesh.is_outward() {
                    let towards = mesh.face_normal(ti as u32).dot(s);
                    if towards <= 0.0 || towards.is_nan() {
                        return None;
                    }
                }
                let f = |v: f64, o: f64| (v - o) / cell;
                let x0 = f(a[0].min(b[0]).min(c[0]), origin[0]) - 1e-9;
                let x1 = f(a[0].max(b[0]).max(c[0]), origin[0]) + 1e-9;
                let y0 = f(a[1].min(b[1]).min(c[1]), origin[1]) - 1e-9;
                let y1 = f(a[1].max(b[1]).max(c[1]), origin[1]) + 1e-9;
                let cl = |v: f64, n: usize| (floor_i(v).max(0) as usize).min(n - 1) as u32;
                // f32 bounds rounded outwards by far more than their rounding error.
                let (dn, up) = (|v: f64| (v - 1e-3) as f32, |v: f64| (v + 1e-3) as f32);
                let hmax = a[2].max(b[2]).max(c[2]);
                let item = Item {
                    tri: ti as u32,
                    hmax: (hmax + 1e-6 * extent) as f32,
                    x0: dn(x0),
                    x1: up(x1),
                    y0: dn(y0),
                    y1: up(y1),
                };
                Some(([cl(x0, nx), cl(x1, nx), cl(y0, ny), cl(y1, ny)], item))
            })
            .collect_into_vec(&mut boxes);
        // The triangles by decreasing height, so that every cell's list comes out sorted and a
        // query stops at the first triangle that does not reach above its point: a counting sort
        // on SHADOW_LEVELS height levels (ids ascending within one), each triangle's height
        // replaced by the top of its level (at least its own; the filter stays conservative).
        let (mut hlo, mut hhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, it) in boxes.iter().flatten() {
            hlo = hlo.min(it.hmax as f64);
            hhi = hhi.max(it.hmax as f64);
        }
        let width = ((hhi - hlo) / SHADOW_LEVELS as f64).max(f64::MIN_POSITIVE);
        let level = |h: f32| (((hhi - h as f64) / width) as usize).min(SHADOW_LEVELS - 1);
        let mut first = std::mem::take(&mut sc.first);
        refill(&mut first, SHADOW_LEVELS + 1, 0);
        for (_, it) in boxes.iter().flatten() {
            first[level(it.hmax) + 1] += 1;
        }
        for l in 1..first.len() {
            first[l] += first[l - 1];
        }
        let blank = Item {
            tri: 0,
            hmax: 0.0,
            x0: 0.0,
            x1: 0.0,
            y0: 0.0,
            y1: 0.0,
        };
        let mut live = std::mem::take(&mut sc.live);
        refill(&mut live, first[SHADOW_LEVELS] as usize, ([0; 4], blank));
        for (cells, it) in boxes.iter().flatten() {
            let l = level(it.hmax);
            let top = (hhi - l as f64 * width + 1e-6 * extent) as f32;
            live[first[l] as usize] = (*cells, Item { hmax: top, ..*it });
            first[l] += 1;
        }
        // Counting sort into the cells, in bands of rows filled in parallel (each band takes the
        // triangles that reach into it, in the sorted order).
        let band_rows = ny.div_ceil(SHADOW_BANDS);
        let mut count = std::mem::take(&mut sc.count);
        refill(&mut count, nx * ny, 0);
        count
            .par_chunks_mut(band_rows * nx)
            .enumerate()
            .for_each(|(band, cells)| {
                let r0 = band * band_rows;
                let r1 = r0 + cells.len() / nx;
                for ([x0, x1, y0, y1], _) in &live {
                    for y in (*y0 as usize).max(r0)..=(*y1 as usize).min(r1 - 1) {
                        let row = (y - r0) * nx;
                        for c in &mut cells[row + *x0 as usize..=row + *x1 as usize] {
                            *c += 1;
                        }
                    }
                }
            });
        let mut start = std::mem::take(&mut sc.start);
        start.clear();
        start.push(0);
        let mut sum = 0u32;
        for c in &count {
            sum += c;
            start.push(sum);
        }
        let mut items = std::mem::take(&mut sc.items);
        refill(&mut items, sum as usize, blank);
        let mut parts: Vec<(usize, &mut [Item])> = Vec::with_capacity(SHADOW_BANDS);
        let mut rest: &mut [Item] = &mut items;
        for r0 in (0..ny).step_by(band_rows) {
            let r1 = (r0 + band_rows).min(ny);
            let (head, tail) = rest.split_at_mut((start[r1 * nx] - start[r0 * nx]) as usize);
            parts.push((r0, head));
            rest = tail;
        }
        parts.par_iter_mut().for_each(|(r0, out)| {
            let r0 = *r0;
            let r1 = (r0 + band_rows).min(ny);
            let base = start[r0 * nx];
            let mut next: Vec<u32> = start[r0 * nx..r1 * nx].iter().map(|s| s - base).collect();
            for ([x0, x1, y0, y1], item) in &live {
                for y in (*y0 as usize).max(r0)..=(*y1 as usize).min(r1 - 1) {
                    let row = (y - r0) * nx;
                    for k in &mut next[row + *x0 as usize..=row + *x1 as usize] {
                        out[*k as usize] = *item;
                        *k += 1;
                    }
                }
            }
        });
        drop(parts);
        sc.live = live;
        sc.abh = abh;
        sc.boxes = boxes;
        sc.first = first;
        sc.count = count;
        ShadowGrid {
            e1,
            e2,
            origin,
            cell,
            nx,
            ny,
            start,
            items,
        }
    }

    /// Whether the reference's shadow ray `p + t s`, `t > 0`, from `p` (in T, already offset off
    /// the surface) hits the mesh: the same Möller–Trumbore test on every triangle whose box
    /// holds the cell of `p`'s projection and which reaches above `p`, except `own`, the triangle
    /// `p` was lifted off: `p` lies on the side of its plane that `s` points to, so the ray moves
    /// away from that plane (the reference's test gives it `t < 0`). `tests` counts the exact
    /// tests.
    fn shadowed(&self, mesh: &Mesh, p: &Vector3<f64>, s: &Vector3<f64>, own: u32, tests: &mut usize) -> bool {
        let qx = (p.dot(&self.e1) - self.origin[0]) / self.cell;
        let qy = (p.dot(&self.e2) - self.origin[1]) / self.cell;
        // Truncation is the floor here (NaN fails the test).
        if !(qx >= 0.0 && qy >= 0.0) {
            return false;
        }
        let (x, y) = (qx as usize, qy as usize);
        if x >= self.nx || y >= self.ny {
            return false;
        }
        let i = y * self.nx + x;
        let (h, qx, qy) = (p.dot(s) as f32, qx as f32, qy as f32);
        for it in &self.items[self.start[i] as usize..self.start[i + 1] as usize] {
            if it.hmax <= h {
                // Sorted by height: no later item reaches above p.
                return false;
            }
            if it.tri != own && qx >= it.x0 && qx <= it.x1 && qy >= it.y0 && qy <= it.y1 {
                *tests += 1;
                if mesh.triangle_ray(p, s, it.tri).is_some_and(|r| r.0 > 0.0) {
                    return true;
                }
            }
        }
        false
    }

    /// Give the buffers back to the pool.
    fn recycle(self, sc: &mut Scratch) {
        sc.start = self.start;
        sc.items = self.items;
    }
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
/// the pixel-centre rays of the masks, and whether to shade (`false`: masks only).
pub(crate) struct SceneArgs<'a> {
    pub prepared: &'a Prepared,
    pub centre: &'a RayTable,
    pub shade: bool,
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
    if dist.is_nan() || dist <= bound * (1.0 + 1e-9) || !r_lim.is_finite() || r_lim <= 0.0 {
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
    let shading = scene.is_none_or(|s| s.shade);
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
        let frame = FrameGeometry {
            c_tc: &c_tc,
            o: &o,
            s_t: &s_t,
            bound,
        };
        shade(rays, opts, &m, &frame, region, scene, &mut rgb, masks.as_mut())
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
        self_shadow: opts.shadows && matches!(shape, Shape::Mesh(_)) && scene.shade,
    };
    let mut rgb = vec![0u8; w * h * 3];
    let mut masks = FrameMasks::background(model.width, model.height);
    let frame = FrameGeometry {
        c_tc: &c_tc,
        o: &o,
        s_t: &s_t,
        bound,
    };
    let (stats, hits) = shade(
        rays,
        opts,
        &m,
        &frame,
        [0, w - 1, 0, h - 1],
        Some(scene),
        &mut rgb,
        Some(&mut masks),
    );
    Rendered {
        rgb,
        hits,
        stats,
        masks: Some(masks),
    }
}

/// What the shading loop asks of the mockup.
trait MockupRays: Sync {
    /// The first hit of sub-pixel sample `(gx, gy)`'s ray `o + t d` and its triangle (`NONE` for
    /// an analytic shape).
    fn primary(&self, o: &Vector3<f64>, d: &Vector3<f64>, gx: i64, gy: i64, st: &mut RasterStats)
        -> Option<(Hit, u32)>;
    /// The distance to the mockup along pixel `(u, v)`'s centre ray.
    fn centre(&self, o: &Vector3<f64>, d: &Vector3<f64>, u: usize, v: usize) -> Option<f64>;
    /// Whether the mockup casts shadows (on itself and on the parts).
    fn casts(&self) -> bool;
    /// Whether sample `(gx, gy)` certainly misses the mockup (no triangle named near it).
    fn far(&self, _gx: i64, _gy: i64) -> bool {
        false
    }
    /// Whether every ray of pixel `(u, v)` certainly misses the mockup.
    fn far_pixel(&self, _u: usize, _v: usize) -> bool {
        false
    }
    /// Whether the ray `p + t s`, `t > 0`, meets the mockup (`own`: the triangle `p` lies on,
    /// skipped; `NONE` for a point off the mockup).
    fn shadowed(&self, p: &Vector3<f64>, s: &Vector3<f64>, own: u32, tests: &mut usize) -> bool;
}

/// The mockup through the visibility buffer and the shadow grid.
struct Rasterised<'a> {
    mesh: &'a Mesh,
    vis: &'a IdBuffer,
    grid: Option<&'a ShadowGrid>,
    n: usize,
}

impl MockupRays for Rasterised<'_> {
    #[inline]
    fn primary(
        &self,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
        gx: i64,
        gy: i64,
        st: &mut RasterStats,
    ) -> Option<(Hit, u32)> {
        // Farther than one sample from the buffer's window: no triangle is named around it.
        if !self.near_window(gx, gy, gx, gy) {
            return None;
        }
        primary_hit(self.mesh, self.vis, o, d, gx, gy, st)
    }

    fn centre(&self, o: &Vector3<f64>, d: &Vector3<f64>, u: usize, v: usize) -> Option<f64> {
        let n = self.n as i64;
        let (x0, y0) = (u as i64 * n, v as i64 * n);
        if !self.near_window(x0, y0, x0 + n - 1, y0 + n - 1) {
            return None;
        }
        let mut named = false;
        let mut best: Option<f64> = None;
        let mut test = |x: i64, y: i64, best: &mut Option<f64>| {
            if let Some((ti, _)) = self.vis.at(x, y) {
                named = true;
                if let Some((t, _, _)) = self.mesh.triangle_ray(o, d, ti) {
                    if t > 0.0 && best.is_none_or(|b| t < b) {
                        *best = Some(t);
                    }
                }
            }
        };
        // The pixel's own samples, then the ring around them, then the BVH.
        for y in y0..y0 + n {
            for x in x0..x0 + n {
                test(x, y, &mut best);
            }
        }
        if best.is_some() {
            return best;
        }
        for y in y0 - 1..=y0 + n {
            for x in x0 - 1..=x0 + n {
                if x < x0 || y < y0 || x >= x0 + n || y >= y0 + n {
                    test(x, y, &mut best);
                }
            }
        }
        if best.is_some() || !named {
            return best;
        }
        self.mesh.intersect(o, d, 0.0, f64::INFINITY).map(|h| h.t)
    }

    #[inline]
    fn casts(&self) -> bool {
        self.grid.is_some()
    }

    #[inline]
    fn far(&self, gx: i64, gy: i64) -> bool {
        !self.near_window(gx, gy, gx, gy)
    }

    #[inline]
    fn far_pixel(&self, u: usize, v: usize) -> bool {
        let n = self.n as i64;
        let (x0, y0) = (u as i64 * n, v as i64 * n);
        !self.near_window(x0, y0, x0 + n - 1, y0 + n - 1)
    }

    #[inline]
    fn shadowed(&self, p: &Vector3<f64>, s: &Vector3<f64>, own: u32, tests: &mut usize) -> bool {
        self.grid.is_some_and(|g| g.shadowed(self.mesh, p, s, own, tests))
    }
}

impl Rasterised<'_> {
    /// Whether the grid box `[x0, x1] x [y0, y1]` grown by one sample meets the buffer's window.
    #[inline]
    fn near_window(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> bool {
        let v = self.vis;
        x1 + 1 >= v.x0 && y1 + 1 >= v.y0 && x0 - 1 < v.x0 + v.w as i64 && y0 - 1 < v.y0 + v.h as i64
    }
}

/// The mockup by the reference's ray casting (BVH, or the analytic ellipsoid).
struct Traced<'a> {
    shape: &'a Shape,
    bound: f64,
    self_shadow: bool,
}

impl Traced<'_> {
    #[inline]
    fn misses_bound(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> bool {
        let b = o.dot(d);
        b * b - (o.norm_squared() - self.bound * self.bound) < 0.0
    }
}

impl MockupRays for Traced<'_> {
    #[inline]
    fn primary(&self, o: &Vector3<f64>, d: &Vector3<f64>, _: i64, _: i64, _: &mut RasterStats) -> Option<(Hit, u32)> {
        if self.misses_bound(o, d) {
            return None;
        }
        self.shape.intersect(o, d, 0.0).map(|h| (h, NONE))
    }

    fn centre(&self, o: &Vector3<f64>, d: &Vector3<f64>, _: usize, _: usize) -> Option<f64> {
        if self.misses_bound(o, d) {
            return None;
        }
        self.shape.intersect(o, d, 0.0).map(|h| h.t)
    }

    #[inline]
    fn casts(&self) -> bool {
        self.self_shadow
    }

    #[inline]
    fn shadowed(&self, p: &Vector3<f64>, s: &Vector3<f64>, _: u32, tests: &mut usize) -> bool {
        *tests += 1;
        self.self_shadow && self.shape.hits(p, s, 0.0)
    }
}

/// The camera in T: `C_TC`, its origin, the unit lamp axis, and the mockup's bounding radius
/// (the shadow rays' offset).
struct FrameGeometry<'a> {
    c_tc: &'a Matrix3<f64>,
    o: &'a Vector3<f64>,
    s_t: &'a Vector3<f64>,
    bound: f64,
}

/// Steps 2 and 3 of the module documentation for the pixels of `region` (`[u0, u1, v0, v1]`,
/// inclusive): the grey levels into `rgb`, the counts and the number of pixels showing the
/// body; with `scene`, the parts' surfaces and the masks.
#[allow(clippy::too_many_arguments)]
fn shade<M: MockupRays>(
    rays: &RayTable,
    opts: &RenderOptions,
    m: &M,
    fg: &FrameGeometry<'_>,
    region: [usize; 4],
    scene: Option<&SceneArgs<'_>>,
    rgb: &mut [u8],
    masks: Option<&mut FrameMasks>,
) -> (RasterStats, usize) {
    let model = &rays.camera;
    let w = model.width as usize;
    let n = rays.samples.max(1) as usize;
    let ns = n * n;
    let [u0, u1, v0, v1] = region;
    let (c_tc, o, s_t, bound) = (fg.c_tc, fg.o, fg.s_t, fg.bound);
    let shading = scene.is_none_or(|s| s.shade);
    let prep = scene.map(|s| s.prepared);
    type MaskRow<'r> = Option<(&'r mut [u8], &'r mut [u8], &'r mut [u16])>;
    let mask_rows: Vec<MaskRow<'_>> = match masks {
        Some(mk) => mk
            .class
            .chunks_mut(w)
            .zip(mk.surface.chunks_mut(w))
            .zip(mk.flags.chunks_mut(w))
            .map(|((a, b), c)| Some((a, b, c)))
            .collect(),
        None => (0..model.height).map(|_| None).collect(),
    };
    let rows: Vec<(usize, RasterStats)> = rgb
        .par_chunks_mut(w * 3)
        .zip(mask_rows.into_par_iter())
        .enumerate()
        .skip(v0)
        .take(v1 + 1 - v0)
        .map(|(v, (row, mut mrow))| {
            let mut st = RasterStats::default();
            let mut n_hit = 0;
            for u in u0..=u1 {
                let pmask = prep.map_or(0, |p| p.mask_at(u, v));
                let mut sum = 0.0;
                let mut any = false;
                let mut drawn = false;
                let mut fl: u16 = 0;
                for k in 0..ns {
                    let ray = rays.rays[(v * w + u) * ns + k];
                    if ray.z == 0.0 {
                        fl |= Class::Background.bit();
                        continue;
                    }
                    let (gx, gy) = ((u * n + k % n) as i64, (v * n + k / n) as i64);
                    if !shading && pmask != 0 && m.far(gx, gy) {
                        // Masks only, the mockup out of reach: the class is the only part the
                        // tile may see when the camera is inside it (the cage).
                        let p = prep.expect("a part mask comes with the scene");
                        if pmask == p.enclosing {
                            drawn = true;
                            fl |= p.scene.parts[p.enclosing.trailing_zeros() as usize].class.bit();
                            continue;
                        }
                    }
                    let d = c_tc * ray;
                    let mh = m.primary(o, &d, gx, gy, &mut st);
                    if pmask != 0 {
                        let p = prep.expect("a part mask comes with the scene");
                        let t_m = mh.as_ref().map_or(f64::INFINITY, |h| h.0.t);
                        if let Some((pi, sh)) = p.first_hit(o, &d, t_m, pmask) {
                            drawn = true;
                            fl |= p.scene.parts[pi].class.bit();
                            if shading {
                                sum += part_level(opts, m, p, pi, &sh, o, &d, &mut st);
                            }
                            continue;
                        }
                    }
                    let Some((hit, ti)) = mh else {
                        fl |= Class::Background.bit();
                        continue;
                    };
                    any = true;
                    drawn = true;
                    fl |= Class::Asteroid.bit();
                    if !shading {
                        continue;
                    }
                    let mut level = radiance(opts, &hit.normal, s_t, &-d);
                    if opts.shadows && hit.face_normal.dot(s_t) > 0.0 && level > opts.ambient {
                        let p = o + d * hit.t + hit.face_normal * (1e-6 * bound);
                        let dark = m.casts() && {
                            st.shadow_rays += 1;
                            m.shadowed(&p, s_t, ti, &mut st.shadow_tests)
                        };
                        if dark {
                            level = opts.ambient;
                        } else if prep.is_some_and(|pp| pp.shadows_mockup() && pp.part_shadow(&p, usize::MAX, true)) {
                            level = opts.ambient;
                            fl |= FLAG_PART_SHADOW;
                        }
                    }
                    sum += recorded(opts, level);
                }
                if any {
                    n_hit += 1;
                }
                if drawn && shading {
                    let g = (255.0 * (sum / ns as f64).clamp(0.0, 1.0)).round() as u8;
                    row[3 * u..3 * u + 3].copy_from_slice(&[g, g, g]);
                }
                if let (Some((cls, surf, flags)), Some(sa)) = (mrow.as_mut(), scene) {
                    let c = centre_class(m, sa, pmask, c_tc, o, u, v, w);
                    cls[u] = c.0.index();
                    surf[u] = c.0.index();
                    flags[u] = fl | c.0.bit() | if c.1 { FLAG_SILHOUETTE } else { 0 };
                }
            }
            (n_hit, st)
        })
        .collect();
    let mut stats = RasterStats::default();
    let mut hits = 0;
    for (nh, s) in rows {
        hits += nh;
        stats.direct += s.direct;
        stats.neighbour += s.neighbour;
        stats.bvh_primary += s.bvh_primary;
        stats.shadow_rays += s.shadow_rays;
        stats.shadow_tests += s.shadow_tests;
    }
    (stats, hits)
}

/// The class of pixel `(u, v)`'s centre ray and whether that ray meets the mockup.
#[allow(clippy::too_many_arguments)]
#[inline]
fn centre_class<M: MockupRays>(
    m: &M,
    sa: &SceneArgs<'_>,
    pmask: u32,
    c_tc: &Matrix3<f64>,
    o: &Vector3<f64>,
    u: usize,
    v: usize,
    w: usize,
) -> (Class, bool) {
    let ray = sa.centre.rays[v * w + u];
    if ray.z == 0.0 {
        return (Class::Background, false);
    }
    let p = sa.prepared;
    if pmask != 0 && pmask == p.enclosing && m.far_pixel(u, v) {
        // Only the enclosing cage in reach: every ray from the camera ends on it.
        return (p.scene.parts[p.enclosing.trailing_zeros() as usize].class, false);
    }
    let d = c_tc * ray;
    let t_m = m.centre(o, &d, u, v);
    let part = if pmask != 0 {
        sa.prepared
            .first_hit(o, &d, t_m.unwrap_or(f64::INFINITY), pmask)
            .map(|(pi, _)| sa.prepared.scene.parts[pi].class)
    } else {
        None
    };
    let class = match (part, t_m) {
        (Some(c), _) => c,
        (None, Some(_)) => Class::Asteroid,
        (None, None) => Class::Background,
    };
    (class, t_m.is_some())
}

/// What the sensor records of a part's surface hit `sh` along `o + t d` (the scene module's
/// light and finish): the lamp's front saturates; elsewhere Lambert's law lit by the lamp unless
/// behind its face, facing away or shadowed by the mockup or another casting part.
#[allow(clippy::too_many_arguments)]
#[inline]
fn part_level<M: MockupRays>(
    opts: &RenderOptions,
    m: &M,
    prep: &Prepared,
    pi: usize,
    sh: &SolidHit,
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    st: &mut RasterStats,
) -> f64 {
    let part = &prep.scene.parts[pi];
    let p = o + d * sh.t;
    let s = &prep.scene.lamp_axis;
    if part.class == Class::Lamp && (p - prep.scene.lamp_point).dot(s) <= 0.0 {
        return 1.0;
    }
    let mu0 = sh.normal.dot(s);
    if mu0 <= 0.0 || prep.to_lamp(&p) <= 0.0 {
        return recorded(opts, opts.ambient);
    }
    let q = p + sh.normal * PART_OFFSET;
    if opts.shadows {
        let dark = (m.casts() && {
            st.shadow_rays += 1;
            m.shadowed(&q, s, NONE, &mut st.shadow_tests)
        }) || prep.part_shadow(&q, pi, false);
        if dark {
            return recorded(opts, opts.ambient);
        }
    }
    recorded(opts, part.albedo * (opts.irradiance * mu0) + opts.ambient)
}

/// Offset of a part's shadow ray off its surface [m].
const PART_OFFSET: f64 = 1e-6;

/// The first surface hit by the sample's ray `o + t d` (`t > 0`) and its triangle: its own
/// triangle, else the nearest of its neighbours' triangles, else the BVH (only next to a covered
/// sample).
#[inline]
fn primary_hit(
    mesh: &Mesh,
    vis: &IdBuffer,
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    gx: i64,
    gy: i64,
    st: &mut RasterStats,
) -> Option<(Hit, u32)> {
    let own = vis.at(gx, gy).map(|(ti, _)| ti);
    if let Some(ti) = own {
        if let Some((t, u, v)) = mesh.triangle_ray(o, d, ti) {
            if t > 0.0 {
                st.direct += 1;
                return Some((mesh.hit_on(d, t, ti, u, v), ti));
            }
        }
    }
    let mut best: Option<(f64, u32, f64, f64)> = None;
    let mut named = own.is_some();
    for dy in -1..=1 {
        for dx in -1..=1 {
            let Some((ti, _)) = vis.at(gx + dx, gy + dy) else {
                continue;
            };
            named = true;
            if Some(ti) == own || best.is_some_and(|b| b.1 == ti) {
                continue;
            }
            if let Some((t, u, v)) = mesh.triangle_ray(o, d, ti) {
                if t > 0.0 && best.is_none_or(|b| t < b.0) {
                    best = Some((t, ti, u, v));
                }
            }
        }
    }
    if let Some((t, ti, u, v)) = best {
        st.neighbour += 1;
        return Some((mesh.hit_on(d, t, ti, u, v), ti));
    }
    if !named {
        return None;
    }
    st.bvh_primary += 1;
    mesh.intersect_id(o, d, 0.0, f64::INFINITY)
}
