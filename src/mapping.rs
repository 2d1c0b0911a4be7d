//! Trajectory mapping into the facility (thesis §2.2, docs/method.md §5) for a decision vector
//! x = (x1 [rad], x2 [rad per facility second], x3 [-] in [0.2, 1]).
//!
//! Per sample k (mission time t_k, facility time `tau_k = dT (t_k - t_0)`):
//! `A_k` is the smallest rotation with `A_k s_k = s_F` (Rodrigues; Taylor form below 1e-6 rad; a
//! fixed perpendicular axis when anti-parallel), `B_k = Rot(s_F, x1 + x2 tau_k)`, `R_k = B_k A_k`.
//! Target centre `p_T = p_L - d(x3) s_F` (fixed over the leg), target attitude `C_FT = R_k C_NT`,
//! camera `p_C = p_T + dL R_k r_k`, `C_FC = R_k C_NC`. Velocities by the transport theorem:
//! `dp_C/dtau = (dL/dT) (R_k v_k + W_k x R_k r_k)` with `W_k` the angular velocity of R (per mission
//! second) from finite differences of the rotation sequence — thesis eq. 3, central inside the
//! leg, one-sided at its ends ([`DiffScheme::Thesis`]) or a higher-order Fornberg stencil on the
//! rotation logarithm ([`DiffScheme::HigherOrder`]). Payload angular velocities come from the same
//! scheme on `C_FC` and `C_FT`.
//!
//! With a rotation curve ([`crate::curves`]) `B = Rot(s_F, c(tau)) B_line`, and the angular
//! velocities are `c'(tau) dT s_F + Rot(s_F, c) W_line` (per mission second), `W_line` by the
//! scheme above on `B_line A`; a distance curve adds `-d'(tau) s_F` to both payloads' velocities.
//!
//! Everything that does not depend on x (A_k applied to positions, velocities, attitudes; the
//! relative rotations that the difference scheme needs) is computed once in [`LegData`]; the GPU
//! explorer uploads the same data.

use crate::curves::{CurveEval, Curves, Dof};
use crate::facility::Facility;
use crate::kinematics::{Arm, FkFrames, IkFailure, Joints};
use crate::mission::Sample;
use crate::roles::{Hemisphere, Robot};
use crate::rotation::{align, log, quat_to_matrix, AlignCase, Pose};
use nalgebra::{Matrix3, Vector3};

pub use crate::xspace::{XError, XSpace, X3_RANGE};

/// Finite-difference scheme for the angular velocities of the rotation sequences.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DiffScheme {
    /// Thesis eq. 3: `log(R_{k+1} R_{k-1}^T) / (t_{k+1} - t_{k-1})` inside the leg, forward/backward
    /// first-order differences at its two ends.
    #[default]
    Thesis,
    /// Fornberg weights on `phi_j = log(R_{k+j} R_k^T)` over five neighbours (fourth order inside
    /// on uniform steps, third order one-sided at the ends).
    HigherOrder,
}

/// Facility-frame state of the two payloads at one sample.
#[derive(Debug, Clone, Copy)]
pub struct ScenePose {
    /// Scene rotation `R_k`.
    pub r: Matrix3<f64>,
    /// Camera C in F.
    pub camera: Pose,
    /// Target T in F.
    pub target: Pose,
    /// Camera velocity [m per facility second].
    pub v_camera: Vector3<f64>,
    /// Camera and target angular velocities [rad per facility second], in F.
    pub w_camera: Vector3<f64>,
    pub w_target: Vector3<f64>,
    /// Scene angular velocity `W_k` [rad per mission second], in F.
    pub w_scene: Vector3<f64>,
    /// Target centre velocity [m per facility second] (zero unless the distance follows a curve,
    /// [`crate::curves`]: then `-d'(tau) s_F`).
    pub v_target: Vector3<f64>,
    /// Robot 1's rail position relative to the facility's `rail.position` [m], and its speed
    /// [m per facility second] (both zero unless the rail follows a curve).
    pub rail: f64,
    pub rail_rate: f64,
}

