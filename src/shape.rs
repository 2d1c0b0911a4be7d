//! Shape of the asteroid mockup for the synthetic frames: the analytic ellipsoid, a seeded,
//! procedurally cratered mesh on the same semi-axes, or a Wavefront OBJ shape model.
//!
//! Frame T (target body, z north), metres at facility scale (already multiplied by dL).
//!
//! Procedural shape ([`Shape::procedural`]): an icosphere (subdivided `level` times) whose unit
//! directions `u` are mapped to the ellipsoid, `p = (a ∘ u) (1 + h(u))`, with a relative height
//! `h` summed from
//! - a few broad lumps (angular radius 0.5–1.2 rad, amplitude up to 6 % of the radius), so the
//!   body is not a clean ellipsoid;
//! - craters with a power-law size distribution `N(>R) ∝ R^-2`, angular radius `R` in
//!   [0.035, 0.4] rad (about 1/30 to 1/3 of the body), 160 of them: a parabolic bowl of depth `0.4 R` inside
//!   (`x = θ/R < 1`) and a raised rim `0.08 R` that decays as `x^-6` outside;
//! - 300 boulders: Gaussian bumps of angular radius 0.006–0.02 rad and height `0.6 R`.
//!
//! The same seed gives the same mesh on every platform ([`crate::rng::XorShift64`]).
//!
//! OBJ shape models ([`Shape::from_obj`], read with the `tobj` crate): triangulated, taken in T
//! about the file's own origin (published small-body models are centred on the centre of mass),
//! and scaled uniformly so that the largest extent of the vertices along T's axes,
//! `max_i |v_i|_∞`, equals the largest scaled semi-axis: the file's units (km for published
//! models, mm for CAD exports) do not matter.
//!
//! Ray casting on meshes goes through a bounding-volume hierarchy (median split on the longest
//! axis, up to 4 triangles per leaf) with the Möller–Trumbore test; normals are interpolated from
//! area-weighted vertex normals (smooth shading), and shadow rays use the geometric face normal
//! offset.

use crate::rng::XorShift64;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Shape-model errors name the file.
#[derive(Debug, thiserror::Error)]
pub enum ShapeError {
    #[error("{path}: cannot read the OBJ shape model: {message}")]
    Load { path: PathBuf, message: String },
    #[error("{path}: OBJ shape model has no triangles")]
    Empty { path: PathBuf },
    #[error("{path}: OBJ shape model has a non-finite vertex")]
    NotFinite { path: PathBuf },
}

/// A triangle mesh with vertex normals and a BVH.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub vertices: Vec<Vector3<f64>>,
    /// Unit, area-weighted vertex normals.
    pub normals: Vec<Vector3<f64>>,
    pub triangles: Vec<[u32; 3]>,
    nodes: Vec<Node>,
    /// Triangle indices in BVH leaf order.
    order: Vec<u32>,
    /// Mean edge length [m].
    mean_edge: f64,
    /// Closed and consistently wound outwards: every directed edge once, its reverse once, and a
    /// positive enclosed volume (then only triangles facing a viewer can be hit first).
    outward: bool,
    /// Largest vertex distance from the origin [m] (a bounding sphere), computed once.
    bound: f64,
    /// Per triangle, what every ray test needs, computed once (the same floating-point
    /// operations as from the vertices, so every test is bit for bit what it was).
    tris: Vec<Tri>,
}

/// One triangle `(a, b, c)` as the ray tests use it: `a`, the edges `b - a` and `c - a`, and the
/// unit geometric normal `(b - a) x (c - a) / |...|` (as wound). The fields of a mesh are not
/// changed after [`Mesh::new`], so the table stays the vertices'.
#[derive(Debug, Clone, Copy)]
struct Tri {
    a: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    face: Vector3<f64>,
    /// The vertex normals of `a`, `b`, `c` (copies of [`Mesh::normals`], beside the edges so
    /// that a hit reads one triangle's memory).
    n: [Vector3<f64>; 3],
}

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    /// Leaf: first index in `order`; inner: index of the left child (right = left + 1).
    start: u32,
    /// Leaf: triangle count (> 0); inner: 0.
    count: u32,
}

