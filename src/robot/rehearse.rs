//! Controller rehearsal: replay an exported coordinated JointTrajectory the way
//! ros2_controllers' joint_trajectory_controller interpolates it, run the project's FK on the
//! result and judge it with the one verdict.
//!
//! Interpolation, per axis between consecutive points `(p, v, a)` at `t_i`, `t_{i+1}`
//! (`h = t_{i+1} - t_i`, local `s` in `[0, h]`): the quintic Hermite polynomial matching
//! position, velocity and acceleration at both ends when the points carry accelerations
//! (`c3 = (20 dp - (8 v1 + 12 v0) h - (3 a0 - a1) h^2) / (2 h^3)`,
//! `c4 = (-30 dp + (14 v1 + 16 v0) h + (3 a0 - 2 a1) h^2) / (2 h^4)`,
//! `c5 = (12 dp - 6 (v1 + v0) h - (a0 - a1) h^2) / (2 h^5)`), the cubic Hermite otherwise; the
//! controller samples it at its update rate (250 Hz here) and at every trigger time.
//!
//! Reports (facility frame F, m and rad inside, mm and deg in the text):
//! - at every trigger time: the camera and mockup poses from FK (robot 1 through the camera
//!   mount, robot 2 through the plug) against the labels (FK of the mapped joints,
//!   [`crate::mapping::payload_poses`], what the dataset writes) and against the mapped poses
//!   (`cam_*`, `tgt_*` of `trajectory.csv`);
//! - between samples of the mapped span: the same poses against the mission interpolated at the
//!   same facility time (cubic Hermite through the mapped positions with three-point
//!   finite-difference tangents; attitudes along the geodesic between samples);
//! - the worst row of every constraint group in every part ([`crate::robot::motion::rows_at`],
//!   the no-shadow row only in the mapped span);
//! - the peak |acceleration| and |jerk| of every axis against `[motion]`'s limits (exact per
//!   segment: [`Poly::peaks`]).
//!
//! The rail is replayed like every axis, and robot 1's base stands where the replayed rail puts
//! it (FK and rows: [`crate::robot::motion::payload_on_rail`], [`rows_on_rail`]). When the
//! piece's rail follows a curve the rehearsal also reports the rail's travel and peak speed
//! against `[0, travel]` and `[motion] rail_max_speed` ([`RailRehearsal`]; a breach is a
//! violation), and the figure plots its speed ratio.

use crate::constraints::{Evaluator, GROUP_NAMES, GROUP_RANGES};
pub use crate::interp::hermite;
use crate::mapping::payload_poses;
use crate::products::{MappedPiece, TrajectoryRow};
use crate::robot::motion::{
    self, payload_on_rail, rows_on_rail, split, AxisLimits, GroupWorst, PartKind, Poly, Run, SpanAccumulator, AXES,
};
use crate::robot::ros::msg::JointTrajectory;
use crate::rotation::{angle_between, Pose};
use nalgebra::{UnitQuaternion, Vector3};

/// The controller's update rate [Hz].
pub const RATE_HZ: f64 = 250.0;

/// Largest trigger-pose difference from the labels that passes [m].
pub const TRIGGER_TOLERANCE_M: f64 = 1e-9;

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
    pub peak_acceleration: AxisPeak,
    pub peak_jerk: AxisPeak,
}

/// Worst difference of a pose from a reference.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Default)]
pub struct PoseError {
    pub camera_m: f64,
    pub camera_rad: f64,
    pub mockup_m: f64,
    pub mockup_rad: f64,
}