impl ScenePose {
    /// The scene of joints at rest: camera and target poses from FK, no twist, the identity
    /// scene rotation, robot 1's rail at offset `rail` [m] moving at `rail_rate` [m/s].
    pub fn at_rest(camera: Pose, target: Pose, rail: f64, rail_rate: f64) -> Self {
        ScenePose {
            r: Matrix3::identity(),
            camera,
            target,
            v_camera: Vector3::zeros(),
            w_camera: Vector3::zeros(),
            w_target: Vector3::zeros(),
            w_scene: Vector3::zeros(),
            v_target: Vector3::zeros(),
            rail,
            rail_rate,
        }
    }

    /// Whether robot 1's base is off its planned rail position or moving.
    #[inline]
    pub fn rail_moves(&self) -> bool {
        self.rail != 0.0 || self.rail_rate != 0.0
    }
}

/// x-independent precomputation for one leg.
#[derive(Debug, Clone)]
pub struct LegData {
    pub t: Vec<f64>,
    /// Facility time [s].
    pub tau: Vec<f64>,
    /// `A_k`.
    pub a: Vec<Matrix3<f64>>,
    /// `A_k r_k` [m, mission scale], `A_k v_k` [m/s].
    pub ar: Vec<Vector3<f64>>,
    pub av: Vec<Vector3<f64>>,
    /// `A_k C_NC,k` and `A_k C_NT,k`.
    pub pc: Vec<Matrix3<f64>>,
    pub pt: Vec<Matrix3<f64>>,
    /// Two-point stencil of the thesis scheme: neighbours (minus, plus) and their time span.
    pub stencil: Vec<(usize, usize, f64)>,
    /// `A_{k+} A_{k-}^T`, `P^C_{k+} P^C_{k-}^T`, `P^T_{k+} P^T_{k-}^T` for the thesis scheme.
    pub rel_scene: Vec<Matrix3<f64>>,
    pub rel_camera: Vec<Matrix3<f64>>,
    pub rel_target: Vec<Matrix3<f64>>,
    /// Phase angle [rad] (angle between r_k and s_k): a natural constraint, independent of x.
    pub phase: Vec<f64>,
    /// Camera hemisphere of the leg, decides the plug side.
    pub hemisphere: Hemisphere,
    /// How many samples used each case of the Sun alignment.
    pub align_small_angle: usize,
    pub align_antiparallel: usize,
}

/// Mapping settings that are not facility properties.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MapSettings {
    /// Length scale dL [-].
    pub scale: f64,
    pub scheme: DiffScheme,
}

