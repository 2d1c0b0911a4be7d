//! Yaskawa GP12 kinematics: forward kinematics (FK), closed-form inverse kinematics (IK), the
//! geometric Jacobian, inverse velocity kinematics (IVK) and manipulability indicators.
//!
//! The arm is described once, as data ([`GP12`]): the URDF joint chain of ROS-Industrial's
//! `motoman_gp12_support` (joint origins in the parent link, joint axes in the child link, limits
//! and speeds). FK is the URDF product `T = Π_i Trans(o_i) Rot(a_i, q_i) · T_tool`, in metres and
//! radians, expressed in `base_link`; the flange is `tool0`. IK reads its link lengths from the same
//! table and relies on the PUMA structure checked by [`ArmSpec::check_puma_structure`]: joint 1
//! about z, joints 2–3 parallel (about ±y), a spherical wrist (joints 4–6 intersect at the wrist
//! centre). Position IK solves joints 1–3 for the wrist centre (law of cosines), orientation IK
//! solves the X–Y–X Euler angles of the wrist.
//!
//! Branches: shoulder `righty` (joint 1 faces the wrist centre) / `lefty` (joint 1 + pi), elbow
//! `up` / `down`, wrist `noflip` / `flip` (`(q4, q5, q6) -> (q4 + pi, -q5, q6 + pi)`), and every
//! 2 pi multiple of joints 4 and 6 inside their limits. At the wrist singularity (q5 = 0) only
//! q4 + q6 is determined; the solver keeps q4 at the reference value (the previous sample, or 0)
//! so that a path through the singularity shows no jump of joints 4/6.
//!
//! Jacobian: geometric, at the flange, in `base_link`: `[v; w] = J(q) qdot` with `v` the flange
//! origin velocity. IVK uses the spherical-wrist decoupling (wrist-centre velocity gives joints 1–3,
//! the angular velocity gives joints 4–6), two 3x3 solves that equal `J^-1 [v; w]` wherever J is
//! invertible and stay finite near singularities (Tikhonov-regularised determinant).

use crate::rotation::{rpy, Pose};
use nalgebra::{Matrix3, Matrix6, Vector3};
use std::f64::consts::PI;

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

/// The Yaskawa GP12 from the ROS-Industrial `motoman_gp12_support` URDF (docs/method.md §4). The limits
/// are the URDF's rounded values (e.g. -1.5708, not -pi/2), kept as published.
#[allow(clippy::approx_constant)]
pub const GP12: ArmSpec = ArmSpec {
    name: "Yaskawa GP12",
    joints: [
        JointSpec {
            name: "joint_1_s",
            origin: [0.0, 0.0, 0.450],
            axis: [0.0, 0.0, 1.0],
            lower: -2.9670,
            upper: 2.9670,
            max_speed: 4.5355,
        },
        JointSpec {
            name: "joint_2_l",
            origin: [0.155, 0.0, 0.0],
            axis: [0.0, 1.0, 0.0],
            lower: -1.5708,
            upper: 2.7052,
            max_speed: 4.0132,
        },
        JointSpec {
            name: "joint_3_u",
            origin: [0.0, 0.0, 0.614],
            axis: [0.0, -1.0, 0.0],
            lower: -1.4835,
            upper: 2.6179,
            max_speed: 4.5375,
        },
        JointSpec {
            name: "joint_4_r",
            origin: [0.640, 0.0, 0.200],
            axis: [-1.0, 0.0, 0.0],
            lower: -3.4906,
            upper: 3.4906,
            max_speed: 8.2007,
        },
        JointSpec {
            name: "joint_5_b",
            origin: [0.0, 0.0, 0.0],
            axis: [0.0, -1.0, 0.0],
            lower: -2.6179,
            upper: 2.6179,
            max_speed: 8.1992,
        },
        JointSpec {
            name: "joint_6_t",
            origin: [0.0, 0.0, 0.0],
            axis: [-1.0, 0.0, 0.0],
            lower: -7.9412,
            upper: 7.9412,
            max_speed: 12.2143,
        },
    ],
    tool_origin: [0.100, 0.0, 0.0],
    tool_rpy: [PI, -PI / 2.0, 0.0],
};

/// Joint vector [rad].
pub type Joints = [f64; 6];

/// Every joint frame and the flange of one FK evaluation, in `base_link`.
#[derive(Debug, Clone, Copy)]
pub struct FkFrames {
    /// Pose of joint frame i (after its rotation), i = 0..6.
    pub joints: [Pose; 6],
    /// Joint axes in `base_link`.
    pub axes: [Vector3<f64>; 6],
    /// `tool0`.
    pub flange: Pose,
}

