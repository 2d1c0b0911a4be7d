//! The arm, written once over a [`Real`]: forward kinematics of every joint frame, the
//! closed-form position and wrist IK of a PUMA-type 6R arm (righty/lefty, elbow up/down, both
//! wrist branches), one step of a continuous joint path, the geometric Jacobian's columns,
//! inverse velocity kinematics and the manipulability measure mu1.
//!
//! Frames and units: everything in the arm's `base_link` [m, rad, rad/s]; the flange is
//! `tool0`. FK is the URDF product `T = Π_i Trans(o_i) Rot(a_i, q_i) · T_tool`; a joint about a
//! principal axis of its link rotates two columns ([`Mat3::rotate_principal`]), any other joint
//! takes the Rodrigues matrix `I + [a]x sin q + [a]x^2 (1 - cos q)`. IK: the law of cosines for
//! joints 1–3 at the wrist centre, then the X–Y–X Euler angles of `R_36 = R_03^T R_06`.
//! IVK: `J_v(1..3) q̇_123 = v_wc`, `J_w(4..6) q̇_456 = w - J_w(1..3) q̇_123`, each by the
//! regularised Cramer rule `x_i = det_i · det / (det^2 + eps^2)`. mu1 = `sqrt(λmax/λmin)` of
//! `A = B B^T` (closed-form eigenvalues of a symmetric 3x3), λmin floored at [`MU_EIG_FLOOR`].
//!
//! Decisions go through masks: a rare branch (a singular wrist, a wrist centre on the joint 1
//! axis, an exact unwrap tie) is computed only when some lane needs it ([`Real::any`]), so the
//! `f64` instantiation is the plain `if` of the reference. Each step also reports, in a `near`
//! mask, the lanes within [`NEAR`] of such a decision: the lane walk hands those cells to the
//! `f64` walk ([`crate::explore::simd`]); the `f64` callers ignore it.

use super::linalg::{Mat3, Pose3, Vec3};
use super::real::Real;
use crate::rotation::{rpy, Pose};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Below this the kernel takes a singular branch [m or rad]: the wrist centre's distance from
/// the joint 1 axis, `sin q5` of the wrist decomposition, `|q5|` of a branch, and the distance of
/// an unwrap from an exact half-turn tie.
pub const SINGULAR: f64 = 1e-12;

/// A lane within this of a discrete decision of the kernel (a singular branch, a branch or
/// unwrap comparison) is a near-tie: its rounding against `f64` could tip the decision.
pub const NEAR: f64 = 1e-7;

/// Regularisation of the arm (joints 1–3) determinant in IVK [m^3].
pub const IVK_EPS_ARM: f64 = 1e-6;
/// Regularisation of the wrist (joints 4–6) determinant in IVK [-].
pub const IVK_EPS_WRIST: f64 = 1e-6;

/// Smallest eigenvalue used in mu1/mu2 (keeps them finite at exact singularities).
pub const MU_EIG_FLOOR: f64 = 1e-12;

/// One revolute joint as in the URDF.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JointSpec {
    pub name: &'static str,
    /// Origin of the joint frame in the parent link [m] (all URDF rpy are zero for the GP12).
    pub origin: [f64; 3],
    /// Rotation axis in the child link (unit).
    pub axis: [f64; 3],
    pub lower: f64,
    pub upper: f64,
    /// Maximum speed [rad/s].
    pub max_speed: f64,
    /// Effort limit [N m] as the published URDF gives it (the URDF `<limit effort>`); no row
    /// uses it.
    pub effort: f64,
}

/// A 6R arm: joint chain and the fixed flange (`tool0`) transform on link 6.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ArmSpec {
    pub name: &'static str,
    pub joints: [JointSpec; 6],
    /// `tool0` origin in link 6 [m].
    pub tool_origin: [f64; 3],
    /// `tool0` roll, pitch, yaw in link 6 [rad].
    pub tool_rpy: [f64; 3],
}

