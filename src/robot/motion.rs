//! A runnable piece: the mapped span with the motion a controller needs around it, and the
//! verdict of that motion.
//!
//! Axes (13, the order of every array here and of the exported messages): robot 1's rail
//! `r1_rail` [m], robot 1's joints 1–6, robot 2's joints 1–6 [rad]. Time: seconds from the start
//! of the run, kept as whole nanoseconds (the exported `time_from_start`), so the file and this
//! plan hold the same times.
//!
//! Parts, in order (docs/method.md §14): `approach` from park to the lead-in start (at rest at
//! both ends; around what the straight move violates where needed, [`crate::robot::paths`]),
//! `lead_in` from rest to the mapped state of sample 0, `mapped` (the samples as mapped:
//! positions, IVK velocities, accelerations by finite differences of the velocities; at its
//! knots, [`crate::robot::knots`]), `lead_out` from the last sample's state to rest, `return` to
//! park.
//!
//! Goals ([`Goal`]): the run is sent as three FollowJointTrajectory goals, each from rest to
//! rest, because MotoROS2 takes a goal only from the robots' current state and at most
//! `[motion] max_goal_points` points per goal: `approach` (park, each via-point, the lead-in
//! start), `run` (the lead-in start at rest, the mapped span's knots, the lead-out end at rest)
//! and `return`. A rest-to-rest quintic and a lead-in or lead-out quartic are polynomials of
//! degree <= 5, so the controller's quintic Hermite segment through their two end points
//! (positions, velocities, accelerations) is each of them exactly: two points per move, not one
//! per `point_step_s`.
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
//! Every part's duration is a multiple of `point_step_s`; [`Run::points`] samples the plan at
//! that step for display (the replay page), [`Run::goals`] is what is exported.
//!
//! Verdict ([`check_segments`]): at every `check_step_s` of a part (and its end) both robots' states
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
/// One polynomial segment of a part: from `t0_ns` [ns from the run's start], each axis'
/// polynomial in the segment's local time `s` in `[0, dur]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub t0_ns: i64,
    pub polys: [Poly; AXES],
}

impl Segment {
    /// The segment's end [ns from the run's start].
    pub fn t1_ns(&self) -> i64 {
        self.t0_ns + ns(self.polys[0].dur)
    }

    /// Position, velocity, acceleration and jerk of every axis at local time `s` [s].
    pub fn at(&self, s: f64) -> [[f64; 4]; AXES] {
        std::array::from_fn(|i| self.polys[i].eval(s))
    }
}

/// One part: its time span [ns from the run's start] and its motion as the controller follows
/// it: the rest-to-rest quintic(s) of the approach and return (one per move of the planned
/// path: several where via-points were needed, [`crate::robot::paths`]), the quartic of the
/// lead-in and of the lead-out, and the quintic Hermite segments between the mapped span's
/// knots ([`crate::robot::knots`]; one per sample when no knot was dropped).
#[derive(Debug, Clone)]
pub struct Part {
    pub kind: PartKind,
    pub t0_ns: i64,
    pub t1_ns: i64,
    pub segments: Vec<Segment>,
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

/// The goals of a run, in order: each starts and ends at rest (MotoROS2 takes a goal only from
/// the robots' current state; joint_trajectory_controller refuses a non-zero final velocity).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalKind {
    /// Park to the lead-in start (the approach, with its via-points).
    Approach,
    /// The lead-in, the mapped span with the frames, the lead-out.
    Run,
    /// The lead-out's end back to park (the return, with its via-points).
    Return,
}

impl GoalKind {
    pub fn name(self) -> &'static str {
        match self {
            GoalKind::Approach => "approach",
            GoalKind::Run => "run",
            GoalKind::Return => "return",
        }
    }
}

/// One exported goal: its points, times from the run's start (its first point is the end of
/// the goal before, at rest: a goal's `time_from_start` is `t_ns` less its first point's).
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    pub kind: GoalKind,
    pub points: Vec<RunPoint>,
}