impl FkFrames {
    /// Every frame at the identity (a buffer for [`Arm::fk_frames_into`]).
    pub fn identity() -> Self {
        Self {
            joints: [Pose::identity(); 6],
            axes: [Vector3::zeros(); 6],
            flange: Pose::identity(),
        }
    }

    /// Wrist centre (origin of joints 4–6).
    pub fn wrist_centre(&self) -> Vector3<f64> {
        self.joints[4].p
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

/// One IK solution with its branch label.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IkSolution {
    pub shoulder: Shoulder,
    pub elbow: Elbow,
    /// Wrist flipped (`q5` of the opposite sign to the `noflip` solution, which has q5 <= 0).
    pub flip: bool,
    /// 2 pi multiples added to joints 4 and 6 relative to their principal values.
    pub k4: i32,
    pub k6: i32,
    pub joints: Joints,
}

impl IkSolution {
    /// Branch label, e.g. `righty-up-noflip` or `righty-up-flip-q6-1`.
    pub fn branch(&self) -> String {
        let mut s = format!(
            "{}-{}-{}",
            match self.shoulder {
                Shoulder::Righty => "righty",
                Shoulder::Lefty => "lefty",
            },
            match self.elbow {
                Elbow::Up => "up",
                Elbow::Down => "down",
            },
            if self.flip { "flip" } else { "noflip" }
        );
        if self.k4 != 0 {
            s.push_str(&format!("-q4{:+}", self.k4));
        }
        if self.k6 != 0 {
            s.push_str(&format!("-q6{:+}", self.k6));
        }
        s
    }
}

/// Closed-form position solution with the reach information that the constraints need.
#[derive(Debug, Clone, Copy)]
pub struct PositionIk {
    pub q1: f64,
    pub q2: f64,
    pub q3: f64,
    /// Distance from the shoulder (joint 2 axis point) to the wrist centre [m].
    pub reach: f64,
    /// True when the wrist centre is geometrically reachable (before joint limits).
    pub reachable: bool,
}

/// Wrist-branch preference for the stateless and the continuous selection.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WristPreference {
    /// Preferred sign of q5 (+1 or -1) for the first sample of a trajectory and for the
    /// stateless (per-sample) selection. Default: -1 (the GP12 zero-offset `noflip` wrist).
    pub q5_sign: f64,
    /// Preferred direction of rotation of joints 4 and 6 (+1 or -1): when two 2 pi multiples are
    /// equally close to the previous sample, the one reached by rotating this way is chosen.
    pub direction: f64,
}

impl Default for WristPreference {
    fn default() -> Self {
        Self {
            q5_sign: -1.0,
            direction: 1.0,
        }
    }
}

/// Wrap an angle into (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let mut x = (a + PI).rem_euclid(2.0 * PI) - PI;
    if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Arm data without the structure the closed-form IK assumes (which condition failed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("arm data is not a PUMA-type arm: {0}")]