/// A ray hit: distance along the (unit) ray, smooth normal and geometric normal (both unit, the
/// geometric one facing the ray origin).
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub t: f64,
    pub normal: Vector3<f64>,
    pub face_normal: Vector3<f64>,
}

/// The mockup's shape.
#[derive(Debug, Clone)]
pub enum Shape {
    /// Analytic ellipsoid with these semi-axes [m] along T.
    Ellipsoid([f64; 3]),
    /// A triangle mesh in T [m].
    Mesh(Arc<Mesh>),
}

/// Default subdivision level of the procedural shape (327 680 triangles, vertices about
/// 0.5 deg apart).
pub const PROCEDURAL_LEVEL: u32 = 7;

impl Shape {
    /// Seeded, procedurally cratered shape on the ellipsoid of semi-axes `a` (see the module
    /// documentation).
    pub fn procedural(a: [f64; 3], seed: u64, level: u32) -> Shape {
        let (dirs, tris) = icosphere(level);
        let mut rng = XorShift64::new(seed);
        let mut unit = || {
            let z = rng.uniform(-1.0, 1.0);
            let phi = rng.uniform(0.0, std::f64::consts::TAU);
            let r = (1.0 - z * z).max(0.0).sqrt();
            (Vector3::new(r * phi.cos(), r * phi.sin(), z), rng.next_f64())
        };
        // (centre, cos of the influence radius, kind, R, amplitude)
        struct Feature {
            c: Vector3<f64>,
            r: f64,
            amp: f64,
            kind: u8,
        }
        let mut feats = Vec::new();
        for _ in 0..6 {
            let (c, s) = unit();
            feats.push(Feature {
                c,
                r: 0.5 + 0.7 * s,
                amp: 0.06 * (2.0 * s - 1.0),
                kind: 0,
            });
        }
        let (rmin, rmax) = (0.035f64, 0.4f64);
        for _ in 0..160 {
            let (c, s) = unit();
            let r = rmin * (1.0 - s * (1.0 - (rmin / rmax).powi(2))).powf(-0.5);
            feats.push(Feature {
                c,
                r,
                amp: 0.4 * r,
                kind: 1,
            });
        }
        for _ in 0..300 {
            let (c, s) = unit();
            let r = 0.006 + 0.014 * s * s;
            feats.push(Feature {
                c,
                r,
                amp: 0.6 * r,
                kind: 2,
            });
        }
        let av = Vector3::from(a);
        let vertices: Vec<Vector3<f64>> = {
            use rayon::prelude::*;
            dirs.par_iter()
                .map(|u| {
                    let mut h = 0.0;
                    for f in &feats {
                        let cosd = u.dot(&f.c);
                        // Influence radius: 3 R for lumps and boulders, 2.5 R for craters.
                        let reach = match f.kind {
                            1 => 2.5 * f.r,
                            _ => 3.0 * f.r,
                        };
                        if cosd < reach.min(std::f64::consts::PI).cos() {
                            continue;
                        }
                        let theta = cosd.clamp(-1.0, 1.0).acos();
                        let x = theta / f.r;
                        h += match f.kind {
                            0 => f.amp * (-x * x).exp(),
                            1 => {
                                let rim = 0.2 * f.amp;
                                if x < 1.0 {
                                    rim + f.amp * (x * x - 1.0)
                                } else {
                                    rim * x.powi(-6)
                                }
                            }
                            _ => f.amp * (-x * x).exp(),
                        };
                    }
                    av.component_mul(u) * (1.0 + h)
                })
                .collect()
        };
        Shape::Mesh(Arc::new(Mesh::new(vertices, tris)))
    }