impl Goal {
    /// The goal's start [ns from the run's start].
    pub fn t0_ns(&self) -> i64 {
        self.points.first().map_or(0, |p| p.t_ns)
    }
    /// The goal's end [ns from the run's start].
    pub fn t1_ns(&self) -> i64 {
        self.points.last().map_or(0, |p| p.t_ns)
    }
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

/// A runnable piece: its parts, the goals the controller is sent, the triggers, and the plan's
/// own verdict of every part.
#[derive(Debug, Clone)]
pub struct Run {
    pub leg: String,
    /// The planned motion sampled for display: every `point_step_s` of the approach, lead-in,
    /// lead-out and return, every mapped sample in the mapped span (the replay page animates
    /// it). Not what is exported: that is [`Run::goals`].
    pub points: Vec<RunPoint>,
    pub parts: Vec<Part>,
    /// The exported goals: approach, run, return.
    pub goals: Vec<Goal>,
    pub triggers: Vec<Trigger>,
    /// Largest |exported time - mapped time| over the mapped samples (nanosecond rounding) [s].
    pub time_rounding_s: f64,
    /// The verdict of every part as planned, at `[motion] check_step_s` (approach, lead-in,
    /// lead-out, return) and, where the mapped span's knots were reduced, at the controller's
    /// rate and every knot in the mapped span (what the knot reduction held).
    pub checks: Vec<SpanCheck>,
    /// How the approach and the return were planned.
    pub paths: Vec<crate::robot::paths::PathReport>,
    /// The knots of the mapped span and the tolerance they keep.
    pub knots: crate::robot::knots::KnotReport,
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
pub fn rest_move(a: &[f64; AXES], b: &[f64; AXES], m: &MotionConfig, lim: &AxisLimits) -> [Poly; AXES] {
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

/// The lead-in and lead-out of a mapped piece and what they join: the mapped samples' states
/// and accelerations, the lead-in's start and the lead-out's end (both at rest).
#[derive(Debug, Clone)]
pub struct Blends {
    /// Accelerations of the mapped samples ([`mapped_accelerations`]), both robots.
    pub acc: Vec<[Joints; 2]>,
    /// The 13 axes' state (positions, velocities, accelerations) at every mapped sample.
    pub states: Vec<[[f64; AXES]; 3]>,
    pub lead_in: [Poly; AXES],
    pub lead_out: [Poly; AXES],
    /// Where the lead-in starts and the lead-out ends (at rest).
    pub start: [f64; AXES],
    pub end: [f64; AXES],
}

/// The blends of a mapped piece ([`Poly::lead_in`], [`Poly::lead_out`] of the shortest
/// duration within the limits), after the checks that make them impossible: fewer than two
/// samples, a first or last sample's acceleration over its limit, a rail curve outside the
/// travel or the rail's limits, blends that carry the rail outside its travel.
pub fn plan_blends(p: &MappedPiece) -> Result<Blends, MotionError> {
    let m = &p.facility.motion;
    let lim = AxisLimits::of(m);
    let bad = |message: String| MotionError::Infeasible {
        leg: p.leg.clone(),
        message,
    };
    let n = p.len();
    if n < 2 {
        return Err(bad(format!("{n} samples: nothing to run")));
    }
    let a1 = mapped_accelerations(&p.t_facility, &p.dq[0]);
    let a2 = mapped_accelerations(&p.t_facility, &p.dq[1]);
    let acc: Vec<[Joints; 2]> = a1.into_iter().zip(a2).map(|(a, b)| [a, b]).collect();
    let states: Vec<[[f64; AXES]; 3]> = (0..n).map(|k| mapped_state(p, &acc, k)).collect();
    let (first, last) = (&states[0], &states[n - 1]);
    for (what, s) in [("first", first), ("last", last)] {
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
    let lead_in = blend(first, false)?;
    let lead_out = blend(last, true)?;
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
    let start: [f64; AXES] = std::array::from_fn(|i| lead_in[i].eval(0.0)[0]);
    let end: [f64; AXES] = std::array::from_fn(|i| lead_out[i].eval(lead_out[i].dur)[0]);
    Ok(Blends {
        acc,
        states,
        lead_in,
        lead_out,
        start,
        end,
    })
}

/// The blends the export runs: [`plan_blends`], each shortened where it crosses a row of the
/// verdict `ev` ([`shorten_blends`]). The park scan plans its approaches to the same ends.
pub fn blends_holding(ev: &Evaluator, p: &MappedPiece) -> Result<Blends, MotionError> {
    let mut b = plan_blends(p)?;
    shorten_blends(ev, p, &mut b, &AxisLimits::of(&p.facility.motion));
    Ok(b)
}

/// Where a blend of [`plan_blends`] (the shortest within the limits and `min_duration_s`)
/// violates a row of the verdict, a shorter one that holds: a blend from rest travels about
/// `v T / 2` off the mapped path before (after) the piece, so a shorter `T` (down to what the
/// acceleration and jerk limits allow, below `min_duration_s`) leaves less of the mapped
/// margin. The longest such `T` below the default is taken; where none holds the blend stays
/// as planned and the run is refused with its rows.
fn shorten_blends(ev: &Evaluator, p: &MappedPiece, b: &mut Blends, lim: &AxisLimits) {
    let m = &p.facility.motion;
    let step = ns(m.point_step_s).max(1);
    let n = b.states.len();
    for out in [false, true] {
        let kind = if out { PartKind::LeadOut } else { PartKind::LeadIn };
        let holds = |polys: &[Poly; AXES]| {
            let seg = Segment {
                t0_ns: 0,
                polys: *polys,
            };
            check_segments(ev, kind, std::slice::from_ref(&seg), m.check_step_s, false).passed()
        };
        let current = if out { &b.lead_out } else { &b.lead_in };
        if holds(current) {
            continue;
        }
        let s = b.states[if out { n - 1 } else { 0 }];
        let k0 = ns(current[0].dur) / step;
        let better = (1..k0).rev().find_map(|k| {
            let t = secs(k * step);
            let polys: [Poly; AXES] = std::array::from_fn(|i| {
                if out {
                    Poly::lead_out(s[0][i], s[1][i], s[2][i], t)
                } else {
                    Poly::lead_in(s[0][i], s[1][i], s[2][i], t)
                }
            });
            (within(&polys, lim) && holds(&polys)).then_some(polys)
        });
        if let Some(polys) = better {
            if out {
                b.end = std::array::from_fn(|i| polys[i].eval(polys[i].dur)[0]);
                b.lead_out = polys;
            } else {
                b.start = std::array::from_fn(|i| polys[i].eval(0.0)[0]);
                b.lead_in = polys;
            }
        }
    }
}

/// What [`plan_run_with`] plans beyond the straight run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlanOptions {
    /// Where the straight approach or return violates a row, search a path around it
    /// ([`crate::robot::paths::plan_path`]).
    pub search_paths: bool,
    /// Drop mapped samples between the frames where the knot tolerance and the verdict allow
    /// ([`crate::robot::knots::reduce`]); else every sample is a knot.
    pub reduce_knots: bool,
}

impl PlanOptions {
    /// Everything: path search and knot reduction (what `robot` exports).
    pub const EXPORT: PlanOptions = PlanOptions {
        search_paths: true,
        reduce_knots: true,
    };
}

/// Plan the run of a mapped piece with a camera trigger every `every` samples (0, K, 2K, ...),
/// from and back to the facility's park (`[motion] park_r1, park_r2`), as `robot` exports it
/// ([`PlanOptions::EXPORT`]).
pub fn plan_run(p: &MappedPiece, every: usize) -> Result<Run, MotionError> {
    let m = &p.facility.motion;
    plan_run_parked(p, every, [m.park_r1, m.park_r2])
}

/// [`plan_run`] from and back to the park `park` (robot 1's joints, robot 2's) [rad].
pub fn plan_run_parked(p: &MappedPiece, every: usize, park: [Joints; 2]) -> Result<Run, MotionError> {
    plan_run_with(p, every, park, PlanOptions::EXPORT)
}

/// The run of a mapped piece from and back to `park`: approach (planned around what the
/// straight move violates, where `o.search_paths`), lead-in, the mapped span at its knots
/// (reduced where `o.reduce_knots`), lead-out, return; the parts' verdict; the three goals.
pub fn plan_run_with(p: &MappedPiece, every: usize, park: [Joints; 2], o: PlanOptions) -> Result<Run, MotionError> {
    use crate::robot::{knots, paths};
    let m = &p.facility.motion;
    let lim = AxisLimits::of(m);
    if every == 0 {
        return Err(MotionError::Infeasible {
            leg: p.leg.clone(),
            message: "a trigger every 0 samples".into(),
        });
    }
    let n = p.len();
    let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
    let b = blends_holding(&ev, p)?;
    let park = park_axes(park, p.rail);
    let step = ns(m.point_step_s).max(1);

    // Approach, lead-in.
    let approach = paths::plan_path(&ev, &park, &b.start, 0, PartKind::Approach, m, &lim, o.search_paths);
    let lead_in = Segment {
        t0_ns: approach.t1_ns(),
        polys: b.lead_in,
    };
    let t_map0 = lead_in.t1_ns();
    // The mapped span's knots (every trigger's sample among them).
    let times: Vec<i64> = (0..n).map(|k| t_map0 + ns(p.time_from_start(k))).collect();
    let reduced = if o.reduce_knots {
        knots::reduce(p, &b.states, &times, every, &ev, &lim)
    } else {
        knots::all(p, &b.states, &times, every)
    };
    let t_map1 = times[n - 1];
    let lead_out = Segment {
        t0_ns: t_map1,
        polys: b.lead_out,
    };
    let back = paths::plan_path(
        &ev,
        &b.end,
        &park,
        lead_out.t1_ns(),
        PartKind::Return,
        m,
        &lim,
        o.search_paths,
    );

    let cs = m.check_step_s;
    let mut checks = vec![
        approach.check.clone(),
        check_segments(&ev, PartKind::LeadIn, std::slice::from_ref(&lead_in), cs, false),
    ];
    checks.extend(reduced.check.clone());
    checks.push(check_segments(
        &ev,
        PartKind::LeadOut,
        std::slice::from_ref(&lead_out),
        cs,
        false,
    ));
    checks.push(back.check.clone());

    let mut run = Run {
        leg: p.leg.clone(),
        points: Vec::new(),
        parts: Vec::new(),
        goals: Vec::new(),
        triggers: Vec::new(),
        time_rounding_s: 0.0,
        checks,
        paths: vec![approach.report.clone(), back.report.clone()],
        knots: reduced.report.clone(),
    };
    for (k, &t_ns) in times.iter().enumerate() {
        let tk = p.time_from_start(k);
        run.time_rounding_s = run.time_rounding_s.max((secs(ns(tk)) - tk).abs());
        if k % every == 0 {
            run.triggers.push(Trigger {
                frame: run.triggers.len(),
                sample: k,
                t_ns,
                exposure: p.distance_moves().then(|| p.exposure(k)),
            });
        }
    }

    // The display points: every `point_step_s` of the polynomial parts, every mapped sample.
    let rest = |t_ns: i64, pos: [f64; AXES], part: PartKind| RunPoint {
        t_ns,
        pos,
        vel: [0.0; AXES],
        acc: [0.0; AXES],
        part,
        sample: None,
    };
    // `ends`: the exact positions of the segments' rest ends (start, via-points, end), which
    // the polynomials reach only to rounding; `skip_first`: the part's first point is the last
    // one of the part before.
    let sampled = |segs: &[Segment], kind: PartKind, ends: Option<&[[f64; AXES]]>, skip_first: bool| {
        let mut out = Vec::new();
        for (si, seg) in segs.iter().enumerate() {
            let k_n = ns(seg.polys[0].dur) / step;
            for k in 0..=k_n {
                if k == 0 && (si > 0 || skip_first) {
                    continue;
                }
                let e = seg.at(secs(k * step));
                let at_rest = match kind {
                    PartKind::Approach | PartKind::Return => k == 0 || k == k_n,
                    PartKind::LeadIn => k == 0,
                    PartKind::LeadOut => k == k_n,
                    PartKind::Mapped => false,
                };
                let pos = match ends {
                    Some(q) if k == 0 => q[si],
                    Some(q) if k == k_n => q[si + 1],
                    _ => std::array::from_fn(|i| e[i][0]),
                };
                out.push(RunPoint {
                    t_ns: seg.t0_ns + k * step,
                    pos,
                    vel: if at_rest {
                        [0.0; AXES]
                    } else {
                        std::array::from_fn(|i| e[i][1])
                    },
                    acc: if at_rest {
                        [0.0; AXES]
                    } else {
                        std::array::from_fn(|i| e[i][2])
                    },
                    part: kind,
                    sample: None,
                });
            }
        }
        out
    };
    let mapped_point = |k: usize| RunPoint {
        t_ns: times[k],
        pos: b.states[k][0],
        vel: b.states[k][1],
        acc: b.states[k][2],
        part: PartKind::Mapped,
        sample: Some(k),
    };
    let mut pts = sampled(&approach.segments, PartKind::Approach, Some(&approach.ends), false);
    let mut li = sampled(std::slice::from_ref(&lead_in), PartKind::LeadIn, None, true);
    li.pop(); // the lead-in's last point is mapped sample 0
    pts.extend(li);
    pts.extend((0..n).map(mapped_point));
    pts.extend(sampled(
        std::slice::from_ref(&lead_out),
        PartKind::LeadOut,
        Some(&[b.states[n - 1][0], b.end]),
        true,
    ));
    pts.extend(sampled(&back.segments, PartKind::Return, Some(&back.ends), true));
    run.points = pts;

    // The goals: each from rest to rest, at the knots only.
    let path_goal = |kind: GoalKind, part: PartKind, plan: &paths::PlannedPath| Goal {
        kind,
        points: std::iter::once(rest(plan.segments[0].t0_ns, plan.ends[0], part))
            .chain(
                plan.segments
                    .iter()
                    .zip(&plan.ends[1..])
                    .map(|(s, q)| rest(s.t1_ns(), *q, part)),
            )
            .collect(),
    };
    let mut run_goal = vec![rest(lead_in.t0_ns, b.start, PartKind::LeadIn)];
    run_goal.extend(reduced.knots.iter().map(|&k| mapped_point(k)));
    run_goal.push(rest(lead_out.t1_ns(), b.end, PartKind::LeadOut));
    run.goals = vec![
        path_goal(GoalKind::Approach, PartKind::Approach, &approach),
        Goal {
            kind: GoalKind::Run,
            points: run_goal,
        },
        path_goal(GoalKind::Return, PartKind::Return, &back),
    ];

    run.parts = vec![
        Part {
            kind: PartKind::Approach,
            t0_ns: 0,
            t1_ns: approach.t1_ns(),
            segments: approach.segments,
        },
        Part {
            kind: PartKind::LeadIn,
            t0_ns: lead_in.t0_ns,
            t1_ns: lead_in.t1_ns(),
            segments: vec![lead_in],
        },
        Part {
            kind: PartKind::Mapped,
            t0_ns: t_map0,
            t1_ns: t_map1,
            segments: reduced.segments,
        },
        Part {
            kind: PartKind::LeadOut,
            t0_ns: t_map1,
            t1_ns: lead_out.t1_ns(),
            segments: vec![lead_out],
        },
        Part {
            kind: PartKind::Return,
            t0_ns: back.segments[0].t0_ns,
            t1_ns: back.t1_ns(),
            segments: back.segments,
        },
    ];
    Ok(run)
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
        secs(self.goals.last().map_or(0, |g| g.t1_ns()))
    }

    /// The goal `kind`.
    pub fn goal(&self, kind: GoalKind) -> &Goal {
        self.goals
            .iter()
            .find(|g| g.kind == kind)
            .expect("every run has every goal")
    }

    /// Points of the longest goal.
    pub fn longest_goal(&self) -> usize {
        self.goals.iter().map(|g| g.points.len()).max().unwrap_or(0)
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

/// One violated row over a span: its largest value and where, and when it is first violated.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ViolatedRow {
    pub row: String,
    pub group: &'static str,
    /// Largest value over the span (> 0) [`unit`].
    pub value: f64,
    pub unit: &'static str,
    /// Where the largest value is, and the first time the row is violated [s from the run's
    /// start].
    pub t: f64,
    pub first_t: f64,
}

/// Why a run is refused, one reason each: a violated row of a part, an axis over its
/// acceleration or jerk limit, the rail, a frame's label, a goal too long for the driver, a
/// plan that cannot be made. `value` and `unit`: the row's g (> 0), the peak (with `limit`), the
/// error or the count.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Violation {
    /// The part (`approach`, `lead_in`, `mapped`, `lead_out`, `return`), `rail`, a goal
    /// (`goal.run`), or `plan`.
    pub part: String,
    /// The row's name, `acceleration.<axis>`, `jerk.<axis>`, `rail.travel`, `rail.speed`,
    /// `frame.relative_pose`, `goal.points`, `goal.start`, or `plan`.
    pub row: String,
    /// The row's group, `acceleration`, `jerk`, `rail`, `frame`, `goal` or `plan`.
    pub group: String,
    pub value: Option<f64>,
    pub unit: String,
    pub limit: Option<f64>,
    /// Where the value is, and the first time it is violated [s from the run's start].
    pub t: Option<f64>,
    pub first_t: Option<f64>,
    /// Who found it: `verdict` (the plan's check), `rehearsal` (the controller's replay of the
    /// written goals), `export`.
    pub by: String,
    /// The reason in one line.
    pub text: String,
}

impl Violation {
    /// A violated row of part `part`.
    pub fn of_row(part: PartKind, v: &ViolatedRow, by: &str) -> Self {
        Violation {
            part: part.name().into(),
            row: v.row.clone(),
            group: v.group.into(),
            value: Some(v.value),
            unit: v.unit.into(),
            limit: None,
            t: Some(v.t),
            first_t: Some(v.first_t),
            by: by.into(),
            text: format!(
                "{}: row {} = {} {} at t = {:.3} s ({by})",
                part.name(),
                v.row,
                crate::constraints::value_text(v.value),
                v.unit,
                v.t
            ),
        }
    }

