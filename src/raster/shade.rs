//! Steps 2 and 3 of [`super`] per pixel: every sub-pixel ray (in T, [m]; the camera model's
//! undistorted rays turned by `C_TC`) meets the mockup through [`MockupRays`] (the buffers'
//! triangles, or the reference's ray casting) and the scene's parts ([`crate::scene::Prepared`]);
//! the nearer surface is shaded ([`radiance`], [`recorded`]: linear radiance, clipped, averaged
//! over the pixel's rays in their fixed order, rounded to 8 bits) and the masks get each pixel's
//! classes. The per-row results are reduced in row order, so frames do not depend on the thread
//! count.

use super::{IdBuffer, RasterStats, SceneArgs, ShadowGrid, NONE};
use crate::camera::{radiance, recorded, RayTable, RenderOptions};
use crate::scene::{Class, FrameMasks, Prepared, SolidHit, FLAG_PART_SHADOW, FLAG_SILHOUETTE};
use crate::shape::{Hit, Mesh, Shape};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// What the shading loop asks of the mockup.
pub(super) trait MockupRays: Sync {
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
pub(super) struct Rasterised<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) vis: &'a IdBuffer,
    pub(super) grid: Option<&'a ShadowGrid>,
    pub(super) n: usize,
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
pub(super) struct Traced<'a> {
    pub(super) shape: &'a Shape,
    pub(super) bound: f64,
    pub(super) self_shadow: bool,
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
pub(super) struct FrameGeometry<'a> {
    pub(super) c_tc: &'a Matrix3<f64>,
    pub(super) o: &'a Vector3<f64>,
    pub(super) s_t: &'a Vector3<f64>,
    pub(super) bound: f64,
}

/// The shading loop of one frame: the sub-pixel rays and the render settings, the mockup, the
/// camera in T, and the scene's parts and mask rays (`None`: the mockup alone, no masks).
pub(super) struct Shader<'a, M: MockupRays> {
    pub(super) rays: &'a RayTable,
    pub(super) opts: &'a RenderOptions,
    pub(super) mockup: &'a M,
    pub(super) geometry: FrameGeometry<'a>,
    pub(super) scene: Option<&'a SceneArgs<'a>>,
}

impl<M: MockupRays> Shader<'_, M> {
    /// Steps 2 and 3 of the [`super`] documentation for the pixels of `region` (`[u0, u1, v0, v1]`,
    /// inclusive): the grey levels into `rgb`, the counts and the number of pixels showing the
    /// body; with `scene`, the parts' surfaces and the masks.
    pub(super) fn shade(
        &self,
        region: [usize; 4],
        rgb: &mut [u8],
        masks: Option<&mut FrameMasks>,
    ) -> (RasterStats, usize) {
        let (rays, opts, m, fg, scene) = (self.rays, self.opts, self.mockup, &self.geometry, self.scene);
        let model = &rays.camera;
        let w = model.width as usize;
        let n = rays.samples.max(1) as usize;
        let ns = n * n;
        let [u0, u1, v0, v1] = region;
        let (c_tc, o, s_t, bound) = (fg.c_tc, fg.o, fg.s_t, fg.bound);
        let shading = scene.is_none_or(|s| s.shading.shades());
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
                                    sum += self.part_level(p, pi, &sh, &d, &mut st);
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
                            } else if prep.is_some_and(|pp| pp.shadows_mockup() && pp.part_shadow(&p, usize::MAX, true))
                            {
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
                        let c = self.centre_class(sa, pmask, u, v);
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
    #[inline]
    fn centre_class(&self, sa: &SceneArgs<'_>, pmask: u32, u: usize, v: usize) -> (Class, bool) {
        let (m, c_tc, o) = (self.mockup, self.geometry.c_tc, self.geometry.o);
        let w = self.rays.camera.width as usize;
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
    #[inline]
    fn part_level(&self, prep: &Prepared, pi: usize, sh: &SolidHit, d: &Vector3<f64>, st: &mut RasterStats) -> f64 {
        let (opts, m, o) = (self.opts, self.mockup, self.geometry.o);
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