    /// Read a Wavefront OBJ and scale it to the semi-axes `a` (see the module documentation).
    pub fn from_obj(path: &Path, a: [f64; 3]) -> Result<Shape, ShapeError> {
        let opts = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ignore_lines: true,
            ignore_points: true,
        };
        let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| ShapeError::Load {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let mut vertices = Vec::new();
        let mut tris = Vec::new();
        for m in &models {
            let base = vertices.len() as u32;
            for p in m.mesh.positions.chunks_exact(3) {
                vertices.push(Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            }
            for t in m.mesh.indices.chunks_exact(3) {
                tris.push([base + t[0], base + t[1], base + t[2]]);
            }
        }
        if tris.is_empty() {
            return Err(ShapeError::Empty {
                path: path.to_path_buf(),
            });
        }
        if vertices.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
            return Err(ShapeError::NotFinite {
                path: path.to_path_buf(),
            });
        }
        let extent = vertices.iter().map(|v| v.amax()).fold(0.0, f64::max);
        if extent <= 0.0 {
            return Err(ShapeError::Empty {
                path: path.to_path_buf(),
            });
        }
        let k = a.iter().copied().fold(0.0, f64::max) / extent;
        for v in &mut vertices {
            *v *= k;
        }
        Ok(Shape::Mesh(Arc::new(Mesh::new(vertices, tris))))
    }

    /// Nearest intersection with `t > t_min` of the ray `o + t d` (`d` unit), in T.
    pub fn intersect(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_min: f64) -> Option<Hit> {
        match self {
            Shape::Ellipsoid(a) => {
                let a = Vector3::from(*a);
                let (t0, t1) = ray_ellipsoid(o, d, &a)?;
                let t = if t0 > t_min {
                    t0
                } else if t1 > t_min {
                    t1
                } else {
                    return None;
                };
                let p = o + d * t;
                let mut n = p.component_div(&a.component_mul(&a)).normalize();
                if n.dot(d) > 0.0 {
                    n = -n;
                }
                Some(Hit {
                    t,
                    normal: n,
                    face_normal: n,
                })
            }
            Shape::Mesh(m) => m.intersect(o, d, t_min, f64::INFINITY),
        }
    }

    /// Whether the shape blocks the segment from `o` along unit `d` up to distance `dist`
    /// (endpoints excluded by a relative tolerance).
    pub fn blocks(&self, o: &Vector3<f64>, d: &Vector3<f64>, dist: f64) -> bool {
        let eps = crate::tolerance::RELATIVE * dist.max(1.0);
        match self {
            Shape::Ellipsoid(a) => match ray_ellipsoid(o, d, &Vector3::from(*a)) {
                Some((t0, t1)) => t1 > eps && t0 < dist - eps,
                None => false,
            },
            Shape::Mesh(m) => m.occluded(o, d, eps, dist - eps),
        }
    }

    /// Whether the ray from `o` along unit `d` hits the shape at `t > t_min` (shadow rays).
    pub fn hits(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_min: f64) -> bool {
        match self {
            Shape::Ellipsoid(_) => self.intersect(o, d, t_min).is_some(),
            Shape::Mesh(m) => m.occluded(o, d, t_min, f64::INFINITY),
        }
    }

    /// The surface point seen from outside along the direction `dir` from the centre, with its
    /// outward normal: where a ray from far out along `dir`, aimed at the centre, first hits.
    pub fn surface_point(&self, dir: &Vector3<f64>) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let u = dir.normalize();
        let far = 10.0 * self.radius_bound();
        let h = self.intersect(&(u * far), &-u, 0.0)?;
        Some((u * (far - h.t), h.normal))
    }

    /// An upper bound of the distance of any surface point from the centre [m].
    pub fn radius_bound(&self) -> f64 {
        match self {
            Shape::Ellipsoid(a) => a.iter().copied().fold(0.0, f64::max),
            Shape::Mesh(m) => m.bound(),
        }
    }
}

/// Ray parameters `(t_near, t_far)` of the intersection of `o + t d` with the ellipsoid of
/// semi-axes `a` centred at the origin, if any.
pub fn ray_ellipsoid(o: &Vector3<f64>, d: &Vector3<f64>, a: &Vector3<f64>) -> Option<(f64, f64)> {
    let os = o.component_div(a);
    let ds = d.component_div(a);
    let qa = ds.norm_squared();
    let qb = os.dot(&ds);
    let qc = os.norm_squared() - 1.0;
    let disc = qb * qb - qa * qc;
    if disc < 0.0 || qa == 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // Numerically stable roots.
    let q = -(qb + qb.signum() * sq);
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (q / qa, qc / q) };
    Some((t0.min(t1), t0.max(t1)))
}