/// Arm data without the structure the closed-form IK assumes (which condition failed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("arm data is not a PUMA-type arm: {0}")]
pub struct NotPuma(pub &'static str);

/// Link lengths of the PUMA structure, read from the arm data.
#[derive(Debug, Clone, Copy)]
pub struct PumaGeometry {
    /// Height of joint 2 above `base_link` (joint 1's and joint 2's origin z) [m].
    pub d1: f64,
    /// Forward offset of joint 2 from the joint 1 axis [m].
    pub a1: f64,
    /// Length of the upper arm (joint 2 → joint 3), `hypot(a2x, a2z)` [m].
    pub a2: f64,
    /// The upper arm along x and z of link 2 [m]: `(0, a2)` on the GP12 (upright at zero), `(a2,
    /// 0)` on arms whose URDF lays it forward (KUKA).
    pub a2x: f64,
    pub a2z: f64,
    /// Forearm offsets from joint 3 to the wrist centre, along x and z of link 3 (joint 4's origin
    /// plus joint 5's, which lies on joint 4's axis) [m].
    pub fx: f64,
    pub fz: f64,
    /// Wrist centre → flange distance along link 6 x (joint 6's origin plus `tool0`'s) [m].
    pub d6: f64,
}

/// The axes of the PUMA structure the closed-form IK assumes (z, y, y, x, y, x; see
/// [`ArmSpec::check_puma_structure`]): each joint's URDF axis is `±` this one
/// ([`Arm::axis_signs`]).
pub const PUMA_REFERENCE_AXES: [[f64; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
];

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl ArmSpec {
    /// Joint limits `[lower, upper]`.
    pub fn limits(&self) -> [(f64, f64); 6] {
        let mut l = [(0.0, 0.0); 6];
        for (i, j) in self.joints.iter().enumerate() {
            l[i] = (j.lower, j.upper);
        }
        l
    }

    /// Flange transform on link 6.
    pub fn tool(&self) -> Pose {
        Pose::new(
            rpy(self.tool_rpy[0], self.tool_rpy[1], self.tool_rpy[2]),
            v3(self.tool_origin),
        )
    }

    /// Verify the structure the closed-form IK assumes; returns the link lengths.
    pub fn check_puma_structure(&self) -> Result<PumaGeometry, NotPuma> {
        let j = &self.joints;
        let ax = |i: usize| v3(j[i].axis);
        let par = |a: Vector3<f64>, b: Vector3<f64>| a.cross(&b).norm() < 1e-12;
        let puma = |i: usize| par(ax(i), v3(PUMA_REFERENCE_AXES[i]));
        if !(0..3).all(puma) {
            return Err(NotPuma("joints 1-3 must be about z, y, y"));
        }
        if !(3..6).all(puma) {
            return Err(NotPuma("the wrist must be X-Y-X"));
        }
        // Joints 5 and 6 on joint 4's axis (link 4 and 5 x): the three wrist axes meet at
        // joint 5's origin.
        let on_x = |o: [f64; 3]| o[1] == 0.0 && o[2] == 0.0;
        if !on_x(j[4].origin) || !on_x(j[5].origin) {
            return Err(NotPuma("joints 4-6 must intersect (spherical wrist)"));
        }
        if j[0].origin[0] != 0.0 || j[0].origin[1] != 0.0 || j[1].origin[1] != 0.0 {
            return Err(NotPuma("no lateral offsets allowed in joints 1-2"));
        }
        if j[2].origin[1] != 0.0 {
            return Err(NotPuma("joint 3 must lie in link 2's x-z plane"));
        }
        if j[3].origin[1] != 0.0 || self.tool_origin[1] != 0.0 || self.tool_origin[2] != 0.0 {
            return Err(NotPuma("no lateral offsets allowed in the forearm or tool"));
        }
        // Sums written so that an arm without the offset (the GP12) adds an exact zero.
        let (a2x, a2z) = (j[2].origin[0], j[2].origin[2]);
        Ok(PumaGeometry {
            d1: j[0].origin[2] + j[1].origin[2],
            a1: j[1].origin[0],
            a2: a2x.hypot(a2z),
            a2x,
            a2z,
            fx: j[3].origin[0] + j[4].origin[0],
            fz: j[3].origin[2],
            d6: j[5].origin[0] + self.tool_origin[0],
        })
    }
}

/// Kinematic model of one arm: the data plus quantities derived once from it.
#[derive(Debug, Clone)]
pub struct Arm {
    pub spec: ArmSpec,
    pub geo: PumaGeometry,
    tool: Pose,
    /// `tool.r^T` and `tool.r^T x` (link 6's x axis in the flange frame).
    tool_rt: Matrix3<f64>,
    x6_in_flange: Vector3<f64>,
    /// Signs of the joint axes relative to +z, +y, +y, +x, +y, +x.
    sign: [f64; 6],
    /// Length of the forearm offset vector and its angle `atan2(fz, fx)`.
    l: f64,
    alpha: f64,
    /// `[a]x` and `[a]x^2` of every joint axis (Rodrigues without rebuilding them per call).
    axis_k: [(Matrix3<f64>, Matrix3<f64>); 6],
    /// Per joint, `(k, sign)` when its axis is exactly `sign * e_k` (every GP12 joint): FK then
    /// rotates two columns instead of multiplying by the Rodrigues matrix.
    principal: [Option<(usize, f64)>; 6],
}

impl Arm {
    pub fn new(spec: ArmSpec) -> Result<Self, NotPuma> {
        let geo = spec.check_puma_structure()?;
        let mut sign = [1.0; 6];
        for i in 0..6 {
            sign[i] = v3(spec.joints[i].axis).dot(&v3(PUMA_REFERENCE_AXES[i])).signum();
        }
        let axis_k = std::array::from_fn(|i| {
            let k = crate::rotation::skew(&v3(spec.joints[i].axis));
            (k, k * k)
        });
        let principal = std::array::from_fn(|i| {
            let a = spec.joints[i].axis;
            (0..3).find_map(|k| {
                let unit = (a[k] == 1.0 || a[k] == -1.0) && (0..3).all(|m| m == k || a[m] == 0.0);
                unit.then_some((k, a[k]))
            })
        });
        let tool = spec.tool();
        Ok(Self {
            spec,
            axis_k,
            principal,
            tool,
            tool_rt: tool.r.transpose(),
            x6_in_flange: tool.r.transpose() * Vector3::x(),
            sign,
            l: geo.fx.hypot(geo.fz),
            // The law of cosines' phase: the forearm's angle plus the upper arm's tilt from link
            // 2 z (an exact 0 on the GP12).
            alpha: geo.fz.atan2(geo.fx) + geo.a2x.atan2(geo.a2z),
            geo,
        })
    }

    /// Link 6's x axis in the flange frame, `T_tool^T x` (the wrist centre lies `d6` back along
    /// it).
    pub fn x6_in_flange(&self) -> Vector3<f64> {
        self.x6_in_flange
    }

    /// Signs of the joint axes against [`PUMA_REFERENCE_AXES`] (+1 or -1 per joint).
    pub fn axis_signs(&self) -> [f64; 6] {
        self.sign
    }

    /// Length `L = hypot(fx, fz)` of the forearm offset (joint 3 to the wrist centre) [m].
    pub fn forearm_length(&self) -> f64 {
        self.l
    }

    /// Phase `alpha = atan2(fz, fx) + atan2(a2x, a2z)` [rad] of the law of cosines
    /// `reach^2 = a2^2 + L^2 + 2 a2 L sin(q3' + alpha)`: the forearm offset's angle in link 3 plus
    /// the upper arm's tilt from link 2 z (0 on the GP12).
    pub fn forearm_angle(&self) -> f64 {
        self.alpha
    }

    /// `tool0` in link 6 ([`ArmSpec::tool`], built once).
    pub fn tool_pose(&self) -> &Pose {
        &self.tool
    }

    /// `s4 s6`: the product of the signs of joints 4 and 6 against their reference axes. At the
    /// wrist singularity only `s4 q4 + s6 q6` is determined ([`continue_path`]).
    pub fn wrist_sign_product(&self) -> f64 {
        self.sign[3] * self.sign[5]
    }

    /// Each joint's axis as a principal axis of its link, `(index, sign)` (the GP12: every
    /// joint), or `None` when a joint turns about another axis.
    pub fn principal_axes(&self) -> Option<[(usize, f64); 6]> {
        let mut out = [(0, 0.0); 6];
        for (o, p) in out.iter_mut().zip(&self.principal) {
            *o = (*p)?;
        }
        Some(out)
    }
}

/// Shoulder branch of the position IK.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shoulder {
    Righty,
    Lefty,
}

/// Elbow branch of the position IK.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Elbow {
    Up,
    Down,
}

