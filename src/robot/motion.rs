//! A runnable piece: the mapped span with the motion a controller needs around it, and the
//! verdict of that motion.
//!
//! Axes (13, the order of every array here and of the exported messages): robot 1's rail
//! `r1_rail` [m], robot 1's joints 1–6, robot 2's joints 1–6 [rad]. Time: seconds from the start
//! of the run, kept as whole nanoseconds (the exported `time_from_start`), so the file and this
//! plan hold the same times.
//!
//! Parts, in order (docs/method.md §14): `approach` from park to the lead-in start (at rest at
//! both ends), `lead_in` from rest to the mapped state of sample 0, `mapped` (the samples as
//! mapped: positions, IVK velocities, accelerations by finite differences of the velocities),
//! `lead_out` from the last sample's state to rest, `return` to park.
//!
//! The rail is a coordinated axis like any joint (docs/method.md §13): in the mapped span its
//! position, speed and acceleration are the piece's rail curve at each sample
//! ([`MappedPiece::rail_state`]; constant at the piece's rail position, speed 0, when it has
//! none), so the lead-in and lead-out blend it from and to rest with the joints, under
//! `[motion] rail_max_speed`, `rail_max_acceleration` and `rail_max_jerk`; a run whose rail
//! curve or blends break those limits or leave `[0, travel]` is refused. At park the rail is at
//! the piece's rail position ([`park_axes`]): the approach and the return move it, with the
//! joints, to and from wherever the blends start and end.
//!
//! Polynomials, per axis, in the part's local time `s` in `[0, T]`:
//! - approach and return: the minimum-jerk rest-to-rest quintic
//!   `q = q0 + D (10 u^3 - 15 u^4 + 6 u^5)`, `u = s / T`; peaks `1.875 |D| / T` (speed),
//!   `5.7735 |D| / T^2` (acceleration), `60 |D| / T^3` (jerk); `T` is the smallest multiple of
//!   `point_step_s` (and at least `min_duration_s`) that keeps all three within the limits
//!   (speed: `approach_speed_percent` of the GP12 maximum).
//! - lead-in: rest (`v = a = 0`) at `s = 0` to `(q_m, v_m, a_m)` at `s = T`, start position free.
//!   The jerk-optimal curve (least integral of jerk^2) with a free end position has a zero fifth
//!   derivative (the natural boundary condition), so it is the quartic with
//!   `v(s) = c2 s^2 + c3 s^3`, `c2 = (3 v_m - a_m T) / T^2`, `c3 = (a_m T - 2 v_m) / T^3`; the
//!   lead-out is its mirror. Jerk is linear in `s` (peak at an end) and acceleration quadratic
//!   (peak at an end or the vertex), so the peaks are exact; `T` is the smallest multiple of
//!   `point_step_s` (at least `min_duration_s`) that keeps every axis within
//!   `[motion] max_acceleration`, `max_jerk`.
//!
//! The exported points of the polynomial parts are `point_step_s` apart with exact positions,
//! velocities and accelerations: a quintic Hermite segment through two such points (what
//! joint_trajectory_controller does when accelerations are given) reproduces a polynomial of
//! degree <= 5 exactly, so the controller follows these parts as planned.
//!
//! Verdict ([`check_part`]): at every `check_step_s` of a part (and its end) both robots' states
//! go through the one row definition ([`crate::constraints::Evaluator::rows`]) with the FK of
//! the commanded joints: the camera and the mockup where the mounts put them, robot 1's base
//! where the commanded rail puts it ([`rows_on_rail`]: the scene's rail offset from the
//! facility's `rail.position`, so its capsules and its camera move with it), reach from the FK
//! wrist centre, joint speeds from the polynomial (and the chord since the previous step).
//! Rows that apply to robot motion: joint angle, joint speed, reach, robot–robot, robot–cage,
//! robot–lamp. The no-shadow row is about the picture (the phase angle of a frame): outside the
//! mapped span no frame is taken and it does not apply. Frames and triggers lie only inside the
//! mapped span.

use crate::constraints::{names, Evaluator, Group, GROUP_NAMES, GROUP_RANGES, ROWS};
use crate::facility::MotionConfig;
pub use crate::interp::{mapped_accelerations, Poly};
use crate::kinematics::{Joints, GP12};
use crate::mapping::{RobotState, ScenePose};
use crate::products::MappedPiece;
use crate::robot::urdf::{JOINT_NAMES, RAIL_JOINT};
use nalgebra::{Matrix3, Vector3};

/// Axes of a run: the rail, robot 1's six joints, robot 2's six joints.
pub const AXES: usize = 13;

/// Names of the 13 axes (the URDF's joint names), in order.
pub fn axis_names() -> [&'static str; AXES] {
    let mut n = [RAIL_JOINT; AXES];
    n[1..7].copy_from_slice(&JOINT_NAMES[0]);
    n[7..13].copy_from_slice(&JOINT_NAMES[1]);
    n
}

/// Nanoseconds of a time [s] (rounded).
pub fn ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// Seconds of a time in nanoseconds.
pub fn secs(t_ns: i64) -> f64 {
    t_ns as f64 * 1e-9
}

/// The limits of the 13 axes: speed [rad/s, m/s], acceleration, jerk.
#[derive(Debug, Clone, Copy)]
pub struct AxisLimits {
    pub speed: [f64; AXES],
    pub acc: [f64; AXES],
    pub jerk: [f64; AXES],
}

impl AxisLimits {
    /// From `[motion]` and the GP12's maximum joint speeds (the URDF's).
    pub fn of(m: &MotionConfig) -> Self {
        let mut l = AxisLimits {
            speed: [m.rail_max_speed; AXES],
            acc: [m.rail_max_acceleration; AXES],
            jerk: [m.rail_max_jerk; AXES],
        };
        for r in 0..2 {
            for j in 0..6 {
                l.speed[1 + 6 * r + j] = GP12.joints[j].max_speed;
                l.acc[1 + 6 * r + j] = m.max_acceleration[j];
                l.jerk[1 + 6 * r + j] = m.max_jerk[j];
            }
        }
        l
    }
}

/// The parts of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PartKind {
    Approach,
    LeadIn,
    Mapped,
    LeadOut,
    Return,
}

impl PartKind {
    pub fn name(self) -> &'static str {
        match self {
            PartKind::Approach => "approach",
            PartKind::LeadIn => "lead_in",
            PartKind::Mapped => "mapped",
            PartKind::LeadOut => "lead_out",
            PartKind::Return => "return",
        }
    }
}