impl LegData {
    /// Precompute a leg. `hemisphere` is the camera's side for the whole leg.
    pub fn new(samples: &[Sample], fac: &Facility, hemisphere: Hemisphere) -> Self {
        let n = samples.len();
        let s_f = fac.lamp_axis();
        let t0 = samples.first().map(|s| s.t).unwrap_or(0.0);
        let mut d = LegData {
            t: Vec::with_capacity(n),
            tau: Vec::with_capacity(n),
            a: Vec::with_capacity(n),
            ar: Vec::with_capacity(n),
            av: Vec::with_capacity(n),
            pc: Vec::with_capacity(n),
            pt: Vec::with_capacity(n),
            stencil: Vec::with_capacity(n),
            rel_scene: Vec::with_capacity(n),
            rel_camera: Vec::with_capacity(n),
            rel_target: Vec::with_capacity(n),
            phase: Vec::with_capacity(n),
            hemisphere,
            align_small_angle: 0,
            align_antiparallel: 0,
        };
        for s in samples {
            let (a, case) = align(&s.sun, &s_f);
            match case {
                AlignCase::SmallAngle => d.align_small_angle += 1,
                AlignCase::AntiParallel => d.align_antiparallel += 1,
                AlignCase::Rodrigues => {}
            }
            d.t.push(s.t);
            d.tau.push(fac.time_scale * (s.t - t0));
            d.ar.push(a * s.r);
            d.av.push(a * s.v);
            d.pc.push(a * quat_to_matrix(&s.q_nc));
            d.pt.push(a * quat_to_matrix(&s.q_nt));
            d.a.push(a);
            let c = s.r.normalize().dot(&s.sun).clamp(-1.0, 1.0);
            d.phase.push(s.r.normalize().cross(&s.sun).norm().atan2(c));
        }
        for k in 0..n {
            let (m, p) = if n < 2 {
                (k, k)
            } else if k == 0 {
                (0, 1)
            } else if k == n - 1 {
                (n - 2, n - 1)
            } else {
                (k - 1, k + 1)
            };
            let dt = if m == p { 1.0 } else { d.t[p] - d.t[m] };
            d.stencil.push((m, p, dt));
            d.rel_scene.push(d.a[p] * d.a[m].transpose());
            d.rel_camera.push(d.pc[p] * d.pc[m].transpose());
            d.rel_target.push(d.pt[p] * d.pt[m].transpose());
        }
        d
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// The decision of one leg in x and its curves: the line `x1 + x2 tau` and the distance
/// `d(x3)`, plus the curves of [`crate::curves`] (none: the lines).
#[derive(Debug, Clone, Copy)]
pub struct LegX {
    pub x: [f64; 3],
    pub s_f: Vector3<f64>,
    /// Target centre of the line, `p_L - d(x3) s_F`.
    pub p_t: Vector3<f64>,
    /// The curves (all `k = 0` for the lines).
    pub curves: CurveEval,
    /// `[s_F]x` and `[s_F]x^2`.
    k: Matrix3<f64>,
    k2: Matrix3<f64>,
}

impl LegX {
    pub fn new(fac: &Facility, x: [f64; 3]) -> Self {
        let s_f = fac.lamp_axis();
        let k = crate::rotation::skew(&s_f);
        Self {
            x,
            s_f,
            p_t: fac.target_centre(fac.distance_of(x[2])),
            curves: CurveEval::default(),
            k,
            k2: k * k,
        }
    }

    /// x with the curves `curves` ([`crate::curves::Curves::is_lines`]: the same as [`LegX::new`]).
    pub fn with_curves(fac: &Facility, x: [f64; 3], curves: &Curves) -> Self {
        Self {
            curves: curves.eval_form(),
            ..Self::new(fac, x)
        }
    }

    /// Free rotation `B = Rot(s_F, beta(tau))` at facility time `tau` (Rodrigues), with
    /// `beta = x1 + x2 tau` plus the rotation curve when there is one.
    pub fn b(&self, tau: f64) -> Matrix3<f64> {
        let mut angle = self.x[0] + self.x[1] * tau;
        if self.curves.on(Dof::Rotation) {
            angle += self.curves.at(Dof::Rotation, tau)[0];
        }
        let (s, c) = angle.sin_cos();
        Matrix3::identity() + self.k * s + self.k2 * (1.0 - c)
    }

    /// The line's free rotation `Rot(s_F, x1 + x2 tau)` (without the rotation curve).
    pub fn b_line(&self, tau: f64) -> Matrix3<f64> {
        let (s, c) = (self.x[0] + self.x[1] * tau).sin_cos();
        Matrix3::identity() + self.k * s + self.k2 * (1.0 - c)
    }

    /// The rotation curve's part of B at `tau`: `Rot(s_F, c(tau))` and `c'(tau)` [rad per
    /// facility second] (`B = Rot(s_F, c) B_line`: rotations about one axis commute).
    pub fn curve_rotation(&self, tau: f64) -> (Matrix3<f64>, f64) {
        let [c, dc, _] = self.curves.at(Dof::Rotation, tau);
        let (s, co) = c.sin_cos();
        (Matrix3::identity() + self.k * s + self.k2 * (1.0 - co), dc)
    }

    /// Target centre [m] and its velocity [m per facility second] at `tau`:
    /// `p_L - d(tau) s_F`, `-d'(tau) s_F`.
    #[inline]
    pub fn target_at(&self, tau: f64) -> (Vector3<f64>, Vector3<f64>) {
        if self.curves.on(Dof::Distance) {
            let [e, de, _] = self.curves.at(Dof::Distance, tau);
            (self.p_t - self.s_f * e, -self.s_f * de)
        } else {
            (self.p_t, Vector3::zeros())
        }
    }

    /// Robot 1's rail offset from its planned position [m] and speed [m/s] at `tau`.
    #[inline]
    pub fn rail_at(&self, tau: f64) -> (f64, f64) {
        if self.curves.on(Dof::Rail) {
            let [c, dc, _] = self.curves.at(Dof::Rail, tau);
            (c, dc)
        } else {
            (0.0, 0.0)
        }
    }

    /// The lamp distance of the target centre at `tau` [m], for the line's reference `d_ref`.
    pub fn distance_at(&self, d_ref: f64, tau: f64) -> f64 {
        d_ref + self.curves.at(Dof::Distance, tau)[0]
    }
}

/// Scene pose at sample k with the thesis' two-point scheme (what the explorer and the
/// constraints use; the GPU shader mirrors it).
pub fn scene_at(d: &LegData, lx: &LegX, k: usize, scale: f64, time_scale: f64) -> ScenePose {
    let (m, p, _) = d.stencil[k];
    let (at, before, after) = (lx.b(d.tau[k]), lx.b(d.tau[m]), lx.b(d.tau[p]));
    let b = StencilRotations {
        at: &at,
        before: &before,
        after: &after,
    };
    scene_at_with(
        d,
        lx,
        k,
        b,
        Scales {
            length: scale,
            time: time_scale,
        },
    )
}

/// The free rotations `B` at sample k and at its two stencil neighbours (`m` and `p` of
/// [`LegData::stencil`]).
#[derive(Debug, Clone, Copy)]
pub struct StencilRotations<'a> {
    pub at: &'a Matrix3<f64>,
    pub before: &'a Matrix3<f64>,
    pub after: &'a Matrix3<f64>,
}

/// The two scales of the mapping: `length` dL [facility m per mission m] and `time` [facility s
/// per mission s].
#[derive(Debug, Clone, Copy)]
pub struct Scales {
    pub length: f64,
    pub time: f64,
}

/// [`scene_at`] with the free rotations `B` at sample k and at its two stencil neighbours given
/// (callers that sweep a whole leg compute every `B_k` once).
pub fn scene_at_with(d: &LegData, lx: &LegX, k: usize, b: StencilRotations, s: Scales) -> ScenePose {
    let (bm, bp, b) = (*b.before, *b.after, *b.at);
    let (m, p, dt) = d.stencil[k];
    if lx.curves.on(Dof::Rotation) {
        // R = Rot(s_F, c) B_line A: the spatial angular velocity is c' s_F + Rot(s_F, c) W_line,
        // with W_line by the thesis scheme on B_line A (exact in the line) and c' exact.
        let (blm, blp) = (lx.b_line(d.tau[m]), lx.b_line(d.tau[p]));
        let (rc, dc) = lx.curve_rotation(d.tau[k]);
        let spin = lx.s_f * (dc * s.time);
        let w_of = |rel: &Matrix3<f64>| spin + rc * (log(&(blp * rel * blm.transpose())) / dt);
        let w = Spins {
            scene: w_of(&d.rel_scene[k]),
            camera: w_of(&d.rel_camera[k]),
            target: w_of(&d.rel_target[k]),
        };
        return assemble(d, lx, k, b, w, s);
    }
    let w_of = |rel: &Matrix3<f64>| log(&(bp * rel * bm.transpose())) / dt;
    let w = Spins {
        scene: w_of(&d.rel_scene[k]),
        camera: w_of(&d.rel_camera[k]),
        target: w_of(&d.rel_target[k]),
    };
    assemble(d, lx, k, b, w, s)
}

/// The camera's offset from the target centre at sample k [facility m]: `dL B_k A_k r_k`
/// (independent of x3, which moves the target centre alone).
#[inline]
pub fn camera_offset(d: &LegData, b: &Matrix3<f64>, k: usize, scale: f64) -> Vector3<f64> {
    (b * d.ar[k]) * scale
}

/// Spatial angular velocities at one sample, per unit of mission time: the scene's (`B A`), the
/// camera's and the target's.
struct Spins {
    scene: Vector3<f64>,
    camera: Vector3<f64>,
    target: Vector3<f64>,
}

fn assemble(d: &LegData, lx: &LegX, k: usize, b: Matrix3<f64>, w: Spins, s: Scales) -> ScenePose {
    let (scale, time_scale) = (s.length, s.time);
    let rr = b * d.ar[k];
    let (p_t, v_t) = lx.target_at(d.tau[k]);
    let (rail, rail_rate) = lx.rail_at(d.tau[k]);
    let mut v_camera = (b * d.av[k] + w.scene.cross(&rr)) * (scale / time_scale);
    if lx.curves.on(Dof::Distance) {
        v_camera += v_t;
    }
    ScenePose {
        r: b * d.a[k],
        camera: Pose::new(b * d.pc[k], p_t + camera_offset(d, &b, k, scale)),
        target: Pose::new(b * d.pt[k], p_t),
        v_camera,
        w_camera: w.camera / time_scale,
        w_target: w.target / time_scale,
        w_scene: w.scene,
        v_target: v_t,
        rail,
        rail_rate,
    }
}

/// Fornberg finite-difference weights for the first derivative at `z` from nodes `x`.
pub fn fornberg_first_derivative(z: f64, x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut c = vec![vec![0.0; 2]; n];
    let mut c1 = 1.0;
    let mut c4 = x[0] - z;
    c[0][0] = 1.0;
    for i in 1..n {
        let mn = i.min(1);
        let mut c2 = 1.0;
        let c5 = c4;
        c4 = x[i] - z;
        for j in 0..i {
            let c3 = x[i] - x[j];
            c2 *= c3;
            if j == i - 1 {
                for kk in (1..=mn).rev() {
                    c[i][kk] = c1 * (kk as f64 * c[i - 1][kk - 1] - c5 * c[i - 1][kk]) / c2;
                }
                c[i][0] = -c1 * c5 * c[i - 1][0] / c2;
            }
            for kk in (1..=mn).rev() {
                c[j][kk] = (c4 * c[j][kk] - kk as f64 * c[j][kk - 1]) / c3;
            }
            c[j][0] = c4 * c[j][0] / c3;
        }
        c1 = c2;
    }
    c.iter().map(|r| r[1]).collect()
}

/// Angular velocity of a rotation sequence at sample `k` (spatial, per unit of `t`) by Fornberg
/// weights of a `w`-point stencil on the logarithms `log(R_j R_k^T)` (shifted inwards near the
/// ends). The higher-order scheme uses five points; validation uses seven as its reference.
pub fn angular_velocity_stencil(rot: &[Matrix3<f64>], t: &[f64], k: usize, w: usize) -> Vector3<f64> {
    let n = rot.len();
    let w = w.min(n).max(2);
    let start = k.saturating_sub(w / 2).min(n - w);
    let nodes: Vec<f64> = (start..start + w).map(|j| t[j]).collect();
    let weights = fornberg_first_derivative(t[k], &nodes);
    let rk_t = rot[k].transpose();
    let mut acc = Vector3::zeros();
    for (i, j) in (start..start + w).enumerate() {
        if j != k {
            acc += log(&(rot[j] * rk_t)) * weights[i];
        }
    }
    acc
}

/// Facility poses and twists of every sample of a leg for one x.
pub fn scene(d: &LegData, fac: &Facility, x: [f64; 3], set: &MapSettings) -> Vec<ScenePose> {
    scene_of(d, fac, &LegX::new(fac, x), set)
}

/// [`scene`] for x with curves.
pub fn scene_of(d: &LegData, fac: &Facility, lx: &LegX, set: &MapSettings) -> Vec<ScenePose> {
    let lx = *lx;
    match set.scheme {
        DiffScheme::Thesis => (0..d.len())
            .map(|k| scene_at(d, &lx, k, set.scale, fac.time_scale))
            .collect(),
        DiffScheme::HigherOrder => {
            let bs: Vec<Matrix3<f64>> = d.tau.iter().map(|&tau| lx.b(tau)).collect();
            let rs: Vec<Matrix3<f64>> = (0..d.len()).map(|k| bs[k] * d.a[k]).collect();
            let cs: Vec<Matrix3<f64>> = (0..d.len()).map(|k| bs[k] * d.pc[k]).collect();
            let ts: Vec<Matrix3<f64>> = (0..d.len()).map(|k| bs[k] * d.pt[k]).collect();
            (0..d.len())
                .map(|k| {
                    let w = Spins {
                        scene: angular_velocity_stencil(&rs, &d.t, k, 5),
                        camera: angular_velocity_stencil(&cs, &d.t, k, 5),
                        target: angular_velocity_stencil(&ts, &d.t, k, 5),
                    };
                    let s = Scales {
                        length: set.scale,
                        time: fac.time_scale,
                    };
                    assemble(d, &lx, k, bs[k], w, s)
                })
                .collect()
        }
    }
}

/// Flange pose and twist of one robot in its `base_link`.
#[derive(Debug, Clone, Copy)]
pub struct FlangeTarget {
    pub pose: Pose,
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
}

/// Precomputed mount and base transforms.
#[derive(Debug, Clone, Copy)]
pub struct Mounts {
    pub base: [Pose; 2],
    pub base_inv: [Pose; 2],
    /// Camera C in robot 1's flange, and its inverse.
    pub camera_in_flange: Pose,
    pub flange_in_camera: Pose,
    /// Robot 2's flange in T for this leg's hemisphere and scale.
    pub flange_in_target: Pose,
    /// Unit rail axis in F (the rail robot's base moves along it).
    pub rail_axis: Vector3<f64>,
    /// The slot of the robot the rail carries (0: robot 1, the camera; 1: robot 2, the mockup).
    pub rail_slot: usize,
}

impl Mounts {
    /// Mounts for a facility (rail already resolved), a length scale and the leg's hemisphere.
    pub fn new(fac: &Facility, scale: f64, hemisphere: Hemisphere) -> Self {
        let base = Robot::BOTH.map(|r| fac.base_pose(r));
        Self {
            base,
            base_inv: [base[0].inverse(), base[1].inverse()],
            camera_in_flange: fac.camera_in_flange(),
            flange_in_camera: fac.camera_in_flange().inverse(),
            flange_in_target: fac.flange_in_target(hemisphere, scale),
            rail_axis: fac.rail_axis(),
            rail_slot: fac.rail_robot().index(),
        }
    }

