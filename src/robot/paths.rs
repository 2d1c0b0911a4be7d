//! Approach and return that find their way: the rest-to-rest path between park and a piece's
//! end (the lead-in's start, the lead-out's end), planned around what the straight move
//! violates, judged by the one verdict.
//!
//! Axes: the 13 of [`crate::robot::poly::AXES`] (rail [m], both robots' joints [rad]). A path
//! is a sequence of poses at rest `a = p_0, p_1, ..., p_m = b`; each move `p_i -> p_{i+1}` is the
//! minimum-jerk rest-to-rest quintic of all axes ([`crate::robot::poly::rest_move`]: its
//! duration the smallest multiple of `point_step_s` within the speed, acceleration and jerk
//! limits), so the controller's quintic Hermite through the move's two end points is the move
//! exactly, and every via-point is one more exported point at rest.
//!
//! Search, in a fixed order (deterministic), where the straight move `a -> b` violates a row at
//! some `check_step_s` (the no-shadow row does not apply outside the mapped span):
//! 1. another order of the joints: robot 2 first (then robot 1 and the rail), or robot 1 and the
//!    rail first (then robot 2) (the rail moves with the robot it carries);
//! 2. a retract midway: one via-point `(a + b) / 2 + d`, with `d` an offset of joints L and U
//!    (axes 2 and 3) of robot 1, robot 2 or both, each in `{-0.8, -0.4, 0, 0.4, 0.8}` rad, the
//!    smallest offsets first;
//! 3. a retract at both ends: via-points `a + d` and `b + d` (lift or fold at the start, move so,
//!    undo at the end), with the same offsets.
//!
//! The first candidate whose every move passes the verdict at every `check_step_s` (and at each
//! end) is the path. Where both ends themselves violate a row at rest no path can help, and no
//! search is run. Where none passes, the straight move is kept and the run is refused with the
//! straight move's rows (the path's report says how many candidates were tried).

use crate::constraints::Evaluator;
use crate::facility::MotionConfig;
use crate::robot::poly::{rest_move, secs, AxisLimits, PartKind, Segment, AXES};
use crate::robot::verdict::{check_segments, first_violation, rows_on_rail, split, GroupWorst, SpanCheck};
use crate::roles::{Robot, Roles};

/// Whether [`plan_path`] searches a path around what the straight move violates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathSearch {
    /// The straight move only (refused by its check where it violates a row).
    Straight,
    /// The first of [`candidates`] that passes, where the straight move violates a row.
    AroundViolations,
}

/// How a path between park and a piece's end was planned.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PathReport {
    pub part: PartKind,
    /// `straight`, or the candidate that passed (e.g. `robot 2 first`, `retract midway: robot
    /// 1 L +0.4 rad, U -0.4 rad`).
    pub how: String,
    /// The via-points [rail m, joints rad] (none: the straight move).
    pub via: Vec<[f64; AXES]>,
    /// Moves (rest to rest) and the path's duration [s].
    pub moves: usize,
    pub duration_s: f64,
    /// The straight move's first violated row, where it violates one (then the search ran).
    pub straight_violation: Option<GroupWorst>,
    /// Candidates judged by the search (0: the straight move held, or no search).
    pub tried: usize,
    /// Whether the path passes the verdict.
    pub passed: bool,
}

/// A planned path: its moves (from `t0_ns`), the poses at rest at their ends (`a`, every
/// via-point, `b`), its verdict and report.
#[derive(Debug, Clone)]
pub struct PlannedPath {
    pub segments: Vec<Segment>,
    pub ends: Vec<[f64; AXES]>,
    pub check: SpanCheck,
    pub report: PathReport,
}

impl PlannedPath {
    /// The path's end [ns from the run's start].
    pub fn t1_ns(&self) -> i64 {
        self.segments.last().map_or(0, Segment::t1_ns)
    }
}

/// The moves through `poses` (at rest at each) from `t0_ns`.
fn moves(poses: &[[f64; AXES]], t0_ns: i64, m: &MotionConfig, lim: &AxisLimits) -> Vec<Segment> {
    let mut t = t0_ns;
    poses
        .windows(2)
        .map(|w| {
            let seg = Segment {
                t0_ns: t,
                polys: rest_move(&w[0], &w[1], m, lim),
            };
            t = seg.t1_ns();
            seg
        })
        .collect()
}