pub struct NotPuma(pub &'static str);

/// Link lengths of the PUMA structure, read from the arm data.
#[derive(Debug, Clone, Copy)]
pub struct PumaGeometry {
    /// Height of joint 2 above `base_link` [m].
    pub d1: f64,
    /// Forward offset of joint 2 from the joint 1 axis [m].
    pub a1: f64,
    /// Upper arm (joint 2 → joint 3) [m].
    pub a2: f64,
    /// Forearm offsets from joint 3 to the wrist centre, along x and z of link 3 [m].
    pub fx: f64,
    pub fz: f64,
    /// Wrist centre → flange distance along link 6 x [m].
    pub d6: f64,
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
        if j[4].origin != [0.0; 3] || j[5].origin != [0.0; 3] {
            return Err(NotPuma("joints 4-6 must intersect (spherical wrist)"));
        }
        if j[0].origin[0] != 0.0 || j[0].origin[1] != 0.0 || j[1].origin[1] != 0.0 {
            return Err(NotPuma("no lateral offsets allowed in joints 1-2"));
        }
        if j[1].origin[2] != 0.0 || j[2].origin[0] != 0.0 || j[2].origin[1] != 0.0 {
            return Err(NotPuma("joint 3 must sit on link 2 z"));
        }
        if j[3].origin[1] != 0.0 || self.tool_origin[1] != 0.0 || self.tool_origin[2] != 0.0 {
            return Err(NotPuma("no lateral offsets allowed in the forearm or tool"));
        }
        Ok(PumaGeometry {
            d1: j[0].origin[2],
            a1: j[1].origin[0],
            a2: j[2].origin[2],
            fx: j[3].origin[0],
            fz: j[3].origin[2],
            d6: self.tool_origin[0],
        })
    }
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

/// Kinematic model of one arm: the data plus quantities derived once from it.
#[derive(Debug, Clone)]
pub struct Arm {
    pub spec: ArmSpec,
    pub geo: PumaGeometry,
    tool: Pose,
    /// Signs of the joint axes relative to +z, +y, +y, +x, +y, +x.
    sign: [f64; 6],
    /// Length of the forearm offset vector and its angle `atan2(fz, fx)`.
    l: f64,
    alpha: f64,
    /// `[a]x` and `[a]x^2` of every joint axis (Rodrigues without rebuilding them per call).
    axis_k: [(Matrix3<f64>, Matrix3<f64>); 6],
    /// Per joint, `(k, sign)` when its axis is exactly `sign * e_k` (every GP12 joint): FK then
    /// rotates two columns instead of multiplying by the Rodrigues matrix ([`rotate_principal`]).
    principal: [Option<(usize, f64)>; 6],
}

impl Default for Arm {
    fn default() -> Self {
        Self::gp12()
    }
}

impl Arm {
    /// The GP12.
    pub fn gp12() -> Self {
        Self::new(GP12).expect("GP12 data has the PUMA structure")
    }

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
        Ok(Self {
            spec,
            axis_k,
            principal,
            tool: spec.tool(),
            sign,
            l: geo.fx.hypot(geo.fz),
            alpha: geo.fz.atan2(geo.fx),
            geo,
        })
    }

    /// Reach range allowed by the joint 3 limits (elbow-up branch): `[r_min, r_max]` [m].
    pub fn reach_bounds(&self) -> (f64, f64) {
        // reach^2 = a2^2 + L^2 + 2 a2 L sin(q3 + alpha)
        let (lo, hi) = (self.spec.joints[2].lower, self.spec.joints[2].upper);
        let f = |q3: f64| {
            (self.geo.a2 * self.geo.a2 + self.l * self.l + 2.0 * self.geo.a2 * self.l * (q3 + self.alpha).sin())
                .max(0.0)
                .sqrt()
        };
        let mut rmin = f(lo).min(f(hi));
        let mut rmax = f(lo).max(f(hi));
        let peak = PI / 2.0 - self.alpha;
        if peak > lo && peak < hi {
            rmax = rmax.max(f(peak));
        }
        let trough = -PI / 2.0 - self.alpha;
        if trough > lo && trough < hi {
            rmin = rmin.min(f(trough));
        }
        (rmin, rmax)
    }

    fn joint_rot(&self, i: usize, q: f64) -> Matrix3<f64> {
        let (s, c) = q.sin_cos();
        let (k, k2) = &self.axis_k[i];
        Matrix3::identity() + k * s + k2 * (1.0 - c)
    }

    /// Forward kinematics of every joint frame and the flange, in `base_link`.
    pub fn fk_frames(&self, q: &Joints) -> FkFrames {
        let mut f = FkFrames::identity();
        self.fk_frames_into(q, &mut f);
        f
    }

    /// [`Arm::fk_frames`] written into `out` (no copy of the frames on a hot path).
    pub fn fk_frames_into(&self, q: &Joints, out: &mut FkFrames) {
        let mut t = Pose::identity();
        for (i, &qi) in q.iter().enumerate() {
            let j = &self.spec.joints[i];
            t.p += t.r * v3(j.origin);
            match self.principal[i] {
                Some((k, sign)) if qi.is_finite() => {
                    out.axes[i] = t.r.column(k) * sign;
                    rotate_principal(&mut t.r, k, sign, qi);
                }
                _ => {
                    out.axes[i] = t.r * v3(j.axis);
                    t.r *= self.joint_rot(i, qi);
                }
            }
            out.joints[i] = t;
        }
        out.flange = t.compose(&self.tool);
    }

    /// Flange (`tool0`) pose in `base_link`.
    pub fn fk(&self, q: &Joints) -> Pose {
        self.fk_frames(q).flange
    }

    /// Wrist centre for a flange pose.
    pub fn wrist_centre_of(&self, flange: &Pose) -> Vector3<f64> {
        // tool0 sits d6 along x of link 6; link 6 x axis in base = flange R * (tool R^T x).
        let x6 = flange.r * (self.tool.r.transpose() * Vector3::x());
        flange.p - x6 * self.geo.d6
    }

    /// Signs of the joint axes against [`PUMA_REFERENCE_AXES`] (+1 or -1 per joint).
    pub fn axis_signs(&self) -> [f64; 6] {
        self.sign
    }

    /// Length `L = hypot(fx, fz)` of the forearm offset (joint 3 to the wrist centre) [m].
    pub fn forearm_length(&self) -> f64 {
        self.l
    }

    /// Angle `alpha = atan2(fz, fx)` of the forearm offset in link 3 [rad].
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

    /// Shoulder point (joint 2 axis) for joint 1 angle `q1`.
    pub fn shoulder_point(&self, q1: f64) -> Vector3<f64> {
        let c = self.sign[0] * q1;
        Vector3::new(self.geo.a1 * c.cos(), self.geo.a1 * c.sin(), self.geo.d1)
    }

    /// Position IK for a wrist centre. When the wrist centre is out of reach the angles of the
    /// nearest reachable configuration (arm stretched or folded towards it) are returned with
    /// `reachable = false`: every output is finite and continuous.
    pub fn position_ik(&self, wc: &Vector3<f64>, shoulder: Shoulder, elbow: Elbow, q1_ref: f64) -> PositionIk {
        let g = &self.geo;
        let rxy = (wc.x * wc.x + wc.y * wc.y).sqrt();
        let phi = if rxy < 1e-12 {
            self.sign[0] * q1_ref
        } else {
            wc.y.atan2(wc.x)
        };
        let (q1_raw, rho) = match shoulder {
            Shoulder::Righty => (phi, rxy - g.a1),
            Shoulder::Lefty => (wrap_pi(phi + PI), -rxy - g.a1),
        };
        let h = wc.z - g.d1;
        let d2 = rho * rho + h * h;
        let k = (d2 - g.a2 * g.a2 - self.l * self.l) / (2.0 * g.a2 * self.l);
        let reachable = (-1.0..=1.0).contains(&k);
        let kc = k.clamp(-1.0, 1.0);
        let s = kc.asin();
        let q3 = match elbow {
            Elbow::Up => s - self.alpha,
            Elbow::Down => wrap_pi(PI - s - self.alpha),
        };
        let ux = g.fx * q3.cos() - g.fz * q3.sin();
        let uz = g.a2 + g.fx * q3.sin() + g.fz * q3.cos();
        let q2 = wrap_pi(rho.atan2(h) - ux.atan2(uz));
        PositionIk {
            q1: self.sign[0] * q1_raw,
            q2: self.sign[1] * q2,
            q3: -self.sign[2] * q3,
            reach: d2.sqrt(),
            reachable,
        }
    }

    /// Rotation of link 3 in `base_link` for joints 1–3.
    fn r03(&self, q1: f64, q2: f64, q3: f64) -> Matrix3<f64> {
        let mut r = self.joint_rot(0, q1);
        for (i, q) in [(1, q2), (2, q3)] {
            match self.principal[i] {
                Some((k, sign)) if q.is_finite() => rotate_principal(&mut r, k, sign, q),
                _ => r *= self.joint_rot(i, q),
            }
        }
        r
    }

    /// Wrist angles (noflip branch, principal values) for a given link-3 → link-6 rotation.
    /// `q4_ref` is used at the singularity.
    fn wrist_ik(&self, r36: &Matrix3<f64>, q4_ref: f64) -> [f64; 3] {
        // r36 = Rx(a) Ry(b) Rx(c) in the reference axes; q4 = s4 a, q5 = s5 b, q6 = s6 c.
        let m = r36;
        let sb = (m[(1, 0)] * m[(1, 0)] + m[(2, 0)] * m[(2, 0)]).sqrt();
        let b = sb.atan2(m[(0, 0)]);
        let (a, c);
        if sb > 1e-12 {
            a = m[(1, 0)].atan2(-m[(2, 0)]);
            // c from the sum (b < pi/2) or difference (b > pi/2) of a and c, read off the
            // lower-right block: accurate even when sin(b) is small.
            c = if m[(0, 0)] >= 0.0 {
                wrap_pi((m[(2, 1)] - m[(1, 2)]).atan2(m[(1, 1)] + m[(2, 2)]) - a)
            } else {
                wrap_pi(a - (m[(2, 1)] + m[(1, 2)]).atan2(m[(1, 1)] - m[(2, 2)]))
            };
        } else {
            // Singular: only a + c (b = 0) is determined. Keep a at the reference.
            let sum = m[(2, 1)].atan2(m[(1, 1)]);
            a = self.sign[3] * q4_ref;
            c = wrap_pi(sum - a);
        }
        // This is the branch with b >= 0 in reference axes.
        let (s4, s5, s6) = (self.sign[3], self.sign[4], self.sign[5]);
        [wrap_pi(s4 * a), s5 * b, wrap_pi(s6 * c)]
    }

    /// Both wrist branches for a flange pose and joints 1–3: `[noflip, flip]`, principal values.
    /// `noflip` has `q5 <= 0` for the GP12 axis signs.
    pub fn wrist_branches(&self, flange: &Pose, q123: (f64, f64, f64), q4_ref: f64) -> [[f64; 3]; 2] {
        let r06 = flange.r * self.tool.r.transpose();
        let r36 = self.r03(q123.0, q123.1, q123.2).transpose() * r06;
        let w = self.wrist_ik(&r36, q4_ref);
        let f = [wrap_pi(w[0] + PI), -w[1], wrap_pi(w[2] + PI)];
        // At the singularity keep q4 of both branches at the reference.
        if w[1].abs() < 1e-12 {
            return [w, [w[0], -w[1], w[2]]];
        }
        if w[1] <= 0.0 {
            [w, f]
        } else {
            [f, w]
        }
    }

    /// Every IK solution within the joint limits (all branches and 2 pi multiples of joints 4, 6).
    /// Empty when the pose is out of reach.
    pub fn ik_all(&self, flange: &Pose) -> Vec<IkSolution> {
        let mut out = Vec::new();
        let wc = self.wrist_centre_of(flange);
        let lim = self.spec.limits();
        for shoulder in [Shoulder::Righty, Shoulder::Lefty] {
            for elbow in [Elbow::Up, Elbow::Down] {
                let p = self.position_ik(&wc, shoulder, elbow, 0.0);
                if !p.reachable {
                    continue;
                }
                let q123 = [p.q1, p.q2, p.q3];
                if (0..3).any(|i| q123[i] < lim[i].0 || q123[i] > lim[i].1) {
                    continue;
                }
                let branches = self.wrist_branches(flange, (p.q1, p.q2, p.q3), 0.0);
                let singular = w_is_singular(&branches);
                for (bi, w) in branches.iter().enumerate() {
                    if (bi == 1 && singular) || w[1] < lim[4].0 || w[1] > lim[4].1 {
                        continue;
                    }
                    for k4 in -2..=2 {
                        let q4 = w[0] + 2.0 * PI * k4 as f64;
                        if q4 < lim[3].0 || q4 > lim[3].1 {
                            continue;
                        }
                        for k6 in -3..=3 {
                            let q6 = w[2] + 2.0 * PI * k6 as f64;
                            if q6 < lim[5].0 || q6 > lim[5].1 {
                                continue;
                            }
                            out.push(IkSolution {
                                shoulder,
                                elbow,
                                flip: bi == 1,
                                k4,
                                k6,
                                joints: [p.q1, p.q2, p.q3, q4, w[1], q6],
                            });
                        }
                    }
                }
            }
        }
        out
    }

    /// Geometric Jacobian at the flange in `base_link`: rows `[v; w]`.
    pub fn jacobian(&self, q: &Joints) -> Matrix6<f64> {
        self.jacobian_of(&self.fk_frames(q))
    }

    /// Geometric Jacobian from precomputed FK frames.
    pub fn jacobian_of(&self, f: &FkFrames) -> Matrix6<f64> {
        let pe = f.flange.p;
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            let z = f.axes[i];
            let v = z.cross(&(pe - f.joints[i].p));
            for r in 0..3 {
                j[(r, i)] = v[r];
                j[(r + 3, i)] = z[r];
            }
        }
        j
    }

    /// Inverse velocity kinematics: joint speeds for a flange twist (`v` of the flange origin and
    /// `w`, both in `base_link`) at joints `q`. Exact `J^-1 [v; w]` where J is invertible; finite
    /// near singularities (see [`solve3_regularised`]).
    pub fn ivk(&self, q: &Joints, v: &Vector3<f64>, w: &Vector3<f64>) -> Joints {
        self.ivk_of(&self.fk_frames(q), v, w)
    }

    /// IVK from precomputed FK frames.
    pub fn ivk_of(&self, f: &FkFrames, v: &Vector3<f64>, w: &Vector3<f64>) -> Joints {
        let pw = f.wrist_centre();
        let vw = v + w.cross(&(pw - f.flange.p));
        let mut a = Matrix3::zeros();
        let mut b = Matrix3::zeros();
        for i in 0..3 {
            let z = f.axes[i];
            a.set_column(i, &z.cross(&(pw - f.joints[i].p)));
            b.set_column(i, &f.axes[i + 3]);
        }
        let q123 = solve3_regularised(&a, &vw, IVK_EPS_ARM);
        let jw123 = Matrix3::from_columns(&[f.axes[0], f.axes[1], f.axes[2]]);
        let rhs = w - jw123 * q123;
        let q456 = solve3_regularised(&b, &rhs, IVK_EPS_WRIST);
        [q123[0], q123[1], q123[2], q456[0], q456[1], q456[2]]
    }
}

