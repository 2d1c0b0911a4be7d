//! Knots of the mapped span: which mapped samples a goal carries, so that it fits MotoROS2's
//! `[motion] max_goal_points`, every frame stays within the knot tolerance of its label and the
//! verdict holds on what the controller interpolates.
//!
//! The controller (joint_trajectory_controller, MotoROS2) interpolates between consecutive
//! points `(q, v, a)` with the quintic Hermite segment ([`crate::interp::hermite`]); a knot is a
//! mapped sample exported as a point, with its mapped state (positions, IVK velocities,
//! finite-difference accelerations; 13 axes, rad and m). Units: m, rad, s; times in whole
//! nanoseconds from the run's start.
//!
//! Rule ([`reduce`]):
//! 1. the first and the last sample are knots; a frame (a trigger's sample, 0, K, 2K, ...) may
//!    lie between knots: the ROS-side trigger fires at the sample's mapped time, where the
//!    interpolation is held to the knot tolerance like every dropped sample's (a tenth of the
//!    frame tolerance, which the rehearsal holds every frame's relative pose to);
//! 2. greedily from each knot `a`, the next knot is the farthest sample `c` for which the
//!    Hermite segment `a -> c` keeps the camera and the
//!    mockup (each in F, FK of the interpolated joints, robot 1's base where the interpolated
//!    rail puts it) within `[motion] knot_tolerance_m` and `knot_tolerance_deg` of their
//!    mapped poses (FK of the mapped joints) at every dropped sample's time, and every axis'
//!    peak acceleration and jerk on the segment ([`crate::interp::Poly::acc_jerk_peaks`], exact)
//!    within `[motion] max_acceleration`, `max_jerk`;
//! 3. the verdict (every row, the no-shadow row included) is judged on the reduced segments at
//!    the controller's rate ([`crate::robot::poly::RATE_HZ`], the rehearsal's grid) and at
//!    every sample's time; a segment that violates a row (or, once split, an acceleration or
//!    jerk limit) and spans dropped samples gets the dropped sample nearest the violation back
//!    as a knot, until no such segment is left (a segment
//!    between two consecutive samples is the mapping's own path: a violation there stays and
//!    the run is refused).
//!
//! The report ([`KnotReport`]) gives the knots, the knots put back, and the worst camera and
//! mockup deviation from the mapped poses at the dropped samples and at the frames' samples
//! (mm and deg in the texts).

use crate::constraints::Evaluator;
use crate::products::MappedPiece;
use crate::robot::frames::PoseError;
use crate::robot::poly::{secs, AxisLimits, Interpolation, PartKind, Segment, AXES, RATE_HZ};
use crate::robot::verdict::{check_segments_at, payload_on_rail, rows_of_segments, split, SpanCheck};
use crate::rotation::Pose;

/// The knots of a mapped span and what they keep.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KnotReport {
    pub samples: usize,
    /// Exported knots (samples carried by the run goal).
    pub knots: usize,
    /// Frames (trigger samples); a frame need not be a knot.
    pub frames: usize,
    /// Samples dropped, and knots put back because the verdict failed between two knots.
    pub dropped: usize,
    pub restored: usize,
    /// `[motion] knot_tolerance_m` [m] and `knot_tolerance_deg` [deg].
    pub tolerance_m: f64,
    pub tolerance_deg: f64,
    /// Worst deviation of the interpolated reduced trajectory from the mapped poses (FK of the
    /// mapped joints) at the dropped samples' times [m, rad].
    pub at_dropped: PoseError,
    /// The same at the frames' samples (zero to rounding where a frame is a knot) [m, rad].
    pub at_frames: PoseError,
}

/// The knots (sample indices, increasing), the Hermite segments between them, the verdict the
/// reduction held (absent when nothing was reduced) and the report.
#[derive(Debug, Clone)]
pub struct Reduced {
    pub knots: Vec<usize>,
    pub segments: Vec<Segment>,
    pub check: Option<SpanCheck>,
    pub report: KnotReport,
}