/// Joint L's and U's axes of robot `r` (0 or 1).
fn lu(r: usize) -> [usize; 2] {
    [1 + 6 * r + 1, 1 + 6 * r + 2]
}

/// The search's candidates, in order: (description, via-points); the rail (axis 0) moves with
/// the robot it carries (slot `rail_slot`). Axes 1..7 are the camera robot's, 7..13 the mockup
/// robot's; the descriptions name them by lab number (`roles`).
pub fn candidates(a: &[f64; AXES], b: &[f64; AXES], rail_slot: usize, roles: Roles) -> Vec<(String, Vec<[f64; AXES]>)> {
    let mut c: Vec<(String, Vec<[f64; AXES]>)> = Vec::new();
    let lab = |r: Robot| format!("robot {}", roles.number(r));
    let (cam, mock) = (lab(Robot::Camera), lab(Robot::Mockup));
    let mut mockup_first = *a;
    mockup_first[7..13].copy_from_slice(&b[7..13]);
    let mut camera_first = *a;
    camera_first[1..7].copy_from_slice(&b[1..7]);
    let (first, then) = if rail_slot == 0 {
        camera_first[0] = b[0];
        (format!("{mock} first"), format!("{cam} and the rail first"))
    } else {
        mockup_first[0] = b[0];
        (format!("{mock} and the rail first"), format!("{cam} first"))
    };
    for (what, v) in [(first, mockup_first), (then, camera_first)] {
        if v != *a && v != *b {
            c.push((what, vec![v]));
        }
    }
    let steps = [-2i32, -1, 0, 1, 2];
    let mut offsets: Vec<[i32; 2]> = Vec::new();
    for dl in steps {
        for du in steps {
            if (dl, du) != (0, 0) {
                offsets.push([dl, du]);
            }
        }
    }
    offsets.sort_by_key(|o| (o[0].abs().max(o[1].abs()), o[0].abs() + o[1].abs()));
    let arms: [(&str, &[usize]); 3] = [(cam.as_str(), &[0]), (mock.as_str(), &[1]), ("both robots", &[0, 1])];
    let shift = |x: &[f64; AXES], arms: &[usize], o: &[i32; 2]| {
        let mut y = *x;
        for &r in arms {
            for (axis, d) in lu(r).into_iter().zip(o) {
                y[axis] += 0.4 * *d as f64;
            }
        }
        y
    };
    let mid: [f64; AXES] = std::array::from_fn(|i| 0.5 * (a[i] + b[i]));
    let text = |o: &[i32; 2]| format!("L {:+.1} rad, U {:+.1} rad", 0.4 * o[0] as f64, 0.4 * o[1] as f64);
    for o in &offsets {
        for (name, arms) in arms {
            c.push((
                format!("retract midway: {name} {}", text(o)),
                vec![shift(&mid, arms, o)],
            ));
        }
    }
    for o in &offsets {
        for (name, arms) in arms {
            c.push((
                format!("retract at both ends: {name} {}", text(o)),
                vec![shift(a, arms, o), shift(b, arms, o)],
            ));
        }
    }
    c
}

/// Whether both robots at rest at `x` violate a row that applies outside the mapped span.
fn violates_at_rest(ev: &Evaluator, x: &[f64; AXES]) -> bool {
    let end = crate::constraints::GROUP_RANGES[crate::constraints::Group::NoShadow.index()].0;
    let (q, _) = split(x, &[0.0; AXES]);
    let (g, _) = rows_on_rail(ev, x[0], 0.0, &q, &[[0.0; 6]; 2], None);
    g[..end].iter().any(|v| crate::constraints::sanitize(*v) > 0.0)
}