/// Wrist branch: `Noflip` has `q5 <= 0` for the GP12 axis signs, `Flip` is
/// `(q4, q5, q6) -> (q4 + pi, -q5, q6 + pi)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WristBranch {
    Noflip,
    Flip,
}

impl WristBranch {
    /// 0 for `Noflip`, 1 for `Flip`: the position in `[noflip, flip]` pairs.
    pub const fn index(self) -> usize {
        match self {
            WristBranch::Noflip => 0,
            WristBranch::Flip => 1,
        }
    }
    /// The other branch.
    pub const fn other(self) -> WristBranch {
        match self {
            WristBranch::Noflip => WristBranch::Flip,
            WristBranch::Flip => WristBranch::Noflip,
        }
    }
    /// The branch whose q5 has the sign of `s` (`Noflip` for a negative sign).
    pub fn of_q5_sign(s: f64) -> WristBranch {
        if s < 0.0 {
            WristBranch::Noflip
        } else {
            WristBranch::Flip
        }
    }
    /// The branch of the joints `q` (`Flip` where q5 > 0).
    pub fn of_joints(q: &[f64; 6]) -> WristBranch {
        if q[4] > 0.0 {
            WristBranch::Flip
        } else {
            WristBranch::Noflip
        }
    }
}

/// The direction of rotation that takes an exact half-turn unwrap tie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turn {
    Positive,
    Negative,
}

impl Turn {
    /// +1 or -1.
    pub const fn sign(self) -> f64 {
        match self {
            Turn::Positive => 1.0,
            Turn::Negative => -1.0,
        }
    }
    /// The turn of a sign (`Negative` for a negative sign).
    pub fn of_sign(s: f64) -> Turn {
        if s < 0.0 {
            Turn::Negative
        } else {
            Turn::Positive
        }
    }
}