/// Unit vertices and triangles of an icosphere subdivided `level` times (outward winding).
fn icosphere(level: u32) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vector3::from(*p).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(f.len() * 4);
        let mut m = |a: u32, b: u32, v: &mut Vec<Vector3<f64>>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                (v.len() - 1) as u32
            })
        };
        for [a, b, c] in f {
            let ab = m(a, b, &mut v);
            let bc = m(b, c, &mut v);
            let ca = m(c, a, &mut v);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    (v, f)
}

impl Mesh {
    /// Build vertex normals and the BVH.
    pub fn new(vertices: Vec<Vector3<f64>>, triangles: Vec<[u32; 3]>) -> Mesh {
        let mut normals = vec![Vector3::zeros(); vertices.len()];
        for t in &triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let n = (b - a).cross(&(c - a)); // area-weighted
            for &i in t {
                normals[i as usize] += n;
            }
        }
        for n in &mut normals {
            let l = n.norm();
            *n = if l > 0.0 { *n / l } else { Vector3::z() };
        }
        let edges: f64 = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                (b - a).norm() + (c - b).norm() + (a - c).norm()
            })
            .sum();
        let mean_edge = edges / (3 * triangles.len()).max(1) as f64;
        let outward = {
            let mut directed: Vec<(u32, u32)> = triangles
                .iter()
                .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
                .collect();
            directed.sort_unstable();
            let unique = directed.windows(2).all(|w| w[0] != w[1]);
            let paired = directed.iter().all(|&(a, b)| directed.binary_search(&(b, a)).is_ok());
            let volume: f64 = triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| vertices[i as usize]);
                    a.dot(&b.cross(&c))
                })
                .sum();
            unique && paired && volume > 0.0
        };
        let tris = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                let (e1, e2) = (b - a, c - a);
                Tri {
                    a,
                    e1,
                    e2,
                    face: e1.cross(&e2).normalize(),
                    n: t.map(|i| normals[i as usize]),
                }
            })
            .collect();
        let bound = vertices.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let mut mesh = Mesh {
            bound,
            vertices,
            normals,
            triangles,
            nodes: Vec::new(),
            order: Vec::new(),
            mean_edge,
            outward,
            tris,
        };
        mesh.build_bvh();
        mesh
    }

    fn build_bvh(&mut self) {
        let cent: Vec<Vector3<f64>> = self
            .triangles
            .iter()
            .map(|t| t.iter().map(|&i| self.vertices[i as usize]).sum::<Vector3<f64>>() / 3.0)
            .collect();
        let mut order: Vec<u32> = (0..self.triangles.len() as u32).collect();
        let mut nodes = vec![Node {
            lo: Vector3::zeros(),
            hi: Vector3::zeros(),
            start: 0,
            count: 0,
        }];
        // (node index, start, end) to process.
        let mut stack = vec![(0usize, 0usize, order.len())];
        while let Some((ni, s, e)) = stack.pop() {
            let mut lo = Vector3::repeat(f64::INFINITY);
            let mut hi = Vector3::repeat(f64::NEG_INFINITY);
            for &ti in &order[s..e] {
                for &vi in &self.triangles[ti as usize] {
                    let p = self.vertices[vi as usize];
                    lo = lo.inf(&p);
                    hi = hi.sup(&p);
                }
            }
            nodes[ni].lo = lo;
            nodes[ni].hi = hi;
            if e - s <= 4 {
                nodes[ni].start = s as u32;
                nodes[ni].count = (e - s) as u32;
                continue;
            }
            let ext = hi - lo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = (s + e) / 2;
            order[s..e].select_nth_unstable_by(mid - s, |a, b| {
                cent[*a as usize][axis].total_cmp(&cent[*b as usize][axis])
            });
            let left = nodes.len();
            let blank = nodes[ni];
            nodes.push(blank);
            nodes.push(blank);
            nodes[ni].start = left as u32;
            nodes[ni].count = 0;
            stack.push((left, s, mid));
            stack.push((left + 1, mid, e));
        }
        self.nodes = nodes;
        self.order = order;
    }

    /// Entry distance of the ray into node `i`'s box within `(t_min, t_max)`, if it enters.
    #[inline]
    fn slab(&self, i: u32, o: &Vector3<f64>, inv: &Vector3<f64>, t_min: f64, t_max: f64) -> Option<f64> {
        let node = &self.nodes[i as usize];
        let mut t0 = t_min;
        let mut t1 = t_max;
        for k in 0..3 {
            let a = (node.lo[k] - o[k]) * inv[k];
            let b = (node.hi[k] - o[k]) * inv[k];
            let (a, b) = if a < b { (a, b) } else { (b, a) };
            t0 = t0.max(a);
            t1 = t1.min(b);
        }
        (t0 <= t1 && !t1.is_nan()).then_some(t0)
    }

    /// Closest hit `(t, triangle, u, v)` in `(t_min, t_max)`; with `any`, the first one found.
    fn traverse(
        &self,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
        t_min: f64,
        t_max: f64,
        any: bool,
    ) -> Option<(f64, u32, f64, f64)> {
        let inv = Vector3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
        let mut best: Option<(f64, u32, f64, f64)> = None;
        let mut t_best = t_max;
        self.slab(0, o, &inv, t_min, t_best)?;
        let mut stack = [0u32; 64];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let node = self.nodes[stack[sp] as usize];
            if node.count > 0 {
                for &ti in &self.order[node.start as usize..(node.start + node.count) as usize] {
                    if let Some((t, u, v)) = self.triangle_ray(o, d, ti) {
                        if t > t_min && t < t_best {
                            t_best = t;
                            best = Some((t, ti, u, v));
                            if any {
                                return best;
                            }
                        }
                    }
                }
                continue;
            }
            // Children the ray enters, the nearer one visited first.
            let (l, r) = (node.start, node.start + 1);
            let tl = self.slab(l, o, &inv, t_min, t_best);
            let tr = self.slab(r, o, &inv, t_min, t_best);
            let mut push = |i: u32| {
                if sp < stack.len() {
                    stack[sp] = i;
                    sp += 1;
                }
            };
            match (tl, tr) {
                (Some(a), Some(b)) => {
                    if a <= b {
                        push(r);
                        push(l);
                    } else {
                        push(l);
                        push(r);
                    }
                }
                (Some(_), None) => push(l),
                (None, Some(_)) => push(r),
                (None, None) => {}
            }
        }
        best
    }

    /// Mean edge length of the triangles [m].
    pub fn mean_edge(&self) -> f64 {
        self.mean_edge
    }

    /// Whether the mesh is closed and wound outwards (see the field).
    pub fn is_outward(&self) -> bool {
        self.outward
    }

    /// Whether anything lies on the ray within `(t_min, t_max)` (any-hit: stops at the first).
    pub fn occluded(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_min: f64, t_max: f64) -> bool {
        self.traverse(o, d, t_min, t_max, true).is_some()
    }

    /// Nearest hit with `t_min < t < t_max` of `o + t d` (`d` unit).
    pub fn intersect(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_min: f64, t_max: f64) -> Option<Hit> {
        let (t, ti, u, v) = self.traverse(o, d, t_min, t_max, false)?;
        Some(self.hit_on(d, t, ti, u, v))
    }

    /// [`Mesh::intersect`] with the id of the triangle hit.
    pub fn intersect_id(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_min: f64, t_max: f64) -> Option<(Hit, u32)> {
        let (t, ti, u, v) = self.traverse(o, d, t_min, t_max, false)?;
        Some((self.hit_on(d, t, ti, u, v), ti))
    }

    /// The Möller–Trumbore test of the ray `o + t d` against triangle `ti` alone: `(t, u, v)`
    /// (any sign of `t`), the same arithmetic as the BVH traversal.
    #[inline]
    pub fn triangle_ray(&self, o: &Vector3<f64>, d: &Vector3<f64>, ti: u32) -> Option<(f64, f64, f64)> {
        let t = &self.tris[ti as usize];
        moller_trumbore(o, d, &t.a, &t.e1, &t.e2)
    }

    /// Largest vertex distance from the origin [m].
    #[inline]
    pub fn bound(&self) -> f64 {
        self.bound
    }

    /// Unit geometric normal of triangle `ti` as wound, `(b - a) x (c - a)` normalised (NaN for a
    /// degenerate triangle).
    #[inline]
    pub fn face_normal(&self, ti: u32) -> Vector3<f64> {
        self.tris[ti as usize].face
    }

    /// The [`Hit`] of the ray along unit `d` at distance `t` on triangle `ti` with barycentric
    /// `(u, v)`: smooth normal and geometric normal, both facing the ray origin (what
    /// [`Mesh::intersect`] returns).
    pub fn hit_on(&self, d: &Vector3<f64>, t: f64, ti: u32, u: f64, v: f64) -> Hit {
        let tri = &self.tris[ti as usize];
        let mut face = tri.face;
        if face.dot(d) > 0.0 {
            face = -face;
        }
        let [na, nb, nc] = &tri.n;
        let n = na * (1.0 - u - v) + nb * u + nc * v;
        // `normalize` divides by the norm: the same arithmetic, the norm taken once.
        let len = n.norm();
        let mut n = if len > 0.0 { n.unscale(len) } else { face };
        if n.dot(&face) < 0.0 {
            n = -n;
        }
        Hit {
            t,
            normal: n,
            face_normal: face,
        }
    }
}