/// `r *= Rot(sign * e_k, q)` for a finite `q`, with the arithmetic of the Rodrigues product
/// `r * (I + [a]x sin q + [a]x^2 (1 - cos q))` on every entry that product can make nonzero: the
/// rotation leaves column `k` and mixes the two others (`a`, `b` cyclic after `k`) through
/// `c' = 1 - (1 - cos q)` and `sign * sin q`; the terms left out are exact zeros (only the sign
/// of a zero may differ from the full product).
#[inline]
fn rotate_principal(r: &mut Matrix3<f64>, k: usize, sign: f64, q: f64) {
    let (s, c) = q.sin_cos();
    let cc = 1.0 - (1.0 - c);
    let ss = sign * s;
    let (a, b) = ((k + 1) % 3, (k + 2) % 3);
    let (ca, cb) = (r.column(a).into_owned(), r.column(b).into_owned());
    r.set_column(a, &(ca * cc + cb * ss));
    r.set_column(b, &(ca * (-ss) + cb * cc));
}

/// At the wrist singularity both branches coincide (q5 = 0).
fn w_is_singular(br: &[[f64; 3]; 2]) -> bool {
    br[0][1].abs() < 1e-12 && br[1][1].abs() < 1e-12
}

/// Regularisation of the arm (joints 1–3) determinant in IVK [m^3].
pub const IVK_EPS_ARM: f64 = 1e-6;
/// Regularisation of the wrist (joints 4–6) determinant in IVK [-].
pub const IVK_EPS_WRIST: f64 = 1e-6;