    /// Flange targets of robot 1 (camera) and robot 2 (mockup), in their base frames; the rail
    /// robot's base at the scene's rail offset, moving with it (its flange velocity relative to
    /// the base loses the rail's).
    pub fn flange_targets(&self, s: &ScenePose) -> [FlangeTarget; 2] {
        // Robot 1: E1 = C * (C in E1)^-1.
        let e1 = s.camera.compose(&self.flange_in_camera);
        let v1 = s.v_camera + s.w_camera.cross(&(e1.p - s.camera.p));
        // Robot 2: E2 = T * (E2 in T); the target centre moves only on a distance curve.
        let e2 = s.target.compose(&self.flange_in_target);
        let mut v2 = s.w_target.cross(&(e2.p - s.target.p));
        if s.v_target != Vector3::zeros() {
            v2 += s.v_target;
        }
        let to_base = |i: usize, e: Pose, v: Vector3<f64>, w: Vector3<f64>| {
            if i == self.rail_slot && s.rail_moves() {
                let inv = self.base_at_rail(s.rail).inverse();
                FlangeTarget {
                    pose: inv.compose(&e),
                    v: inv.r * (v - self.rail_axis * s.rail_rate),
                    w: inv.r * w,
                }
            } else {
                FlangeTarget {
                    pose: self.base_inv[i].compose(&e),
                    v: self.base_inv[i].r * v,
                    w: self.base_inv[i].r * w,
                }
            }
        };
        [to_base(0, e1, v1, s.w_camera), to_base(1, e2, v2, s.w_target)]
    }

