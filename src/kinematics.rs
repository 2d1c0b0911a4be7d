//! Arm kinematics (the Yaskawa GP12 of the testbed, and any preset of [`crate::arms`]): forward
//! kinematics (FK), closed-form inverse kinematics (IK), the geometric Jacobian, inverse velocity
//! kinematics (IVK) and manipulability indicators.
//!
//! An arm is described once, as data ([`GP12`]): the URDF joint chain of ROS-Industrial's
//! `motoman_gp12_support` (joint origins in the parent link, joint axes in the child link, limits
//! and speeds). FK is the URDF product `T = Π_i Trans(o_i) Rot(a_i, q_i) · T_tool`, in metres and
//! radians, expressed in `base_link`; the flange is `tool0`. IK reads its link lengths from the same
//! table and relies on the PUMA structure checked by [`ArmSpec::check_puma_structure`]: joint 1
//! about z, joints 2–3 parallel (about ±y), a spherical wrist (joints 4–6 intersect at the wrist
//! centre, joint 5's origin, which may lie along joint 4's axis), no lateral offset; the upper arm
//! may lie along link 2's z (GP12, ABB, FANUC) or x (KUKA). Position IK solves joints 1–3 for the
//! wrist centre (law of cosines, with the upper arm's tilt in its phase), orientation IK solves the
//! X–Y–X Euler angles of the wrist.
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

use crate::kernel::arm;
pub use crate::kernel::arm::{
    Arm, ArmSpec, Elbow, JointSpec, NotPuma, PumaGeometry, Shoulder, Turn, WristBranch, IVK_EPS_ARM, IVK_EPS_WRIST,
    MU_EIG_FLOOR, PUMA_REFERENCE_AXES,
};
use crate::kernel::{Mat3, Pose3, Vec3};
use crate::rotation::Pose;
use nalgebra::{Matrix3, Matrix6, Vector3};
use std::f64::consts::PI;

/// The Yaskawa GP12 from the ROS-Industrial `motoman_gp12_support` URDF (docs/method.md §4). The limits
/// are the URDF's rounded values (e.g. -1.5708, not -pi/2), kept as published. The efforts [N m]
/// are that URDF's `effort` attributes (`gp12_macro.xacro` of ros-industrial/motoman and of
/// Yaskawa-Global/motoman_ros2_support_packages give the same six numbers).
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
            effort: 926.10,
        },
        JointSpec {
            name: "joint_2_l",
            origin: [0.155, 0.0, 0.0],
            axis: [0.0, 1.0, 0.0],
            lower: -1.5708,
            upper: 2.7052,
            max_speed: 4.0132,
            effort: 1029.00,
        },
        JointSpec {
            name: "joint_3_u",
            origin: [0.0, 0.0, 0.614],
            axis: [0.0, -1.0, 0.0],
            lower: -1.4835,
            upper: 2.6179,
            max_speed: 4.5375,
            effort: 551.25,
        },
        JointSpec {
            name: "joint_4_r",
            origin: [0.640, 0.0, 0.200],
            axis: [-1.0, 0.0, 0.0],
            lower: -3.4906,
            upper: 3.4906,
            max_speed: 8.2007,
            effort: 89.96,
        },
        JointSpec {
            name: "joint_5_b",
            origin: [0.0, 0.0, 0.0],
            axis: [0.0, -1.0, 0.0],
            lower: -2.6179,
            upper: 2.6179,
            max_speed: 8.1992,
            effort: 67.03,
        },
        JointSpec {
            name: "joint_6_t",
            origin: [0.0, 0.0, 0.0],
            axis: [-1.0, 0.0, 0.0],
            lower: -7.9412,
            upper: 7.9412,
            max_speed: 12.2143,
            effort: 33.30,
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
    /// 2 pi multiples added to joints 1-3 (all 0 on the GP12, whose ranges are within a turn).
    #[serde(skip_serializing_if = "is_principal")]
    pub k123: [i32; 3],
    pub joints: Joints,
}