/// Solve `A x = b` by Cramer's rule with `1/det` replaced by `det/(det^2 + eps^2)`: exact to
/// relative `(eps/det)^2` away from singularity, finite and smooth everywhere.
pub fn solve3_regularised(a: &Matrix3<f64>, b: &Vector3<f64>, eps: f64) -> Vector3<f64> {
    let c0 = a.column(0).into_owned();
    let c1 = a.column(1).into_owned();
    let c2 = a.column(2).into_owned();
    let det = c0.dot(&c1.cross(&c2));
    let inv = det / (det * det + eps * eps);
    Vector3::new(
        b.dot(&c1.cross(&c2)) * inv,
        c0.dot(&b.cross(&c2)) * inv,
        c0.dot(&c1.cross(b)) * inv,
    )
}

/// Eigenvalues of a symmetric 3x3 matrix, ascending (closed-form trigonometric method).
pub fn sym3_eigenvalues(m: &Matrix3<f64>) -> [f64; 3] {
    let p1 = m[(0, 1)].powi(2) + m[(0, 2)].powi(2) + m[(1, 2)].powi(2);
    let q = m.trace() / 3.0;
    let p2 = (m[(0, 0)] - q).powi(2) + (m[(1, 1)] - q).powi(2) + (m[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p < 1e-300 {
        return [q, q, q];
    }
    let bm = (m - Matrix3::identity() * q) / p;
    let r = (bm.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * PI / 3.0).cos();
    let e2 = 3.0 * q - e1 - e3;
    // e3 <= e2 <= e1 analytically; enforce the order against rounding without a sort.
    let lo = e3.min(e2).min(e1);
    let hi = e1.max(e2).max(e3);
    [lo, 3.0 * q - lo - hi, hi]
}

/// Smallest eigenvalue used in mu1/mu2 (keeps them finite at exact singularities).
pub const MU_EIG_FLOOR: f64 = 1e-12;

/// Manipulability indicators of one 3x6 sub-Jacobian block (`A = J J^T`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Manipulability {
    /// `sqrt(lmax/lmin)` (>= 1).
    pub mu1: f64,
    /// `lmax/lmin` (>= 1).
    pub mu2: f64,
    /// `sqrt(det A)`.
    pub mu3: f64,
}

/// Indicators for `A_v = J_v J_v^T` and `A_w = J_w J_w^T`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ManipulabilityPair {
    pub linear: Manipulability,
    pub angular: Manipulability,
}