/// The controller's quintic Hermite segment from knot `a` to knot `c`.
pub fn segment(states: &[[[f64; AXES]; 3]], times: &[i64], a: usize, c: usize) -> Segment {
    let h = secs(times[c] - times[a]);
    let (sa, sc) = (&states[a], &states[c]);
    Segment {
        t0_ns: times[a],
        polys: std::array::from_fn(|i| {
            Interpolation::Quintic.segment([sa[0][i], sa[1][i], sa[2][i]], [sc[0][i], sc[1][i], sc[2][i]], h)
        }),
    }
}

fn segments_of(states: &[[[f64; AXES]; 3]], times: &[i64], knots: &[usize]) -> Vec<Segment> {
    knots.windows(2).map(|w| segment(states, times, w[0], w[1])).collect()
}

/// The camera and mockup of the state `pos` (13 axes) [F].
fn payloads(ev: &Evaluator, pos: &[f64; AXES]) -> (Pose, Pose) {
    let (q, _) = split(pos, &[0.0; AXES]);
    payload_on_rail(ev, pos[0], &q)
}

/// Deviation of segment `seg` at time `t_ns` from the mapped poses `label`.
fn deviation(ev: &Evaluator, seg: &Segment, t_ns: i64, label: &(Pose, Pose)) -> PoseError {
    let e = seg.at(secs(t_ns - seg.t0_ns));
    let (c, t) = payloads(ev, &e.map(|x| x[0]));
    PoseError::of(&c, &t, &label.0, &label.1)
}

/// Every mapped sample a knot (no reduction).
pub fn all(p: &MappedPiece, states: &[[[f64; AXES]; 3]], times: &[i64], every: usize) -> Reduced {
    let n = states.len();
    let knots: Vec<usize> = (0..n).collect();
    let m = &p.facility.motion;
    Reduced {
        segments: segments_of(states, times, &knots),
        check: None,
        report: KnotReport {
            samples: n,
            knots: n,
            frames: (0..n).step_by(every.max(1)).count(),
            dropped: 0,
            restored: 0,
            tolerance_m: m.knot_tolerance_m,
            tolerance_deg: m.knot_tolerance_deg,
            at_dropped: PoseError::default(),
            at_frames: PoseError::default(),
        },
        knots,
    }
}

/// The controller's grid over `[t0, t1]` [s from the run's start]: every `1 / RATE_HZ` s of the
/// run and every time in `extra`, sorted, times within 1 ns merged.
pub fn controller_grid(t0: f64, t1: f64, extra: &[f64]) -> Vec<f64> {
    let rate = RATE_HZ;
    let k0 = (t0 * rate).ceil() as i64;
    let mut g: Vec<f64> = (k0..).map(|k| k as f64 / rate).take_while(|t| *t <= t1).collect();
    g.extend(extra.iter().copied().filter(|t| (t0..=t1).contains(t)));
    g.sort_by(f64::total_cmp);
    g.dedup_by(|b, a| (*b - *a).abs() < crate::tolerance::TIME_S);
    g
}

/// The first time [s] at which a row (the no-shadow row included) is violated on segment
/// `seg`, judged at the grid times in `(t_a, t_c]` (and `t_a` for the span's first segment),
/// the chord speed from the time before.
fn segment_violation(ev: &Evaluator, seg: &Segment, grid: &[f64], first: bool) -> Option<f64> {
    let (ta, tc) = (secs(seg.t0_ns), secs(seg.t1_ns()));
    let segs = std::slice::from_ref(seg);
    let (_, q0) = rows_of_segments(ev, segs, ta, None);
    let mut prev = Some((q0, ta));
    for &t in grid
        .iter()
        .filter(|t| (if first { **t >= ta } else { **t > ta + 1e-12 }) && **t <= tc + 1e-12)
    {
        let (g, q) = rows_of_segments(ev, segs, t, if t > ta { prev.as_ref() } else { None });
        if g.iter().any(|v| crate::constraints::sanitize(*v) > 0.0) {
            return Some(t);
        }
        prev = Some((q, t));
    }
    None
}