impl PoseError {
    fn take(&mut self, c: (f64, f64), m: (f64, f64)) {
        self.camera_m = self.camera_m.max(c.0);
        self.camera_rad = self.camera_rad.max(c.1);
        self.mockup_m = self.mockup_m.max(m.0);
        self.mockup_rad = self.mockup_rad.max(m.1);
    }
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
    /// At the trigger times: FK of the replay against the labels (FK of the mapped joints).
    pub trigger_vs_labels: PoseError,
    /// At the trigger times: against the mapped poses (`cam_*`, `tgt_*`).
    pub trigger_vs_mapped: PoseError,
    /// Between samples of the mapped span: against the mission interpolated at the same time.
    pub between_samples: PoseError,
    pub parts: Vec<PartRehearsal>,
    /// The rail's replay, when the piece's rail follows a curve (absent: the rail stands).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rail: Option<RailRehearsal>,
    /// Why the piece is not runnable (empty: it is).
    pub violations: Vec<String>,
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
    pub group_worst: Vec<[f64; 7]>,
    pub acc_ratio: Vec<f64>,
    pub jerk_ratio: Vec<f64>,
    /// |rail speed| / limit per step (filled only when the rail follows a curve).
    pub rail_speed_ratio: Vec<f64>,
}

/// The replayed trajectory: segment polynomials per axis in [`motion::AXES`] order.
struct Replay {
    t: Vec<f64>,
    seg: Vec<[Poly; AXES]>,
}

impl Replay {
    fn new(m: &JointTrajectory, leg: &str) -> Result<Self, RehearsalError> {
        let bad = |message: String| RehearsalError::Message {
            leg: leg.to_string(),
            message,
        };
        crate::robot::ros::msg::check(m).map_err(&bad)?;
        let names = motion::axis_names();
        let idx: Vec<usize> = names
            .iter()
            .map(|n| {
                m.joint_names
                    .iter()
                    .position(|x| x == n)
                    .ok_or_else(|| bad(format!("the message has no joint `{n}`")))
            })
            .collect::<Result<_, _>>()?;
        if m.points.len() < 2 {
            return Err(bad("fewer than 2 points".into()));
        }
        let quintic = !m.points[0].accelerations.is_empty();
        let t: Vec<f64> = m.points.iter().map(|p| motion::secs(p.time_from_start.ns())).collect();
        let st = |k: usize, i: usize| {
            let p = &m.points[k];
            [
                p.positions[idx[i]],
                p.velocities[idx[i]],
                if quintic { p.accelerations[idx[i]] } else { 0.0 },
            ]
        };
        let seg = (0..m.points.len() - 1)
            .map(|k| std::array::from_fn(|i| hermite(st(k, i), st(k + 1, i), t[k + 1] - t[k], quintic)))
            .collect();
        Ok(Replay { t, seg })
    }

    /// Segment index and local time of `t` (the last point holds after the end).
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
            let m = k.clamp(1, n - 2);
            let (t0, t1, t2) = (t[m - 1], t[m], t[m + 1]);
            let x = t[k];
            let w0 = (2.0 * x - t1 - t2) / ((t0 - t1) * (t0 - t2));
            let w1 = (2.0 * x - t0 - t2) / ((t1 - t0) * (t1 - t2));
            let w2 = (2.0 * x - t0 - t1) / ((t2 - t0) * (t2 - t1));
            p[m - 1].p * w0 + p[m].p * w1 + p[m + 1].p * w2
        })
        .collect()
}