/// Every joint frame and the flange of one FK evaluation, in `base_link`.
#[derive(Debug, Clone, Copy)]
pub struct Chain<T> {
    /// Rotation and origin of joint frame i (after its rotation).
    pub r: [Mat3<T>; 6],
    pub p: [Vec3<T>; 6],
    /// Joint axes.
    pub z: [Vec3<T>; 6],
    /// `tool0`.
    pub flange: Pose3<T>,
}

/// The Rodrigues matrix of joint `i` at `q`: `I + [a]x sin q + [a]x^2 (1 - cos q)`.
#[inline(always)]
pub fn joint_rot<T: Real>(arm: &Arm, i: usize, q: T) -> Mat3<T> {
    let (s, c) = q.sin_cos();
    let omc = T::splat(1.0) - c;
    let (k, k2) = &arm.axis_k[i];
    let mut m = Mat3::identity();
    for col in 0..3 {
        let mut e = [T::zero(); 3];
        for (r, e) in e.iter_mut().enumerate() {
            let id = if r == col { 1.0 } else { 0.0 };
            *e = T::splat(id) + s * k[(r, col)] + omc * k2[(r, col)];
        }
        m.c[col] = Vec3::new(e[0], e[1], e[2]);
    }
    m
}

/// `r *= Rot(a_i, q)`: two columns for a principal axis (a finite `q`), the Rodrigues product
/// otherwise. Returns the joint axis `r a_i` before the rotation.
#[inline(always)]
fn rotate_joint<T: Real>(arm: &Arm, i: usize, r: &mut Mat3<T>, q: T) -> Vec3<T> {
    match arm.principal[i] {
        Some((k, sign)) if T::all(q.is_finite()) => {
            let z = r.c[k].scale_f(sign);
            let (s, c) = q.sin_cos();
            r.rotate_principal(k, sign, s, c);
            z
        }
        _ => {
            let z = r.mul_vec(Vec3::splat_a(arm.spec.joints[i].axis));
            *r = r.mul(&joint_rot(arm, i, q));
            z
        }
    }
}

/// Forward kinematics of every joint frame and the flange.
#[inline(always)]
pub fn fk<T: Real>(arm: &Arm, q: &[T; 6]) -> Chain<T> {
    let mut r = Mat3::identity();
    let mut p = Vec3::zero();
    let mut rs = [r; 6];
    let mut ps = [p; 6];
    let mut zs = [p; 6];
    for i in 0..6 {
        p = p.add(r.mul_vec(Vec3::splat_a(arm.spec.joints[i].origin)));
        zs[i] = rotate_joint(arm, i, &mut r, q[i]);
        rs[i] = r;
        ps[i] = p;
    }
    Chain {
        r: rs,
        p: ps,
        z: zs,
        flange: Pose3 { r, p }.compose(&Pose3::splat(&arm.tool)),
    }
}

/// The wrist centre a flange pose asks for: `p - d6 R (T_tool^T x)`.
#[inline(always)]
pub fn wrist_centre_of<T: Real>(arm: &Arm, flange: &Pose3<T>) -> Vec3<T> {
    let x6 = flange.r.mul_vec(Vec3::splat(&arm.x6_in_flange));
    flange.p.sub(x6.scale_f(arm.geo.d6))
}

/// Link 6's orientation `R_06 = R_flange T_tool^T` for a flange orientation.
#[inline(always)]
pub fn r06_of<T: Real>(arm: &Arm, flange_r: &Mat3<T>) -> Mat3<T> {
    flange_r.mul(&Mat3::splat(&arm.tool_rt))
}

/// Joints 1–3 of one position-IK branch.
#[derive(Debug, Clone, Copy)]
pub struct PositionIk<T: Real> {
    pub q: [T; 3],
    /// Distance from the shoulder (joint 2 axis point) to the wrist centre [m].
    pub reach: T,
    /// The wrist centre is geometrically reachable (before joint limits).
    pub reachable: T::Mask,
    /// Within [`NEAR`] of the joint 1 axis.
    pub near: T::Mask,
}

