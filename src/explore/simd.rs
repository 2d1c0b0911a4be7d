//! Lane-parallel classification: the verdict-only walk of [`crate::verdict`] for
//! [`LANES`] cells at once, one cell per SIMD lane ([`crate::lanes`]), for the cells of one
//! (x1, x2) group ([`crate::explore::fast`]): their scenes share every orientation and differ in
//! the target centre `p_T(x3)` only.
//!
//! Same path and rows as the reference: righty / elbow-up joints 1–3 unwrapped towards the
//! previous sample, the nearer wrist branch after unwrapping q4 and q6, both wrist starts tried
//! with the 2 pi multiples of [`crate::verdict::best_multiple`], the key
//! `(max(angle, chord), angle)`; then per sample FK, IVK, the 161 rows, mu1. The arithmetic is
//! the reference's with two differences: the transcendental functions are the lanes' own
//! (within a few ulp of libm) and a few sums are ordered differently, so values agree to
//! rounding, not bit for bit. Hence parity within a tolerance:
//! * a lane whose worst row lies within [`SIMD_TOLERANCE`] of 0 is re-evaluated by the scalar
//!   reference ([`Outcome::Scalar`]), so the verdict is the reference's on every cell;
//! * so is a lane at any discrete decision the rounding could tip: a wrist or shoulder
//!   singularity, an unwrap or branch near-tie, a start-key or 2 pi-multiple near-tie, a
//!   principal value near ±pi at the first sample, a degenerate capsule, a NaN row;
//! * a feasible lane's summary (group maxima, worst row, cost) is the reference's to rounding
//!   (held by the parity tests, which report the worst difference).
//!
//! Units and frames as in [`crate::verdict`] (rad, rad per facility second, m; robot base frames
//! for the kinematics, F for the rows). Needs an arm whose joints turn about principal axes (the
//! GP12); [`walkable`] says whether this evaluator qualifies. [`classify_pack`] runs an AVX2 build
//! where the CPU has it ([`uses_avx2`]) and the plain (SSE2) build otherwise, with the same
//! results.

use crate::constraints::{CellSummary, Evaluator, GROUPS, GROUP_RANGES};
use crate::facility::CostKind;
use crate::lanes::{select, LANES, M, V};
use crate::mapping::{LegData, ScenePose};
use crate::verdict::best_multiple;
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Rows within this of 0 [m, rad] are re-evaluated by the scalar reference: far above the lanes'
/// rounding against the reference (about 1e-15 on the demo legs, reported by the parity tests).
pub const SIMD_TOLERANCE: f64 = 1e-7;

/// Width of the bands around the reference's discrete thresholds (singularities at 1e-12,
/// unwrap ties, branch and key comparisons) inside which a lane goes to the scalar reference.
const BAND: f64 = 1e-7;

/// What the lanes decided for one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The verdict and, for a feasible cell, its summary to rounding; for an infeasible cell one
    /// violated row as found (`g_max > SIMD_TOLERANCE`, `infeasible_samples = 1`, cost NaN).
    Decided(CellSummary),
    /// Inside the tolerance or at a near-tie: evaluate with the scalar reference.
    Scalar,
}

/// Whether the lane walk applies to this evaluator (every joint about a principal axis).
pub fn walkable(ev: &Evaluator) -> bool {
    ev.arm.principal_axes().is_some()
}

#[derive(Clone, Copy)]
struct V3 {
    x: V,
    y: V,
    z: V,
}

