//! The run of a mapped piece: the motion a controller needs around the mapped span, and the
//! goals it is sent.
//!
//! Parts, in order (docs/method.md §14), times in whole nanoseconds from the run's start:
//! `approach` from park to the lead-in start (at rest at both ends; around what the straight
//! move violates where needed, [`crate::robot::paths`]), `lead_in` from rest to the mapped state
//! of sample 0 ([`Blends`]), `mapped` (the samples as mapped: positions [rad, m], IVK velocities,
//! accelerations by finite differences of the velocities; at its knots,
//! [`crate::robot::knots`]), `lead_out` from the last sample's state to rest, `return` to park.
//! At park the rail [m] is at the piece's rail position ([`park_axes`]).
//!
//! Goals ([`Goal`]): three FollowJointTrajectory goals, each from rest to rest (MotoROS2 takes a
//! goal only from the robots' current state, at most `[motion] max_goal_points` points):
//! `approach` (park, each via-point, the lead-in start), `run` (the lead-in start, the mapped
//! span's knots, the lead-out end) and `return`. Every polynomial part is of degree <= 5, so the
//! controller's quintic Hermite through its two end points is it exactly. [`Run::points`]
//! samples the plan every `point_step_s` for display; [`Run::goals`] is what is exported.
//!
//! The rail is a coordinated axis like any joint (docs/method.md §13): in the mapped span its
//! position, speed and acceleration are the piece's rail curve at each sample
//! ([`MappedPiece::rail_state`]; constant at the piece's rail position, speed 0, when it has
//! none), so the lead-in and lead-out blend it from and to rest with the joints, under
//! `[motion] rail_max_speed`, `rail_max_acceleration` and `rail_max_jerk`; a run whose rail
//! curve or blends break those limits or leave `[0, travel]` is refused ([`plan_blends`]).