/// The path of part `kind` from `a` to `b` (`ends`, at rest at both) from `t0_ns`: the straight
/// move where it passes the verdict at every `[motion] check_step_s`, else (with
/// [`PathSearch::AroundViolations`]) the first of [`candidates`] that passes, else the straight
/// move (refused by its check).
pub fn plan_path(
    ev: &Evaluator,
    ends: (&[f64; AXES], &[f64; AXES]),
    t0_ns: i64,
    kind: PartKind,
    m: &MotionConfig,
    lim: &AxisLimits,
    search: PathSearch,
) -> PlannedPath {
    let (a, b) = ends;
    use rayon::prelude::*;
    let step = m.check_step_s;
    let straight = moves(&[*a, *b], t0_ns, m, lim);
    let check = check_segments(ev, kind, &straight, step, false);
    let mut report = PathReport {
        part: kind,
        how: "straight".into(),
        via: vec![],
        moves: 1,
        duration_s: secs(straight[0].t1_ns() - t0_ns),
        straight_violation: check.first_violation.clone(),
        tried: 0,
        passed: check.passed(),
    };
    let keep = |check: SpanCheck, report: PathReport| PlannedPath {
        segments: straight.clone(),
        ends: vec![*a, *b],
        check,
        report,
    };
    if check.passed() || search == PathSearch::Straight || violates_at_rest(ev, a) || violates_at_rest(ev, b) {
        return keep(check, report);
    }
    // Judged in batches, in order; the first that passes is taken (deterministic).
    let all = candidates(a, b, ev.mounts.rail_slot, ev.facility().roles);
    let batch = 2 * rayon::current_num_threads().max(1);
    for chunk in all.chunks(batch) {
        let ok: Vec<bool> = chunk
            .par_iter()
            .map(|(_, via)| {
                let mut poses = vec![*a];
                poses.extend(via.iter().copied());
                poses.push(*b);
                first_violation(ev, &moves(&poses, t0_ns, m, lim), step).is_none()
            })
            .collect();
        report.tried += chunk.len();
        if let Some(i) = ok.iter().position(|x| *x) {
            let (how, via) = &chunk[i];
            let mut poses = vec![*a];
            poses.extend(via.iter().copied());
            poses.push(*b);
            let segments = moves(&poses, t0_ns, m, lim);
            let check = check_segments(ev, kind, &segments, step, false);
            report.how = how.clone();
            report.via = via.clone();
            report.moves = segments.len();
            report.duration_s = secs(segments.last().map_or(t0_ns, Segment::t1_ns) - t0_ns);
            report.passed = check.passed();
            return PlannedPath {
                segments,
                ends: poses,
                check,
                report,
            };
        }
    }
    keep(check, report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidates_keep_the_ends_and_come_in_a_fixed_order() {
        let a: [f64; AXES] = std::array::from_fn(|i| 0.1 * i as f64);
        let b: [f64; AXES] = std::array::from_fn(|i| -0.05 * i as f64);
        let c = candidates(&a, &b, 0, Roles::BUILT_IN);
        assert_eq!(c.len(), 2 + 2 * 3 * 24);
        assert_eq!(c[0].0, "robot 2 first");
        assert_eq!(&c[0].1[0][..7], &a[..7]);
        assert_eq!(&c[0].1[0][7..], &b[7..]);
        // The smallest retracts first: one joint by 0.4 rad.
        let (what, via) = &c[2];
        assert!(what.starts_with("retract midway: robot 1 L -0.4"), "{what}");
        let moved: Vec<usize> = (0..AXES)
            .filter(|&i| (via[0][i] - 0.5 * (a[i] + b[i])).abs() > 1e-12)
            .collect();
        assert_eq!(moved, vec![2]);
        assert_eq!(c, candidates(&a, &b, 0, Roles::BUILT_IN));
        // With the rail under robot 2 it moves with robot 2.
        let c2 = candidates(&a, &b, 1, Roles::BUILT_IN);
        assert_eq!(c2[0].0, "robot 2 and the rail first");
        assert_eq!(c2[0].1[0][0], b[0]);
        assert_eq!(&c2[0].1[0][1..7], &a[1..7]);
        assert_eq!(&c2[0].1[0][7..], &b[7..]);
        assert_eq!(c2[1].0, "robot 1 first");
        assert_eq!(c2[1].1[0][0], a[0]);
        assert_eq!(&c2[1].1[0][1..7], &b[1..7]);
    }
}
