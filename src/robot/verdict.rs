//! The verdict of a run: both robots' states through the one row definition
//! ([`crate::constraints::Evaluator::rows`]) at the steps of a part, and the reasons a run is
//! refused.
//!
//! At every `[motion] check_step_s` of a part (and its end; [`step_times`]) the state of the
//! segment that holds the time ([`rows_of_segments`]) goes through the rows with the FK of the
//! commanded joints: the camera and the mockup where the mounts put them, robot 1's base where
//! the commanded rail puts it ([`rows_on_rail`]: the scene's `rail` is the offset [m] from the
//! facility's `rail.position`), reach from the FK wrist centre, joint speeds [rad/s] from the
//! polynomial and the chord since the previous step. The no-shadow row is about a frame (the
//! phase angle [rad], camera seen from the target against the lamp axis, facility frame F): it
//! applies in the mapped span only. A row's value `g <= 0` holds ([`SpanCheck`]); every reason
//! to refuse a run is one [`Violation`] ([`merge`], [`worst`]).

use crate::constraints::{names, Evaluator, Group, GROUP_NAMES, GROUP_RANGES, ROWS};
use crate::kinematics::Joints;
use crate::leg::LegModel;
use crate::mapping::{RobotState, ScenePose};
use crate::robot::poly::{secs, MotionError, Part, PartKind, Segment, AXES};

/// Both robots' joints and joint speeds from the 13 axes.
pub fn split(pos: &[f64; AXES], vel: &[f64; AXES]) -> ([Joints; 2], [Joints; 2]) {
    let q = [std::array::from_fn(|j| pos[1 + j]), std::array::from_fn(|j| pos[7 + j])];
    let qd = [std::array::from_fn(|j| vel[1 + j]), std::array::from_fn(|j| vel[7 + j])];
    (q, qd)
}

/// The 161 rows at commanded joints `q` and joint speeds `qd` (the chord speed since the
/// previous check step, when given), with the camera and the mockup where FK and the mounts put
/// them and the rail robot's base at the facility's `rail.position`; returns the rows and the phase
/// angle [rad] of that geometry (camera seen from the target against the lamp axis), which the
/// no-shadow row holds. [`rows_on_rail`] with the rail standing there.
pub fn rows_at(ev: &Evaluator, q: &[Joints; 2], qd: &[Joints; 2], chord: Option<&[Joints; 2]>) -> ([f64; ROWS], f64) {
    rows_on_rail(ev, ev.fac.rail.position, 0.0, q, qd, chord)
}

/// Both bases with the rail commanded at `rail_pos` [m]: the mounts' bases when that is the
/// facility's `rail.position`, else the rail robot's shifted along the rail axis
/// ([`crate::mapping::Mounts::bases_at_rail`]).
pub fn bases_on_rail(ev: &Evaluator, rail_pos: f64) -> [crate::rotation::Pose; 2] {
    ev.mounts.bases_at_rail(rail_pos - ev.fac.rail.position)
}

/// The rail robot's base pose with the rail commanded at `rail_pos` [m]
/// ([`bases_on_rail`] of the robot the rail carries).
pub fn base_on_rail(ev: &Evaluator, rail_pos: f64) -> crate::rotation::Pose {
    bases_on_rail(ev, rail_pos)[ev.mounts.rail_slot]
}

/// The camera C and the target T in F from both robots' joints, the rail robot's base where
/// the rail at `rail_pos` [m] puts it (the digital twin of [`crate::mapping::payload_poses`],
/// which it is exactly when the rail stands at the facility's `rail.position`).
pub fn payload_on_rail(
    ev: &Evaluator,
    rail_pos: f64,
    q: &[Joints; 2],
) -> (crate::rotation::Pose, crate::rotation::Pose) {
    let b = bases_on_rail(ev, rail_pos);
    let e1 = b[0].compose(&ev.arm.fk(&q[0]));
    let e2 = b[1].compose(&ev.arm.fk(&q[1]));
    (
        e1.compose(&ev.mounts.camera_in_flange),
        e2.compose(&ev.mounts.flange_in_target.inverse()),
    )
}

/// [`rows_at`] with the rail commanded at `rail_pos` [m] moving at `rail_rate` [m/s]: the
/// scene's `rail` is the offset from the facility's `rail.position`, so the rail robot's
/// capsules, its payload (FK through the shifted base) and the phase angle are where the rail
/// puts them.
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
    let b = bases_on_rail(ev, rail_pos);
    let e1 = b[0].compose(&st[0].frames.flange);
    let e2 = b[1].compose(&st[1].frames.flange);
    let camera = e1.compose(&ev.mounts.camera_in_flange);
    let target = e2.compose(&ev.mounts.flange_in_target.inverse());
    let rel = camera.p - target.p;
    let phase = rel.angle(&ev.fac.lamp_axis());
    let scene = ScenePose::at_rest(camera, target, rail_pos - ev.fac.rail.position, rail_rate);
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

    /// Any other reason, without a value, a unit or a time ([`Violation::with_value`],
    /// [`Violation::at`] add them).
    pub fn other(part: &str, row: &str, group: &str, by: &str, text: String) -> Self {
        Violation {
            part: part.into(),
            row: row.into(),
            group: group.into(),
            value: None,
            unit: String::new(),
            limit: None,
            t: None,
            first_t: None,
            by: by.into(),
            text: format!("{part}: {text}"),
        }
    }

    /// This reason with its value `value` [`unit`].
    pub fn with_value(mut self, value: f64, unit: &str) -> Self {
        self.value = Some(value);
        self.unit = unit.into();
        self
    }

    /// This reason at time `t` [s from the run's start].
    pub fn at(mut self, t: f64) -> Self {
        self.t = Some(t);
        self
    }

    /// A run that cannot be planned (the planner's message).
    pub fn plan(e: &MotionError) -> Self {
        Violation::other("plan", "plan", "plan", "export", e.to_string())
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
    roles: crate::roles::Roles,
}

impl SpanAccumulator {
    /// For a span of `part`; `with_phase`: the no-shadow row applies (mapped span only); the
    /// rows are named by the lab numbers of `roles`.
    pub fn new(part: PartKind, with_phase: bool, roles: crate::roles::Roles) -> Self {
        Self {
            roles,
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
        let n = names(self.roles);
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
                .take_while(|s| *s < dur - crate::tolerance::TIME_S)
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
    let mut acc = SpanAccumulator::new(kind, with_phase, ev.facility().roles);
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
pub(crate) fn at_rest_along_rail(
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
    let mut acc = SpanAccumulator::new(PartKind::Approach, false, fac.roles);
    let model = LegModel::new(fac, scale, hemisphere);
    // The "time" of a rail-move check is the rail position [m].
    at_rest_along_rail(model.evaluator(), &fac.parks(), a, b, step, |s, g| acc.put(s, g));
    acc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