/// The knots of the mapped span (module doc): samples `0..n` with states `states` at times
/// `times` [ns from the run's start], a trigger every `every` samples.
pub fn reduce(
    p: &MappedPiece,
    states: &[[[f64; AXES]; 3]],
    times: &[i64],
    every: usize,
    ev: &Evaluator,
    lim: &AxisLimits,
) -> Reduced {
    use rayon::prelude::*;
    let m = &p.facility.motion;
    let n = states.len();
    let every = every.max(1);
    let (tol_m, tol_deg) = (m.knot_tolerance_m, m.knot_tolerance_deg);
    let labels: Vec<(Pose, Pose)> = (0..n).map(|k| payloads(ev, &states[k][0])).collect();
    let within_limits = |seg: &Segment| {
        seg.polys.iter().enumerate().all(|(i, poly)| {
            let [a, j] = poly.acc_jerk_peaks();
            a <= lim.acc[i] * (1.0 + crate::tolerance::RELATIVE)
                && j <= lim.jerk[i] * (1.0 + crate::tolerance::RELATIVE)
        })
    };
    // 1-2: the first and last samples are knots; greedy between them.
    let mut knots = vec![0usize];
    let mut a = 0usize;
    while a < n - 1 {
        let mut b = a + 1;
        for c in a + 2..=n - 1 {
            let seg = segment(states, times, a, c);
            let ok = within_limits(&seg)
                && (a + 1..c).all(|k| deviation(ev, &seg, times[k], &labels[k]).within(tol_m, tol_deg));
            if !ok {
                break;
            }
            b = c;
        }
        knots.push(b);
        a = b;
    }
    // 3: the verdict on the reduced segments at the controller's grid and every sample's time
    // (a knot's time is a sample's); put dropped samples back where it fails.
    let (t0, t1) = (secs(times[0]), secs(times[n - 1]));
    let sample_times: Vec<f64> = times.iter().map(|t| secs(*t)).collect();
    let grid = controller_grid(t0, t1, &sample_times);
    let mut restored = 0usize;
    let mut to_check: Vec<usize> = (0..knots.len() - 1).filter(|&i| knots[i + 1] - knots[i] >= 2).collect();
    while !to_check.is_empty() {
        // A segment that violates a row, or (after a split) an acceleration or jerk limit.
        let fails: Vec<(usize, f64)> = to_check
            .par_iter()
            .filter_map(|&i| {
                let seg = segment(states, times, knots[i], knots[i + 1]);
                if !within_limits(&seg) {
                    return Some((i, 0.5 * (secs(seg.t0_ns) + secs(seg.t1_ns()))));
                }
                segment_violation(ev, &seg, &grid, i == 0).map(|t| (i, t))
            })
            .collect();
        let mut back: Vec<usize> = fails
            .iter()
            .map(|&(i, t)| {
                let t_ns = crate::robot::poly::ns(t);
                (knots[i] + 1..knots[i + 1])
                    .min_by_key(|&k| ((times[k] - t_ns).abs(), k))
                    .expect("a segment of two or more samples drops one")
            })
            .collect();
        back.sort_unstable();
        restored += back.len();
        for k in &back {
            let at = knots.partition_point(|x| x < k);
            knots.insert(at, *k);
        }
        // Re-judge the segments on both sides of every knot put back (that span two or more
        // samples).
        to_check = (0..knots.len() - 1)
            .filter(|&i| knots[i + 1] - knots[i] >= 2 && (back.contains(&knots[i]) || back.contains(&knots[i + 1])))
            .collect();
    }
    let segments = segments_of(states, times, &knots);
    let check = check_segments_at(ev, PartKind::Mapped, &segments, &grid, true);
    // The tolerance reached: at every dropped sample and every frame's sample.
    let mut at_dropped = PoseError::default();
    let mut at_frames = PoseError::default();
    let mut si = 0usize;
    for k in 0..n {
        while si + 1 < segments.len() && knots[si + 1] <= k {
            si += 1;
        }
        let seg = &segments[si];
        let d = deviation(ev, seg, times[k], &labels[k]);
        if knots.binary_search(&k).is_err() {
            at_dropped = at_dropped.max(d);
        }
        if k % every == 0 {
            at_frames = at_frames.max(d);
        }
    }
    Reduced {
        report: KnotReport {
            samples: n,
            knots: knots.len(),
            frames: (0..n).step_by(every).count(),
            dropped: n - knots.len(),
            restored,
            tolerance_m: tol_m,
            tolerance_deg: tol_deg,
            at_dropped,
            at_frames,
        },
        knots,
        segments,
        check: Some(check),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::facility::Facility;
    use crate::robot::motion::{plan_run_with, GoalKind, PlanOptions};

    /// Both arms swinging slowly about park (joint j by `amp` sin(w t + j)), `n` samples `dt`
    /// apart: a smooth mapped span whose rows hold with margin.
    fn swinging(n: usize, dt: f64, amp: f64) -> MappedPiece {
        let f = Facility::default();
        let m = f.motion.clone();
        let w = 0.05;
        let t: Vec<f64> = (0..n).map(|k| dt * k as f64).collect();
        let q = |park: [f64; 6], tk: f64| -> [f64; 6] {
            std::array::from_fn(|j| park[j] + amp * (w * tk + j as f64).sin())
        };
        let dq = |tk: f64| -> [f64; 6] { std::array::from_fn(|j| amp * w * (w * tk + j as f64).cos()) };
        MappedPiece {
            leg: "s".into(),
            dir: std::path::PathBuf::new(),
            scale: 1.0 / 2000.0,
            hemisphere: crate::roles::Hemisphere::North,
            q: [
                t.iter().map(|&tk| q(m.park_r1, tk)).collect(),
                t.iter().map(|&tk| q(m.park_r2, tk)).collect(),
            ],
            dq: [
                t.iter().map(|&tk| dq(tk)).collect(),
                t.iter().map(|&tk| dq(tk)).collect(),
            ],
            t_facility: t,
            g_max: None,
            rail: 0.5,
            x: None,
            curves: None,
            facility: f,
        }
    }

    #[test]
    fn the_dropped_samples_and_the_frames_keep_the_tolerance() {
        let p = swinging(61, 0.5, 0.05);
        let every = 10;
        let run = plan_run_with(&p, every, p.facility.parks(), PlanOptions::EXPORT).unwrap();
        let goal = run.goal(GoalKind::Run);
        let knots: Vec<usize> = goal.points.iter().filter_map(|pt| pt.sample).collect();
        assert!(knots.contains(&0) && knots.contains(&(p.len() - 1)));
        assert!(
            (0..p.len()).step_by(every).any(|k| !knots.contains(&k)),
            "a frame may lie between knots: {knots:?}"
        );
        assert!(knots.len() < p.len(), "samples were dropped: {knots:?}");
        assert_eq!(goal.points.len(), knots.len() + 2);
        assert_eq!(run.knots.knots, knots.len());
        // Judged afresh: the controller's Hermite through the exported points, at every mapped
        // sample, against FK of the mapped joints.
        let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
        let pts = &goal.points;
        let mut worst = PoseError::default();
        for k in 0..p.len() {
            let t = run.part(PartKind::Mapped).t0_ns + crate::robot::poly::ns(p.time_from_start(k));
            let i = pts
                .partition_point(|x| x.t_ns <= t)
                .saturating_sub(1)
                .min(pts.len() - 2);
            let (a, b) = (&pts[i], &pts[i + 1]);
            let h = secs(b.t_ns - a.t_ns);
            let s = secs(t - a.t_ns);
            let pos: [f64; AXES] = std::array::from_fn(|x| {
                Interpolation::Quintic
                    .segment([a.pos[x], a.vel[x], a.acc[x]], [b.pos[x], b.vel[x], b.acc[x]], h)
                    .eval(s)[0]
            });
            let (c, tg) = payloads(&ev, &pos);
            let (lc, lt) = payloads(&ev, &run.points.iter().find(|x| x.sample == Some(k)).unwrap().pos);
            worst = worst.max(PoseError::of(&c, &tg, &lc, &lt));
        }
        let m = &p.facility.motion;
        assert!(worst.within(m.knot_tolerance_m, m.knot_tolerance_deg), "{worst:?}");
        assert!(worst.camera_m > 0.0, "the reduced path is not the full one");
        let r = &run.knots;
        assert!(
            (r.at_dropped.camera_m - worst.camera_m).abs() < 1e-12,
            "{r:?} vs {worst:?}"
        );
        assert!(r.at_frames.within(m.knot_tolerance_m, m.knot_tolerance_deg), "{r:?}");
        // The verdict the reduction held: the mapped span at the controller's rate.
        let c = run.checks.iter().find(|c| c.part == PartKind::Mapped).unwrap();
        assert!(c.passed() && c.steps > p.len());
    }

    #[test]
    fn a_tight_tolerance_keeps_every_sample_and_without_reduction_all_are_knots() {
        let mut p = swinging(31, 0.5, 0.05);
        p.facility.motion.knot_tolerance_m = 1e-13;
        let park = p.facility.parks();
        let run = plan_run_with(&p, 10, park, PlanOptions::EXPORT).unwrap();
        assert_eq!(run.knots.knots, p.len());
        assert_eq!(run.knots.dropped, 0);
        let plain = plan_run_with(
            &p,
            10,
            park,
            PlanOptions {
                search_paths: true,
                reduce_knots: false,
            },
        )
        .unwrap();
        assert_eq!(plain.goal(GoalKind::Run).points, run.goal(GoalKind::Run).points);
    }

    /// A lead-in that would start beyond a row (robot 1's joint 6 ramping away from its upper
    /// limit, the first sample 0.6 mrad inside it: the default 1 s lead-in starts 2 mrad back,
    /// beyond it) is shortened until it holds, and the run passes.
    #[test]
    fn a_blend_that_crosses_a_row_is_shortened_until_it_holds() {
        use crate::robot::motion::{plan_blends, PartKind};
        let mut p = swinging(61, 0.5, 0.02);
        let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
        // joint_angle_rows(j, q)[0] = q - upper: the effective upper limit (margin included).
        let upper = -ev.joint_angle_rows(5, 0.0)[0];
        let (q0, rate) = (upper - 6e-4, -4e-3);
        for k in 0..p.len() {
            p.q[0][k][5] = q0 + rate * p.t_facility[k];
            p.dq[0][k][5] = rate;
        }
        let b = plan_blends(&p).unwrap();
        let t_default = b.lead_in[0].dur;
        let start = b.lead_in[5 + 1].eval(0.0)[0];
        assert!(
            start - upper > 1e-3,
            "the default lead-in starts beyond the limit: {start} vs {upper}"
        );
        let run = plan_run_with(&p, 10, p.facility.parks(), PlanOptions::EXPORT).unwrap();
        let lead_in = run.checks.iter().find(|c| c.part == PartKind::LeadIn).unwrap();
        assert!(lead_in.passed(), "{:?}", lead_in.first_violation);
        let part = run.part(PartKind::LeadIn);
        let t = secs(part.t1_ns - part.t0_ns);
        assert!(t < t_default - 1e-9 && t > 0.0, "lead-in {t} s against {t_default} s");
        // Its start: at rest inside the limit, the travel v T / 2 short of the 0.6 mrad.
        let q_start = part.segments[0].polys[6].eval(0.0)[0];
        assert!(
            q_start <= upper && (q_start - q0 - 0.5 * rate.abs() * t).abs() < 1e-9,
            "{q_start}"
        );
    }
}