/// Manipulability of a symmetric PSD 3x3 matrix.
pub fn manipulability_of(a: &Matrix3<f64>) -> Manipulability {
    let e = sym3_eigenvalues(a);
    let lmin = e[0].max(MU_EIG_FLOOR);
    let lmax = e[2].max(lmin);
    Manipulability {
        mu1: (lmax / lmin).sqrt(),
        mu2: lmax / lmin,
        mu3: (e[0].max(0.0) * e[1].max(0.0) * e[2].max(0.0)).sqrt(),
    }
}

/// mu1, mu2, mu3 for both blocks of a geometric Jacobian.
pub fn manipulability(j: &Matrix6<f64>) -> ManipulabilityPair {
    let jv = j.fixed_rows::<3>(0);
    let jw = j.fixed_rows::<3>(3);
    ManipulabilityPair {
        linear: manipulability_of(&(jv * jv.transpose())),
        angular: manipulability_of(&(jw * jw.transpose())),
    }
}

/// Singularity proximity in [0, 1]: `1/mu1` of `A_v` and `A_w` (0 = singular, 1 = isotropic).
pub fn singularity_proximity(m: &ManipulabilityPair) -> (f64, f64) {
    (1.0 / m.linear.mu1, 1.0 / m.angular.mu1)
}

