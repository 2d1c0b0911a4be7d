//! Controller rehearsal: replay the exported goals of a run (coordinated JointTrajectory
//! messages, one per goal, sent one after the other) the way ros2_controllers'
//! joint_trajectory_controller interpolates them, run the project's FK on the result and judge
//! it with the one verdict.
//!
//! Interpolation, per axis between consecutive points `(p, v, a)` of a goal at `t_i`, `t_{i+1}`
//! (`h = t_{i+1} - t_i` from the whole nanoseconds, local `s` in `[0, h]`): the quintic Hermite
//! polynomial matching position, velocity and acceleration at both ends when the points carry
//! accelerations (`c3 = (20 dp - (8 v1 + 12 v0) h - (3 a0 - a1) h^2) / (2 h^3)`,
//! `c4 = (-30 dp + (14 v1 + 16 v0) h + (3 a0 - 2 a1) h^2) / (2 h^4)`,
//! `c5 = (12 dp - 6 (v1 + v0) h - (a0 - a1) h^2) / (2 h^5)`), the cubic Hermite otherwise. Goal
//! `g + 1` starts when goal `g` ends (its first point is goal `g`'s last, at rest: a goal whose
//! first point is not is a violation, as MotoROS2 refuses it). The controller samples at its
//! update rate (250 Hz here), and the rehearsal also at every exported point and trigger time.
//!
//! Reports (facility frame F, m and rad inside, mm and deg in the text):
//! - at every trigger time: the camera-to-mockup relative pose of the replay against the
//!   frame's label ([`crate::robot::frames`]; error in mm and deg per frame, each within
//!   `[motion] frame_tolerance_m`, `frame_tolerance_deg` or the run is refused); the camera and
//!   mockup poses from FK (robot 1 through the camera mount, robot 2 through the plug) against
//!   the labels' (FK of the mapped joints, [`crate::mapping::payload_poses`]) and against the
//!   mapped poses (`cam_*`, `tgt_*` of `trajectory.csv`);
//! - at every mapped sample time: the camera and mockup against their mapped poses (FK of the
//!   mapped joints), split into the frames' samples and the samples the knot reduction dropped
//!   ([`crate::robot::knots`]): the tolerance reached;
//! - between samples of the mapped span: the same poses against the mission interpolated at the
//!   same facility time (cubic Hermite through the mapped positions with three-point
//!   finite-difference tangents; attitudes along the geodesic between samples);
//! - the worst row of every constraint group in every part and every violated row
//!   ([`crate::robot::verdict::rows_on_rail`], the no-shadow row only in the mapped span);
//! - the peak |acceleration| and |jerk| of every axis against `[motion]`'s limits (exact per
//!   segment: [`Poly::acc_jerk_peaks`], the quantity the mapping's rows bound);
//! - the points of every goal against `[motion] max_goal_points`.
//!
//! The rail is replayed like every axis, and robot 1's base stands where the replayed rail puts
//! it (FK and rows: [`crate::robot::verdict::payload_on_rail`], [`rows_on_rail`]). When the
//! piece's rail follows a curve the rehearsal also reports the rail's travel and peak speed
//! against `[0, travel]` and `[motion] rail_max_speed` ([`RailRehearsal`]; a breach is a
//! violation), and the figure plots its speed ratio.

use crate::constraints::{Evaluator, GROUPS, GROUP_NAMES, GROUP_RANGES};
pub use crate::interp::hermite;
use crate::leg::LegModel;
use crate::products::{MappedPiece, TrajectoryRow};
pub use crate::robot::frames::PoseError;
use crate::robot::frames::{label_of, relative_pose_error, FrameError};
use crate::robot::msg::JointTrajectory;
pub use crate::robot::poly::RATE_HZ;
use crate::robot::poly::{ns, position_range, secs, AxisLimits, Interpolation, PartKind, Poly, AXES, RAIL_TOL};
use crate::robot::run::{GoalKind, Run};
use crate::robot::verdict::{
    payload_on_rail, rows_on_rail, split, GroupWorst, SpanAccumulator, SpanCheck, ViolatedRow, Violation,
};
use crate::rotation::{angle_between, Pose};
use nalgebra::{UnitQuaternion, Vector3};

/// Why a rehearsal cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RehearsalError {
    #[error("leg {leg}: {message}")]
    Message { leg: String, message: String },
}

/// Peak of one quantity over the axes of a part.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AxisPeak {
    pub axis: String,
    pub value: f64,
    pub limit: f64,
    /// value / limit.
    pub ratio: f64,
}