/// One part: its time span [ns from the run's start] and, for the polynomial parts, each axis'
/// polynomial in the part's local time.
#[derive(Debug, Clone)]
pub struct Part {
    pub kind: PartKind,
    pub t0_ns: i64,
    pub t1_ns: i64,
    pub polys: Option<[Poly; AXES]>,
}

/// One exported point.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPoint {
    pub t_ns: i64,
    pub pos: [f64; AXES],
    pub vel: [f64; AXES],
    pub acc: [f64; AXES],
    pub part: PartKind,
    /// The mapped sample, for points of the mapped span.
    pub sample: Option<usize>,
}

/// A camera trigger: frame `frame` at mapped sample `sample`, at `t_ns` from the run's start.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Trigger {
    pub frame: usize,
    pub sample: usize,
    pub t_ns: i64,
    /// The frame's exposure factor `(d_k / d_ref)^2` ([`MappedPiece::exposure`]) when the
    /// target's distance from the lamp follows a curve; `None` when it is constant (every frame
    /// at the reference exposure).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exposure: Option<f64>,
}

/// A runnable piece: the points of every part, the parts, the triggers.
#[derive(Debug, Clone)]
pub struct Run {
    pub leg: String,
    pub points: Vec<RunPoint>,
    pub parts: Vec<Part>,
    pub triggers: Vec<Trigger>,
    /// Largest |exported time - mapped time| over the mapped samples (nanosecond rounding) [s].
    pub time_rounding_s: f64,
}

/// Why a run cannot be planned (numerical outcomes: the numbers are in the message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("leg {leg}: {message}")]
    Infeasible { leg: String, message: String },
}

/// The smallest multiple of `step` (at least `t_min`) for which `ok` holds, scanning up to
/// `t_max`.
fn shortest(step: f64, t_min: f64, t_max: f64, ok: impl Fn(f64) -> bool) -> Option<f64> {
    let step_ns = ns(step).max(1);
    let mut k = (ns(t_min) + step_ns - 1) / step_ns;
    k = k.max(1);
    loop {
        let t = secs(k * step_ns);
        if t > t_max {
            return None;
        }
        if ok(t) {
            return Some(t);
        }
        k += 1;
    }
}

/// Longest blend or approach searched [s].
pub const MAX_PART_S: f64 = 3600.0;

/// How far the rail may lie outside `[0, travel]` before a run is refused [m] (rounding).
pub const RAIL_TOL: f64 = 1e-9;

/// The rest-to-rest move of all axes from `a` to `b` within the limits (approach speed).
fn rest_move(a: &[f64; AXES], b: &[f64; AXES], m: &MotionConfig, lim: &AxisLimits) -> [Poly; AXES] {
    let f = m.approach_speed_percent / 100.0;
    let mut t: f64 = m.min_duration_s;
    for i in 0..AXES {
        let d = (b[i] - a[i]).abs();
        t = t
            .max(1.875 * d / (f * lim.speed[i]))
            .max((5.773_502_691_896_258 * d / lim.acc[i]).sqrt())
            .max((60.0 * d / lim.jerk[i]).cbrt());
    }
    let step = ns(m.point_step_s).max(1);
    let t = secs((ns(t) + step - 1) / step * step);
    std::array::from_fn(|i| Poly::rest_to_rest(a[i], b[i], t))
}

/// Whether a blend of duration `t` keeps every axis within its acceleration and jerk limits,
/// and the rail within its speed limit too (the joints' speeds are rows of the verdict; the
/// rail's is not).
fn within(polys: &[Poly; AXES], lim: &AxisLimits) -> bool {
    polys.iter().enumerate().all(|(i, p)| {
        let [v, a, j] = p.peaks();
        a <= lim.acc[i] && j <= lim.jerk[i] && (i != 0 || v <= lim.speed[0])
    })
}

/// Least and largest position of a polynomial over `[0, dur]`: its ends and every turning
/// point (a sign change of the velocity on a 256-interval grid, bisected to rounding).
pub fn position_range(p: &Poly) -> [f64; 2] {
    let mut r = [f64::INFINITY, f64::NEG_INFINITY];
    let mut take = |s: f64| {
        let q = p.eval(s)[0];
        r[0] = r[0].min(q);
        r[1] = r[1].max(q);
    };
    take(0.0);
    take(p.dur);
    let n = 256;
    let at = |i: usize| p.dur * i as f64 / n as f64;
    for i in 0..n {
        let (mut a, mut b) = (at(i), at(i + 1));
        let (va, vb) = (p.eval(a)[1], p.eval(b)[1]);
        take(b);
        if va == 0.0 || va.signum() == vb.signum() {
            continue;
        }
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if p.eval(m)[1].signum() == va.signum() {
                a = m;
            } else {
                b = m;
            }
        }
        take(0.5 * (a + b));
    }
    r
}

/// The state of the 13 axes at mapped sample `k`: positions, velocities, accelerations. The
/// rail's from [`MappedPiece::rail_state`] (its curve, or `[rail, 0, 0]` when it stands).
pub fn mapped_state(p: &MappedPiece, acc: &[[Joints; 2]], k: usize) -> [[f64; AXES]; 3] {
    let mut s = [[0.0; AXES]; 3];
    let [rail, rail_v, rail_a] = p.rail_state(k);
    s[0][0] = rail;
    s[1][0] = rail_v;
    s[2][0] = rail_a;
    for r in 0..2 {
        for j in 0..6 {
            s[0][1 + 6 * r + j] = p.q[r][k][j];
            s[1][1 + 6 * r + j] = p.dq[r][k][j];
            s[2][1 + 6 * r + j] = acc[k][r][j];
        }
    }
    s
}

/// The park state of the 13 axes (the rail at the piece's position: between pieces it moves
/// only at park; a piece whose rail follows a curve leaves park and comes back to it there).
pub fn park_axes(park: [Joints; 2], rail: f64) -> [f64; AXES] {
    let mut a = [0.0; AXES];
    a[0] = rail;
    a[1..7].copy_from_slice(&park[0]);
    a[7..13].copy_from_slice(&park[1]);
    a
}

/// Plan the run of a mapped piece with a camera trigger every `every` samples (0, K, 2K, ...),
/// from and back to the facility's park (`[motion] park_r1, park_r2`).
pub fn plan_run(p: &MappedPiece, every: usize) -> Result<Run, MotionError> {
    let m = &p.facility.motion;
    plan_run_parked(p, every, [m.park_r1, m.park_r2])
}