    /// The rail robot's base pose with the rail `offset` m from its planned position.
    #[inline]
    pub fn base_at_rail(&self, offset: f64) -> Pose {
        let b = &self.base[self.rail_slot];
        Pose::new(b.r, b.p + self.rail_axis * offset)
    }

    /// Both bases with the rail `offset` m from its planned position (the mounts' own bases,
    /// bit for bit, at offset 0).
    #[inline]
    pub fn bases_at_rail(&self, offset: f64) -> [Pose; 2] {
        let mut b = self.base;
        if offset != 0.0 {
            b[self.rail_slot] = self.base_at_rail(offset);
        }
        b
    }
}

/// Joint-space solution of one robot at one sample.
#[derive(Debug, Clone, Copy)]
pub struct RobotState {
    pub q: Joints,
    pub qd: Joints,
    pub frames: FkFrames,
    /// Distance from the shoulder point (for this q1) to the wrist centre the flange target asks
    /// for [m]; the reachability rows use it, so they stay meaningful where IK fails.
    pub reach: f64,
    pub failure: Option<IkFailure>,
}

impl RobotState {
    /// A state to be overwritten ([`robot_state_into`]): identity frames, zero joints.
    pub fn blank() -> Self {
        Self::new(FkFrames::identity(), [0.0; 6], [0.0; 6], &Vector3::zeros(), None)
    }