/// One part of the rehearsal.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PartRehearsal {
    pub part: PartKind,
    pub t0: f64,
    pub t1: f64,
    pub steps: usize,
    pub groups: Vec<GroupWorst>,
    pub first_violation: Option<GroupWorst>,
    /// Every violated row of the part.
    pub violated: Vec<ViolatedRow>,
    pub peak_acceleration: AxisPeak,
    pub peak_jerk: AxisPeak,
}

/// One frame's label error: the camera-to-mockup relative pose of the replay at the trigger
/// time against the label (FK of the mapped joints).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FrameCheck {
    pub frame: usize,
    pub sample: usize,
    /// Trigger time [s from the run's start].
    pub t: f64,
    pub position_mm: f64,
    pub angle_deg: f64,
}

/// The replayed trajectory at the mapped samples against their mapped poses (FK of the mapped
/// joints): the tolerance the knots reached.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Default)]
pub struct KnotDeviation {
    /// At the frames' samples [m, rad].
    pub at_frames: PoseError,
    /// At the samples not exported (dropped by the knot reduction) [m, rad].
    pub at_dropped: PoseError,
    pub dropped: usize,
}

/// Points of one replayed goal.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GoalRehearsal {
    pub goal: String,
    pub points: usize,
    /// `[motion] max_goal_points`.
    pub limit: usize,
    /// Start and end [s from the run's start].
    pub t0: f64,
    pub t1: f64,
}

/// The rehearsal of one piece (`<stem>_rehearsal.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Rehearsal {
    pub leg: String,
    pub rate_hz: f64,
    pub interpolation: &'static str,
    pub duration_s: f64,
    pub controller_steps: usize,
    pub triggers: usize,
    pub goals: Vec<GoalRehearsal>,
    /// Every frame's camera-to-mockup relative pose error, and the worst [mm, deg].
    pub frames: Vec<FrameCheck>,
    pub worst_frame_mm: f64,
    pub worst_frame_deg: f64,
    /// `[motion] frame_tolerance_m` (in mm) and `frame_tolerance_deg`.
    pub frame_tolerance_mm: f64,
    pub frame_tolerance_deg: f64,
    /// At the trigger times: FK of the replay against the labels (FK of the mapped joints).
    pub trigger_vs_labels: PoseError,
    /// At the trigger times: against the mapped poses (`cam_*`, `tgt_*`).
    pub trigger_vs_mapped: PoseError,
    /// At every mapped sample: against the mapped poses (frames' samples, dropped samples).
    pub knots: KnotDeviation,
    /// Between samples of the mapped span: against the mission interpolated at the same time.
    pub between_samples: PoseError,
    pub parts: Vec<PartRehearsal>,
    /// The rail's replay, when the piece's rail follows a curve (absent: the rail stands).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rail: Option<RailRehearsal>,
    /// Why the piece is not runnable (empty: it is): every violated row of every part, every
    /// axis over its acceleration or jerk limit, the rail, the frames, the goals.
    pub violations: Vec<Violation>,
}

/// The replayed rail of a piece whose rail follows a curve: its range against the travel and
/// its peak speed against `[motion] rail_max_speed` (exact per segment: [`Poly::peaks`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RailRehearsal {
    /// Least and largest rail position over the replay [m], and the travel `[0, travel]`.
    pub min_m: f64,
    pub max_m: f64,
    pub travel_m: f64,
    /// Peak |speed| [m/s], the limit and their ratio.
    pub peak_speed: f64,
    pub speed_limit: f64,
    pub speed_ratio: f64,
}

impl Rehearsal {
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }
}

/// Per-sample series for the figure: time [s], worst row per group, max |a|/limit and
/// |jerk|/limit over the axes.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    pub t: Vec<f64>,
    pub group_worst: Vec<[f64; GROUPS]>,
    pub acc_ratio: Vec<f64>,
    pub jerk_ratio: Vec<f64>,
    /// |rail speed| / limit per step (filled only when the rail follows a curve).
    pub rail_speed_ratio: Vec<f64>,
}

/// The replayed trajectory: the points' times [ns from the run's start] and the segment
/// polynomials per axis in [`AXES`] order between consecutive points of a goal.
struct Replay {
    t_ns: Vec<i64>,
    t: Vec<f64>,
    seg: Vec<[Poly; AXES]>,
    interpolation: Interpolation,
}