    /// An axis of part `part` over its `what` (acceleration, jerk) limit: peak `value`.
    pub fn limit(part: PartKind, what: &str, axis: &str, value: f64, limit: f64, unit: &str, t: f64) -> Self {
        Violation {
            part: part.name().into(),
            row: format!("{what}.{axis}"),
            group: what.into(),
            value: Some(value),
            unit: unit.into(),
            limit: Some(limit),
            t: Some(t),
            first_t: None,
            by: "rehearsal".into(),
            text: format!(
                "{}: peak {what} of {axis} is {value:.4} {unit}, limit {limit:.4} (segment about t = {t:.3} s)",
                part.name()
            ),
        }
    }

    /// Any other reason.
    #[allow(clippy::too_many_arguments)]
    pub fn other(
        part: &str,
        row: &str,
        group: &str,
        value: Option<f64>,
        unit: &str,
        t: Option<f64>,
        by: &str,
        text: String,
    ) -> Self {
        Violation {
            part: part.into(),
            row: row.into(),
            group: group.into(),
            value,
            unit: unit.into(),
            limit: None,
            t,
            first_t: None,
            by: by.into(),
            text: format!("{part}: {text}"),
        }
    }

    /// A run that cannot be planned (the planner's message).
    pub fn plan(e: &MotionError) -> Self {
        Violation::other("plan", "plan", "plan", None, "", None, "export", e.to_string())
    }