/// [`plan_run`] from and back to the park `park` (robot 1's joints, robot 2's) [rad].
pub fn plan_run_parked(p: &MappedPiece, every: usize, park: [Joints; 2]) -> Result<Run, MotionError> {
    let m = &p.facility.motion;
    let lim = AxisLimits::of(m);
    let bad = |message: String| MotionError::Infeasible {
        leg: p.leg.clone(),
        message,
    };
    let n = p.len();
    if n < 2 || every == 0 {
        return Err(bad(format!("{n} samples, every {every}: nothing to run")));
    }
    let a1 = mapped_accelerations(&p.t_facility, &p.dq[0]);
    let a2 = mapped_accelerations(&p.t_facility, &p.dq[1]);
    let acc: Vec<[Joints; 2]> = a1.into_iter().zip(a2).map(|(a, b)| [a, b]).collect();
    let first = mapped_state(p, &acc, 0);
    let last = mapped_state(p, &acc, n - 1);
    for (what, s) in [("first", &first), ("last", &last)] {
        for (i, (a, l)) in s[2].iter().zip(&lim.acc).enumerate() {
            if a.abs() > *l {
                return Err(bad(format!(
                    "the {what} mapped sample's {} acceleration {a:.4} exceeds the limit {l:.4}",
                    axis_names()[i],
                )));
            }
        }
    }
    let travel = p.facility.rail.travel;
    if p.rail_moves() {
        // The rail is a coordinated axis: its curve must keep the rail's own limits (the
        // mapping's leg rows hold them too) at every mapped sample.
        for k in 0..n {
            let [x, v, a] = p.rail_state(k);
            let why = if !(-RAIL_TOL..=travel + RAIL_TOL).contains(&x) {
                Some(format!("position {x:.4} m outside the travel [0, {travel}] m"))
            } else if v.abs() > lim.speed[0] * (1.0 + 1e-9) {
                Some(format!("speed {v:.4} m/s exceeds the limit {:.4}", lim.speed[0]))
            } else if a.abs() > lim.acc[0] * (1.0 + 1e-9) {
                Some(format!("acceleration {a:.4} m/s^2 exceeds the limit {:.4}", lim.acc[0]))
            } else {
                None
            };
            if let Some(why) = why {
                return Err(bad(format!("mapped sample {k}: the rail's {why}")));
            }
        }
    }
    let blend = |s: &[[f64; AXES]; 3], out: bool| -> Result<[Poly; AXES], MotionError> {
        let make = |t: f64| -> [Poly; AXES] {
            std::array::from_fn(|i| {
                if out {
                    Poly::lead_out(s[0][i], s[1][i], s[2][i], t)
                } else {
                    Poly::lead_in(s[0][i], s[1][i], s[2][i], t)
                }
            })
        };
        let t = shortest(m.point_step_s, m.min_duration_s, MAX_PART_S, |t| within(&make(t), &lim))
            .ok_or_else(|| bad(format!("no lead-in/lead-out within {MAX_PART_S} s keeps the limits")))?;
        Ok(make(t))
    };
    let lead_in = blend(&first, false)?;
    let lead_out = blend(&last, true)?;
    if p.rail_moves() {
        // The blends carry the rail from rest to its mapped speed and back: within the travel.
        // (The approach and return are rest-to-rest moves between those ends and park.)
        for (what, poly) in [("lead-in", &lead_in[0]), ("lead-out", &lead_out[0])] {
            let [lo, hi] = position_range(poly);
            if lo < -RAIL_TOL || hi > travel + RAIL_TOL {
                return Err(bad(format!(
                    "the {what} moves the rail over [{lo:.4}, {hi:.4}] m, outside the travel [0, {travel}] m"
                )));
            }
        }
    }
    let park = park_axes(park, p.rail);
    let start: [f64; AXES] = std::array::from_fn(|i| lead_in[i].eval(0.0)[0]);
    let end: [f64; AXES] = std::array::from_fn(|i| lead_out[i].eval(lead_out[i].dur)[0]);
    let approach = rest_move(&park, &start, m, &lim);
    let back = rest_move(&end, &park, m, &lim);

    let mut run = Run {
        leg: p.leg.clone(),
        points: Vec::new(),
        parts: Vec::new(),
        triggers: Vec::new(),
        time_rounding_s: 0.0,
    };
    let step = ns(m.point_step_s).max(1);
    let mut t_ns = 0i64;
    // `end`: the exact positions of the part's last point (a rest-to-rest move's target, which
    // its polynomial reaches only to rounding).
    let poly_part = |run: &mut Run,
                     kind: PartKind,
                     polys: [Poly; AXES],
                     t_ns: &mut i64,
                     skip_first: bool,
                     end: Option<[f64; AXES]>| {
        let dur = ns(polys[0].dur);
        let k_n = dur / step;
        for k in 0..=k_n {
            if k == 0 && skip_first {
                continue;
            }
            let s = secs(k * step);
            let e: [[f64; 4]; AXES] = std::array::from_fn(|i| polys[i].eval(s));
            run.points.push(RunPoint {
                t_ns: *t_ns + k * step,
                pos: match end {
                    Some(q) if k == k_n => q,
                    _ => std::array::from_fn(|i| e[i][0]),
                },
                vel: std::array::from_fn(|i| {
                    if k == 0 || k == k_n {
                        rest_or(e[i][1], kind, k == 0)
                    } else {
                        e[i][1]
                    }
                }),
                acc: std::array::from_fn(|i| {
                    if k == 0 || k == k_n {
                        rest_or(e[i][2], kind, k == 0)
                    } else {
                        e[i][2]
                    }
                }),
                part: kind,
                sample: None,
            });
        }
        run.parts.push(Part {
            kind,
            t0_ns: *t_ns,
            t1_ns: *t_ns + dur,
            polys: Some(polys),
        });
        *t_ns += dur;
    };
    poly_part(&mut run, PartKind::Approach, approach, &mut t_ns, false, Some(start));
    poly_part(&mut run, PartKind::LeadIn, lead_in, &mut t_ns, true, None);
    // The lead-in's last point is the mapped sample 0: replace it with the sample itself.
    run.points.pop();
    let t_map0 = t_ns;
    for k in 0..n {
        let tk = p.time_from_start(k);
        let t = t_map0 + ns(tk);
        run.time_rounding_s = run.time_rounding_s.max((secs(ns(tk)) - tk).abs());
        let s = mapped_state(p, &acc, k);
        run.points.push(RunPoint {
            t_ns: t,
            pos: s[0],
            vel: s[1],
            acc: s[2],
            part: PartKind::Mapped,
            sample: Some(k),
        });
        if k % every == 0 {
            run.triggers.push(Trigger {
                frame: run.triggers.len(),
                sample: k,
                t_ns: t,
                exposure: p.distance_moves().then(|| p.exposure(k)),
            });
        }
    }
    let t_map1 = t_map0 + ns(p.time_from_start(n - 1));
    run.parts.push(Part {
        kind: PartKind::Mapped,
        t0_ns: t_map0,
        t1_ns: t_map1,
        polys: None,
    });
    t_ns = t_map1;
    poly_part(&mut run, PartKind::LeadOut, lead_out, &mut t_ns, true, Some(end));
    poly_part(&mut run, PartKind::Return, back, &mut t_ns, true, Some(park));
    Ok(run)
}