fn is_principal(k: &[i32; 3]) -> bool {
    *k == [0; 3]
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
        for (i, k) in self.k123.iter().enumerate() {
            if *k != 0 {
                s.push_str(&format!("-q{}{:+}", i + 1, k));
            }
        }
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

impl WristPreference {
    /// The wrist branch a path starts on ([`WristPreference::q5_sign`]).
    pub fn start(&self) -> WristBranch {
        WristBranch::of_q5_sign(self.q5_sign)
    }
    /// The turn that takes unwrap ties ([`WristPreference::direction`]).
    pub fn turn(&self) -> Turn {
        Turn::of_sign(self.direction)
    }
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
    crate::kernel::real::wrap_pi_f64(a)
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

    /// Reach range allowed by the joint 3 limits (elbow-up branch): `[r_min, r_max]` [m].
    pub fn reach_bounds(&self) -> (f64, f64) {
        // reach^2 = a2^2 + L^2 + 2 a2 L sin(q3 + alpha)
        let (lo, hi) = (self.spec.joints[2].lower, self.spec.joints[2].upper);
        let (l, alpha) = (self.forearm_length(), self.forearm_angle());
        let f = |q3: f64| {
            (self.geo.a2 * self.geo.a2 + l * l + 2.0 * self.geo.a2 * l * (q3 + alpha).sin())
                .max(0.0)
                .sqrt()
        };
        let mut rmin = f(lo).min(f(hi));
        let mut rmax = f(lo).max(f(hi));
        let peak = PI / 2.0 - alpha;
        if peak > lo && peak < hi {
            rmax = rmax.max(f(peak));
        }
        let trough = -PI / 2.0 - alpha;
        if trough > lo && trough < hi {
            rmin = rmin.min(f(trough));
        }
        (rmin, rmax)
    }

    /// Forward kinematics of every joint frame and the flange, in `base_link`.
    pub fn fk_frames(&self, q: &Joints) -> FkFrames {
        let mut f = FkFrames::identity();
        self.fk_frames_into(q, &mut f);
        f
    }

    /// [`Arm::fk_frames`] written into `out` (the kernel's [`arm::fk`] in f64).
    pub fn fk_frames_into(&self, q: &Joints, out: &mut FkFrames) {
        let ch = arm::fk(self, q);
        for i in 0..6 {
            out.joints[i] = Pose::new(ch.r[i].to_na(), ch.p[i].to_na());
            out.axes[i] = ch.z[i].to_na();
        }
        out.flange = ch.flange.to_na();
    }

    /// Flange (`tool0`) pose in `base_link`.
    pub fn fk(&self, q: &Joints) -> Pose {
        arm::fk(self, q).flange.to_na()
    }

    /// Wrist centre for a flange pose.
    pub fn wrist_centre_of(&self, flange: &Pose) -> Vector3<f64> {
        arm::wrist_centre_of(self, &Pose3::from_na(flange)).to_na()
    }

    /// Shoulder point (joint 2 axis) for joint 1 angle `q1`.
    pub fn shoulder_point(&self, q1: f64) -> Vector3<f64> {
        let c = self.axis_signs()[0] * q1;
        Vector3::new(self.geo.a1 * c.cos(), self.geo.a1 * c.sin(), self.geo.d1)
    }

    /// Position IK for a wrist centre ([`arm::position_ik`]). When the wrist centre is out of
    /// reach the angles of the nearest reachable configuration (arm stretched or folded towards
    /// it) are returned with `reachable = false`: every output is finite and continuous.
    pub fn position_ik(&self, wc: &Vector3<f64>, shoulder: Shoulder, elbow: Elbow, q1_ref: f64) -> PositionIk {
        let p = arm::position_ik(self, Vec3::from_na(wc), shoulder, elbow, q1_ref);
        PositionIk {
            q1: p.q[0],
            q2: p.q[1],
            q3: p.q[2],
            reach: p.reach,
            reachable: p.reachable,
        }
    }

    /// Both wrist branches for a flange pose and joints 1–3: `[noflip, flip]`, principal values
    /// ([`arm::wrist_branches`]). `noflip` has `q5 <= 0` for the GP12 axis signs.
    pub fn wrist_branches(&self, flange: &Pose, q123: (f64, f64, f64), q4_ref: f64) -> [[f64; 3]; 2] {
        let r06 = arm::r06_of(self, &Mat3::from_na(&flange.r));
        arm::wrist_branches(self, &r06, [q123.0, q123.1, q123.2], q4_ref).br
    }

    /// Every IK solution within the joint limits (all branches, and the 2 pi multiples of every
    /// joint whose range allows one: joints 4 and 6, and on some arms joints 1-3). Empty when the
    /// pose is out of reach.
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
                // Joints 1-3 at their principal values (in (-pi, pi]), and a turn away where the
                // range reaches past +-pi (KUKA's joint 2, -190..45 deg; none on the GP12).
                let turns: [Vec<i32>; 3] = std::array::from_fn(|i| {
                    (-1..=1)
                        .filter(|&k| {
                            let v = q123[i] + 2.0 * PI * k as f64;
                            v >= lim[i].0 && v <= lim[i].1
                        })
                        .collect()
                });
                if turns.iter().any(Vec::is_empty) {
                    continue;
                }
                let branches = self.wrist_branches(flange, (p.q1, p.q2, p.q3), 0.0);
                let singular = w_is_singular(&branches);
                let mut k123s = Vec::new();
                for &a in &turns[0] {
                    for &b in &turns[1] {
                        for &c in &turns[2] {
                            k123s.push([a, b, c]);
                        }
                    }
                }
                for k123 in k123s {
                    let q = |i: usize| q123[i] + 2.0 * PI * k123[i] as f64;
                    let (q1, q2, q3) = if k123 == [0; 3] {
                        (p.q1, p.q2, p.q3)
                    } else {
                        (q(0), q(1), q(2))
                    };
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
                                    k123,
                                    joints: [q1, q2, q3, q4, w[1], q6],
                                });
                            }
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

    /// Geometric Jacobian from precomputed FK frames ([`arm::jacobian_columns`]).
    pub fn jacobian_of(&self, f: &FkFrames) -> Matrix6<f64> {
        let (jv, jw) = arm::jacobian_columns(&joints3(f));
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            for r in 0..3 {
                j[(r, i)] = jv[i].get(r);
                j[(r + 3, i)] = jw[i].get(r);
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

    /// IVK from precomputed FK frames ([`arm::ivk`]).
    pub fn ivk_of(&self, f: &FkFrames, v: &Vector3<f64>, w: &Vector3<f64>) -> Joints {
        arm::ivk(&joints3(f), Vec3::from_na(v), Vec3::from_na(w))
    }
}

/// The kernel's view of FK frames: joint origins, axes and the flange position.
pub fn joints3(f: &FkFrames) -> arm::Joints3<f64> {
    arm::Joints3 {
        p: std::array::from_fn(|i| Vec3::from_na(&f.joints[i].p)),
        z: std::array::from_fn(|i| Vec3::from_na(&f.axes[i])),
        flange: Vec3::from_na(&f.flange.p),
    }
}

/// At the wrist singularity both branches coincide (q5 = 0).
fn w_is_singular(br: &[[f64; 3]; 2]) -> bool {
    br[0][1].abs() < arm::SINGULAR && br[1][1].abs() < arm::SINGULAR
}

/// Solve `A x = b` by Cramer's rule with `1/det` replaced by `det/(det^2 + eps^2)`
/// ([`arm::solve3_regularised`]).
pub fn solve3_regularised(a: &Matrix3<f64>, b: &Vector3<f64>, eps: f64) -> Vector3<f64> {
    let c = |j: usize| Vec3::from_na(&a.column(j).into_owned());
    arm::solve3_regularised(c(0), c(1), c(2), Vec3::from_na(b), eps).to_na()
}

/// Eigenvalues of a symmetric 3x3 matrix, ascending ([`arm::sym3_eigenvalues`]).
pub fn sym3_eigenvalues(m: &Matrix3<f64>) -> [f64; 3] {
    arm::sym3_eigenvalues([m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(0, 1)], m[(0, 2)], m[(1, 2)]])
}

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
    let [mu1, mu2, mu3] = arm::manipulability(sym3_eigenvalues(a));
    Manipulability { mu1, mu2, mu3 }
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