/// Position IK for a wrist centre. Out of reach, the angles of the nearest reachable
/// configuration (arm stretched or folded towards it) with `reachable` false: every output is
/// finite and continuous. On the joint 1 axis (within [`SINGULAR`]) q1 stays at `q1_ref`.
#[inline(always)]
pub fn position_ik<T: Real>(arm: &Arm, wc: Vec3<T>, shoulder: Shoulder, elbow: Elbow, q1_ref: T) -> PositionIk<T> {
    let g = &arm.geo;
    let rxy = (wc.x * wc.x + wc.y * wc.y).sqrt();
    let on_axis = rxy.lt(T::splat(SINGULAR));
    let mut phi = wc.y.atan2(wc.x);
    if T::any(on_axis) {
        phi = T::select(on_axis, q1_ref * arm.sign[0], phi);
    }
    let (q1_raw, rho) = match shoulder {
        Shoulder::Righty => (phi, rxy - g.a1),
        Shoulder::Lefty => ((phi + PI).wrap_pi(), -rxy - g.a1),
    };
    let h = wc.z - g.d1;
    let d2 = rho * rho + h * h;
    let k = (d2 - g.a2 * g.a2 - arm.l * arm.l) / (2.0 * g.a2 * arm.l);
    let reachable = k.ge(T::splat(-1.0)) & k.le(T::splat(1.0));
    let s = k.clamp(-1.0, 1.0).asin();
    let q3 = match elbow {
        Elbow::Up => s - arm.alpha,
        Elbow::Down => (T::splat(PI) - s - arm.alpha).wrap_pi(),
    };
    let (s3, c3) = q3.sin_cos();
    let mut ux = c3 * g.fx - s3 * g.fz;
    if g.a2x != 0.0 {
        ux += T::splat(g.a2x);
    }
    let uz = s3 * g.fx + g.a2z + c3 * g.fz;
    let q2 = (rho.atan2(h) - ux.atan2(uz)).wrap_pi();
    PositionIk {
        q: [q1_raw * arm.sign[0], q2 * arm.sign[1], q3 * -arm.sign[2]],
        reach: d2.sqrt(),
        reachable,
        near: rxy.lt(T::splat(NEAR)),
    }
}

/// Rotation of link 3 for joints 1–3.
#[inline(always)]
fn r03<T: Real>(arm: &Arm, q: [T; 3]) -> Mat3<T> {
    let mut r = joint_rot(arm, 0, q[0]);
    rotate_joint(arm, 1, &mut r, q[1]);
    rotate_joint(arm, 2, &mut r, q[2]);
    r
}

/// Both wrist branches (principal values) and how near a decision they are.
#[derive(Debug, Clone, Copy)]
pub struct WristIk<T: Real> {
    /// `[noflip, flip]`: `noflip` has `q5 <= 0` for the GP12 axis signs.
    pub br: [[T; 3]; 2],
    /// Within [`NEAR`] of the wrist singularity.
    pub near: T::Mask,
}

/// Both wrist branches for link 6's orientation `r06` and joints 1–3. `q4_ref` is kept at the
/// singularity (`sin q5` within [`SINGULAR`]: only `q4 + q6` is determined).
#[inline(always)]
pub fn wrist_branches<T: Real>(arm: &Arm, r06: &Mat3<T>, q123: [T; 3], q4_ref: T) -> WristIk<T> {
    // r36 = Rx(a) Ry(b) Rx(c) in the reference axes; q4 = s4 a, q5 = s5 b, q6 = s6 c.
    let m = r03(arm, q123).tr_mul(r06);
    let (m00, m10, m20) = (m.at(0, 0), m.at(1, 0), m.at(2, 0));
    let sb = (m10 * m10 + m20 * m20).sqrt();
    let b = sb.atan2(m00);
    let mut a = m10.atan2(-m20);
    // c from the sum (b < pi/2) or difference (b > pi/2) of a and c, read off the lower-right
    // block: accurate even when sin(b) is small.
    let pos = m00.ge(T::zero());
    let (m11, m12, m21, m22) = (m.at(1, 1), m.at(1, 2), m.at(2, 1), m.at(2, 2));
    let at = T::select(pos, m21 - m12, m21 + m12).atan2(T::select(pos, m11 + m22, m11 - m22));
    let mut c = T::select(pos, at - a, a - at).wrap_pi();
    let singular = !sb.gt(T::splat(SINGULAR));
    if T::any(singular) {
        // Only a + c (b = 0) is determined: keep a at the reference.
        let sum = m21.atan2(m11);
        let a_s = q4_ref * arm.sign[3];
        a = T::select(singular, a_s, a);
        c = T::select(singular, (sum - a_s).wrap_pi(), c);
    }
    let (s4, s5, s6) = (arm.sign[3], arm.sign[4], arm.sign[5]);
    let w = [(a * s4).wrap_pi(), b * s5, (c * s6).wrap_pi()];
    let f = [(w[0] + PI).wrap_pi(), -w[1], (w[2] + PI).wrap_pi()];
    // At the singularity keep q4 of both branches at the reference.
    let at_sing = w[1].abs().lt(T::splat(SINGULAR));
    let noflip = w[1].le(T::zero());
    let mut br = [T::select3(noflip, w, f), T::select3(noflip, f, w)];
    if T::any(at_sing) {
        br = [
            T::select3(at_sing, w, br[0]),
            T::select3(at_sing, [w[0], -w[1], w[2]], br[1]),
        ];
    }
    WristIk {
        br,
        near: sb.lt(T::splat(NEAR)) | w[1].abs().lt(T::splat(NEAR)),
    }
}