impl Replay {
    /// The goals `goals`, in order, back to back; `joins`: where a goal does not start at the
    /// state the one before ends in (goal index, largest difference).
    fn new(
        goals: &[JointTrajectory],
        leg: &str,
        names: [&'static str; AXES],
    ) -> Result<(Self, Vec<(usize, f64)>), RehearsalError> {
        let bad = |message: String| RehearsalError::Message {
            leg: leg.to_string(),
            message,
        };
        if goals.is_empty() {
            return Err(bad("no goal".into()));
        }
        let quintic = !goals[0].points.first().is_some_and(|p| p.accelerations.is_empty());
        let interpolation = if quintic {
            Interpolation::Quintic
        } else {
            Interpolation::Cubic
        };
        let mut rp = Replay {
            t_ns: vec![],
            t: vec![],
            seg: vec![],
            interpolation,
        };
        let mut joins = Vec::new();
        let mut offset = 0i64;
        let mut last: Option<[[f64; 3]; AXES]> = None;
        for (gi, m) in goals.iter().enumerate() {
            let bad_goal = |message: String| bad(format!("goal {}: {message}", gi + 1));
            crate::robot::msg::check(m).map_err(|e| bad_goal(e.to_string()))?;
            let idx: Vec<usize> = names
                .iter()
                .map(|n| {
                    m.joint_names
                        .iter()
                        .position(|x| x == n)
                        .ok_or_else(|| bad_goal(format!("the message has no joint `{n}`")))
                })
                .collect::<Result<_, _>>()?;
            if m.points.len() < 2 {
                return Err(bad_goal("fewer than 2 points".into()));
            }
            if m.points[0].accelerations.is_empty() == quintic {
                return Err(bad_goal("accelerations given in some goals only".into()));
            }
            let st = |k: usize| -> [[f64; 3]; AXES] {
                let p = &m.points[k];
                std::array::from_fn(|i| {
                    [
                        p.positions[idx[i]],
                        p.velocities[idx[i]],
                        if quintic { p.accelerations[idx[i]] } else { 0.0 },
                    ]
                })
            };
            let t0 = m.points[0].time_from_start.ns();
            if let Some(prev) = &last {
                let first = st(0);
                let d = (0..AXES)
                    .flat_map(|i| (0..3).map(move |c| (i, c)))
                    .map(|(i, c)| (first[i][c] - prev[i][c]).abs())
                    .fold(0.0, f64::max);
                if d > 0.0 || t0 != 0 {
                    joins.push((gi, d));
                }
            } else {
                rp.t_ns.push(offset + t0);
            }
            for k in 0..m.points.len() - 1 {
                let (a, b) = (st(k), st(k + 1));
                let (ta, tb) = (m.points[k].time_from_start.ns(), m.points[k + 1].time_from_start.ns());
                let h = secs(tb - ta);
                rp.seg
                    .push(std::array::from_fn(|i| interpolation.segment(a[i], b[i], h)));
                rp.t_ns.push(offset + tb - t0);
            }
            offset += m.points.last().expect("two points").time_from_start.ns() - t0;
            last = Some(st(m.points.len() - 1));
        }
        rp.t = rp.t_ns.iter().map(|t| secs(*t)).collect();
        Ok((rp, joins))
    }

    /// Segment index and local time of `t` (the later segment at a point; the last point holds
    /// after the end).
    fn locate(&self, t: f64) -> (usize, f64) {
        let k = match self.t.binary_search_by(|x| x.partial_cmp(&t).expect("finite times")) {
            Ok(k) => k,
            Err(k) => k.saturating_sub(1),
        };
        let k = k.min(self.seg.len() - 1);
        (k, (t - self.t[k]).clamp(0.0, self.seg[k][0].dur))
    }

    /// Position, velocity, acceleration and jerk of every axis at `t`.
    fn at(&self, t: f64) -> [[f64; 4]; AXES] {
        let (k, s) = self.locate(t);
        std::array::from_fn(|i| self.seg[k][i].eval(s))
    }
}

fn pose_diff(a: &Pose, b: &Pose) -> (f64, f64) {
    ((a.p - b.p).norm(), angle_between(&a.r, &b.r))
}

/// The mission's pose at local fraction `u` of the segment `k..k+1`: cubic Hermite positions
/// with finite-difference tangents `m`, geodesic attitude.
fn mission_between(p: &[Pose], m: &[Vector3<f64>], t: &[f64], k: usize, u: f64) -> Pose {
    let h = t[k + 1] - t[k];
    let (h00, h10, h01, h11) = (
        2.0 * u.powi(3) - 3.0 * u * u + 1.0,
        u.powi(3) - 2.0 * u * u + u,
        -2.0 * u.powi(3) + 3.0 * u * u,
        u.powi(3) - u * u,
    );
    let pos = p[k].p * h00 + m[k] * (h10 * h) + p[k + 1].p * h01 + m[k + 1] * (h11 * h);
    let qa = UnitQuaternion::from_matrix(&p[k].r);
    let qb = UnitQuaternion::from_matrix(&p[k + 1].r);
    let q = qa.slerp(&qb, u);
    Pose::new(*q.to_rotation_matrix().matrix(), pos)
}

/// Three-point finite-difference tangents of positions at times `t`.
fn tangents(p: &[Pose], t: &[f64]) -> Vec<Vector3<f64>> {
    let n = p.len();
    (0..n)
        .map(|k| {
            if n < 3 {
                return (p[n - 1].p - p[0].p) / (t[n - 1] - t[0]);
            }
            let (m, [w0, w1, w2]) = crate::interp::derivative_stencil(t, k);
            p[m - 1].p * w0 + p[m].p * w1 + p[m + 1].p * w2
        })
        .collect()
}

/// Rehearse the exported goals `goals` (parsed from the written file, in order) of the planned
/// `run` of piece `p`, whose mapped rows are `rows` (`trajectory.csv`).
/// Compiles the piece's model; [`rehearse_on`] takes one the caller has.
pub fn rehearse(
    p: &MappedPiece,
    rows: &[TrajectoryRow],
    run: &Run,
    goals: &[JointTrajectory],
) -> Result<(Rehearsal, Trace), RehearsalError> {
    rehearse_on(p, &p.model(), rows, run, goals)
}

/// [`rehearse`] on the piece's model `model` ([`MappedPiece::model`]).
pub fn rehearse_on(
    p: &MappedPiece,
    model: &LegModel,
    rows: &[TrajectoryRow],
    run: &Run,
    goals: &[JointTrajectory],
) -> Result<(Rehearsal, Trace), RehearsalError> {
    let (rp, joins) = Replay::new(goals, &p.leg, run.names)?;
    let ev = model.evaluator();
    let mo = &p.facility.motion;
    let cx = Rehearsing {
        p,
        model,
        ev,
        run,
        rp: &rp,
        lim: AxisLimits::of(mo, &p.facility.arm_preset().spec),
        moving: p.rail_moves(),
    };
    let bad = |message: String| RehearsalError::Message {
        leg: p.leg.clone(),
        message,
    };
    if rows.len() != p.len() {
        return Err(bad(format!("{} trajectory rows for {} samples", rows.len(), p.len())));
    }
    if goals.len() != run.goals.len() {
        return Err(bad(format!(
            "{} goals written for {} planned",
            goals.len(),
            run.goals.len()
        )));
    }
    let mut violations: Vec<Violation> = joins.iter().map(|(gi, d)| join_violation(run, *gi, *d)).collect();
    let tr = cx.triggers(rows);
    let (ftol_m, ftol_deg) = (mo.frame_tolerance_m, mo.frame_tolerance_deg);
    violations.extend(frame_violation(&tr.frames, ftol_m, ftol_deg));
    let knots = cx.knot_deviation();
    let (times, dur) = cx.controller_times();
    let (accs, between, trace) = cx.replay(rows, &times);
    let peaks = cx.segment_peaks();
    let parts: Vec<PartRehearsal> = accs
        .into_iter()
        .zip(&peaks)
        .map(|(acc, (pa, pj))| cx.part_rehearsal(acc.finish(), pa, pj, &mut violations))
        .collect();
    let rail = cx.moving.then(|| cx.rail_rehearsal());
    if let Some(r) = &rail {
        violations.extend(rail_violations(r));
    }
    let goal_reports: Vec<GoalRehearsal> = goals
        .iter()
        .zip(&run.goals)
        .map(|(m, g)| GoalRehearsal {
            goal: g.kind.name().to_string(),
            points: m.points.len(),
            limit: mo.max_goal_points,
            t0: secs(g.t0_ns()),
            t1: secs(g.t1_ns()),
        })
        .collect();
    Ok((
        Rehearsal {
            leg: p.leg.clone(),
            rate_hz: RATE_HZ,
            interpolation: if rp.interpolation == Interpolation::Quintic {
                "quintic Hermite (positions, velocities, accelerations)"
            } else {
                "cubic Hermite (positions, velocities)"
            },
            duration_s: dur,
            controller_steps: times.len(),
            triggers: run.triggers.len(),
            goals: goal_reports,
            frames: tr.frames,
            worst_frame_mm: 1e3 * tr.worst_frame.position_m,
            worst_frame_deg: tr.worst_frame.angle_rad.to_degrees(),
            frame_tolerance_mm: 1e3 * ftol_m,
            frame_tolerance_deg: ftol_deg,
            trigger_vs_labels: tr.vs_labels,
            trigger_vs_mapped: tr.vs_mapped,
            knots,
            between_samples: between,
            parts,
            rail,
            violations,
        },
        trace,
    ))
}

/// A goal that does not start at rest where the one before ends (largest difference `d`).
fn join_violation(run: &Run, gi: usize, d: f64) -> Violation {
    Violation::other(
        &format!("goal.{}", run.goals[gi].kind.name()),
        "goal.start",
        "goal",
        "rehearsal",
        format!(
            "goal {} ({}) does not start at rest where goal {} ends (largest difference {d:.3e}): MotoROS2 refuses it",
            gi + 1,
            run.goals[gi].kind.name(),
            gi
        ),
    )
    .with_value(d, "")
}

/// The frames off their labels by more than the frame tolerance `ftol_m` [m], `ftol_deg` [deg]
/// (one violation, the worst frame named), if any.
fn frame_violation(frames: &[FrameCheck], ftol_m: f64, ftol_deg: f64) -> Option<Violation> {
    let off: Vec<&FrameCheck> = frames
        .iter()
        .filter(|f| f.position_mm > 1e3 * ftol_m || f.angle_deg > ftol_deg)
        .collect();
    let f = off
        .iter()
        .max_by(|a, b| (a.position_mm / ftol_m).total_cmp(&(b.position_mm / ftol_m)))?;
    Some(
        Violation::other(
            "mapped",
            "frame.relative_pose",
            "frame",
            "rehearsal",
            format!(
                "{} of {} frames' labels are off by more than {} mm or {} deg (camera-to-mockup relative pose; worst: frame {} at {:.3} mm, {:.4} deg)",
                off.len(),
                frames.len(),
                1e3 * ftol_m,
                ftol_deg,
                f.frame,
                f.position_mm,
                f.angle_deg
            ),
        )
        .with_value(f.position_mm, "mm")
        .at(f.t),
    )
}

/// The replayed rail outside its travel or over its speed limit.
fn rail_violations(r: &RailRehearsal) -> Vec<Violation> {
    let mut violations = Vec::new();
    if r.min_m < -RAIL_TOL || r.max_m > r.travel_m + RAIL_TOL {
        let out = (-r.min_m).max(r.max_m - r.travel_m);
        violations.push(
            Violation::other(
                "rail",
                "rail.travel",
                "rail",
                "rehearsal",
                format!(
                    "the replay moves the rail over [{:.4}, {:.4}] m, outside the travel [0, {}] m",
                    r.min_m, r.max_m, r.travel_m
                ),
            )
            .with_value(out, "m"),
        );
    }
    if r.speed_ratio > 1.0 + crate::tolerance::RELATIVE {
        let mut v = Violation::other(
            "rail",
            "rail.speed",
            "rail",
            "rehearsal",
            format!("peak speed {:.4} m/s, limit {:.4}", r.peak_speed, r.speed_limit),
        )
        .with_value(r.peak_speed, "m/s");
        v.limit = Some(r.speed_limit);
        violations.push(v);
    }
    violations
}

/// The peak |acceleration| or |jerk| of an axis over a part, and where [s from the run's start].
type Peak = (f64, f64);

/// What the rehearsal judges at the trigger times.
struct TriggerChecks {
    vs_labels: PoseError,
    vs_mapped: PoseError,
    frames: Vec<FrameCheck>,
    worst_frame: FrameError,
}

/// One rehearsal: the piece, its evaluator, the planned run and its replay.
struct Rehearsing<'a> {
    p: &'a MappedPiece,
    model: &'a LegModel,
    ev: &'a Evaluator,
    run: &'a Run,
    rp: &'a Replay,
    lim: AxisLimits,
    /// Whether the piece's rail follows a curve.
    moving: bool,
}