/// The Möller–Trumbore test of `o + t d` against the triangle at `a` with edges `e1 = b - a`,
/// `e2 = c - a`: `(t, u, v)`, any sign of `t`.
#[inline]
fn moller_trumbore(
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    a: &Vector3<f64>,
    e1: &Vector3<f64>,
    e2: &Vector3<f64>,
) -> Option<(f64, f64, f64)> {
    let p = d.cross(e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some((e2.dot(&q) * inv, u, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_counts_and_closure() {
        let (v, f) = icosphere(2);
        assert_eq!(f.len(), 20 * 16);
        assert_eq!(v.len(), 10 * 16 + 2);
        // Closed surface: every edge is shared by exactly two faces.
        let mut edges = std::collections::HashMap::new();
        for t in &f {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2));
    }

    #[test]
    fn mesh_ray_matches_the_ellipsoid_it_approximates() {
        let a = [0.3, 0.2, 0.1];
        let (dirs, tris) = icosphere(5);
        let av = Vector3::from(a);
        let mesh = Mesh::new(dirs.iter().map(|u| av.component_mul(u)).collect(), tris);
        let ell = Shape::Ellipsoid(a);
        let mut rng = XorShift64::new(7);
        for _ in 0..200 {
            let o = Vector3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 2.0);
            let target = Vector3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), 0.0);
            let d = (target - o).normalize();
            let he = ell.intersect(&o, &d, 0.0).expect("aimed inside");
            let hm = mesh.intersect(&o, &d, 0.0, f64::INFINITY).expect("aimed inside");
            // Chord error of a level-5 icosphere on a 0.3 m body: well under a millimetre.
            assert!((he.t - hm.t).abs() < 1e-3, "{} vs {}", he.t, hm.t);
            assert!(he.normal.dot(&hm.normal) > 0.99);
        }
    }

    #[test]
    fn procedural_shape_is_seeded_and_stays_near_the_ellipsoid() {
        let a = [0.13, 0.07, 0.05];
        let s1 = Shape::procedural(a, 1, 4);
        let s2 = Shape::procedural(a, 1, 4);
        let s3 = Shape::procedural(a, 2, 4);
        let (Shape::Mesh(m1), Shape::Mesh(m2), Shape::Mesh(m3)) = (&s1, &s2, &s3) else {
            panic!("meshes expected")
        };
        assert_eq!(m1.vertices, m2.vertices);
        assert_ne!(m1.vertices, m3.vertices);
        // Relief within +-25 % of the ellipsoid radius in every direction, and not zero.
        let av = Vector3::from(a);
        let rel: Vec<f64> = m1.vertices.iter().map(|p| p.component_div(&av).norm() - 1.0).collect();
        assert!(
            rel.iter().all(|r| r.abs() < 0.25),
            "{:?}",
            rel.iter().fold(0.0f64, |m, r| m.max(r.abs()))
        );
        assert!(rel.iter().any(|r| r.abs() > 0.01));
        let p = s1.surface_point(&Vector3::x()).unwrap();
        assert!((p.0.x / a[0] - 1.0).abs() < 0.25 && p.1.x > 0.0);
    }
}