/// At a part's rest end the velocity and acceleration are written as exact zeros (the
/// polynomial gives them to rounding).
fn rest_or(v: f64, kind: PartKind, at_start: bool) -> f64 {
    let rest = match kind {
        PartKind::Approach | PartKind::Return => true,
        PartKind::LeadIn => at_start,
        PartKind::LeadOut => !at_start,
        PartKind::Mapped => false,
    };
    if rest {
        0.0
    } else {
        v
    }
}

impl Run {
    /// The part `kind`.
    pub fn part(&self, kind: PartKind) -> &Part {
        self.parts
            .iter()
            .find(|p| p.kind == kind)
            .expect("every run has every part")
    }

    /// Duration of the whole run [s].
    pub fn duration_s(&self) -> f64 {
        secs(self.points.last().map(|p| p.t_ns).unwrap_or(0))
    }
}

/// Both robots' joints and joint speeds from the 13 axes.
pub fn split(pos: &[f64; AXES], vel: &[f64; AXES]) -> ([Joints; 2], [Joints; 2]) {
    let q = [std::array::from_fn(|j| pos[1 + j]), std::array::from_fn(|j| pos[7 + j])];
    let qd = [std::array::from_fn(|j| vel[1 + j]), std::array::from_fn(|j| vel[7 + j])];
    (q, qd)
}

/// The 161 rows at commanded joints `q` and joint speeds `qd` (the chord speed since the
/// previous check step, when given), with the camera and the mockup where FK and the mounts put
/// them and robot 1's base at the facility's `rail.position`; returns the rows and the phase
/// angle [rad] of that geometry (camera seen from the target against the lamp axis), which the
/// no-shadow row holds. [`rows_on_rail`] with the rail standing there.
pub fn rows_at(ev: &Evaluator, q: &[Joints; 2], qd: &[Joints; 2], chord: Option<&[Joints; 2]>) -> ([f64; ROWS], f64) {
    rows_on_rail(ev, ev.fac.rail.position, 0.0, q, qd, chord)
}

/// Robot 1's base pose with the rail commanded at `rail_pos` [m]: the mounts' base when that is
/// the facility's `rail.position`, else shifted along the rail axis
/// ([`crate::mapping::Mounts::base_at_rail`]).
pub fn base_on_rail(ev: &Evaluator, rail_pos: f64) -> crate::rotation::Pose {
    let offset = rail_pos - ev.fac.rail.position;
    if offset != 0.0 {
        ev.mounts.base_at_rail(offset)
    } else {
        ev.mounts.base[0]
    }
}

/// The camera C and the target T in F from both robots' joints, robot 1's base where the rail
/// at `rail_pos` [m] puts it (the digital twin of [`crate::mapping::payload_poses`], which it is
/// exactly when the rail stands at the facility's `rail.position`).
pub fn payload_on_rail(
    ev: &Evaluator,
    rail_pos: f64,
    q: &[Joints; 2],
) -> (crate::rotation::Pose, crate::rotation::Pose) {
    let e1 = base_on_rail(ev, rail_pos).compose(&ev.arm.fk(&q[0]));
    let e2 = ev.mounts.base[1].compose(&ev.arm.fk(&q[1]));
    (
        e1.compose(&ev.mounts.camera_in_flange),
        e2.compose(&ev.mounts.flange_in_target.inverse()),
    )
}

/// [`rows_at`] with robot 1's rail commanded at `rail_pos` [m] moving at `rail_rate` [m/s]: the
/// scene's `rail` is the offset from the facility's `rail.position`, so robot 1's capsules, its
/// camera (FK through the shifted base) and the phase angle are where the rail puts them.
pub fn rows_on_rail(
    ev: &Evaluator,
    rail_pos: f64,
    rail_rate: f64,
    q: &[Joints; 2],
    qd: &[Joints; 2],
    chord: Option<&[Joints; 2]>,
) -> ([f64; ROWS], f64) {
    let arm = &ev.arm;
    let st: [RobotState; 2] = std::array::from_fn(|r| {
        let f = arm.fk_frames(&q[r]);
        let wc = f.wrist_centre();
        RobotState::new(f, q[r], qd[r], &wc, None)
    });
    let e1 = base_on_rail(ev, rail_pos).compose(&st[0].frames.flange);
    let e2 = ev.mounts.base[1].compose(&st[1].frames.flange);
    let camera = e1.compose(&ev.mounts.camera_in_flange);
    let target = e2.compose(&ev.mounts.flange_in_target.inverse());
    let rel = camera.p - target.p;
    let phase = rel.angle(&ev.fac.lamp_axis());
    let scene = ScenePose {
        r: Matrix3::identity(),
        camera,
        target,
        v_camera: Vector3::zeros(),
        w_camera: Vector3::zeros(),
        w_target: Vector3::zeros(),
        w_scene: Vector3::zeros(),
        v_target: Vector3::zeros(),
        rail: rail_pos - ev.fac.rail.position,
        rail_rate,
    };
    let mut g = [0.0; ROWS];
    ev.rows(&scene, &st, phase, chord, &mut g);
    (g, phase)
}

/// The worst row of one constraint group over a span.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GroupWorst {
    pub group: &'static str,
    /// Largest row value (<= 0: satisfied) [the group's unit].
    pub value: f64,
    pub row: String,
    /// Where [s from the run's start].
    pub t: f64,
}

/// The verdict of one span of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SpanCheck {
    pub part: PartKind,
    pub t0: f64,
    pub t1: f64,
    pub steps: usize,
    /// The worst row of every group that applies (the no-shadow group only in the mapped span).
    pub groups: Vec<GroupWorst>,
    /// The first violated row in time (`None`: every applicable row holds at every step).
    pub first_violation: Option<GroupWorst>,
}

impl SpanCheck {
    pub fn passed(&self) -> bool {
        self.first_violation.is_none()
    }
}

/// Accumulates the per-group worst and the first violation over the steps of a span.
#[derive(Debug, Clone)]
pub struct SpanAccumulator {
    part: PartKind,
    with_phase: bool,
    worst: Vec<Option<(f64, usize, f64)>>,
    first: Option<(f64, usize, f64)>,
    steps: usize,
    t0: f64,
    t1: f64,
}