    /// Rank for [`worst`]: rows of the verdict, then axis and rail limits, then frames, goals,
    /// plans.
    fn class(&self) -> u8 {
        match self.group.as_str() {
            "acceleration" | "jerk" | "rail" => 1,
            "frame" => 2,
            "goal" => 3,
            "plan" => 4,
            _ => 0,
        }
    }

    /// The largest value relative to its limit (rows: the value itself).
    fn size(&self) -> f64 {
        let v = self.value.unwrap_or(f64::INFINITY);
        match self.limit {
            Some(l) if l > 0.0 => v / l,
            _ => v,
        }
    }

    /// `row = value unit (limit L) at t = T s (part)`: the reason in the verdict line.
    pub fn short(&self) -> String {
        let mut s = self.row.clone();
        if let Some(v) = self.value {
            s.push_str(&format!(" = {} {}", crate::constraints::value_text(v), self.unit));
            s = s.trim_end().to_string();
        }
        if let Some(l) = self.limit {
            s.push_str(&format!(" (limit {})", crate::constraints::value_text(l)));
        }
        if let Some(t) = self.t {
            s.push_str(&format!(" at t = {t:.3} s"));
        }
        s.push_str(&format!(" ({})", self.part));
        if self.group == "plan" || self.group == "goal" || self.group == "frame" {
            s = self.text.clone();
        }
        s
    }
}

/// The worst of `v`: a violated row before a limit, a limit before a frame, a frame before a
/// goal, a goal before a plan; the largest value (relative to its limit) among equals.
pub fn worst(v: &[Violation]) -> Option<&Violation> {
    v.iter()
        .min_by(|a, b| a.class().cmp(&b.class()).then(b.size().total_cmp(&a.size())))
}

/// `v` with one entry per part and row (the largest value; the verdict's and the rehearsal's
/// findings of one row merged), worst first.
pub fn merge(v: Vec<Violation>) -> Vec<Violation> {
    let mut out: Vec<Violation> = Vec::new();
    for x in v {
        match out.iter_mut().find(|y| y.part == x.part && y.row == x.row) {
            Some(y) => {
                if x.value.unwrap_or(f64::NEG_INFINITY) > y.value.unwrap_or(f64::NEG_INFINITY) {
                    let first = match (x.first_t, y.first_t) {
                        (Some(a), Some(b)) => Some(a.min(b)),
                        (a, b) => a.or(b),
                    };
                    *y = x;
                    y.first_t = first;
                }
            }
            None => out.push(x),
        }
    }
    out.sort_by(|a, b| a.class().cmp(&b.class()).then(b.size().total_cmp(&a.size())));
    out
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
    /// Every violated row (largest value first), not only the first.
    pub violated: Vec<ViolatedRow>,
}

impl SpanCheck {
    pub fn passed(&self) -> bool {
        self.first_violation.is_none()
    }
}

/// Accumulates the per-group worst, the first violation and every violated row over the steps
/// of a span.
#[derive(Debug, Clone)]
pub struct SpanAccumulator {
    part: PartKind,
    with_phase: bool,
    worst: Vec<Option<(f64, usize, f64)>>,
    first: Option<(f64, usize, f64)>,
    /// Per row: (largest value, its time, first violated time), for violated rows.
    violated: Vec<Option<(f64, f64, f64)>>,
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
            violated: vec![None; ROWS],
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
                if v > 0.0 {
                    if self.first.is_none() {
                        self.first = Some((v, r, t));
                    }
                    match &mut self.violated[r] {
                        Some(x) if v > x.0 => {
                            x.0 = v;
                            x.1 = t;
                        }
                        Some(_) => {}
                        None => self.violated[r] = Some((v, t, t)),
                    }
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
        let mut violated: Vec<ViolatedRow> = self
            .violated
            .iter()
            .enumerate()
            .filter_map(|(r, x)| {
                x.map(|(v, t, t_first)| {
                    let gi = crate::constraints::group_of(r);
                    ViolatedRow {
                        row: n[r].clone(),
                        group: GROUP_NAMES[gi],
                        value: v,
                        unit: crate::constraints::LAYOUT[gi].unit,
                        t,
                        first_t: t_first,
                    }
                })
            })
            .collect();
        violated.sort_by(|a, b| b.value.total_cmp(&a.value));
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
            violated,
        }
    }
}

/// The rows of both robots at time `t` [s from the run's start] of `segs` (segments back to
/// back, in time order): the state of the segment that holds `t` (the later one at a join),
/// robot 1's base where the commanded rail puts it, the chord speed since `prev` (the
/// previous step's joints and time, when given).
pub fn rows_of_segments(
    ev: &Evaluator,
    segs: &[Segment],
    t: f64,
    prev: Option<&([Joints; 2], f64)>,
) -> ([f64; ROWS], [Joints; 2]) {
    let i = segs
        .partition_point(|s| secs(s.t0_ns) <= t)
        .saturating_sub(1)
        .min(segs.len() - 1);
    let seg = &segs[i];
    let s = (t - secs(seg.t0_ns)).clamp(0.0, seg.polys[0].dur);
    let e = seg.at(s);
    let pos = e.map(|x| x[0]);
    let vel = e.map(|x| x[1]);
    let (q, qd) = split(&pos, &vel);
    let chord = prev.map(|(qp, tp)| {
        let h = t - tp;
        [0, 1].map(|r| std::array::from_fn(|j| (q[r][j] - qp[r][j]) / h))
    });
    let (g, _) = rows_on_rail(ev, pos[0], vel[0], &q, &qd, chord.as_ref());
    (g, q)
}

/// Every `step` seconds of each segment from its start, and its end (a grid time within 1 ns of
/// the end is the end; a segment's start is the end of the one before) [s from the run's
/// start].
pub fn step_times(segs: &[Segment], step: f64) -> Vec<f64> {
    let mut at = Vec::new();
    for (i, seg) in segs.iter().enumerate() {
        let (t0, dur) = (secs(seg.t0_ns), seg.polys[0].dur);
        let from = usize::from(i > 0);
        at.extend(
            (from..)
                .map(|k| k as f64 * step)
                .take_while(|s| *s < dur - 1e-9)
                .map(|s| t0 + s),
        );
        at.push(t0 + dur);
    }
    at
}

/// The verdict of the segments `segs` of a part at the times `times` (sorted, inside the
/// segments): every applicable row at every time, the chord speed from the time before.
pub fn check_segments_at(
    ev: &Evaluator,
    kind: PartKind,
    segs: &[Segment],
    times: &[f64],
    with_phase: bool,
) -> SpanCheck {
    let mut acc = SpanAccumulator::new(kind, with_phase);
    let mut prev: Option<([Joints; 2], f64)> = None;
    for &t in times {
        let (g, q) = rows_of_segments(ev, segs, t, prev.as_ref());
        acc.put(t, &g);
        prev = Some((q, t));
    }
    acc.finish()
}

/// The verdict of a part's segments every `step` seconds and at each end ([`step_times`]).
pub fn check_segments(ev: &Evaluator, kind: PartKind, segs: &[Segment], step: f64, with_phase: bool) -> SpanCheck {
    check_segments_at(ev, kind, segs, &step_times(segs, step), with_phase)
}

/// The first time [s] at which a row that applies outside the mapped span (all but the
/// no-shadow row) is violated on `segs`, every `step` seconds ([`step_times`]); `None`: none.
pub fn first_violation(ev: &Evaluator, segs: &[Segment], step: f64) -> Option<f64> {
    let end = GROUP_RANGES[Group::NoShadow.index()].0;
    let mut prev: Option<([Joints; 2], f64)> = None;
    for t in step_times(segs, step) {
        let (g, q) = rows_of_segments(ev, segs, t, prev.as_ref());
        if g[..end].iter().any(|v| crate::constraints::sanitize(*v) > 0.0) {
            return Some(t);
        }
        prev = Some((q, t));
    }
    None
}

/// The verdict of a part every `step` seconds and at its end ([`check_segments`]; the no-shadow
/// row only in the mapped span).
pub fn check_part(ev: &Evaluator, part: &Part, step: f64) -> SpanCheck {
    check_segments(ev, part.kind, &part.segments, step, part.kind == PartKind::Mapped)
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

/// How many of `pieces` (each with its evaluator) have a straight approach from park `q` and a
/// straight return to it that pass the verdict (a piece whose blends cannot be planned counts
/// as failing; the path search is not run here: the scan prefers parks that need none).
fn approaches_holding(pieces: &[PieceEnds<'_>], q: &[Joints; 2]) -> usize {
    pieces
        .iter()
        .filter(|(p, ev, ends)| {
            let m = &p.facility.motion;
            let lim = AxisLimits::of(m);
            let park = park_axes(*q, p.rail);
            ends.is_some_and(|(start, end)| {
                [(park, start), (end, park)].iter().all(|(x, y)| {
                    let seg = Segment {
                        t0_ns: 0,
                        polys: rest_move(x, y, m, &lim),
                    };
                    first_violation(ev, &[seg], m.check_step_s).is_none()
                })
            })
        })
        .count()
}

/// A piece of the park scan: its evaluator and where its run's blends start and end
/// ([`blends_holding`]; `None` where they cannot be planned). Independent of the park, so
/// computed once per piece.
type PieceEnds<'a> = (&'a MappedPiece, Evaluator, Option<([f64; AXES], [f64; AXES])>);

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
    let runs: Vec<PieceEnds<'_>> = pieces
        .par_iter()
        .map(|p| {
            let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
            let ends = blends_holding(&ev, p).ok().map(|b| (b.start, b.end));
            (p, ev, ends)
        })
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
        for part in run.parts.iter().filter(|pt| pt.kind != PartKind::Mapped) {
            for seg in &part.segments {
                let [v, a, j] = seg.polys[0].peaks();
                assert!(
                    v <= lim.speed[0] && a <= lim.acc[0] && j <= lim.jerk[0],
                    "{:?}",
                    part.kind
                );
            }
        }
        let li = &run.part(PartKind::LeadIn).segments[0].polys[0];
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
        let e: [[f64; 4]; AXES] = std::array::from_fn(|i| run.part(PartKind::LeadIn).segments[0].polys[i].eval(s));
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