/// The value `a + 2 pi k` nearest to `reference`; exact ties (within [`SINGULAR`]) go the way
/// of `turn`. Lanes within [`NEAR`] of a tie are marked in `tie`.
#[inline(always)]
pub fn unwrap_near<T: Real>(a: T, reference: T, turn: Turn, tie: &mut T::Mask) -> T {
    let direction = turn.sign();
    let k = ((reference - a) / (2.0 * PI)).round();
    let c = a + k * (2.0 * PI);
    let d = c - reference;
    let off = (d.abs() - PI).abs();
    *tie = *tie | off.lt(T::splat(NEAR));
    let exact = off.lt(T::splat(SINGULAR));
    if T::any(exact) {
        // tie between c and c -/+ 2pi
        let alt = T::select(d.gt(T::zero()), c - 2.0 * PI, c + 2.0 * PI);
        let take = exact & ((alt - reference) * direction).gt(T::zero());
        return T::select(take, alt, c);
    }
    c
}

/// One step of a continuous joint path (the verdict's rule, [`crate::verdict`]): joints 1–3
/// unwrapped to the 2 pi multiple nearest the previous sample; of the two wrist branches `br`
/// (principal values), the one nearest the previous sample after unwrapping q4 and q6 (squared
/// distance over joints 4–6), the previous branch `label` (per lane: true = [`WristBranch::Flip`])
/// keeping ties; exact unwrap ties go the way of `direction`. At the
/// wrist singularity (`q5 = 0`, where only `s4 q4 + s6 q6` is determined and the branches were
/// solved with `q4_ref = 0`) q4 stays at the previous sample and q6 takes the rest: `s46 = s4 s6`
/// ([`Arm::wrist_sign_product`]). Returns the joints and the branch taken; `near` marks lanes
/// at an unwrap tie on the branch taken or within [`NEAR`] of the branch comparison.
#[inline(always)]
pub fn continue_path<T: Real>(
    q123: [T; 3],
    br: &[[T; 3]; 2],
    prev: &[T; 6],
    label: T::Mask,
    direction: Turn,
    s46: f64,
    near: &mut T::Mask,
) -> ([T; 6], T::Mask) {
    let (w, l) = wrist_step(br, prev, label, direction, s46, near);
    let q = unwrap_joints123(q123, prev, direction, near);
    ([q[0], q[1], q[2], w[0], w[1], w[2]], l)
}

/// The wrist half of [`continue_path`]: the branch of `br` nearest the previous sample's
/// joints 4–6 after unwrapping, and the branch taken.
#[inline(always)]
pub fn wrist_step<T: Real>(
    br: &[[T; 3]; 2],
    prev: &[T; 6],
    label: T::Mask,
    direction: Turn,
    s46: f64,
    near: &mut T::Mask,
) -> ([T; 3], T::Mask) {
    let mine = T::select3(label, br[1], br[0]);
    let other = T::select3(label, br[0], br[1]);
    let (mut tie_m, mut tie_o) = (T::mask(false), T::mask(false));
    let (cm, dm) = wrist_candidate(mine, prev, direction, &mut tie_m);
    let (co, d_o) = wrist_candidate(other, prev, direction, &mut tie_o);
    // The previous branch first (a NaN distance takes neither: zeros, as the reference), then
    // the other when strictly nearer.
    let inf = T::splat(f64::INFINITY);
    let keep = dm.lt(inf);
    let best_d = T::select(keep, dm, inf);
    let zero = T::zero();
    let mut best = T::select3(keep, cm, [zero, zero, zero]);
    let take = d_o.lt(best_d);
    best = T::select3(take, co, best);
    let mut out_label = T::select_mask(take, !label, label);
    *near = *near | (d_o - dm).abs().lt(T::splat(NEAR)) | T::select_mask(take, tie_o, tie_m);
    let sing = br[0][1].abs().lt(T::splat(SINGULAR)) & br[1][1].abs().lt(T::splat(SINGULAR));
    if T::any(sing) {
        let mut unused = T::mask(false);
        let s = [
            prev[3],
            br[0][1],
            unwrap_near(br[0][2] - prev[3] * s46, prev[5], direction, &mut unused),
        ];
        best = T::select3(sing, s, best);
        out_label = T::select_mask(sing, label, out_label);
    }
    (best, out_label)
}

/// Joints 1–3 of a path step: each unwrapped to the 2 pi multiple nearest the previous
/// sample (the first half of [`continue_path`]; the wrist half does not depend on it).
#[inline(always)]
pub fn unwrap_joints123<T: Real>(q123: [T; 3], prev: &[T; 6], direction: Turn, near: &mut T::Mask) -> [T; 3] {
    let mut tie = T::mask(false);
    let q = [
        unwrap_near(q123[0], prev[0], direction, &mut tie),
        unwrap_near(q123[1], prev[1], direction, &mut tie),
        unwrap_near(q123[2], prev[2], direction, &mut tie),
    ];
    *near = *near | tie;
    q
}

/// The joint origins, axes and flange position the Jacobian, IVK and mu1 need (borrowed from a
/// [`Chain`] or from the `f64` API's frames).
#[derive(Debug, Clone, Copy)]
pub struct Joints3<T> {
    pub p: [Vec3<T>; 6],
    pub z: [Vec3<T>; 6],
    pub flange: Vec3<T>,
}