    /// State from joints and joint speeds; `reach` is measured from the shoulder point of `q` to
    /// the wrist centre `wc` (the one the flange target asks for, or FK's own).
    pub fn new(
        frames: FkFrames,
        q: Joints,
        qd: Joints,
        wc: &nalgebra::Vector3<f64>,
        failure: Option<IkFailure>,
    ) -> Self {
        // The shoulder point (joint 2 axis) is the origin of joint frame 2.
        let reach = (wc - frames.joints[1].p).norm();
        Self {
            q,
            qd,
            frames,
            reach,
            failure,
        }
    }
}

/// Solve one robot at one sample from its flange target (IK given, IVK and FK here).
pub fn robot_state(arm: &Arm, t: &FlangeTarget, q: Joints, failure: Option<IkFailure>) -> RobotState {
    let mut st = RobotState::blank();
    robot_state_into(arm, t, q, failure, &mut st);
    st
}

/// [`robot_state`] written into `st` (the walk's buffer: no copy of the frames per sample).
pub fn robot_state_into(arm: &Arm, t: &FlangeTarget, q: Joints, failure: Option<IkFailure>, st: &mut RobotState) {
    arm.fk_frames_into(&q, &mut st.frames);
    st.qd = arm.ivk_of(&st.frames, &t.v, &t.w);
    st.q = q;
    st.reach = (arm.wrist_centre_of(&t.pose) - st.frames.joints[1].p).norm();
    st.failure = failure;
}

/// [`payload_poses`] with robot 1's rail at `rail` [m] (a sample of a rail curve); exactly
/// [`payload_poses`] when `rail` is the facility's `rail.position`.
pub fn payload_poses_on_rail(
    fac: &Facility,
    scale: f64,
    hemisphere: Hemisphere,
    q1: &Joints,
    q2: &Joints,
    rail: f64,
) -> (Pose, Pose) {
    if rail == fac.rail.position {
        return payload_poses(fac, scale, hemisphere, q1, q2);
    }
    let mut f = fac.clone();
    f.rail.position = rail;
    payload_poses(&f, scale, hemisphere, q1, q2)
}

/// Digital twin: camera frame C and target frame T in F from the joints of both robots (FK of
/// robot 1 through the camera mount, FK of robot 2 through the plug), for a facility whose rail
/// position is already resolved, the leg's length scale and hemisphere.
/// Tests and one-off callers use it; the library goes through its leg model
/// ([`crate::leg::LegModel::payload_poses`], the model's arm and mounts).
pub fn payload_poses(fac: &Facility, scale: f64, hemisphere: Hemisphere, q1: &Joints, q2: &Joints) -> (Pose, Pose) {
    payload_poses_of(&fac.arm(), &Mounts::new(fac, scale, hemisphere), q1, q2)
}

/// [`payload_poses`] with the arm and the mounts given.
pub fn payload_poses_of(arm: &Arm, mounts: &Mounts, q1: &Joints, q2: &Joints) -> (Pose, Pose) {
    let e1 = mounts.base[0].compose(&arm.fk(q1));
    let e2 = mounts.base[1].compose(&arm.fk(q2));
    let camera = e1.compose(&mounts.camera_in_flange);
    let target = e2.compose(&mounts.flange_in_target.inverse());
    (camera, target)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fornberg_weights_central_five_point() {
        let w = fornberg_first_derivative(0.0, &[-2.0, -1.0, 0.0, 1.0, 2.0]);
        let expect = [1.0 / 12.0, -2.0 / 3.0, 0.0, 2.0 / 3.0, -1.0 / 12.0];
        for (a, b) in w.iter().zip(expect) {
            assert!((a - b).abs() < 1e-14, "{w:?}");
        }
    }
}