/// Rehearse the coordinated message `m` (parsed from the exported file) of the planned `run`
/// of piece `p`, whose mapped rows are `rows` (`trajectory.csv`).
pub fn rehearse(
    p: &MappedPiece,
    rows: &[TrajectoryRow],
    run: &Run,
    m: &JointTrajectory,
) -> Result<(Rehearsal, Trace), RehearsalError> {
    let rp = Replay::new(m, &p.leg)?;
    let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
    let lim = AxisLimits::of(&p.facility.motion);
    let names = motion::axis_names();
    // FK of both robots, robot 1's base where the rail at `rail` [m] puts it (the one FK of the
    // labels when the rail stands at the piece's position).
    let moving = p.rail_moves();
    let fk = |rail: f64, q: &[[f64; 6]; 2]| {
        if moving {
            payload_on_rail(&ev, rail, q)
        } else {
            payload_poses(&p.facility, p.scale, p.hemisphere, &q[0], &q[1])
        }
    };
    let bad = |message: String| RehearsalError::Message {
        leg: p.leg.clone(),
        message,
    };
    if rows.len() != p.len() {
        return Err(bad(format!("{} trajectory rows for {} samples", rows.len(), p.len())));
    }

    // Triggers: against the labels (FK of the mapped joints) and the mapped poses.
    let mut vs_labels = PoseError::default();
    let mut vs_mapped = PoseError::default();
    for tr in &run.triggers {
        let e = rp.at(motion::secs(tr.t_ns));
        let (q, _) = split(&e.map(|x| x[0]), &e.map(|x| x[1]));
        let (cam, tgt) = fk(e[0][0], &q);
        let (lc, lt) = fk(p.rail_state(tr.sample)[0], &[p.q[0][tr.sample], p.q[1][tr.sample]]);
        vs_labels.take(pose_diff(&cam, &lc), pose_diff(&tgt, &lt));
        let r = &rows[tr.sample];
        vs_mapped.take(pose_diff(&cam, &r.camera()), pose_diff(&tgt, &r.target()));
    }

    // The controller's steps: 250 Hz over the run and every trigger time.
    let dur = run.duration_s();
    let n_steps = (dur * RATE_HZ).floor() as usize;
    let mut times: Vec<f64> = (0..=n_steps).map(|k| k as f64 / RATE_HZ).collect();
    times.extend(run.triggers.iter().map(|t| motion::secs(t.t_ns)));
    times.push(dur);
    times.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    // A grid time within 1 ns of a trigger time is that time (no near-zero chord steps).
    times.dedup_by(|b, a| (*b - *a).abs() < 1e-9);

    let mapped = run.part(PartKind::Mapped);
    let (tm0, tm1) = (motion::secs(mapped.t0_ns), motion::secs(mapped.t1_ns));
    let tf: Vec<f64> = (0..p.len()).map(|k| tm0 + p.time_from_start(k)).collect();
    let cams: Vec<Pose> = rows.iter().map(|r| r.camera()).collect();
    let tgts: Vec<Pose> = rows.iter().map(|r| r.target()).collect();
    let (mc, mt) = (tangents(&cams, &tf), tangents(&tgts, &tf));

    let mut accs: Vec<SpanAccumulator> = run
        .parts
        .iter()
        .map(|pt| SpanAccumulator::new(pt.kind, pt.kind == PartKind::Mapped))
        .collect();
    let part_of = |t: f64| -> usize {
        run.parts
            .iter()
            .position(|pt| t <= motion::secs(pt.t1_ns))
            .unwrap_or(run.parts.len() - 1)
    };
    let mut between = PoseError::default();
    let mut trace = Trace::default();
    let mut prev: Option<([[f64; 6]; 2], f64)> = None;
    for &t in &times {
        let e = rp.at(t);
        let (q, qd) = split(&e.map(|x| x[0]), &e.map(|x| x[1]));
        let chord = prev.map(|(qp, tp)| {
            let h = t - tp;
            [0, 1].map(|r| std::array::from_fn(|j| (q[r][j] - qp[r][j]) / h))
        });
        let (g, _) = rows_on_rail(&ev, e[0][0], e[0][1], &q, &qd, chord.as_ref());
        let pi = part_of(t);
        accs[pi].put(t, &g);
        prev = Some((q, t));
        if t > tm0 && t < tm1 {
            let k = match tf.binary_search_by(|x| x.partial_cmp(&t).expect("finite")) {
                Ok(k) => k.min(p.len() - 2),
                Err(k) => k - 1,
            };
            let u = (t - tf[k]) / (tf[k + 1] - tf[k]);
            let (cam, tgt) = fk(e[0][0], &q);
            let rc = mission_between(&cams, &mc, &tf, k, u);
            let rt = mission_between(&tgts, &mt, &tf, k, u);
            between.take(pose_diff(&cam, &rc), pose_diff(&tgt, &rt));
        }
        let mut gw = [f64::NEG_INFINITY; 7];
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
        if moving {
            trace.rail_speed_ratio.push(e[0][1].abs() / lim.speed[0]);
        }
    }

    // Exact peaks per segment, assigned to the part that holds the segment's midpoint.
    let mut peaks = vec![([0.0f64; AXES], [0.0f64; AXES]); run.parts.len()];
    for (k, seg) in rp.seg.iter().enumerate() {
        let pi = part_of(0.5 * (rp.t[k] + rp.t[k + 1]));
        for (i, poly) in seg.iter().enumerate() {
            let [_, a, j] = poly.peaks();
            peaks[pi].0[i] = peaks[pi].0[i].max(a);
            peaks[pi].1[i] = peaks[pi].1[i].max(j);
        }
    }
    let peak = |v: &[f64; AXES], l: &[f64; AXES]| -> AxisPeak {
        let i = (0..AXES)
            .max_by(|&a, &b| (v[a] / l[a]).total_cmp(&(v[b] / l[b])))
            .expect("13 axes");
        AxisPeak {
            axis: names[i].to_string(),
            value: v[i],
            limit: l[i],
            ratio: v[i] / l[i],
        }
    };
    let mut violations = Vec::new();
    let parts: Vec<PartRehearsal> = accs
        .into_iter()
        .zip(&peaks)
        .map(|(acc, (pa, pj))| {
            let c = acc.finish();
            let pr = PartRehearsal {
                part: c.part,
                t0: c.t0,
                t1: c.t1,
                steps: c.steps,
                groups: c.groups,
                first_violation: c.first_violation,
                peak_acceleration: peak(pa, &lim.acc),
                peak_jerk: peak(pj, &lim.jerk),
            };
            if let Some(v) = &pr.first_violation {
                violations.push(format!(
                    "{}: row {} = {} {} at t = {:.3} s",
                    pr.part.name(),
                    v.row,
                    crate::constraints::value_text(v.value),
                    unit_of(v.group),
                    v.t
                ));
            }
            // The mapped span's accelerations come from the mapping; the limits bind the parts
            // this plan adds and the mapped span alike.
            for (what, pk) in [("acceleration", &pr.peak_acceleration), ("jerk", &pr.peak_jerk)] {
                if pk.ratio > 1.0 + 1e-9 {
                    violations.push(format!(
                        "{}: peak {what} of {} is {:.4}, limit {:.4}",
                        pr.part.name(),
                        pk.axis,
                        pk.value,
                        pk.limit
                    ));
                }
            }
            pr
        })
        .collect();
    let rail = moving.then(|| {
        let travel = p.facility.rail.travel;
        let (mut lo, mut hi, mut v) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for seg in &rp.seg {
            let [a, b] = motion::position_range(&seg[0]);
            lo = lo.min(a);
            hi = hi.max(b);
            v = v.max(seg[0].peaks()[0]);
        }
        RailRehearsal {
            min_m: lo,
            max_m: hi,
            travel_m: travel,
            peak_speed: v,
            speed_limit: lim.speed[0],
            speed_ratio: v / lim.speed[0],
        }
    });
    if let Some(r) = &rail {
        if r.min_m < -motion::RAIL_TOL || r.max_m > r.travel_m + motion::RAIL_TOL {
            violations.push(format!(
                "rail: the replay moves the rail over [{:.4}, {:.4}] m, outside the travel [0, {}] m",
                r.min_m, r.max_m, r.travel_m
            ));
        }
        if r.speed_ratio > 1.0 + 1e-9 {
            violations.push(format!(
                "rail: peak speed {:.4} m/s, limit {:.4}",
                r.peak_speed, r.speed_limit
            ));
        }
    }
    if vs_labels.camera_m > TRIGGER_TOLERANCE_M || vs_labels.mockup_m > TRIGGER_TOLERANCE_M {
        violations.push(format!(
            "trigger poses differ from the labels by {:.3e} m (camera), {:.3e} m (mockup); tolerance {TRIGGER_TOLERANCE_M:e} m",
            vs_labels.camera_m, vs_labels.mockup_m
        ));
    }
    Ok((
        Rehearsal {
            leg: p.leg.clone(),
            rate_hz: RATE_HZ,
            interpolation: if m.points[0].accelerations.is_empty() {
                "cubic Hermite (positions, velocities)"
            } else {
                "quintic Hermite (positions, velocities, accelerations)"
            },
            duration_s: dur,
            controller_steps: times.len(),
            triggers: run.triggers.len(),
            trigger_vs_labels: vs_labels,
            trigger_vs_mapped: vs_mapped,
            between_samples: between,
            parts,
            rail,
            violations,
        },
        trace,
    ))
}