impl<T: Real> Chain<T> {
    /// The points and axes of [`Joints3`].
    #[inline(always)]
    pub fn joints3(&self) -> Joints3<T> {
        Joints3 {
            p: self.p,
            z: self.z,
            flange: self.flange.p,
        }
    }
}

/// A wrist branch `w` unwrapped towards the previous joints (q4 and q6), and its squared
/// distance from them over joints 4–6.
#[inline(always)]
fn wrist_candidate<T: Real>(w: [T; 3], prev: &[T; 6], direction: Turn, tie: &mut T::Mask) -> ([T; 3], T) {
    let c = [
        unwrap_near(w[0], prev[3], direction, tie),
        w[1],
        unwrap_near(w[2], prev[5], direction, tie),
    ];
    let d =
        (c[0] - prev[3]) * (c[0] - prev[3]) + (c[1] - prev[4]) * (c[1] - prev[4]) + (c[2] - prev[5]) * (c[2] - prev[5]);
    (c, d)
}

/// Linear (`z_i x (p_flange - p_i)`) and angular (`z_i`) columns of the geometric Jacobian.
#[inline(always)]
pub fn jacobian_columns<T: Real>(j: &Joints3<T>) -> ([Vec3<T>; 6], [Vec3<T>; 6]) {
    let mut jv = j.z;
    for (i, c) in jv.iter_mut().enumerate() {
        *c = j.z[i].cross(j.flange.sub(j.p[i]));
    }
    (jv, j.z)
}

/// Solve `A x = b` (A by its columns) by Cramer's rule with `1/det` replaced by
/// `det/(det^2 + eps^2)`: exact to relative `(eps/det)^2` away from singularity, finite and
/// smooth everywhere.
#[inline(always)]
pub fn solve3_regularised<T: Real>(c0: Vec3<T>, c1: Vec3<T>, c2: Vec3<T>, b: Vec3<T>, eps: f64) -> Vec3<T> {
    let det = c0.dot(c1.cross(c2));
    let inv = det / (det * det + eps * eps);
    Vec3::new(
        b.dot(c1.cross(c2)) * inv,
        c0.dot(b.cross(c2)) * inv,
        c0.dot(c1.cross(b)) * inv,
    )
}

/// Inverse velocity kinematics: joint speeds for a flange twist (`v` of the flange origin and
/// `w`, both in `base_link`) at the configuration `ch` (wrist centre: the origin of joint 5).
#[inline(always)]
pub fn ivk<T: Real>(ch: &Joints3<T>, v: Vec3<T>, w: Vec3<T>) -> [T; 6] {
    let pw = ch.p[4];
    let vw = v.add(w.cross(pw.sub(ch.flange)));
    let (a0, a1, a2) = (
        ch.z[0].cross(pw.sub(ch.p[0])),
        ch.z[1].cross(pw.sub(ch.p[1])),
        ch.z[2].cross(pw.sub(ch.p[2])),
    );
    let q123 = solve3_regularised(a0, a1, a2, vw, IVK_EPS_ARM);
    let jw123 = Mat3 {
        c: [ch.z[0], ch.z[1], ch.z[2]],
    };
    let rhs = w.sub(jw123.mul_vec(q123));
    let q456 = solve3_regularised(ch.z[3], ch.z[4], ch.z[5], rhs, IVK_EPS_WRIST);
    [q123.x, q123.y, q123.z, q456.x, q456.y, q456.z]
}

/// `A = B B^T` of a 3x6 block given by its columns: `(a00, a11, a22, a01, a02, a12)`, each
/// entry summed over the columns in order.
#[inline(always)]
pub fn gram<T: Real>(cols: &[Vec3<T>; 6]) -> [T; 6] {
    let mut a = [
        cols[0].x * cols[0].x,
        cols[0].y * cols[0].y,
        cols[0].z * cols[0].z,
        cols[0].x * cols[0].y,
        cols[0].x * cols[0].z,
        cols[0].y * cols[0].z,
    ];
    for c in &cols[1..] {
        a[0] += c.x * c.x;
        a[1] += c.y * c.y;
        a[2] += c.z * c.z;
        a[3] += c.x * c.y;
        a[4] += c.x * c.z;
        a[5] += c.y * c.z;
    }
    a
}