impl Rehearsing<'_> {
    /// FK of both robots, robot 1's base where the rail at `rail` [m] puts it (the one FK of the
    /// labels when the rail stands at the piece's position).
    fn fk(&self, rail: f64, q: &[[f64; 6]; 2]) -> (Pose, Pose) {
        let p = self.p;
        if self.moving {
            payload_on_rail(self.ev, rail, q)
        } else {
            self.model.payload_poses(&q[0], &q[1], p.facility.rail.position)
        }
    }

    /// The part that holds time `t` [s].
    fn part_of(&self, t: f64) -> usize {
        let run = self.run;
        run.parts
            .iter()
            .position(|pt| t <= secs(pt.t1_ns))
            .unwrap_or(run.parts.len() - 1)
    }

    /// Triggers: the relative pose against the label; camera and mockup against the labels and
    /// the mapped poses.
    fn triggers(&self, rows: &[TrajectoryRow]) -> TriggerChecks {
        let (p, ev, rp) = (self.p, self.ev, self.rp);
        let mut vs_labels = PoseError::default();
        let mut vs_mapped = PoseError::default();
        let mut frames = Vec::new();
        let mut worst_frame = FrameError::default();
        for tr in &self.run.triggers {
            let t = secs(tr.t_ns);
            let e = rp.at(t);
            let (q, _) = split(&e.map(|x| x[0]), &e.map(|x| x[1]));
            let (cam, tgt) = self.fk(e[0][0], &q);
            let (lc, lt) = self.fk(p.rail_state(tr.sample)[0], &[p.q[0][tr.sample], p.q[1][tr.sample]]);
            vs_labels.take(pose_diff(&cam, &lc), pose_diff(&tgt, &lt));
            let r = &rows[tr.sample];
            vs_mapped.take(pose_diff(&cam, &r.camera()), pose_diff(&tgt, &r.target()));
            let fe = relative_pose_error(ev, e[0][0], &q, &label_of(ev, p, tr.sample));
            worst_frame = worst_frame.max(fe);
            frames.push(FrameCheck {
                frame: tr.frame,
                sample: tr.sample,
                t,
                position_mm: 1e3 * fe.position_m,
                angle_deg: fe.angle_rad.to_degrees(),
            });
        }
        TriggerChecks {
            vs_labels,
            vs_mapped,
            frames,
            worst_frame,
        }
    }

    /// The mapped samples against their mapped poses (FK of the mapped joints): the frames'
    /// samples and the dropped ones.
    fn knot_deviation(&self) -> KnotDeviation {
        let (p, run, rp) = (self.p, self.run, self.rp);
        let mapped = run.part(PartKind::Mapped);
        let exported: std::collections::BTreeSet<usize> = run
            .goal(GoalKind::Run)
            .points
            .iter()
            .filter_map(|pt| pt.sample)
            .collect();
        let trig: std::collections::BTreeSet<usize> = run.triggers.iter().map(|t| t.sample).collect();
        let mut knots = KnotDeviation::default();
        for k in 0..p.len() {
            let t = secs(mapped.t0_ns + ns(p.time_from_start(k)));
            let e = rp.at(t);
            let (q, _) = split(&e.map(|x| x[0]), &e.map(|x| x[1]));
            let (cam, tgt) = self.fk(e[0][0], &q);
            let (lc, lt) = self.fk(p.rail_state(k)[0], &[p.q[0][k], p.q[1][k]]);
            let d = PoseError::of(&cam, &tgt, &lc, &lt);
            if trig.contains(&k) {
                knots.at_frames = knots.at_frames.max(d);
            }
            if !exported.contains(&k) {
                knots.at_dropped = knots.at_dropped.max(d);
                knots.dropped += 1;
            }
        }
        knots
    }

    /// The controller's steps: 250 Hz over the run, every exported point and trigger time; and
    /// the run's duration [s].
    fn controller_times(&self) -> (Vec<f64>, f64) {
        let rp = self.rp;
        let dur = secs(*rp.t_ns.last().expect("points"));
        let n_steps = (dur * RATE_HZ).floor() as usize;
        let mut times: Vec<f64> = (0..=n_steps).map(|k| k as f64 / RATE_HZ).collect();
        times.extend(self.run.triggers.iter().map(|t| secs(t.t_ns)));
        times.extend(rp.t.iter().copied());
        times.push(dur);
        times.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        // A grid time within 1 ns of a point's time is that time (no near-zero chord steps).
        times.dedup_by(|b, a| (*b - *a).abs() < crate::tolerance::TIME_S);
        (times, dur)
    }

    /// Every controller step `times`: the rows into each part's accumulator, the poses between
    /// samples of the mapped span against the mission interpolated, the figure's trace.
    fn replay(&self, rows: &[TrajectoryRow], times: &[f64]) -> (Vec<SpanAccumulator>, PoseError, Trace) {
        let (p, run, rp, lim) = (self.p, self.run, self.rp, &self.lim);
        let mapped = run.part(PartKind::Mapped);
        let (tm0, tm1) = (secs(mapped.t0_ns), secs(mapped.t1_ns));
        let tf: Vec<f64> = (0..p.len()).map(|k| tm0 + p.time_from_start(k)).collect();
        let cams: Vec<Pose> = rows.iter().map(|r| r.camera()).collect();
        let tgts: Vec<Pose> = rows.iter().map(|r| r.target()).collect();
        let (mc, mt) = (tangents(&cams, &tf), tangents(&tgts, &tf));

        let mut accs: Vec<SpanAccumulator> = run
            .parts
            .iter()
            .map(|pt| SpanAccumulator::new(pt.kind, pt.kind == PartKind::Mapped, p.facility.roles))
            .collect();
        let mut between = PoseError::default();
        let mut trace = Trace::default();
        let mut prev: Option<([[f64; 6]; 2], f64)> = None;
        for &t in times {
            let e = rp.at(t);
            let (q, qd) = split(&e.map(|x| x[0]), &e.map(|x| x[1]));
            let chord = prev.map(|(qp, tp)| {
                let h = t - tp;
                [0, 1].map(|r| std::array::from_fn(|j| (q[r][j] - qp[r][j]) / h))
            });
            let (g, _) = rows_on_rail(self.ev, e[0][0], e[0][1], &q, &qd, chord.as_ref());
            let pi = self.part_of(t);
            accs[pi].put(t, &g);
            prev = Some((q, t));
            if t > tm0 && t < tm1 {
                let k = match tf.binary_search_by(|x| x.partial_cmp(&t).expect("finite")) {
                    Ok(k) => k.min(p.len() - 2),
                    Err(k) => k - 1,
                };
                let u = (t - tf[k]) / (tf[k + 1] - tf[k]);
                let (cam, tgt) = self.fk(e[0][0], &q);
                let rc = mission_between(&cams, &mc, &tf, k, u);
                let rt = mission_between(&tgts, &mt, &tf, k, u);
                between.take(pose_diff(&cam, &rc), pose_diff(&tgt, &rt));
            }
            let mut gw = [f64::NEG_INFINITY; GROUPS];
            for (gi, (a, b)) in GROUP_RANGES.iter().enumerate() {
                gw[gi] = g[*a..*b]
                    .iter()
                    .map(|v| crate::constraints::sanitize(*v))
                    .fold(f64::NEG_INFINITY, f64::max);
            }
            trace.t.push(t);
            trace.group_worst.push(gw);
            trace
                .acc_ratio
                .push((0..AXES).map(|i| e[i][2].abs() / lim.acc[i]).fold(0.0, f64::max));
            trace
                .jerk_ratio
                .push((0..AXES).map(|i| e[i][3].abs() / lim.jerk[i]).fold(0.0, f64::max));
            if self.moving {
                trace.rail_speed_ratio.push(e[0][1].abs() / lim.speed[0]);
            }
        }
        (accs, between, trace)
    }

    /// Exact peaks per segment (and where), assigned to the part that holds the segment's
    /// midpoint: per part, every axis' peak acceleration and peak jerk.
    fn segment_peaks(&self) -> Vec<([Peak; AXES], [Peak; AXES])> {
        let rp = self.rp;
        let mut peaks = vec![([(0.0f64, 0.0f64); AXES], [(0.0f64, 0.0f64); AXES]); self.run.parts.len()];
        for (k, seg) in rp.seg.iter().enumerate() {
            let pi = self.part_of(0.5 * (rp.t[k] + rp.t[k + 1]));
            for (i, poly) in seg.iter().enumerate() {
                let [a, j] = poly.acc_jerk_peaks();
                let mid = 0.5 * (rp.t[k] + rp.t[k + 1]);
                if a > peaks[pi].0[i].0 {
                    peaks[pi].0[i] = (a, mid);
                }
                if j > peaks[pi].1[i].0 {
                    peaks[pi].1[i] = (j, mid);
                }
            }
        }
        peaks
    }

    /// One part's rehearsal from its verdict `c` and its peaks `pa`, `pj`; its violated rows and
    /// every axis over its acceleration or jerk limit go into `violations`.
    fn part_rehearsal(
        &self,
        c: SpanCheck,
        pa: &[Peak; AXES],
        pj: &[Peak; AXES],
        violations: &mut Vec<Violation>,
    ) -> PartRehearsal {
        let (lim, names) = (&self.lim, self.run.names);
        let peak = |v: &[Peak; AXES], l: &[f64; AXES]| -> AxisPeak {
            let i = (0..AXES)
                .max_by(|&a, &b| (v[a].0 / l[a]).total_cmp(&(v[b].0 / l[b])))
                .expect("13 axes");
            AxisPeak {
                axis: names[i].to_string(),
                value: v[i].0,
                limit: l[i],
                ratio: v[i].0 / l[i],
            }
        };
        let part = c.part;
        violations.extend(c.violated.iter().map(|v| Violation::of_row(part, v, "rehearsal")));
        // The mapped span's accelerations come from the mapping; the limits bind the parts
        // this plan adds and the mapped span alike: every axis over its limit.
        for (what, pk, l, unit_rail, unit) in [
            ("acceleration", pa, &lim.acc, "m/s^2", "rad/s^2"),
            ("jerk", pj, &lim.jerk, "m/s^3", "rad/s^3"),
        ] {
            for i in 0..AXES {
                if pk[i].0 > l[i] * (1.0 + crate::tolerance::RELATIVE) {
                    violations.push(Violation::limit(
                        part,
                        what,
                        names[i],
                        pk[i].0,
                        l[i],
                        if i == 0 { unit_rail } else { unit },
                        pk[i].1,
                    ));
                }
            }
        }
        PartRehearsal {
            part,
            t0: c.t0,
            t1: c.t1,
            steps: c.steps,
            groups: c.groups,
            first_violation: c.first_violation,
            violated: c.violated,
            peak_acceleration: peak(pa, &lim.acc),
            peak_jerk: peak(pj, &lim.jerk),
        }
    }

    /// The replayed rail's range and peak speed (a piece whose rail follows a curve).
    fn rail_rehearsal(&self) -> RailRehearsal {
        let travel = self.p.facility.rail.travel;
        let (mut lo, mut hi, mut v) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for seg in &self.rp.seg {
            let [a, b] = position_range(&seg[0]);
            lo = lo.min(a);
            hi = hi.max(b);
            v = v.max(seg[0].peaks()[0]);
        }
        RailRehearsal {
            min_m: lo,
            max_m: hi,
            travel_m: travel,
            peak_speed: v,
            speed_limit: self.lim.speed[0],
            speed_ratio: v / self.lim.speed[0],
        }
    }
}