fn unit_of(group: &str) -> &'static str {
    crate::constraints::LAYOUT
        .iter()
        .find(|g| g.name == group)
        .map(|g| g.unit)
        .unwrap_or("")
}

/// The short Markdown report of a rehearsal.
pub fn markdown(r: &Rehearsal) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "# Controller rehearsal: leg {}\n", r.leg);
    let _ = writeln!(
        s,
        "{} at {} Hz and at the {} trigger times, {:.3} s, {} controller steps; FK of both robots, the one verdict at every step.\n",
        r.interpolation, r.rate_hz, r.triggers, r.duration_s, r.controller_steps
    );
    let _ = writeln!(
        s,
        "**{}**{}\n",
        if r.passed() { "runnable" } else { "NOT runnable" },
        if r.passed() {
            String::new()
        } else {
            format!(": {}", r.violations.join("; "))
        }
    );
    let _ = writeln!(s, "| poses | camera [m] | camera [deg] | mockup [m] | mockup [deg] |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for (what, e) in [
        ("at triggers vs labels (FK of mapped joints)", &r.trigger_vs_labels),
        ("at triggers vs mapped poses (cam_*, tgt_*)", &r.trigger_vs_mapped),
        ("between samples vs mission interpolated", &r.between_samples),
    ] {
        let _ = writeln!(
            s,
            "| {what} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |",
            e.camera_m,
            e.camera_rad.to_degrees(),
            e.mockup_m,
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

/// The rehearsal figure: worst row per group and the acceleration and jerk ratios over time.
pub fn figure(path: &std::path::Path, r: &Rehearsal, tr: &Trace, run: &Run) -> Result<(), crate::plot::PlotError> {
    use crate::plot::{render_lines, LinePanel, Series};
    // At most ~3000 points per series: the max over each bin (the worst is kept).
    let bins = 3000usize;
    let stride = tr.t.len().div_ceil(bins).max(1);
    let binned = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..tr.t.len())
            .step_by(stride)
            .map(|a| {
                let b = (a + stride).min(tr.t.len());
                let v = (a..b).map(f).fold(f64::NEG_INFINITY, f64::max);
                (tr.t[a], v)
            })
            .collect()
    };
    let (x0, x1) = (0.0, r.duration_s);
    let zero = |x0: f64, x1: f64| Series {
        label: "limit".into(),
        points: vec![(x0, 0.0), (x1, 0.0)],
        color: 3,
        dashed: true,
    };
    // The axis range of a panel: every solid series and the limit line `limit` (a dashed
    // series does not set the range by itself, so a limit far from the data would fall off the
    // axes), padded by 5 %.
    let with_limit = |series: &[Series], limit: f64| -> Option<(f64, f64)> {
        let (lo, hi) = series
            .iter()
            .filter(|s| !s.dashed)
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold((limit, limit), |(a, b), v| (a.min(v), b.max(v)));
        let pad = 0.05 * (hi - lo).max(1e-12);
        Some((lo - pad, hi + pad))
    };
    let bounds: Vec<String> = run
        .parts
        .iter()
        .map(|p| format!("{} {:.1}", p.part_label(), motion::secs(p.t1_ns)))
        .collect();
    // One panel per unit: the rows in metres, the joint angles and the joint speeds (shown in
    // degrees and degrees per second).
    let unit_panel = |unit: &str, shown: &str, factor: f64, title: String| -> LinePanel {
        let mut series: Vec<Series> = (0..GROUP_NAMES.len())
            .filter(|&gi| crate::constraints::LAYOUT[gi].unit == unit)
            .map(|gi| Series {
                label: GROUP_NAMES[gi].to_string(),
                points: binned(&|k| tr.group_worst[k][gi] * factor),
                color: gi,
                dashed: false,
            })
            .collect();
        series.push(zero(x0, x1));
        let y_range = with_limit(&series, 0.0);
        LinePanel {
            title,
            x_label: "time from start [s]".into(),
            y_label: format!("g (<= 0 holds) [{shown}]"),
            series,
            y_axis: crate::plot::YAxis::Linear,
            y_range,
        }
    };
    let deg = 180.0 / std::f64::consts::PI;
    let ratio_series: Vec<Series> = vec![
        Series {
            label: "acceleration".into(),
            points: binned(&|k| tr.acc_ratio[k]),
            color: 0,
            dashed: false,
        },
        Series {
            label: "jerk".into(),
            points: binned(&|k| tr.jerk_ratio[k]),
            color: 1,
            dashed: false,
        },
    ]
    .into_iter()
    // The rail's speed, when it follows a curve (its speed is no row of the verdict).
    .chain((tr.rail_speed_ratio.len() == tr.t.len()).then(|| Series {
        label: "rail speed".into(),
        points: binned(&|k| tr.rail_speed_ratio[k]),
        color: 2,
        dashed: false,
    }))
    .chain([Series {
        label: "limit".into(),
        points: vec![(x0, 1.0), (x1, 1.0)],
        color: 3,
        dashed: true,
    }])
    .collect();
    let ratio_range = with_limit(&ratio_series, 1.0);
    let panels = vec![
        unit_panel("m", "m", 1.0, "distance rows: worst per group".into()),
        unit_panel("rad", "deg", deg, "angle rows: worst per group".into()),
        unit_panel("rad/s", "deg/s", deg, "joint speed rows: worst per group".into()),
        LinePanel {
            title: "peak over the 13 axes, relative to the [motion] limit".into(),
            x_label: "time from start [s]".into(),
            y_label: "|value| / limit [-]".into(),
            series: ratio_series,
            y_axis: crate::plot::YAxis::Linear,
            y_range: ratio_range,
        },
    ];
    render_lines(
        path,
        &panels,
        2,
        2,
        &format!(
            "Controller rehearsal of leg {}: {} - {} at {} Hz; parts end at [s]: {}",
            r.leg,
            if r.passed() { "runnable" } else { "NOT RUNNABLE" },
            if r.interpolation.starts_with("quintic") {
                "quintic"
            } else {
                "cubic"
            },
            r.rate_hz,
            bounds.join(", ")
        ),
    )
}

impl motion::Part {
    /// Short label of the part for figures.
    pub fn part_label(&self) -> &'static str {
        self.kind.name()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_matches_both_ends_and_reproduces_a_quintic() {
        let p = Poly {
            c: [0.3, -0.2, 0.05, 0.01, -0.004, 0.0007],
            dur: 2.0,
        };
        let a = p.eval(0.0);
        let b = p.eval(2.0);
        let h = hermite([a[0], a[1], a[2]], [b[0], b[1], b[2]], 2.0, true);
        for (x, y) in h.c.iter().zip(p.c) {
            assert!((x - y).abs() < 1e-14, "{:?} vs {:?}", h.c, p.c);
        }
        let c = hermite([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], 1.5, false);
        let (e0, e1) = (c.eval(0.0), c.eval(1.5));
        assert!((e0[0]).abs() < 1e-15 && (e0[1] - 1.0).abs() < 1e-15);
        assert!((e1[0] - 1.0).abs() < 1e-14 && e1[1].abs() < 1e-14);
    }
}