/// One step of a continuous joint path (the verdict's rule, [`crate::verdict`]): joints 1–3
/// unwrapped to the 2 pi multiple nearest the previous sample; of the two wrist branches `br`
/// (principal values), the one nearest the previous sample after unwrapping q4 and q6 (squared
/// distance over joints 4–6), the previous branch `label` keeping ties. At the wrist singularity
/// (`q5 = 0`, where only `s4 q4 + s6 q6` is determined and the branches were solved with
/// `q4_ref = 0`) q4 stays at the previous sample and q6 takes the rest: `s46 = s4 s6` is the
/// product of the two axis signs ([`Arm::wrist_sign_product`]). Returns the joints and the
/// branch index taken.
pub fn continue_path(
    q123: [f64; 3],
    br: &[[f64; 3]; 2],
    prev: &Joints,
    label: usize,
    direction: f64,
    s46: f64,
) -> (Joints, usize) {
    let mut best = [0.0; 3];
    let mut best_d = f64::INFINITY;
    let mut best_l = label;
    if br[0][1].abs() < 1e-12 && br[1][1].abs() < 1e-12 {
        best = [
            prev[3],
            br[0][1],
            unwrap_near(br[0][2] - s46 * prev[3], prev[5], direction),
        ];
        best_d = 0.0;
    }
    for b in [label, 1 - label] {
        if best_d == 0.0 {
            break;
        }
        let w = br[b];
        let c = [
            unwrap_near(w[0], prev[3], direction),
            w[1],
            unwrap_near(w[2], prev[5], direction),
        ];
        let d = (c[0] - prev[3]).powi(2) + (c[1] - prev[4]).powi(2) + (c[2] - prev[5]).powi(2);
        if d < best_d {
            best_d = d;
            best = c;
            best_l = b;
        }
    }
    (
        [
            unwrap_near(q123[0], prev[0], direction),
            unwrap_near(q123[1], prev[1], direction),
            unwrap_near(q123[2], prev[2], direction),
            best[0],
            best[1],
            best[2],
        ],
        best_l,
    )
}

/// Continuity-preserving IK along a trajectory streamed sample by sample (thesis §2.1), with the
/// verdict's rule ([`continue_path`]): righty and elbow-up for joints 1–3, the wrist branch and
/// the 2 pi multiples nearest the previous sample. The first sample takes the preferred wrist
/// branch (`q5_sign`) at principal values, or continues from given joints.
#[derive(Debug, Clone)]
pub struct IkTracker {
    pub pref: WristPreference,
    prev: Option<(Joints, usize)>,
}

/// Why a sample of a trajectory has no IK solution.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum IkFailure {
    /// The wrist centre is outside the arm's geometric reach: distance from the shoulder [m].
    OutOfReach { reach: f64 },
    /// Reachable, but a joint of the path is outside its hard (URDF) limits.
    JointLimit { joint: usize, value: f64 },
}

impl IkTracker {
    pub fn new(pref: WristPreference) -> Self {
        Self { pref, prev: None }
    }

    /// A tracker that continues from known joints (e.g. the robot's current configuration).
    pub fn starting_at(pref: WristPreference, q: Joints) -> Self {
        let label = if q[4] > 0.0 { 1 } else { 0 };
        Self {
            pref,
            prev: Some((q, label)),
        }
    }

    /// Forget the previous sample (start of a new trajectory).
    pub fn reset(&mut self) {
        self.prev = None;
    }