/// The short Markdown report of a rehearsal.
pub fn markdown(r: &Rehearsal) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "# Controller rehearsal: leg {}\n", r.leg);
    let _ = writeln!(
        s,
        "{} at {} Hz, at every exported point and the {} trigger times, {:.3} s, {} controller steps; FK of both robots, the one verdict at every step.\n",
        r.interpolation, r.rate_hz, r.triggers, r.duration_s, r.controller_steps
    );
    let goals: Vec<String> = r
        .goals
        .iter()
        .map(|g| format!("{} {} points ({:.2}–{:.2} s)", g.goal, g.points, g.t0, g.t1))
        .collect();
    let _ = writeln!(
        s,
        "Goals, sent in order (each from rest to rest; at most {} points): {}.\n",
        r.goals.first().map_or(0, |g| g.limit),
        goals.join(", ")
    );
    let _ = writeln!(
        s,
        "Frames: the camera-to-mockup relative pose at the {} triggers against the labels: worst {:.3e} mm, {:.3e} deg (tolerance {} mm, {} deg).\n",
        r.frames.len(),
        r.worst_frame_mm,
        r.worst_frame_deg,
        r.frame_tolerance_mm,
        r.frame_tolerance_deg
    );
    let _ = writeln!(
        s,
        "**{}**{}\n",
        if r.passed() { "runnable" } else { "NOT runnable" },
        if r.passed() {
            String::new()
        } else {
            format!(
                ": {}",
                r.violations
                    .iter()
                    .map(|v| v.text.as_str())
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        }
    );
    let _ = writeln!(s, "| poses | camera [mm] | camera [deg] | mockup [mm] | mockup [deg] |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for (what, e) in [
        ("at triggers vs labels (FK of mapped joints)", &r.trigger_vs_labels),
        ("at triggers vs mapped poses (cam_*, tgt_*)", &r.trigger_vs_mapped),
        (
            "at the frames' samples vs mapped (FK of mapped joints)",
            &r.knots.at_frames,
        ),
        ("at the dropped samples vs mapped (knot reduction)", &r.knots.at_dropped),
        ("between samples vs mission interpolated", &r.between_samples),
    ] {
        let _ = writeln!(
            s,
            "| {what} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |",
            1e3 * e.camera_m,
            e.camera_rad.to_degrees(),
            1e3 * e.mockup_m,
            e.mockup_rad.to_degrees()
        );
    }
    if let Some(rl) = &r.rail {
        let _ = writeln!(
            s,
            "\nRail (follows the leg's curve): {:.4} m .. {:.4} m of [0, {}] m, peak speed {:.4} m/s ({:.3} of the limit {} m/s).",
            rl.min_m, rl.max_m, rl.travel_m, rl.peak_speed, rl.speed_ratio, rl.speed_limit
        );
    }
    let _ = writeln!(s);
    let mut hdr = String::from("| part | time [s] |");
    let mut sep = String::from("|---|---|");
    for g in GROUP_NAMES {
        hdr.push_str(&format!(" {g} |"));
        sep.push_str("---|");
    }
    hdr.push_str(" peak acc / limit | peak jerk / limit |");
    sep.push_str("---|---|");
    let _ = writeln!(
        s,
        "Worst row of each group (<= 0 holds; no_shadow only where frames are taken):\n"
    );
    let _ = writeln!(s, "{hdr}\n{sep}");
    for p in &r.parts {
        let mut line = format!("| {} | {:.2}–{:.2} |", p.part.name(), p.t0, p.t1);
        for g in GROUP_NAMES {
            match p.groups.iter().find(|x| x.group == g) {
                Some(w) => line.push_str(&format!(" {:.4} |", w.value)),
                None => line.push_str(" n/a |"),
            }
        }
        line.push_str(&format!(
            " {:.3} ({}) | {:.3} ({}) |",
            p.peak_acceleration.ratio, p.peak_acceleration.axis, p.peak_jerk.ratio, p.peak_jerk.axis
        ));
        let _ = writeln!(s, "{line}");
    }
    s
}