use crate::constraints::Evaluator;
use crate::kinematics::Joints;
use crate::leg::LegModel;
use crate::products::MappedPiece;
use crate::robot::poly::{
    axis_names, mapped_accelerations, ns, position_range, secs, shortest, within, AxisLimits, Blend, MotionError, Part,
    PartKind, Poly, Segment, AXES, MAX_PART_S, RAIL_TOL,
};
use crate::robot::verdict::{check_segments, SpanCheck};
use crate::robot::{knots, paths};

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
    /// The names of the 13 axes ([`axis_names`] of the facility's arm) the goals carry.
    pub names: [&'static str; AXES],
    /// The verdict of every part as planned, at `[motion] check_step_s` (approach, lead-in,
    /// lead-out, return) and, where the mapped span's knots were reduced, at the controller's
    /// rate and every knot in the mapped span (what the knot reduction held).
    pub checks: Vec<SpanCheck>,
    /// How the approach and the return were planned.
    pub paths: Vec<crate::robot::paths::PathReport>,
    /// The knots of the mapped span and the tolerance they keep.
    pub knots: crate::robot::knots::KnotReport,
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
    let lim = AxisLimits::of(m, &p.facility.arm_preset().spec);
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
                    axis_names(&p.facility.arm_preset().spec, p.facility.roles, p.facility.rail_robot())[i],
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
            } else if v.abs() > lim.speed[0] * (1.0 + crate::tolerance::RELATIVE) {
                Some(format!("speed {v:.4} m/s exceeds the limit {:.4}", lim.speed[0]))
            } else if a.abs() > lim.acc[0] * (1.0 + crate::tolerance::RELATIVE) {
                Some(format!("acceleration {a:.4} m/s^2 exceeds the limit {:.4}", lim.acc[0]))
            } else {
                None
            };
            if let Some(why) = why {
                return Err(bad(format!("mapped sample {k}: the rail's {why}")));
            }
        }
    }
    let blend = |s: &[[f64; AXES]; 3], which: Blend| -> Result<[Poly; AXES], MotionError> {
        let t = shortest(m.point_step_s, m.min_duration_s, MAX_PART_S, |t| {
            within(&which.polys(s, t), &lim)
        })
        .ok_or_else(|| bad(format!("no lead-in/lead-out within {MAX_PART_S} s keeps the limits")))?;
        Ok(which.polys(s, t))
    };
    let lead_in = blend(first, Blend::LeadIn)?;
    let lead_out = blend(last, Blend::LeadOut)?;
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
    shorten_blends(
        ev,
        p,
        &mut b,
        &AxisLimits::of(&p.facility.motion, &p.facility.arm_preset().spec),
    );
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
    for which in [Blend::LeadIn, Blend::LeadOut] {
        let kind = which.part();
        let holds = |polys: &[Poly; AXES]| {
            let seg = Segment {
                t0_ns: 0,
                polys: *polys,
            };
            check_segments(ev, kind, std::slice::from_ref(&seg), m.check_step_s, false).passed()
        };
        let current = match which {
            Blend::LeadIn => &b.lead_in,
            Blend::LeadOut => &b.lead_out,
        };
        if holds(current) {
            continue;
        }
        let s = b.states[match which {
            Blend::LeadIn => 0,
            Blend::LeadOut => n - 1,
        }];
        let k0 = ns(current[0].dur) / step;
        let better = (1..k0).rev().find_map(|k| {
            let t = secs(k * step);
            let polys = which.polys(&s, t);
            (within(&polys, lim) && holds(&polys)).then_some(polys)
        });
        if let Some(polys) = better {
            match which {
                Blend::LeadOut => {
                    b.end = std::array::from_fn(|i| polys[i].eval(polys[i].dur)[0]);
                    b.lead_out = polys;
                }
                Blend::LeadIn => {
                    b.start = std::array::from_fn(|i| polys[i].eval(0.0)[0]);
                    b.lead_in = polys;
                }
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
    plan_run_parked(p, every, p.facility.parks())
}

/// [`plan_run`] from and back to the park `park` (robot 1's joints, robot 2's) [rad].
pub fn plan_run_parked(p: &MappedPiece, every: usize, park: [Joints; 2]) -> Result<Run, MotionError> {
    plan_run_with(p, every, park, PlanOptions::EXPORT)
}

/// The run of a mapped piece from and back to `park`: approach (planned around what the
/// straight move violates, where `o.search_paths`), lead-in, the mapped span at its knots
/// (reduced where `o.reduce_knots`), lead-out, return; the parts' verdict; the three goals.
/// Compiles the piece's model; [`plan_run_on`] takes one the caller has.
pub fn plan_run_with(p: &MappedPiece, every: usize, park: [Joints; 2], o: PlanOptions) -> Result<Run, MotionError> {
    plan_run_on(p, &p.model(), every, park, o)
}

/// [`plan_run_with`] on the piece's model `model` ([`MappedPiece::model`]).
pub fn plan_run_on(
    p: &MappedPiece,
    model: &LegModel,
    every: usize,
    park: [Joints; 2],
    o: PlanOptions,
) -> Result<Run, MotionError> {
    let m = &p.facility.motion;
    if every == 0 {
        return Err(MotionError::Infeasible {
            leg: p.leg.clone(),
            message: "a trigger every 0 samples".into(),
        });
    }
    let ev = model.evaluator();
    let b = blends_holding(ev, p)?;
    let park = park_axes(park, p.rail);
    let step = ns(m.point_step_s).max(1);
    let pl = plan_parts(p, ev, &b, &park, every, o);
    let checks = part_checks(ev, &pl, m.check_step_s);
    let mut run = Run {
        leg: p.leg.clone(),
        points: Vec::new(),
        parts: Vec::new(),
        goals: Vec::new(),
        triggers: Vec::new(),
        time_rounding_s: 0.0,
        names: axis_names(&p.facility.arm_preset().spec, p.facility.roles, p.facility.rail_robot()),
        checks,
        paths: vec![pl.approach.report.clone(), pl.back.report.clone()],
        knots: pl.reduced.report.clone(),
    };
    (run.triggers, run.time_rounding_s) = triggers(p, &pl.times, every);
    run.points = display_points(&b, &pl, step);
    run.goals = goals(&b, &pl);
    run.parts = parts(pl);
    Ok(run)
}

/// The parts of a run as planned, before they are sampled and sent: the approach and the
/// return (paths between park and the blends' ends), the blends' segments, the mapped samples'
/// times [ns from the run's start] and the mapped span's knots.
struct Planned {
    approach: paths::PlannedPath,
    lead_in: Segment,
    times: Vec<i64>,
    reduced: knots::Reduced,
    lead_out: Segment,
    back: paths::PlannedPath,
}

/// The approach from `park`, the lead-in, the mapped span's knots (every trigger's sample among
/// them), the lead-out and the return to `park`, back to back from the run's start.
fn plan_parts(
    p: &MappedPiece,
    ev: &Evaluator,
    b: &Blends,
    park: &[f64; AXES],
    every: usize,
    o: PlanOptions,
) -> Planned {
    let m = &p.facility.motion;
    let lim = AxisLimits::of(m, &p.facility.arm_preset().spec);
    let n = p.len();
    let search = if o.search_paths {
        paths::PathSearch::AroundViolations
    } else {
        paths::PathSearch::Straight
    };
    // Approach, lead-in.
    let approach = paths::plan_path(ev, (park, &b.start), 0, PartKind::Approach, m, &lim, search);
    let lead_in = Segment {
        t0_ns: approach.t1_ns(),
        polys: b.lead_in,
    };
    let t_map0 = lead_in.t1_ns();
    // The mapped span's knots (every trigger's sample among them).
    let times: Vec<i64> = (0..n).map(|k| t_map0 + ns(p.time_from_start(k))).collect();
    let reduced = if o.reduce_knots {
        knots::reduce(p, &b.states, &times, every, ev, &lim)
    } else {
        knots::all(p, &b.states, &times, every)
    };
    let t_map1 = times[n - 1];
    let lead_out = Segment {
        t0_ns: t_map1,
        polys: b.lead_out,
    };
    let back = paths::plan_path(ev, (&b.end, park), lead_out.t1_ns(), PartKind::Return, m, &lim, search);
    Planned {
        approach,
        lead_in,
        times,
        reduced,
        lead_out,
        back,
    }
}

/// The verdict of every part as planned: the paths' own, the blends' every `cs` seconds, the
/// mapped span's where its knots were reduced.
fn part_checks(ev: &Evaluator, pl: &Planned, cs: f64) -> Vec<SpanCheck> {
    let mut checks = vec![
        pl.approach.check.clone(),
        check_segments(ev, PartKind::LeadIn, std::slice::from_ref(&pl.lead_in), cs, false),
    ];
    checks.extend(pl.reduced.check.clone());
    checks.push(check_segments(
        ev,
        PartKind::LeadOut,
        std::slice::from_ref(&pl.lead_out),
        cs,
        false,
    ));
    checks.push(pl.back.check.clone());
    checks
}

/// A camera trigger every `every` samples at the mapped samples' times `times`, and the largest
/// |exported time - mapped time| over the samples [s].
fn triggers(p: &MappedPiece, times: &[i64], every: usize) -> (Vec<Trigger>, f64) {
    let mut triggers: Vec<Trigger> = Vec::new();
    let mut rounding = 0.0f64;
    for (k, &t_ns) in times.iter().enumerate() {
        let tk = p.time_from_start(k);
        rounding = rounding.max((secs(ns(tk)) - tk).abs());
        if k % every == 0 {
            triggers.push(Trigger {
                frame: triggers.len(),
                sample: k,
                t_ns,
                exposure: p.distance_moves().then(|| p.exposure(k)),
            });
        }
    }
    (triggers, rounding)
}

/// A point at rest.
fn rest(t_ns: i64, pos: [f64; AXES], part: PartKind) -> RunPoint {
    RunPoint {
        t_ns,
        pos,
        vel: [0.0; AXES],
        acc: [0.0; AXES],
        part,
        sample: None,
    }
}

/// Mapped sample `k` as a point: its mapped state at its time.
fn mapped_point(b: &Blends, times: &[i64], k: usize) -> RunPoint {
    RunPoint {
        t_ns: times[k],
        pos: b.states[k][0],
        vel: b.states[k][1],
        acc: b.states[k][2],
        part: PartKind::Mapped,
        sample: Some(k),
    }
}

/// Whether a part's sampled points start with its first point or leave it out (it is the last
/// one of the part before).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FirstPoint {
    Keep,
    Skip,
}

/// Every `step` ns of the segments `segs` of part `kind`: `ends`, the exact positions of the
/// segments' rest ends (start, via-points, end), which the polynomials reach only to rounding.
fn sampled(
    segs: &[Segment],
    kind: PartKind,
    ends: Option<&[[f64; AXES]]>,
    first: FirstPoint,
    step: i64,
) -> Vec<RunPoint> {
    let mut out = Vec::new();
    for (si, seg) in segs.iter().enumerate() {
        let k_n = ns(seg.polys[0].dur) / step;
        for k in 0..=k_n {
            if k == 0 && (si > 0 || first == FirstPoint::Skip) {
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
}

/// The display points: every `step` ns of the polynomial parts, every mapped sample.
fn display_points(b: &Blends, pl: &Planned, step: i64) -> Vec<RunPoint> {
    let n = pl.times.len();
    let mut pts = sampled(
        &pl.approach.segments,
        PartKind::Approach,
        Some(&pl.approach.ends),
        FirstPoint::Keep,
        step,
    );
    let mut li = sampled(
        std::slice::from_ref(&pl.lead_in),
        PartKind::LeadIn,
        None,
        FirstPoint::Skip,
        step,
    );
    li.pop(); // the lead-in's last point is mapped sample 0
    pts.extend(li);
    pts.extend((0..n).map(|k| mapped_point(b, &pl.times, k)));
    pts.extend(sampled(
        std::slice::from_ref(&pl.lead_out),
        PartKind::LeadOut,
        Some(&[b.states[n - 1][0], b.end]),
        FirstPoint::Skip,
        step,
    ));
    pts.extend(sampled(
        &pl.back.segments,
        PartKind::Return,
        Some(&pl.back.ends),
        FirstPoint::Skip,
        step,
    ));
    pts
}

/// The goal of a path: its start and every move's end, at rest.
fn path_goal(kind: GoalKind, part: PartKind, plan: &paths::PlannedPath) -> Goal {
    Goal {
        kind,
        points: std::iter::once(rest(plan.segments[0].t0_ns, plan.ends[0], part))
            .chain(
                plan.segments
                    .iter()
                    .zip(&plan.ends[1..])
                    .map(|(s, q)| rest(s.t1_ns(), *q, part)),
            )
            .collect(),
    }
}

/// The goals: each from rest to rest, at the knots only.
fn goals(b: &Blends, pl: &Planned) -> Vec<Goal> {
    let mut run_goal = vec![rest(pl.lead_in.t0_ns, b.start, PartKind::LeadIn)];
    run_goal.extend(pl.reduced.knots.iter().map(|&k| mapped_point(b, &pl.times, k)));
    run_goal.push(rest(pl.lead_out.t1_ns(), b.end, PartKind::LeadOut));
    vec![
        path_goal(GoalKind::Approach, PartKind::Approach, &pl.approach),
        Goal {
            kind: GoalKind::Run,
            points: run_goal,
        },
        path_goal(GoalKind::Return, PartKind::Return, &pl.back),
    ]
}

/// The parts, in order, with their segments.
fn parts(pl: Planned) -> Vec<Part> {
    let (t_map0, t_map1) = (pl.lead_in.t1_ns(), pl.times[pl.times.len() - 1]);
    vec![
        Part {
            kind: PartKind::Approach,
            t0_ns: 0,
            t1_ns: pl.approach.t1_ns(),
            segments: pl.approach.segments,
        },
        Part {
            kind: PartKind::LeadIn,
            t0_ns: pl.lead_in.t0_ns,
            t1_ns: pl.lead_in.t1_ns(),
            segments: vec![pl.lead_in],
        },
        Part {
            kind: PartKind::Mapped,
            t0_ns: t_map0,
            t1_ns: t_map1,
            segments: pl.reduced.segments,
        },
        Part {
            kind: PartKind::LeadOut,
            t0_ns: t_map1,
            t1_ns: pl.lead_out.t1_ns(),
            segments: vec![pl.lead_out],
        },
        Part {
            kind: PartKind::Return,
            t0_ns: pl.back.segments[0].t0_ns,
            t1_ns: pl.back.t1_ns(),
            segments: pl.back.segments,
        },
    ]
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::verdict::{rows_at, rows_on_rail, split};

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
        let lim = AxisLimits::of(&p.facility.motion, &p.facility.arm_preset().spec);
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
}