/// Eigenvalues of a symmetric 3x3 matrix `(a00, a11, a22, a01, a02, a12)`, ascending
/// (closed-form trigonometric method).
#[inline(always)]
pub fn sym3_eigenvalues<T: Real>(a: [T; 6]) -> [T; 3] {
    let [a00, a11, a22, a01, a02, a12] = a;
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (T::zero() + a00 + a11 + a22) / 3.0;
    let (d0, d1, d2) = (a00 - q, a11 - q, a22 - q);
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + p1 * 2.0;
    let p = (p2 / 6.0).sqrt();
    let tiny = p.lt(T::splat(1e-300));
    if T::all(tiny) {
        return [q, q, q];
    }
    // (A - q I) / p, the off-diagonal entries as `a - 0 q` (the reference's matrix arithmetic).
    let zq = q * 0.0;
    let (b00, b11, b22) = (d0 / p, d1 / p, d2 / p);
    let (b01, b02, b12) = ((a01 - zq) / p, (a02 - zq) / p, (a12 - zq) / p);
    let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b02 * b12) + b02 * (b01 * b12 - b02 * b11);
    let r = (det / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + p * 2.0 * phi.cos();
    let e3 = q + p * 2.0 * (phi + 2.0 * PI / 3.0).cos();
    let e2 = q * 3.0 - e1 - e3;
    // e3 <= e2 <= e1 analytically; enforce the order against rounding without a sort.
    let lo = e3.min(e2).min(e1);
    let hi = e1.max(e2).max(e3);
    let mid = q * 3.0 - lo - hi;
    [T::select(tiny, q, lo), T::select(tiny, q, mid), T::select(tiny, q, hi)]
}

/// `(mu1, mu2, mu3)` of `A = B B^T` from its eigenvalues: `sqrt(λmax/λmin)`, `λmax/λmin`
/// (λmin floored at [`MU_EIG_FLOOR`]) and `sqrt(det A)`.
#[inline(always)]
pub fn manipulability<T: Real>(e: [T; 3]) -> [T; 3] {
    let lmin = e[0].max(T::splat(MU_EIG_FLOOR));
    let lmax = e[2].max(lmin);
    let z = T::zero();
    [
        (lmax / lmin).sqrt(),
        lmax / lmin,
        (e[0].max(z) * e[1].max(z) * e[2].max(z)).sqrt(),
    ]
}

/// Which Jacobian blocks the cost's mu1 uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Blocks {
    /// `A_v = J_v J_v^T`.
    Linear,
    /// `A_w = J_w J_w^T`.
    Angular,
    /// The mean of the two.
    Both,
}

/// mu1 of `B B^T` for a 3x6 block by its columns.
#[inline(always)]
pub fn mu1_of<T: Real>(cols: &[Vec3<T>; 6]) -> T {
    manipulability(sym3_eigenvalues(gram(cols)))[0]
}

/// mu1 of the configuration `ch` for the blocks `b`.
#[inline(always)]
pub fn mu1<T: Real>(ch: &Joints3<T>, b: Blocks) -> T {
    let (jv, jw) = jacobian_columns(ch);
    match b {
        Blocks::Linear => mu1_of(&jv),
        Blocks::Angular => mu1_of(&jw),
        Blocks::Both => (mu1_of(&jv) + mu1_of(&jw)) * 0.5,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::FkFrames;

    /// The principal-axis rotation of FK and `r03` against the Rodrigues products it replaces,
    /// entry for entry (`==`: only the sign of a zero may differ), including NaN joints.
    #[test]
    fn principal_axis_rotations_equal_the_rodrigues_products() {
        let fast = Arm::gp12();
        assert!(
            fast.principal.iter().all(|p| p.is_some()),
            "every GP12 axis is principal"
        );
        let mut generic = fast.clone();
        generic.principal = [None; 6];
        let mut rng = crate::rng::XorShift64::new(7);
        let special = [0.0, -0.0, PI, -PI, 0.5 * PI, 1e-300, 7.0 * PI];
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        let mut n = 0;
        for k in 0..20_000 {
            let mut q = [0.0; 6];
            for (j, v) in q.iter_mut().enumerate() {
                *v = if k % 10 == 0 {
                    special[(k / 10 + j) % special.len()]
                } else {
                    rng.uniform(-3.0 * PI, 3.0 * PI)
                };
            }
            if k == 5 {
                q[4] = f64::NAN;
            }
            let (a, b) = (fast.fk_frames(&q), generic.fk_frames(&q));
            let mats = |f: &FkFrames| {
                let mut v: Vec<f64> = f
                    .joints
                    .iter()
                    .flat_map(|p| p.r.iter().chain(p.p.iter()).copied().collect::<Vec<_>>())
                    .collect();
                v.extend(f.axes.iter().flat_map(|x| x.iter().copied()));
                v.extend(f.flange.r.iter().chain(f.flange.p.iter()).copied());
                v
            };
            for (x, y) in mats(&a).iter().zip(mats(&b)) {
                assert!(same(*x, y), "q = {q:?}: {x} against {y}");
                n += 1;
            }
            let (ra, rb) = (
                r03(&fast, [q[0], q[1], q[2]]).to_na(),
                r03(&generic, [q[0], q[1], q[2]]).to_na(),
            );
            for (x, y) in ra.iter().zip(rb.iter()) {
                assert!(same(*x, *y), "r03 at q = {q:?}: {x} against {y}");
            }
        }
        assert!(n > 1_000_000);
    }
}