impl V3 {
    #[inline(always)]
    fn splat(v: &Vector3<f64>) -> V3 {
        V3 {
            x: V::splat(v.x),
            y: V::splat(v.y),
            z: V::splat(v.z),
        }
    }
    #[inline(always)]
    fn from_lanes(f: impl Fn(usize) -> Vector3<f64>) -> V3 {
        let mut o = V3::splat(&Vector3::zeros());
        for l in 0..LANES {
            let v = f(l);
            o.x.0[l] = v.x;
            o.y.0[l] = v.y;
            o.z.0[l] = v.z;
        }
        o
    }
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    #[inline(always)]
    fn scale(self, s: V) -> V3 {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    #[inline(always)]
    fn scale_f(self, s: f64) -> V3 {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    #[inline(always)]
    fn dot(self, o: V3) -> V {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    fn cross(self, o: V3) -> V3 {
        V3 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    #[inline(always)]
    fn norm_squared(self) -> V {
        self.dot(self)
    }
    #[inline(always)]
    fn norm(self) -> V {
        self.norm_squared().sqrt()
    }
    #[inline(always)]
    fn dot_f(self, n: &Vector3<f64>) -> V {
        self.x * n.x + self.y * n.y + self.z * n.z
    }
}

/// A 3x3 matrix of lanes, by columns.
#[derive(Clone, Copy)]
struct M3 {
    c: [V3; 3],
}

impl M3 {
    #[inline(always)]
    fn splat(m: &Matrix3<f64>) -> M3 {
        M3 {
            c: std::array::from_fn(|j| V3::splat(&m.column(j).into_owned())),
        }
    }
    /// `self * v` for a scalar vector.
    #[inline(always)]
    fn mul_f(&self, v: &Vector3<f64>) -> V3 {
        self.c[0]
            .scale_f(v.x)
            .add(self.c[1].scale_f(v.y))
            .add(self.c[2].scale_f(v.z))
    }
    /// `self * v`.
    #[inline(always)]
    fn mul(&self, v: V3) -> V3 {
        self.c[0].scale(v.x).add(self.c[1].scale(v.y)).add(self.c[2].scale(v.z))
    }
    /// Entry (row, col).
    #[inline(always)]
    fn at(&self, r: usize, c: usize) -> V {
        match r {
            0 => self.c[c].x,
            1 => self.c[c].y,
            _ => self.c[c].z,
        }
    }
    /// `self^T * m` for a scalar matrix: entry (i, j) = column i of self . column j of m.
    #[inline(always)]
    fn t_mul_f(&self, m: &Matrix3<f64>) -> M3 {
        M3 {
            c: std::array::from_fn(|j| {
                let col = m.column(j).into_owned();
                let e = |i: usize| self.c[i].dot_f(&col);
                V3 {
                    x: e(0),
                    y: e(1),
                    z: e(2),
                }
            }),
        }
    }
    /// `r *= Rot(sign e_k, q)` given `(sin q, cos q)`: [`crate::kinematics`]'s principal-axis rotation.
    #[inline(always)]
    fn rotate_principal(&mut self, k: usize, sign: f64, s: V, c: V) {
        let cc = 1.0 - (1.0 - c);
        let ss = s * sign;
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let (ca, cb) = (self.c[a], self.c[b]);
        self.c[a] = ca.scale(cc).add(cb.scale(ss));
        self.c[b] = ca.scale(-ss).add(cb.scale(cc));
    }
}

/// `A x = b` by the regularised Cramer rule of [`crate::kinematics::solve3_regularised`].
#[inline(always)]
fn solve3_regularised(c0: V3, c1: V3, c2: V3, b: V3, eps: f64) -> [V; 3] {
    let c12 = c1.cross(c2);
    let det = c0.dot(c12);
    let inv = det / (det * det + eps * eps);
    [b.dot(c12) * inv, c0.dot(b.cross(c2)) * inv, c0.dot(c1.cross(b)) * inv]
}

/// `wrap_pi` of [`crate::kinematics::wrap_pi`] to rounding: into (-pi, pi].
#[inline(always)]
fn wrap_pi(a: V) -> V {
    let y = a + PI;
    let r = y - (y / (2.0 * PI)).floor() * (2.0 * PI);
    let x = r - PI;
    let x = select(x.le(V::splat(-PI)), x + 2.0 * PI, x);
    select(x.gt(V::splat(PI)), x - 2.0 * PI, x)
}

/// [`crate::kinematics::unwrap_near`] without its tie rule: lanes within [`BAND`] of a tie are
/// marked in `tie`.
#[inline(always)]
fn unwrap_near(a: V, reference: V, tie: &mut M) -> V {
    let k = ((reference - a) / (2.0 * PI)).round();
    let c = a + k * (2.0 * PI);
    let d = (c - reference).abs();
    *tie = *tie | (d - PI).abs().lt(V::splat(BAND));
    c
}

/// Eigenvalues (min, max) of a symmetric 3x3 matrix given by its six entries, by the
/// trigonometric method of [`crate::kinematics::sym3_eigenvalues`].
#[inline(always)]
fn sym3_min_max(a00: V, a11: V, a22: V, a01: V, a02: V, a12: V) -> (V, V) {
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a00 + a11 + a22) / 3.0;
    let (b00, b11, b22) = (a00 - q, a11 - q, a22 - q);
    let p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let tiny = p.lt(V::splat(1e-300));
    let ps = select(tiny, V::splat(1.0), p);
    let (c00, c11, c22, c01, c02, c12) = (b00 / ps, b11 / ps, b22 / ps, a01 / ps, a02 / ps, a12 / ps);
    let det = c00 * (c11 * c22 - c12 * c12) - c01 * (c01 * c22 - c12 * c02) + c02 * (c01 * c12 - c11 * c02);
    let r = (det / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * PI / 3.0).cos();
    let e2 = 3.0 * q - e1 - e3;
    let lo = e3.min(e2).min(e1);
    let hi = e1.max(e2).max(e3);
    (select(tiny, q, lo), select(tiny, q, hi))
}

/// mu1 of [`crate::kinematics::manipulability_of`] for `B B^T`, `B` given by its 6 columns.
#[inline(always)]
fn mu1_of(cols: &[V3; 6]) -> V {
    let (mut a00, mut a11, mut a22, mut a01, mut a02, mut a12) =
        (V::zero(), V::zero(), V::zero(), V::zero(), V::zero(), V::zero());
    for c in cols {
        a00 += c.x * c.x;
        a11 += c.y * c.y;
        a22 += c.z * c.z;
        a01 += c.x * c.y;
        a02 += c.x * c.z;
        a12 += c.y * c.z;
    }
    let (e0, e2) = sym3_min_max(a00, a11, a22, a01, a02, a12);
    let lmin = e0.max(V::splat(crate::kinematics::MU_EIG_FLOOR));
    let lmax = e2.max(lmin);
    (lmax / lmin).sqrt()
}

/// Segment–segment distance of [`crate::constraints::segment_distance_pre`] for segments with
/// nonzero length (`a`, `e` above its epsilon; degenerate capsules are flagged by the caller).
#[inline(always)]
fn segment_distance(p1: V3, d1: V3, a: V, p2: V3, d2: V3, e: V) -> V {
    const EPS: f64 = 1e-18;
    let r = p1.sub(p2);
    let f = d2.dot(r);
    let c = d1.dot(r);
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    let s0 = select(
        denom.gt(V::splat(EPS)),
        ((b * f - c * e) / denom).clamp(0.0, 1.0),
        V::zero(),
    );
    let t0 = (b * s0 + f) / e;
    let lt = t0.lt(V::zero());
    let gt = t0.gt(V::splat(1.0));
    let s = select(
        lt,
        (-c / a).clamp(0.0, 1.0),
        select(gt, ((b - c) / a).clamp(0.0, 1.0), s0),
    );
    let t = select(lt, V::zero(), select(gt, V::splat(1.0), t0));
    r.add(d1.scale(s)).sub(d2.scale(t)).norm()
}

/// A capsule of lanes: start, direction, squared length, radius, and its bounding sphere.
#[derive(Clone, Copy)]
struct Cap {
    a: V3,
    b: V3,
    d: V3,
    dd: V,
    r: f64,
    centre: V3,
    bound: V,
}

impl Cap {
    #[inline(always)]
    fn new(a: V3, b: V3, r: f64) -> Cap {
        let d = b.sub(a);
        let dd = d.norm_squared();
        Cap {
            a,
            b,
            d,
            dd,
            r,
            centre: a.add(d.scale_f(0.5)),
            bound: dd.sqrt() * 0.5 + r,
        }
    }
    #[inline(always)]
    fn distance(&self, o: &Cap) -> V {
        segment_distance(self.a, self.d, self.dd, o.a, o.d, o.dd) - self.r - o.r
    }
}

/// Per-lane reduction of the rows: per-group maxima, the worst row and where, NaN seen.
struct Red {
    group_max: [V; GROUPS],
    g_max: V,
    worst_row: V,
    worst_sample: V,
    sample_max: V,
    nan: M,
}

impl Red {
    #[inline(always)]
    fn new() -> Red {
        Red {
            group_max: [V::splat(f64::NEG_INFINITY); GROUPS],
            g_max: V::splat(f64::NEG_INFINITY),
            worst_row: V::zero(),
            worst_sample: V::zero(),
            sample_max: V::splat(f64::NEG_INFINITY),
            nan: M::splat(false),
        }
    }
    #[inline(always)]
    fn put(&mut self, group: usize, row: usize, sample: f64, v: V) {
        self.nan = self.nan | v.is_nan();
        let gm = &mut self.group_max[group];
        *gm = select(v.gt(*gm), v, *gm);
        self.sample_max = select(v.gt(self.sample_max), v, self.sample_max);
        let w = v.gt(self.g_max);
        self.g_max = select(w, v, self.g_max);
        self.worst_row = select(w, V::splat(row as f64), self.worst_row);
        self.worst_sample = select(w, V::splat(sample), self.worst_sample);
    }
}

/// One robot's pass-1 data at one sample: joints 1–3 and both wrist branches (principal values).
#[derive(Clone, Copy)]
struct IkLanes {
    q123: [V; 3],
    br: [[V; 3]; 2],
}

/// Per-sample inputs of one robot: the flange target (position, twist), the wrist centre it
/// asks for, and the scalar flange orientation shared by the lanes.
#[derive(Clone, Copy)]
struct TargetLanes {
    v: V3,
    w: V3,
    wc: V3,
}

/// The arm data the lane IK needs ([`crate::kinematics::Arm`]'s PUMA geometry).
struct Kin {
    g: crate::kinematics::PumaGeometry,
    principal: [(usize, f64); 6],
    sign: [f64; 6],
    l_fore: f64,
    alpha: f64,
}

/// Pass 1 of one robot at one sample: [`crate::kinematics::Arm::position_ik`] (righty, elbow
/// up) and [`crate::kinematics::Arm::wrist_branches`] for the wrist centre `wc` the flange
/// target asks for and the flange's `r06`; lanes near a singularity (or, at the `first` sample,
/// a principal value near +-pi) are marked in `flag`.
#[inline(always)]
fn ik_lanes(k: &Kin, wc: V3, r06: &Matrix3<f64>, first: bool, flag: &mut M) -> IkLanes {
    let rxy = (wc.x * wc.x + wc.y * wc.y).sqrt();
    *flag = *flag | rxy.lt(V::splat(BAND));
    let phi = wc.y.atan2(wc.x);
    let rho = rxy - k.g.a1;
    let h = wc.z - k.g.d1;
    let d2 = rho * rho + h * h;
    let kk = (d2 - k.g.a2 * k.g.a2 - k.l_fore * k.l_fore) / (2.0 * k.g.a2 * k.l_fore);
    let s = kk.clamp(-1.0, 1.0).asin();
    let q3 = s - k.alpha;
    let (s3, c3) = q3.sin_cos();
    let ux = c3 * k.g.fx - s3 * k.g.fz;
    let uz = s3 * k.g.fx + k.g.a2 + c3 * k.g.fz;
    let q2 = wrap_pi(rho.atan2(h) - ux.atan2(uz));
    let q123 = [phi * k.sign[0], q2 * k.sign[1], q3 * (-k.sign[2])];
    // r03 and the wrist angles of the noflip branch (reference axes).
    let mut r03 = M3::splat(&Matrix3::identity());
    for (j, q) in q123.iter().enumerate() {
        let (sq, cq) = q.sin_cos();
        r03.rotate_principal(k.principal[j].0, k.principal[j].1, sq, cq);
    }
    let m = r03.t_mul_f(r06);
    let (m00, m10, m20) = (m.at(0, 0), m.at(1, 0), m.at(2, 0));
    let sb = (m10 * m10 + m20 * m20).sqrt();
    *flag = *flag | sb.lt(V::splat(BAND));
    let b = sb.atan2(m00);
    let a = m10.atan2(-m20);
    let pos = m00.ge(V::zero());
    let (m11, m12, m21, m22) = (m.at(1, 1), m.at(1, 2), m.at(2, 1), m.at(2, 2));
    let yy = select(pos, m21 - m12, m21 + m12);
    let xx = select(pos, m11 + m22, m11 - m22);
    let at = yy.atan2(xx);
    let c = wrap_pi(select(pos, at - a, a - at));
    let w = [wrap_pi(a * k.sign[3]), b * k.sign[4], wrap_pi(c * k.sign[5])];
    let f = [wrap_pi(w[0] + PI), -w[1], wrap_pi(w[2] + PI)];
    *flag = *flag | w[1].abs().lt(V::splat(BAND));
    let noflip = w[1].le(V::zero());
    let br0 = std::array::from_fn(|j| select(noflip, w[j], f[j]));
    let br1 = std::array::from_fn(|j| select(noflip, f[j], w[j]));
    if first {
        // A principal value of joints 1-3 near +-pi: the rounding could pick the
        // other end, and the path would start a turn away. (A wrist start a turn
        // away is the same path after its 2 pi multiple is chosen.)
        for v in &q123 {
            *flag = *flag | v.abs().gt(V::splat(PI - BAND));
        }
    }
    IkLanes { q123, br: [br0, br1] }
}

/// What pass 2 needs of the arm and its mounting, as lanes.
struct ArmLanes {
    origins: [Vector3<f64>; 6],
    principal: [(usize, f64); 6],
    tool_p: Vector3<f64>,
    cost: CostKind,
    base_r: [M3; 2],
    base_p: [V3; 2],
    base_caps: [Cap; 2],
    /// Turret, upper arm, forearm, wrist [m].
    radii: [f64; 4],
    camera_radius: f64,
}

/// The payload capsule of a robot: the camera body from the flange to the camera centre
/// (robot 1), or the mockup (robot 2).
enum Payload<'a> {
    Camera(V3),
    Mockup(&'a Cap),
}

/// One robot at one sample of pass 2: joint speeds (IVK), reach, mu1 and the six capsules in F.
struct RobotSample {
    qd: [V; 6],
    reach: V,
    mu: V,
    caps: [Cap; 6],
}

/// Pass 2 of robot `r` at joints `q` for the flange target `t`: [`crate::kinematics::Arm`]'s
/// FK (principal axes), IVK and Jacobian, [`crate::constraints::Evaluator::mu1`] and
/// [`crate::constraints::Evaluator::capsules`], as lanes.
#[inline(always)]
fn robot_sample(a: &ArmLanes, r: usize, q: &[V; 6], t: &TargetLanes, payload: Payload<'_>) -> RobotSample {
    // FK: joint positions and axes in the base frame.
    let mut rot = M3::splat(&Matrix3::identity());
    let mut p = V3::splat(&Vector3::zeros());
    let mut jp = [p; 6];
    let mut z = [p; 6];
    for j in 0..6 {
        p = p.add(rot.mul_f(&a.origins[j]));
        let (kk, sg) = a.principal[j];
        z[j] = rot.c[kk].scale_f(sg);
        let (sq, cq) = q[j].sin_cos();
        rot.rotate_principal(kk, sg, sq, cq);
        jp[j] = p;
    }
    let fl = rot.mul_f(&a.tool_p).add(p);
    let wc = jp[4];
    // IVK.
    let vw = t.v.add(t.w.cross(wc.sub(fl)));
    let c0 = z[0].cross(wc.sub(jp[0]));
    let c1 = z[1].cross(wc.sub(jp[1]));
    let c2 = z[2].cross(wc.sub(jp[2]));
    let q123 = solve3_regularised(c0, c1, c2, vw, crate::kinematics::IVK_EPS_ARM);
    let jw = z[0].scale(q123[0]).add(z[1].scale(q123[1])).add(z[2].scale(q123[2]));
    let q456 = solve3_regularised(z[3], z[4], z[5], t.w.sub(jw), crate::kinematics::IVK_EPS_WRIST);
    // mu1 of the cost kind.
    let jv: [V3; 6] = [
        z[0].cross(fl.sub(jp[0])),
        z[1].cross(fl.sub(jp[1])),
        z[2].cross(fl.sub(jp[2])),
        z[3].cross(fl.sub(jp[3])),
        z[4].cross(fl.sub(jp[4])),
        z[5].cross(fl.sub(jp[5])),
    ];
    let mu = match a.cost {
        CostKind::Linear => mu1_of(&jv),
        CostKind::Angular => mu1_of(&z),
        CostKind::Both => (mu1_of(&jv) + mu1_of(&z)) * 0.5,
    };
    // Capsules in F.
    let to_f = |v: V3| a.base_r[r].mul(v).add(a.base_p[r]);
    let (j1, sh, el, wcf, flf) = (to_f(jp[0]), to_f(jp[1]), to_f(jp[2]), to_f(wc), to_f(fl));
    let payload = match payload {
        Payload::Camera(c) => Cap::new(flf, c, a.camera_radius),
        Payload::Mockup(m) => *m,
    };
    RobotSample {
        qd: [q123[0], q123[1], q123[2], q456[0], q456[1], q456[2]],
        reach: t.wc.sub(jp[1]).norm(),
        mu,
        caps: [
            a.base_caps[r],
            Cap::new(j1, sh, a.radii[0]),
            Cap::new(sh, el, a.radii[1]),
            Cap::new(el, wcf, a.radii[2]),
            Cap::new(wcf, flf, a.radii[3]),
            payload,
        ],
    }
}

/// Classify up to [`LANES`] cells whose scene poses (one per evaluated sample) are `scenes`;
/// `samples` are the evaluated leg samples. Returns one outcome per given cell.
pub fn classify_pack(ev: &Evaluator, d: &LegData, samples: &[usize], scenes: &[&[ScenePose]]) -> Vec<Outcome> {
    assert!(!scenes.is_empty() && scenes.len() <= LANES, "1..=LANES cells per pack");
    assert!(walkable(ev), "the lane walk needs principal joint axes");
    #[cfg(target_arch = "x86_64")]
    {
        if uses_avx2() {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { classify_pack_avx2(ev, d, samples, scenes) };
        }
    }
    walk(ev, d, samples, scenes)
}

/// Whether [`classify_pack`] runs its AVX2 build on this CPU (the same results either way).
pub fn uses_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`walk`] compiled for AVX2 (the same operations, so the same results, in 256-bit lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn classify_pack_avx2(ev: &Evaluator, d: &LegData, samples: &[usize], scenes: &[&[ScenePose]]) -> Vec<Outcome> {
    walk(ev, d, samples, scenes)
}

#[inline(always)]
fn walk(ev: &Evaluator, d: &LegData, samples: &[usize], scenes: &[&[ScenePose]]) -> Vec<Outcome> {
    let n = samples.len();
    let used = scenes.len();
    let lane_scene = |l: usize| scenes[l.min(used - 1)];
    let arm = &ev.arm;
    let g = arm.geo;
    let principal = arm.principal_axes().expect("checked by classify_pack");
    let sign = arm.axis_signs();
    let (l_fore, alpha) = (arm.forearm_length(), arm.forearm_angle());
    let tool = *arm.tool_pose();
    let x6_in_flange = tool.r.transpose() * Vector3::x();
    let preferred = if ev.fac.wrist.q5_sign < 0.0 { 0 } else { 1 };
    let origins: [Vector3<f64>; 6] = std::array::from_fn(|i| {
        let o = arm.spec.joints[i].origin;
        Vector3::new(o[0], o[1], o[2])
    });
    let tau: Vec<f64> = samples.iter().map(|&k| d.tau[k]).collect();

    // Lanes that go to the scalar reference, and lanes decided.
    let mut flag = M::splat(false);
    let mut out: [Option<CellSummary>; LANES] = [None; LANES];

    // Inputs per sample and robot ([`crate::mapping::Mounts::flange_targets`]): the lanes
    // differ in the camera and target positions alone, so the flange orientation, r06 and the
    // twist are shared and only the flange position is a lane value.
    let m = &ev.mounts;
    let base_inv_r = [M3::splat(&m.base_inv[0].r), M3::splat(&m.base_inv[1].r)];
    let mut inputs: Vec<[TargetLanes; 2]> = Vec::with_capacity(n);
    let mut r06: Vec<[Matrix3<f64>; 2]> = Vec::with_capacity(n);
    for i in 0..n {
        let s0 = &lane_scene(0)[i];
        // Robot 1: E1 = C * (C in E1)^-1; robot 2: E2 = T * (E2 in T).
        let (c_off, t_off) = (s0.camera.r * m.flange_in_camera.p, s0.target.r * m.flange_in_target.p);
        let e_rot = [s0.camera.r * m.flange_in_camera.r, s0.target.r * m.flange_in_target.r];
        let e_p = [
            V3::from_lanes(|l| lane_scene(l)[i].camera.p).add(V3::splat(&c_off)),
            V3::from_lanes(|l| lane_scene(l)[i].target.p).add(V3::splat(&t_off)),
        ];
        let v = [s0.v_camera + s0.w_camera.cross(&c_off), s0.w_target.cross(&t_off)];
        let w = [s0.w_camera, s0.w_target];
        let mut pair = [None, None];
        let mut rr = [Matrix3::identity(); 2];
        for r in 0..2 {
            let bi = &m.base_inv[r];
            let rot = bi.r * e_rot[r];
            let x6 = rot * x6_in_flange;
            let p = base_inv_r[r].mul(e_p[r]).add(V3::splat(&bi.p));
            pair[r] = Some(TargetLanes {
                v: V3::splat(&(bi.r * v[r])),
                w: V3::splat(&(bi.r * w[r])),
                wc: p.sub(V3::splat(&(x6 * g.d6))),
            });
            rr[r] = rot * tool.r.transpose();
        }
        inputs.push([pair[0].expect("set"), pair[1].expect("set")]);
        r06.push(rr);
    }

    // Pass 1: IK at every sample.
    let kin = Kin {
        g,
        principal,
        sign,
        l_fore,
        alpha,
    };
    let mut ik: Vec<[IkLanes; 2]> = Vec::with_capacity(n);
    for i in 0..n {
        let a = ik_lanes(&kin, inputs[i][0].wc, &r06[i][0], i == 0, &mut flag);
        let b = ik_lanes(&kin, inputs[i][1].wc, &r06[i][1], i == 0, &mut flag);
        ik.push([a, b]);
    }

    // Pass 1: both robots' paths from the better start.
    let mut path: [Vec<[V; 6]>; 2] = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for r in 0..2 {
        // Joints 1-3 do not depend on the start.
        let mut q123: Vec<[V; 3]> = Vec::with_capacity(n);
        for (i, s) in ik.iter().enumerate() {
            let q = s[r].q123;
            if i == 0 {
                q123.push(q);
            } else {
                let p = q123[i - 1];
                q123.push(std::array::from_fn(|j| unwrap_near(q[j], p[j], &mut flag)));
            }
        }
        let mut cand: [Vec<[V; 3]>; 2] = [Vec::with_capacity(n), Vec::with_capacity(n)];
        for (ci, b) in [preferred, 1 - preferred].into_iter().enumerate() {
            let wrist = &mut cand[ci];
            let mut label = M::splat(b == 1);
            for (i, s) in ik.iter().enumerate() {
                let br = &s[r].br;
                if i == 0 {
                    wrist.push(br[b]);
                    continue;
                }
                let prev = wrist[i - 1];
                let mine: [V; 3] = std::array::from_fn(|j| select(label, br[1][j], br[0][j]));
                let other: [V; 3] = std::array::from_fn(|j| select(label, br[0][j], br[1][j]));
                let unwrapped = |w: [V; 3], flag: &mut M| {
                    let c = [unwrap_near(w[0], prev[0], flag), w[1], unwrap_near(w[2], prev[2], flag)];
                    let dist = (c[0] - prev[0]) * (c[0] - prev[0])
                        + (c[1] - prev[1]) * (c[1] - prev[1])
                        + (c[2] - prev[2]) * (c[2] - prev[2]);
                    (c, dist)
                };
                // An unwrap tie matters on the branch taken only (the other branch is about pi
                // away in q4 and q6 as a rule: a tie there is the common case).
                let (mut tie_m, mut tie_o) = (M::splat(false), M::splat(false));
                let (cm, dm) = unwrapped(mine, &mut tie_m);
                let (co, do_) = unwrapped(other, &mut tie_o);
                flag = flag | (do_ - dm).abs().lt(V::splat(BAND));
                let take = do_.lt(dm);
                flag = flag | (tie_m & !take) | (tie_o & take);
                wrist.push(std::array::from_fn(|j| select(take, co[j], cm[j])));
                label = (label & !take) | (!label & take);
            }
        }
        // The start key per candidate and lane, and the 2 pi multiples.
        let keys: [[(f64, f64, i32, i32); LANES]; 2] = std::array::from_fn(|ci| {
            let wrist = &cand[ci];
            let (mut lo, mut hi) = ([V::splat(f64::INFINITY); 3], [V::splat(f64::NEG_INFINITY); 3]);
            for w in wrist {
                for j in 0..3 {
                    lo[j] = lo[j].min(w[j]);
                    hi[j] = hi[j].max(w[j]);
                }
            }
            let mut chord = V::splat(f64::NEG_INFINITY);
            for (i, w) in wrist.windows(2).enumerate() {
                let dt = tau[i + 1] - tau[i];
                for (j, (a, b)) in w[0].iter().zip(&w[1]).enumerate() {
                    chord = chord.max(((*b - *a) / dt).abs() - ev.v_lim[3 + j]);
                }
            }
            std::array::from_fn(|l| {
                let (k4, w4, t4) = multiple(lo[0].lane(l), hi[0].lane(l), ev.q_lim[3]);
                let w5 = (hi[1].lane(l) - ev.q_lim[4].1).max(ev.q_lim[4].0 - lo[1].lane(l));
                let (k6, w6, t6) = multiple(lo[2].lane(l), hi[2].lane(l), ev.q_lim[5]);
                if t4 || t6 {
                    flag.0[l] = true;
                }
                let angle = crate::verdict::sanitize(w4.max(w5).max(w6));
                (angle.max(crate::verdict::sanitize(chord.lane(l))), angle, k4, k6)
            })
        });
        let mut second = M::splat(false);
        let (mut k4, mut k6) = (V::zero(), V::zero());
        for (l, (&a, &b)) in keys[0].iter().zip(&keys[1]).enumerate() {
            // Exact ties are structural (a flipped wrist mirrors q5, whose limits are
            // symmetric, and leaves the chord speeds) and exact in the reference too: the
            // preferred start, as there. A near-tie could go either way.
            let near = |x: f64, y: f64| x != y && (x - y).abs() < BAND;
            if near(a.0, b.0) || (a.0 == b.0 && near(a.1, b.1)) {
                flag.0[l] = true;
            }
            let pick = if (b.0, b.1) < (a.0, a.1) { b } else { a };
            second.0[l] = (b.0, b.1) < (a.0, a.1);
            k4.0[l] = pick.2 as f64;
            k6.0[l] = pick.3 as f64;
        }
        for i in 0..n {
            let (a, b) = (cand[0][i], cand[1][i]);
            let w: [V; 3] = std::array::from_fn(|j| select(second, b[j], a[j]));
            let q = q123[i];
            path[r].push([q[0], q[1], q[2], w[0] + k4 * (2.0 * PI), w[1], w[2] + k6 * (2.0 * PI)]);
        }
    }

    let mut active = !flag;
    for l in used..LANES {
        active.0[l] = false;
    }

    // The rows pass 1 knows (joint angles, chord speeds, phase): a violation decides a lane.
    for i in 0..n {
        if active.none() {
            break;
        }
        let mut worst = V::splat(f64::NEG_INFINITY);
        let mut nan = M::splat(false);
        for p in &path {
            for (j, &q) in p[i].iter().enumerate() {
                let up = q - ev.q_lim[j].1;
                let down = -q + ev.q_lim[j].0;
                worst = worst.max(up).max(down);
                nan = nan | q.is_nan();
                if i > 0 {
                    let c = ((q - p[i - 1][j]) / (tau[i] - tau[i - 1])).abs() - ev.v_lim[j];
                    worst = worst.max(c);
                }
            }
        }
        worst = worst.max(V::splat(ev.phase_min - d.phase[samples[i]]));
        let violated = active & (worst.gt(V::zero()) | nan);
        decide_violated(&mut out, &mut active, violated, worst, nan, samples[i]);
    }

    // Pass 2: FK, IVK, rows and mu1 per sample.
    let base = ev.mounts.base;
    let links = &ev.fac.links;
    let mr = ev.fac.margins.robot;
    let md = ev.fac.margins.distance;
    let lamp = {
        let c = &ev.lamp;
        Cap::new(V3::splat(&c.a), V3::splat(&c.b), c.r)
    };
    let base_caps: [Cap; 2] = std::array::from_fn(|r| {
        let o = base[r].p;
        let top = o + Vector3::new(0.0, 0.0, g.d1 - links.turret);
        Cap::new(V3::splat(&o), V3::splat(&top), links.base)
    });
    if lamp.dd.lt(V::splat(1e-12)).any() {
        // A degenerate lamp capsule: the reference's own branch.
        flag = M::splat(true);
    }
    let arm_lanes = ArmLanes {
        origins,
        principal,
        tool_p: tool.p,
        cost: ev.fac.cost,
        base_r: [M3::splat(&base[0].r), M3::splat(&base[1].r)],
        base_p: [V3::splat(&base[0].p), V3::splat(&base[1].p)],
        base_caps,
        radii: [links.turret, links.upper_arm, links.forearm, links.wrist],
        camera_radius: ev.fac.camera_mount.body_radius,
    };
    let mut red = Red::new();
    let mut cost = V::zero();
    let mut prev_q: [[V; 6]; 2] = [[V::zero(); 6]; 2];
    for i in 0..n {
        if active.none() {
            break;
        }
        let k = samples[i] as f64;
        red.sample_max = V::splat(f64::NEG_INFINITY);
        let sc = |l: usize| &lane_scene(l)[i];
        let camera = V3::from_lanes(|l| sc(l).camera.p);
        let tp = V3::from_lanes(|l| sc(l).target.p);
        let hx = V3::splat(&(sc(0).target.r.column(0).into_owned() * ev.mockup_half));
        let mockup = Cap::new(tp.sub(hx), tp.add(hx), ev.mockup_radius);
        let rs = [
            robot_sample(&arm_lanes, 0, &path[0][i], &inputs[i][0], Payload::Camera(camera)),
            robot_sample(&arm_lanes, 1, &path[1][i], &inputs[i][1], Payload::Mockup(&mockup)),
        ];
        for c in rs.iter().flat_map(|r| r.caps.iter()) {
            flag = flag | c.dd.le(V::splat(1e-12));
        }
        let caps = [rs[0].caps, rs[1].caps];
        let qd = [rs[0].qd, rs[1].qd];
        let reach = [rs[0].reach, rs[1].reach];
        let mu = [rs[0].mu, rs[1].mu];
        // Rows, in the reference's order.
        let mut row = 0;
        for p in &path {
            for (j, &q) in p[i].iter().enumerate() {
                red.put(0, row, k, q - ev.q_lim[j].1);
                red.put(0, row + 1, k, -q + ev.q_lim[j].0);
                row += 2;
            }
        }
        for r in 0..2 {
            for j in 0..6 {
                let v = qd[r][j];
                let (up, down) = if i == 0 {
                    (v, -v)
                } else {
                    let c = (path[r][i][j] - prev_q[r][j]) / (tau[i] - tau[i - 1]);
                    (v.max(c), (-v).max(-c))
                };
                red.put(1, row, k, up - ev.v_lim[j]);
                red.put(1, row + 1, k, down - ev.v_lim[j]);
                row += 2;
            }
        }
        for rc in reach {
            red.put(2, row, k, rc - ev.reach_lim.1);
            red.put(2, row + 1, k, -rc + ev.reach_lim.0);
            row += 2;
        }
        debug_assert_eq!(row, GROUP_RANGES[3].0);
        let can_reach = |m: f64, a: &Cap, b: &Cap, thr: V| {
            let rr = a.bound + b.bound + (m - thr);
            !(rr.lt(V::zero()) | a.centre.sub(b.centre).norm_squared().gt(rr * rr))
        };
        for a in &caps[0] {
            for b in &caps[1] {
                if (active & can_reach(mr, a, b, red.group_max[3])).any() {
                    red.put(3, row, k, -a.distance(b) + mr);
                }
                row += 1;
            }
        }
        for cs in &caps {
            for c in &cs[1..] {
                for (nrm, off) in &ev.planes {
                    let sd = (c.a.dot_f(nrm) - *off).min(c.b.dot_f(nrm) - *off);
                    red.put(4, row, k, -sd + (c.r + md));
                    row += 1;
                }
            }
        }
        for cs in &caps {
            for c in cs {
                if (active & can_reach(md, c, &lamp, red.group_max[5])).any() {
                    red.put(5, row, k, -c.distance(&lamp) + md);
                }
                row += 1;
            }
        }
        red.put(6, row, k, V::splat(ev.phase_min - d.phase[samples[i]]));
        debug_assert_eq!(row + 1, crate::constraints::ROWS);
        active = active & !flag;
        let violated = active & (red.sample_max.gt(V::zero()) | red.nan);
        let (sm, nan) = (red.sample_max, red.nan);
        decide_violated(&mut out, &mut active, violated, sm, nan, samples[i]);
        cost += (mu[0] + mu[1]) * 0.5;
        prev_q = [path[0][i], path[1][i]];
    }
    active = active & !flag & !red.nan;
    let inv_n = 1.0 / n.max(1) as f64;
    (0..used)
        .map(|l| {
            if let Some(s) = out[l] {
                return Outcome::Decided(s);
            }
            if !active.0[l] || red.g_max.lane(l) >= -SIMD_TOLERANCE {
                return Outcome::Scalar;
            }
            Outcome::Decided(CellSummary {
                group_max: std::array::from_fn(|gi| red.group_max[gi].lane(l)),
                g_max: red.g_max.lane(l),
                worst_row: red.worst_row.lane(l) as usize,
                worst_sample: red.worst_sample.lane(l) as usize,
                infeasible_samples: 0,
                cost: cost.lane(l) * inv_n,
            })
        })
        .collect()
}

/// Lanes of `violated` leave the walk: decided with the value `worst` found at leg sample `k`
/// when it is clear of the tolerance (and not NaN), for the scalar reference otherwise.
#[inline(always)]
fn decide_violated(out: &mut [Option<CellSummary>; LANES], active: &mut M, violated: M, worst: V, nan: M, k: usize) {
    if violated.none() {
        return;
    }
    for (l, o) in out.iter_mut().enumerate() {
        if !violated.0[l] {
            continue;
        }
        active.0[l] = false;
        let v = worst.lane(l);
        if !nan.0[l] && v > SIMD_TOLERANCE {
            let mut s = CellSummary::empty();
            s.g_max = v;
            s.worst_sample = k;
            s.infeasible_samples = 1;
            s.cost = f64::NAN;
            *o = Some(s);
        }
    }
}

/// [`best_multiple`] with a flag for a near-tie between the two candidate multiples.
fn multiple(qmin: f64, qmax: f64, lim: (f64, f64)) -> (i32, f64, bool) {
    let (k, w) = best_multiple(qmin, qmax, lim.0, lim.1);
    let worst = |k: f64| (qmax + 2.0 * PI * k - lim.1).max(lim.0 - qmin - 2.0 * PI * k);
    let kc = ((lim.0 + lim.1) - (qmin + qmax)) / (4.0 * PI);
    let tie = kc.is_finite() && (worst(kc.floor()) - worst(kc.ceil())).abs() < BAND;
    (k, w, tie)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::XorShift64;

    fn lanes(f: impl FnMut(usize) -> f64) -> V {
        V(std::array::from_fn(f))
    }

    #[test]
    fn lane_helpers_equal_the_reference_to_rounding() {
        let mut rng = XorShift64::new(7);
        let mut worst = [0.0f64; 4];
        for _ in 0..2000 {
            // wrap_pi and unwrap_near away from ties.
            let a: [f64; LANES] = std::array::from_fn(|_| rng.uniform(-20.0, 20.0));
            let r: [f64; LANES] = std::array::from_fn(|_| rng.uniform(-20.0, 20.0));
            let w = wrap_pi(V(a));
            let mut tie = M::splat(false);
            let u = unwrap_near(V(a), V(r), &mut tie);
            for l in 0..LANES {
                worst[0] = worst[0].max((w.lane(l) - crate::kinematics::wrap_pi(a[l])).abs());
                if !tie.0[l] {
                    worst[1] = worst[1].max((u.lane(l) - crate::kinematics::unwrap_near(a[l], r[l], 1.0)).abs());
                }
            }
            // Eigenvalues of J J^T and segment distances.
            let cols: [V3; 6] = std::array::from_fn(|_| V3 {
                x: lanes(|_| rng.uniform(-1.0, 1.0)),
                y: lanes(|_| rng.uniform(-1.0, 1.0)),
                z: lanes(|_| rng.uniform(-1.0, 1.0)),
            });
            let mu = mu1_of(&cols);
            let seg: [V3; 4] = std::array::from_fn(|_| V3 {
                x: lanes(|_| rng.uniform(-1.0, 1.0)),
                y: lanes(|_| rng.uniform(-1.0, 1.0)),
                z: lanes(|_| rng.uniform(-1.0, 1.0)),
            });
            let (d1, d2) = (seg[1].sub(seg[0]), seg[3].sub(seg[2]));
            let dist = segment_distance(seg[0], d1, d1.norm_squared(), seg[2], d2, d2.norm_squared());
            for l in 0..LANES {
                let v = |c: &V3| Vector3::new(c.x.lane(l), c.y.lane(l), c.z.lane(l));
                let b = nalgebra::Matrix3x6::from_columns(&cols.map(|c| v(&c)));
                let m = crate::kinematics::manipulability_of(&(b * b.transpose())).mu1;
                worst[2] = worst[2].max((mu.lane(l) - m).abs() / m);
                let e = crate::constraints::segment_distance(&v(&seg[0]), &v(&seg[1]), &v(&seg[2]), &v(&seg[3]));
                worst[3] = worst[3].max((dist.lane(l) - e).abs());
            }
        }
        eprintln!(
            "wrap_pi {:e}, unwrap_near {:e}, mu1 (relative) {:e}, segment distance {:e}",
            worst[0], worst[1], worst[2], worst[3]
        );
        assert!(worst[0] <= 1e-14 && worst[1] <= 1e-14, "{worst:?}");
        assert!(worst[2] <= 1e-10 && worst[3] <= 1e-14, "{worst:?}");
    }

    #[test]
    fn the_avx2_and_the_plain_build_agree_bit_for_bit() {
        // `classify_pack` runs the AVX2 build where the CPU has it; the plain build (SSE2) must
        // give the same outcomes, bit for bit, on a domain-rich leg.
        use crate::explore::{downsample_indices, Grid};
        use crate::facility::Facility;
        use crate::mapping::LegX;
        use crate::mission::demo::{demo, Body};
        use crate::mission::legs::{segment, SegmentConfig};
        use crate::verdict::{free_rotations, scenes};
        let m = demo(Body::Itokawa).mission;
        let fac = Facility::default();
        let leg = segment(&m, &SegmentConfig::default())
            .into_iter()
            .find(|l| l.id == "6.2")
            .unwrap();
        let h = leg.hemisphere;
        let d = LegData::new(leg.samples(&m), &fac, h);
        let ev = Evaluator::new(&fac, 1.0 / 2000.0, h);
        let samples = downsample_indices(d.len(), Some(20));
        let cells = Grid::new(6, 1, 8, 0.0).unwrap().points();
        let (mut feasible, mut packs) = (0, 0);
        // Columns along x3 at fixed x1.
        for i1 in 0..6 {
            let column: Vec<[f64; 3]> = cells.iter().copied().filter(|x| x[0] == cells[i1][0]).collect();
            for pack in column.chunks(LANES) {
                let sc: Vec<Vec<ScenePose>> = pack
                    .iter()
                    .map(|&x| {
                        let lx = LegX::new(&ev.fac, x);
                        scenes(&ev, &d, &lx, &free_rotations(&d, &lx, &samples), &samples)
                    })
                    .collect();
                let refs: Vec<&[ScenePose]> = sc.iter().map(|s| s.as_slice()).collect();
                let dispatched = classify_pack(&ev, &d, &samples, &refs);
                let plain = walk(&ev, &d, &samples, &refs);
                assert_eq!(format!("{dispatched:?}"), format!("{plain:?}"));
                feasible += dispatched
                    .iter()
                    .filter(|o| matches!(o, Outcome::Decided(s) if s.feasible()))
                    .count();
                packs += 1;
            }
        }
        eprintln!(
            "{packs} packs, {feasible} feasible cells, AVX2 build used: {}",
            uses_avx2()
        );
        assert!(feasible > 0);
    }

    #[test]
    fn unwrap_ties_are_flagged() {
        let mut tie = M::splat(false);
        let a = V([0.0, 0.0, 0.3, 1.0]);
        let r = V([PI, 1.0, 0.3 - PI + 1e-9, -2.0]);
        unwrap_near(a, r, &mut tie);
        assert_eq!(tie.0, [true, false, true, false]);
    }

    #[test]
    fn violations_inside_the_tolerance_go_to_the_reference() {
        let mut out = [None; LANES];
        let mut active = M::splat(true);
        let worst = V([SIMD_TOLERANCE * 0.5, 0.25, 3.0, -1.0]);
        let nan = M([false, false, true, false]);
        decide_violated(&mut out, &mut active, M([true, true, true, false]), worst, nan, 17);
        assert_eq!(active.0, [false, false, false, true]);
        assert!(out[0].is_none() && out[2].is_none() && out[3].is_none());
        let s = out[1].expect("decided");
        assert_eq!((s.g_max, s.worst_sample, s.infeasible_samples), (0.25, 17, 1));
        assert!(s.cost.is_nan() && !s.feasible());
    }
}