/// One step of a continuous joint path (the verdict's rule, [`arm::continue_path`] in f64):
/// joints 1–3 unwrapped to the 2 pi multiple nearest the previous sample, the nearer wrist
/// branch of `br` after unwrapping q4 and q6, the previous branch index `label` keeping ties.
/// Returns the joints and the branch taken.
pub fn continue_path(
    q123: [f64; 3],
    br: &[[f64; 3]; 2],
    prev: &Joints,
    label: WristBranch,
    turn: Turn,
    s46: f64,
) -> (Joints, WristBranch) {
    let mut near = false;
    let (q, flip) = arm::continue_path(q123, br, prev, label == WristBranch::Flip, turn, s46, &mut near);
    (q, if flip { WristBranch::Flip } else { WristBranch::Noflip })
}

/// Continuity-preserving IK along a trajectory streamed sample by sample (thesis §2.1), with the
/// verdict's rule ([`continue_path`]): righty and elbow-up for joints 1–3, the wrist branch and
/// the 2 pi multiples nearest the previous sample. The first sample takes the preferred wrist
/// branch (`q5_sign`) at principal values, or continues from given joints.
#[derive(Debug, Clone)]
pub struct IkTracker {
    pub pref: WristPreference,
    prev: Option<(Joints, WristBranch)>,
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
        Self {
            pref,
            prev: Some((q, WristBranch::of_joints(&q))),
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
                let b = self.pref.start();
                let w = br[b.index()];
                ([p.q1, p.q2, p.q3, w[0], w[1], w[2]], b)
            }
            Some((prev, label)) => continue_path(
                [p.q1, p.q2, p.q3],
                &br,
                &prev,
                label,
                self.pref.turn(),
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

/// The value `a + 2 pi k` nearest to `reference`; exact ties go in `direction`
/// ([`arm::unwrap_near`] in f64).
pub fn unwrap_near(a: f64, reference: f64, turn: Turn) -> f64 {
    arm::unwrap_near(a, reference, turn, &mut false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose_err(a: &Pose, b: &Pose) -> (f64, f64) {
        ((a.p - b.p).norm(), crate::rotation::angle_between(&a.r, &b.r))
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
        let found = sols.iter().any(|s| {
            s.joints
                .iter()
                .zip(q.iter())
                .all(|(a, b)| (a - b).abs() < crate::tolerance::ANGLE_RAD)
        });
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
        assert!((br[0][0] + br[0][2] - 0.4).abs() < crate::tolerance::ANGLE_RAD);
    }

    #[test]
    fn eigenvalues_of_diagonal() {
        let e = sym3_eigenvalues(&Matrix3::from_diagonal(&Vector3::new(3.0, 1.0, 2.0)));
        assert!((e[0] - 1.0).abs() < 1e-12 && (e[1] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn unwrap_ties_follow_direction() {
        assert!((unwrap_near(PI, 0.0, Turn::Positive) - PI).abs() < 1e-12);
        assert!((unwrap_near(PI, 0.0, Turn::Negative) + PI).abs() < 1e-12);
        assert!((unwrap_near(0.1, 4.0 * PI, Turn::Positive) - (0.1 + 4.0 * PI)).abs() < 1e-12);
    }
}