impl SpanAccumulator {
    /// For a span of `part`; `with_phase`: the no-shadow row applies (mapped span only).
    pub fn new(part: PartKind, with_phase: bool) -> Self {
        Self {
            part,
            with_phase,
            worst: vec![None; GROUP_NAMES.len()],
            first: None,
            steps: 0,
            t0: f64::INFINITY,
            t1: f64::NEG_INFINITY,
        }
    }

    /// The rows `g` at time `t` [s].
    pub fn put(&mut self, t: f64, g: &[f64; ROWS]) {
        self.steps += 1;
        self.t0 = self.t0.min(t);
        self.t1 = self.t1.max(t);
        for (gi, (a, b)) in GROUP_RANGES.iter().enumerate() {
            if gi == Group::NoShadow.index() && !self.with_phase {
                continue;
            }
            for (r, v) in g.iter().enumerate().take(*b).skip(*a) {
                let v = crate::constraints::sanitize(*v);
                if self.worst[gi].is_none_or(|w| v > w.0) {
                    self.worst[gi] = Some((v, r, t));
                }
                if v > 0.0 && self.first.is_none() {
                    self.first = Some((v, r, t));
                }
            }
        }
    }

    pub fn finish(self) -> SpanCheck {
        let n = names();
        let gw = |gi: usize, (v, r, t): (f64, usize, f64)| GroupWorst {
            group: GROUP_NAMES[gi],
            value: v,
            row: n[r].clone(),
            t,
        };
        SpanCheck {
            part: self.part,
            t0: self.t0,
            t1: self.t1,
            steps: self.steps,
            groups: self
                .worst
                .iter()
                .enumerate()
                .filter_map(|(gi, w)| w.map(|w| gw(gi, w)))
                .collect(),
            first_violation: self
                .first
                .map(|(v, r, t)| gw(crate::constraints::group_of(r), (v, r, t))),
        }
    }
}

/// The verdict of a polynomial part at every `step` seconds and at its end.
pub fn check_part(ev: &Evaluator, part: &Part, step: f64) -> SpanCheck {
    let polys = part.polys.as_ref().expect("a polynomial part");
    let mut acc = SpanAccumulator::new(part.kind, false);
    let dur = polys[0].dur;
    // Every `step` from 0, and the end (a grid time within 1 ns of the end is the end).
    let mut at: Vec<f64> = (0..).map(|k| k as f64 * step).take_while(|s| *s < dur - 1e-9).collect();
    at.push(dur);
    let mut prev: Option<([Joints; 2], f64)> = None;
    for s in at {
        let e: [[f64; 4]; AXES] = std::array::from_fn(|i| polys[i].eval(s));
        let pos = e.map(|x| x[0]);
        let vel = e.map(|x| x[1]);
        let (q, qd) = split(&pos, &vel);
        let chord = prev.map(|(qp, sp)| {
            let h = s - sp;
            [0, 1].map(|r| std::array::from_fn(|j| (q[r][j] - qp[r][j]) / h))
        });
        // Robot 1's base where the commanded rail puts it at this step.
        let (g, _) = rows_on_rail(ev, pos[0], vel[0], &q, &qd, chord.as_ref());
        acc.put(secs(part.t0_ns) + s, &g);
        prev = Some((q, s));
    }
    acc.finish()
}

/// Both robots at rest at `q` with robot 1's rail at every `step` m from `a` to `b` (both ends
/// included): `f(rail position, rows)` per position. One evaluator ([`rows_on_rail`] moves robot
/// 1's base along the rail); joint speeds are zero.
fn at_rest_along_rail(
    ev: &Evaluator,
    q: &[Joints; 2],
    a: f64,
    b: f64,
    step: f64,
    mut f: impl FnMut(f64, &[f64; ROWS]),
) {
    let n = ((b - a).abs() / step).ceil().max(1.0) as usize;
    for k in 0..=n {
        let s = a + (b - a) * k as f64 / n as f64;
        let (g, _) = rows_on_rail(ev, s, 0.0, q, &[[0.0; 6]; 2], None);
        f(s, &g);
    }
}

/// The verdict of the park pose while the rail moves from `a` to `b` [m] (both robots at
/// park; `step` m apart, both ends included). Joint speeds are zero; the rail is not a row.
pub fn check_rail_move(
    fac: &crate::facility::Facility,
    scale: f64,
    hemisphere: crate::roles::Hemisphere,
    a: f64,
    b: f64,
    step: f64,
) -> SpanCheck {
    let m = &fac.motion;
    let mut acc = SpanAccumulator::new(PartKind::Approach, false);
    let ev = Evaluator::new(fac, scale, hemisphere);
    // The "time" of a rail-move check is the rail position [m].
    at_rest_along_rail(&ev, &[m.park_r1, m.park_r2], a, b, step, |s, g| acc.put(s, g));
    acc.finish()
}

/// How far inside every row a park pose chosen by [`choose_park`] keeps both robots (the
/// default park's own margin in the default facility: the unit test below) [m or rad].
pub const PARK_MARGIN: f64 = 0.05;

/// Step of the park scan over joints L, U and B [rad], its half-width about the configured park
/// [rad], and how many poses that keep the margin (nearest first) have their runs' approach and
/// return checked.
const PARK_SCAN_STEP: f64 = 0.1;
const PARK_SCAN_HALF: f64 = 1.0;
const PARK_SHORTLIST: usize = 48;

/// The park pose an export uses, with its verdict over every piece's setup (lamp pose, mockup
/// scale and hemisphere) and the whole rail travel.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ParkChoice {
    pub park_r1: Joints,
    pub park_r2: Joints,
    /// The worst row at park over the setups and the travel (<= 0: it holds; > 0: the runs
    /// from it are refused).
    pub worst_row: String,
    pub worst_value: f64,
    /// Set where the built-in default park (`[motion]` not set in the facility file) violates
    /// a row for these setups and a scanned park replaced it: the default's row and value.
    pub replaced: Option<String>,
    /// Where the facility file's own park violates a row: a scanned park that holds, which the
    /// export does not use (the lab's park is never replaced) but suggests.
    pub suggested: Option<[Joints; 2]>,
    /// For a scanned park (used or suggested): of how many pieces the approach from it and the
    /// return to it hold (pieces, of which held), the count the choice maximised.
    pub approaches_hold: Option<[usize; 2]>,
}