    /// Next sample: the joints, or why none exists. On failure the nearest configuration is
    /// still returned (second element) so that callers can keep going and report.
    pub fn next(&mut self, arm: &Arm, flange: &Pose) -> (Joints, Option<IkFailure>) {
        let wc = arm.wrist_centre_of(flange);
        let p = arm.position_ik(&wc, Shoulder::Righty, Elbow::Up, 0.0);
        let br = arm.wrist_branches(flange, (p.q1, p.q2, p.q3), 0.0);
        let (q, label) = match self.prev {
            None => {
                let b = if self.pref.q5_sign < 0.0 { 0 } else { 1 };
                let w = br[b];
                ([p.q1, p.q2, p.q3, w[0], w[1], w[2]], b)
            }
            Some((prev, label)) => continue_path(
                [p.q1, p.q2, p.q3],
                &br,
                &prev,
                label,
                self.pref.direction,
                arm.wrist_sign_product(),
            ),
        };
        self.prev = Some((q, label));
        if !p.reachable {
            return (q, Some(IkFailure::OutOfReach { reach: p.reach }));
        }
        let lim = arm.spec.limits();
        for i in 0..6 {
            if !(q[i] >= lim[i].0 && q[i] <= lim[i].1) {
                return (
                    q,
                    Some(IkFailure::JointLimit {
                        joint: i + 1,
                        value: q[i],
                    }),
                );
            }
        }
        (q, None)
    }
}

/// The value `a + 2 pi k` nearest to `reference`; exact ties go in `direction`.
pub fn unwrap_near(a: f64, reference: f64, direction: f64) -> f64 {
    let k = ((reference - a) / (2.0 * PI)).round();
    let c = a + 2.0 * PI * k;
    let d = c - reference;
    if (d.abs() - PI).abs() < 1e-12 {
        // tie between c and c -/+ 2pi
        let alt = if d > 0.0 { c - 2.0 * PI } else { c + 2.0 * PI };
        if (alt - reference) * direction > 0.0 {
            return alt;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose_err(a: &Pose, b: &Pose) -> (f64, f64) {
        ((a.p - b.p).norm(), crate::rotation::angle_between(&a.r, &b.r))
    }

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
            let (ra, rb) = (fast.r03(q[0], q[1], q[2]), generic.r03(q[0], q[1], q[2]));
            for (x, y) in ra.iter().zip(rb.iter()) {
                assert!(same(*x, *y), "r03 at q = {q:?}: {x} against {y}");
            }
        }
        assert!(n > 1_000_000);
    }

    #[test]
    fn zero_pose_matches_urdf() {
        let arm = Arm::gp12();
        let f = arm.fk(&[0.0; 6]);
        assert!((f.p - Vector3::new(0.895, 0.0, 1.264)).norm() < 1e-15);
        // flange z along +x
        assert!((f.r.column(2) - Vector3::x()).norm() < 1e-15);
    }

    #[test]
    fn generating_joints_are_among_solutions() {
        let arm = Arm::gp12();
        let q = [0.3, 0.2, -0.4, 1.0, -0.7, 2.5];
        let sols = arm.ik_all(&arm.fk(&q));
        assert!(sols.len() >= 4, "{} solutions", sols.len());
        let found = sols
            .iter()
            .any(|s| s.joints.iter().zip(q.iter()).all(|(a, b)| (a - b).abs() < 1e-9));
        assert!(found, "{sols:#?}");
        for s in &sols {
            let (ep, er) = pose_err(&arm.fk(&s.joints), &arm.fk(&q));
            assert!(ep < 1e-12 && er < 1e-12, "{}: {ep} {er}", s.branch());
        }
    }

    #[test]
    fn wrist_singularity_keeps_reference() {
        let arm = Arm::gp12();
        let q = [0.1, 0.3, 0.2, 0.0, 0.0, 0.4];
        let f = arm.fk(&q);
        let br = arm.wrist_branches(&f, (q[0], q[1], q[2]), 0.25);
        assert!((br[0][0] - 0.25).abs() < 1e-12);
        assert!((br[0][0] + br[0][2] - 0.4).abs() < 1e-9);
    }

    #[test]
    fn eigenvalues_of_diagonal() {
        let e = sym3_eigenvalues(&Matrix3::from_diagonal(&Vector3::new(3.0, 1.0, 2.0)));
        assert!((e[0] - 1.0).abs() < 1e-12 && (e[1] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn unwrap_ties_follow_direction() {
        assert!((unwrap_near(PI, 0.0, 1.0) - PI).abs() < 1e-12);
        assert!((unwrap_near(PI, 0.0, -1.0) + PI).abs() < 1e-12);
        assert!((unwrap_near(0.1, 4.0 * PI, 1.0) - (0.1 + 4.0 * PI)).abs() < 1e-12);
    }
}