/// The worst row (name index, value) of both robots at rest at `q` over `evs` and the rail at
/// every 0.1 m of its travel (both ends included). The no-shadow row is about a frame and does
/// not apply at park.
fn park_worst(evs: &[Evaluator], q: &[Joints; 2]) -> (usize, f64) {
    let end = GROUP_RANGES[Group::NoShadow.index()].0;
    let mut worst = (0, f64::NEG_INFINITY);
    for ev in evs {
        at_rest_along_rail(ev, q, 0.0, ev.fac.rail.travel, 0.1, |_, g| {
            for (i, v) in g[..end].iter().enumerate() {
                let v = crate::constraints::sanitize(*v);
                if v > worst.1 {
                    worst = (i, v);
                }
            }
        });
    }
    worst
}

/// How many of `pieces` (each with its evaluator) have an approach from park `q` and a return
/// to it that pass the verdict (a piece whose run cannot be planned counts as failing).
fn approaches_holding(pieces: &[(&MappedPiece, Evaluator)], q: &[Joints; 2]) -> usize {
    pieces
        .iter()
        .filter(|(p, ev)| {
            let step = p.facility.motion.check_step_s;
            plan_run_parked(p, 1, *q).is_ok_and(|run| {
                run.parts
                    .iter()
                    .filter(|pt| matches!(pt.kind, PartKind::Approach | PartKind::Return) && pt.polys.is_some())
                    .all(|pt| check_part(ev, pt, step).passed())
            })
        })
        .count()
}

/// The park pose for the pieces of a map (the export passes all of them, exported or not, so
/// that every export of one map parks alike): the facility's (`[motion] park_r1, park_r2` of the
/// first piece) where it holds at every piece's setup over the whole rail travel. Where it does
/// not, [`scan_park`] looks for one that does; the scanned pose replaces the built-in default
/// park (an assumption, [`crate::facility::motion::PARK`] for both arms), so that a large
/// mockup (Bennu at 1/669) is not parked in the floor, and is only suggested for a park the
/// facility file sets (the lab's own; its runs are refused, as the verdict says). `None` only
/// without pieces.
pub fn choose_park(pieces: &[MappedPiece]) -> Option<ParkChoice> {
    let first = pieces.first()?;
    let m = &first.facility.motion;
    // One evaluator per distinct setup; the rail is scanned over its travel, so the pieces'
    // own rail positions do not tell setups apart.
    let mut seen: Vec<(crate::facility::Facility, f64, crate::roles::Hemisphere)> = Vec::new();
    for p in pieces {
        let mut f = p.facility.clone();
        f.rail.position = 0.0;
        let key = (f, p.scale, p.hemisphere);
        if !seen.contains(&key) {
            seen.push(key);
        }
    }
    let evs: Vec<Evaluator> = seen.iter().map(|(f, s, h)| Evaluator::new(f, *s, *h)).collect();
    let n = names();
    let configured = [m.park_r1, m.park_r2];
    let (i, v) = park_worst(&evs, &configured);
    let mut c = ParkChoice {
        park_r1: configured[0],
        park_r2: configured[1],
        worst_row: n[i].clone(),
        worst_value: v,
        replaced: None,
        suggested: None,
        approaches_hold: None,
    };
    if v <= 0.0 {
        return Some(c);
    }
    let Some((q, (j, w), held)) = scan_park(pieces, &evs, configured) else {
        return Some(c);
    };
    c.approaches_hold = held;
    if configured == [crate::facility::motion::PARK; 2] {
        c.replaced = Some(format!(
            "the default park ([motion] park_r1, park_r2 not set) violates {} = {} for these setups",
            n[i],
            crate::constraints::value_text(v)
        ));
        c.park_r1 = q[0];
        c.park_r2 = q[1];
        c.worst_row = n[j].clone();
        c.worst_value = w;
    } else {
        c.suggested = Some(q);
    }
    Some(c)
}

/// [`choose_park`] over `pieces` (every piece of a map), and where the chosen park replaced
/// the default one, that park set in every piece's `[motion]`: what the robot export and the
/// replay page plan their runs from.
pub fn apply_park(pieces: &mut [MappedPiece]) -> Option<ParkChoice> {
    let park = choose_park(pieces);
    if let Some(c) = park.as_ref().filter(|c| c.replaced.is_some()) {
        for p in pieces.iter_mut() {
            p.facility.motion.park_r1 = c.park_r1;
            p.facility.motion.park_r2 = c.park_r2;
        }
    }
    park
}

/// A scanned park: both arms' joints, its worst row (name index, value) and, where the approach
/// and return were checked, (pieces, of which held).
type ScannedPark = ([Joints; 2], (usize, f64), Option<[usize; 2]>);

/// A park that holds where `configured` does not: a scan of joints L, U and B of one arm
/// (robot 2 first, then robot 1; `PARK_SCAN_STEP` apart within `PARK_SCAN_HALF` of the
/// configured values) takes the nearest `PARK_SHORTLIST` poses (in the largest joint change)
/// that keep [`PARK_MARGIN`] inside every row over `evs`, and of those the one from which the
/// most pieces' approach and return pass the verdict (ties: the nearest; the count is returned
/// with it). Where no scanned pose keeps the margin, the one with the largest margin that holds
/// at all. The scan's order is fixed, so the choice is deterministic.
fn scan_park(pieces: &[MappedPiece], evs: &[Evaluator], configured: [Joints; 2]) -> Option<ScannedPark> {
    use rayon::prelude::*;
    let k = (PARK_SCAN_HALF / PARK_SCAN_STEP).round() as i32;
    let mut offsets: Vec<[i32; 3]> = Vec::new();
    for a in -k..=k {
        for b in -k..=k {
            for c in -k..=k {
                offsets.push([a, b, c]);
            }
        }
    }
    let ring_of = |o: &[i32; 3]| o.iter().map(|x| x.unsigned_abs()).max().unwrap_or(0);
    // Nearest first (the largest joint change, then the sum of changes).
    offsets.sort_by_key(|o| (ring_of(o), o.iter().map(|x| x.abs()).sum::<i32>()));
    let mut shortlist: Vec<([Joints; 2], (usize, f64))> = Vec::new();
    let mut best: Option<([Joints; 2], (usize, f64))> = None;
    'arms: for arm in [1usize, 0] {
        for ring in 1..=k.unsigned_abs() {
            let poses: Vec<[Joints; 2]> = offsets
                .iter()
                .filter(|o| ring_of(o) == ring)
                .map(|o| {
                    let mut q = configured;
                    for (j, d) in [1usize, 2, 4].into_iter().zip(o) {
                        // Rounded to 1e-6 rad, so that the pose prints as the scan's values.
                        q[arm][j] = ((q[arm][j] + *d as f64 * PARK_SCAN_STEP) * 1e6).round() / 1e6;
                    }
                    q
                })
                .collect();
            let worst: Vec<(usize, f64)> = poses.par_iter().map(|q| park_worst(evs, q)).collect();
            for (q, w) in poses.into_iter().zip(worst) {
                if best.is_none_or(|(_, (_, b))| w.1 < b) {
                    best = Some((q, w));
                }
                if w.1 <= -PARK_MARGIN {
                    shortlist.push((q, w));
                }
            }
            if shortlist.len() >= PARK_SHORTLIST {
                break 'arms;
            }
        }
        if !shortlist.is_empty() {
            break;
        }
    }
    shortlist.truncate(PARK_SHORTLIST);
    if shortlist.is_empty() {
        return best.filter(|(_, (_, w))| *w <= 0.0).map(|(q, w)| (q, w, None));
    }
    let runs: Vec<(&MappedPiece, Evaluator)> = pieces
        .iter()
        .map(|p| (p, Evaluator::new(&p.facility, p.scale, p.hemisphere)))
        .collect();
    let held: Vec<usize> = shortlist
        .par_iter()
        .map(|(q, _)| approaches_holding(&runs, q))
        .collect();
    // The most pieces held; the first (nearest) among equals.
    let (j, h) = held
        .iter()
        .enumerate()
        .fold((0, 0), |acc, (j, h)| if *h > acc.1 { (j, *h) } else { acc });
    let (q, w) = shortlist[j];
    Some((q, w, Some([pieces.len(), h])))
}

/// Duration of a rest-to-rest rail move of `d` metres within `[motion]`'s rail limits [s].
pub fn rail_move_duration(m: &MotionConfig, d: f64) -> f64 {
    let d = d.abs();
    m.min_duration_s
        .max(1.875 * d / m.rail_max_speed)
        .max((5.773_502_691_896_258 * d / m.rail_max_acceleration).sqrt())
        .max((60.0 * d / m.rail_max_jerk).cbrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blends_meet_rest_and_the_mapped_state() {
        let (q, v, a, t) = (0.7, 0.042, -0.003, 2.5);
        let li = Poly::lead_in(q, v, a, t);
        let [q0, v0, a0, _] = li.eval(0.0);
        let [q1, v1, a1, _] = li.eval(t);
        assert!(v0 == 0.0 && a0 == 0.0, "{v0} {a0}");
        assert!((q1 - q).abs() < 1e-15 && (v1 - v).abs() < 1e-15 && (a1 - a).abs() < 1e-15);
        // Displacement of the lead-in: the integral of the velocity cubic.
        assert!((q - q0 - (v * t / 2.0 - a * t * t / 12.0)).abs() < 1e-15, "{}", q - q0);
        let lo = Poly::lead_out(q, v, a, t);
        let [qe, ve, ae, _] = lo.eval(0.0);
        let [_, vz, az, _] = lo.eval(t);
        assert!((qe - q).abs() < 1e-15 && (ve - v).abs() < 1e-15 && (ae - a).abs() < 1e-15);
        assert!(vz.abs() < 1e-15 && az.abs() < 1e-15, "{vz} {az}");
        // The lead-out is the lead-in run backwards with the velocity negated.
        let mirror = Poly::lead_in(q, -v, a, t);
        for s in [0.0, 0.3, 1.1, 2.5] {
            let x = lo.eval(s);
            let y = mirror.eval(t - s);
            assert!((x[0] - y[0]).abs() < 1e-14 && (x[1] + y[1]).abs() < 1e-14 && (x[2] - y[2]).abs() < 1e-14);
        }
    }

    #[test]
    fn peaks_are_the_maxima_on_a_fine_grid() {
        for p in [
            Poly::lead_in(0.1, 0.05, 0.01, 1.7),
            Poly::lead_out(0.1, -0.05, 0.02, 3.1),
            Poly::rest_to_rest(-1.0, 0.5, 4.0),
        ] {
            let pk = p.peaks();
            let mut fine = [0.0f64; 3];
            for k in 0..=100_000 {
                let e = p.eval(p.dur * k as f64 / 100_000.0);
                for i in 0..3 {
                    fine[i] = fine[i].max(e[i + 1].abs());
                }
            }
            for i in 0..3 {
                assert!(
                    pk[i] >= fine[i] * (1.0 - 1e-9) && pk[i] <= fine[i] * (1.0 + 1e-6),
                    "{i}: {pk:?} vs {fine:?}"
                );
            }
        }
        // The minimum-jerk quintic's peaks in closed form.
        let p = Poly::rest_to_rest(0.0, 2.0, 4.0);
        let pk = p.peaks();
        assert!((pk[0] - 1.875 * 2.0 / 4.0).abs() < 1e-12);
        assert!((pk[1] - 5.773_502_691_896_258 * 2.0 / 16.0).abs() < 1e-9);
        assert!((pk[2] - 60.0 * 2.0 / 64.0).abs() < 1e-12);
    }

    #[test]
    fn default_park_passes_the_verdict_in_the_default_facility() {
        use crate::facility::Facility;
        use crate::roles::Hemisphere;
        let base = Facility::default();
        let m = &base.motion;
        for rail in [0.0, 1.0, 2.0] {
            for scale in [0.0005, 1.0 / 669.0] {
                for h in [Hemisphere::North, Hemisphere::South] {
                    let mut f = base.clone();
                    f.rail.position = rail;
                    let ev = Evaluator::new(&f, scale, h);
                    let (g, _) = rows_at(&ev, &[m.park_r1, m.park_r2], &[[0.0; 6]; 2], None);
                    let end = GROUP_RANGES[Group::NoShadow.index()].0;
                    let (i, w) =
                        g[..end]
                            .iter()
                            .enumerate()
                            .fold((0, f64::NEG_INFINITY), |a, (i, v)| if *v > a.1 { (i, *v) } else { a });
                    assert!(w < -0.05, "rail {rail}, scale {scale}, {h:?}: {} = {w}", names()[i]);
                }
            }
        }
        // A park of both arms reaching for each other is caught (robot-robot rows).
        let ev = Evaluator::new(&base, 0.0005, Hemisphere::North);
        let (g, _) = rows_at(&ev, &[[0.0; 6]; 2], &[[0.0; 6]; 2], None);
        let (a, b) = GROUP_RANGES[Group::RobotRobot.index()];
        assert!(g[a..b].iter().any(|v| *v > 0.0));
    }

    #[test]
    fn position_range_is_the_extremes_on_a_fine_grid() {
        // A lead-in whose velocity changes sign (the turning point inside the part).
        for p in [
            Poly::lead_in(0.5, 0.05, 0.2, 2.0),
            Poly::lead_out(0.5, -0.05, 0.3, 2.5),
            Poly::rest_to_rest(0.2, 0.7, 3.0),
        ] {
            let [lo, hi] = position_range(&p);
            let (mut flo, mut fhi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..=100_000 {
                let q = p.eval(p.dur * k as f64 / 100_000.0)[0];
                flo = flo.min(q);
                fhi = fhi.max(q);
            }
            assert!(lo <= flo + 1e-12 && (lo - flo).abs() < 1e-6, "{lo} vs {flo}");
            assert!(hi >= fhi - 1e-12 && (hi - fhi).abs() < 1e-6, "{hi} vs {fhi}");
        }
    }

    /// A piece of `n` samples 0.5 s apart, both arms standing at park, the rail at 0.5 m.
    fn standing_piece(n: usize, curves: Option<crate::curves::Curves>) -> MappedPiece {
        use crate::facility::Facility;
        let f = Facility::default();
        let m = f.motion.clone();
        MappedPiece {
            leg: "t".into(),
            dir: std::path::PathBuf::new(),
            scale: 1.0 / 2000.0,
            hemisphere: crate::roles::Hemisphere::North,
            t_facility: (0..n).map(|k| 0.5 * k as f64).collect(),
            q: [vec![m.park_r1; n], vec![m.park_r2; n]],
            dq: [vec![[0.0; 6]; n], vec![[0.0; 6]; n]],
            g_max: None,
            rail: 0.5,
            x: None,
            curves,
            facility: f,
        }
    }

    #[test]
    fn the_rail_is_blended_like_a_joint_and_stands_without_a_curve() {
        let n = 41;
        let dur = 20.0;
        let standing = standing_piece(n, None);
        let run = plan_run(&standing, 1).unwrap();
        assert!(run
            .points
            .iter()
            .all(|p| p.pos[0] == 0.5 && p.vel[0] == 0.0 && p.acc[0] == 0.0));
        // Curves of zeros are the standing rail.
        let zeros = crate::curves::Curves {
            duration: dur,
            rail: vec![0.0, 0.0],
            ..Default::default()
        };
        let z = standing_piece(n, Some(zeros));
        assert!(!z.rail_moves());
        assert_eq!(plan_run(&z, 1).unwrap().points, run.points);

        let curve = crate::curves::Curves {
            duration: dur,
            rail: vec![0.3, -0.2, 0.1],
            ..Default::default()
        };
        let p = standing_piece(n, Some(curve));
        assert!(p.rail_moves());
        let run = plan_run(&p, 4).unwrap();
        let lim = AxisLimits::of(&p.facility.motion);
        for pt in &run.points {
            if let Some(k) = pt.sample {
                let [x, v, a] = p.rail_state(k);
                assert_eq!((pt.pos[0], pt.vel[0], pt.acc[0]), (x, v, a));
            }
        }
        for part in run.parts.iter().filter(|pt| pt.polys.is_some()) {
            let [v, a, j] = part.polys.as_ref().unwrap()[0].peaks();
            assert!(
                v <= lim.speed[0] && a <= lim.acc[0] && j <= lim.jerk[0],
                "{:?}",
                part.kind
            );
        }
        let li = &run.part(PartKind::LeadIn).polys.as_ref().unwrap()[0];
        let [_, v0, a0, _] = li.eval(0.0);
        let [x1, v1, _, _] = li.eval(li.dur);
        assert!(v0 == 0.0 && a0 == 0.0);
        assert!((x1 - p.rail_state(0)[0]).abs() < 1e-12 && (v1 - p.rail_state(0)[1]).abs() < 1e-12);
        assert!(p.rail_state(0)[1].abs() > 1e-3, "the rail moves at the first sample");
        // Park at both ends with the rail at the piece's position.
        let (first, last) = (&run.points[0], run.points.last().unwrap());
        assert_eq!((first.pos[0], last.pos[0]), (0.5, 0.5));
        // The verdict follows the rail: a lead-in step's rows are those of robot 1's base
        // where the step has the rail.
        let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
        let s = 0.0;
        let e: [[f64; 4]; AXES] =
            std::array::from_fn(|i| run.part(PartKind::LeadIn).polys.as_ref().unwrap()[i].eval(s));
        let (q, qd) = split(&e.map(|x| x[0]), &e.map(|x| x[1]));
        let (g, _) = rows_on_rail(&ev, e[0][0], e[0][1], &q, &qd, None);
        let mut f = p.facility.clone();
        f.rail.position = e[0][0];
        let (want, _) = rows_at(&Evaluator::new(&f, p.scale, p.hemisphere), &q, &qd, None);
        assert!(g.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12));
        let (standing_rows, _) = rows_at(&ev, &q, &qd, None);
        assert!(g.iter().zip(&standing_rows).any(|(a, b)| (a - b).abs() > 1e-6));
    }

    #[test]
    fn rows_on_the_facility_rail_are_rows_at() {
        let f = crate::facility::Facility::default();
        let ev = Evaluator::new(&f, 0.0005, crate::roles::Hemisphere::South);
        let q = [[0.1, -0.3, 0.2, 0.5, -1.0, 0.4], [-0.2, 0.1, -0.4, 1.0, 0.8, -0.3]];
        let qd = [[0.01; 6], [-0.02; 6]];
        let (a, pa) = rows_at(&ev, &q, &qd, None);
        let (b, pb) = rows_on_rail(&ev, f.rail.position, 0.0, &q, &qd, None);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        assert_eq!(pa.to_bits(), pb.to_bits());
        let (c, t) = payload_on_rail(&ev, f.rail.position, &q);
        let (c0, t0) = crate::mapping::payload_poses(&f, 0.0005, crate::roles::Hemisphere::South, &q[0], &q[1]);
        assert!(c.p == c0.p && c.r == c0.r && t.p == t0.p && t.r == t0.r);
    }

    #[test]
    fn accelerations_are_exact_on_a_quadratic_velocity() {
        let t = [0.0, 0.4, 1.0, 1.3, 2.2];
        let v: Vec<Joints> = t.iter().map(|&x| [x * x, 3.0 * x, 1.0, 0.0, 0.0, 0.0]).collect();
        let a = mapped_accelerations(&t, &v);
        for (k, &x) in t.iter().enumerate() {
            assert!((a[k][0] - 2.0 * x).abs() < 1e-12, "{k}: {}", a[k][0]);
            assert!((a[k][1] - 3.0).abs() < 1e-12 && a[k][2].abs() < 1e-12);
        }
    }
}
