//! The controller's path between samples (src/path_rows.rs, docs/method.md §6.1): the
//! between-samples reserve bounds every row on the quintic interpolation the controller runs,
//! the path rows are that interpolation's exact acceleration and jerk peaks, and an
//! acceleration near the wrist singularity is refused by name.

use raffaello::constraints::{all_names, Evaluator, Group, GROUPS, GROUP_RANGES, PATH_ROWS, ROWS};
use raffaello::facility::Facility;
use raffaello::interp::{hermite, mapped_accelerations};
use raffaello::kinematics::Joints;
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::robot::motion::rows_on_rail;
use raffaello::verdict::{evaluate, sanitize, BranchChoice};

/// The demo's legs at a scale, with their data and evaluator.
fn legs(body: Body, scale: f64, fac: &Facility) -> Vec<(String, LegData, Evaluator)> {
    let m = demo(body).mission;
    segment(&m, &SegmentConfig::default())
        .into_iter()
        .filter(|l| l.len() >= 3)
        .map(|l| {
            let d = LegData::new(l.samples(&m), fac, l.hemisphere);
            (l.id.clone(), d, Evaluator::new(fac, scale, l.hemisphere))
        })
        .collect()
}

/// Worst row of group `g` in `rows`.
fn group_worst(rows: &[f64; ROWS], g: Group) -> f64 {
    let (a, b) = GROUP_RANGES[g.index()];
    rows[a..b]
        .iter()
        .map(|v| sanitize(*v))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// On the controller's quintic interpolation between every pair of samples (the export's
/// waypoints: the path's joints, IVK speeds, accelerations by finite differences), each group's
/// worst row at 24 points inside the segment stays below the larger of its two sample values,
/// which include the reserve. Checked on every demo leg at three x, at both scales; reports the
/// smallest slack found.
#[test]
fn the_reserve_bounds_every_row_between_samples() {
    let fac = Facility::default();
    let groups = [
        Group::JointAngle,
        Group::JointSpeed,
        Group::Reach,
        Group::RobotRobot,
        Group::RobotCage,
        Group::RobotLamp,
    ];
    let mut least = (f64::INFINITY, String::new());
    let mut checked = 0usize;
    for scale in [1.0 / 2000.0, 1.0 / 669.0] {
        for (id, d, ev) in legs(Body::Itokawa, scale, &fac) {
            for x in [[0.3, 0.0, 0.6], [-2.0, 0.004, 0.35], [2.6, -0.007, 0.9]] {
                let pe = evaluate(&ev, &d, x, None, BranchChoice::Best);
                if !pe.failures.is_empty() {
                    continue;
                }
                let tau: Vec<f64> = pe.samples.iter().map(|&k| d.tau[k]).collect();
                let qd: [Vec<Joints>; 2] = [0, 1].map(|r| pe.robots.iter().map(|p| p[r].qd).collect());
                let acc = [mapped_accelerations(&tau, &qd[0]), mapped_accelerations(&tau, &qd[1])];
                for i in 1..tau.len() {
                    let h = tau[i] - tau[i - 1];
                    let seg: [[_; 6]; 2] = std::array::from_fn(|r| {
                        std::array::from_fn(|j| {
                            let st = |k: usize| [pe.robots[k][r].q[j], pe.robots[k][r].qd[j], acc[r][k][j]];
                            hermite(st(i - 1), st(i), h, true)
                        })
                    });
                    let bound: Vec<f64> = groups
                        .iter()
                        .map(|g| group_worst(&pe.rows[i - 1], *g).max(group_worst(&pe.rows[i], *g)))
                        .collect();
                    for u in 1..24 {
                        let s = h * u as f64 / 24.0;
                        let q: [Joints; 2] = std::array::from_fn(|r| std::array::from_fn(|j| seg[r][j].eval(s)[0]));
                        let v: [Joints; 2] = std::array::from_fn(|r| std::array::from_fn(|j| seg[r][j].eval(s)[1]));
                        let (g, _) = rows_on_rail(&ev, fac.rail.position, 0.0, &q, &v, None);
                        for (gi, grp) in groups.iter().enumerate() {
                            let slack = bound[gi] - group_worst(&g, *grp);
                            assert!(
                                slack >= 0.0,
                                "leg {id} x {x:?} scale {scale}: group {grp:?} rises {:.3e} above its reserved \
                                 sample values between samples {} and {}",
                                -slack,
                                i - 1,
                                i
                            );
                            if slack < least.0 {
                                least = (slack, format!("leg {id} x {x:?} {grp:?} segment {i}"));
                            }
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(checked > 100_000, "only {checked} checks");
    eprintln!(
        "between samples: {checked} group checks, least slack {:.3e} ({})",
        least.0, least.1
    );
}

/// The path rows are the acceleration and jerk peaks of the interpolation, against the
/// `[motion]` limits; the reserve is zero and the path rows absent with `path_rows = false`.
#[test]
fn path_rows_are_the_interpolations_peaks_and_can_be_turned_off() {
    let fac = Facility::default();
    let (_, d, ev) = legs(Body::Itokawa, 1.0 / 2000.0, &fac).remove(3);
    let pe = evaluate(&ev, &d, [0.3, 0.0, 0.6], None, BranchChoice::Best);
    let tau: Vec<f64> = pe.samples.iter().map(|&k| d.tau[k]).collect();
    let qd: Vec<Joints> = pe.robots.iter().map(|p| p[1].qd).collect();
    let acc = mapped_accelerations(&tau, &qd);
    let i = tau.len() / 2;
    let st = |k: usize| [pe.robots[k][1].q[4], qd[k][4], acc[k][4]];
    let p = hermite(st(i - 1), st(i), tau[i] - tau[i - 1], true);
    let [_, pa, pj] = p.peaks();
    // robot 2, joint 5: acceleration row 6 + 4, jerk row 12 + 6 + 4.
    assert!((pe.path[i][10] - (pa - fac.motion.max_acceleration[4])).abs() < 1e-12);
    assert!((pe.path[i][22] - (pj - fac.motion.max_jerk[4])).abs() < 1e-12);
    assert_eq!(pe.path[0], [f64::NEG_INFINITY; PATH_ROWS]);
    assert!(pe.reserve.iter().all(|r| r.iter().all(|v| *v >= 0.0)));
    assert!(pe.reserve[i][Group::RobotCage.index()] > 0.0);

    let mut off = fac.clone();
    off.motion.path_rows = false;
    let ev_off = Evaluator::new(&off, 1.0 / 2000.0, d.hemisphere);
    let pe_off = evaluate(&ev_off, &d, [0.3, 0.0, 0.6], None, BranchChoice::Best);
    assert!(pe_off.reserve.iter().all(|r| *r == [0.0; GROUPS]));
    assert!(pe_off.path.iter().flatten().all(|v| *v == f64::NEG_INFINITY));
    // The rows differ by the reserve exactly where it is positive.
    let (a, b) = GROUP_RANGES[Group::RobotCage.index()];
    let r = pe.reserve[i][Group::RobotCage.index()];
    for k in a..b {
        assert!((pe.rows[i][k] - (pe_off.rows[i][k] + r)).abs() <= 1e-15 * pe.rows[i][k].abs().max(1.0));
    }
}

/// A tight acceleration limit binds on a piece the 161 rows pass, and the verdict names the row.
#[test]
fn an_acceleration_beyond_the_limit_is_named() {
    let fac = Facility::default();
    // A cell that the 161 rows and the path rows pass on some demo leg (a coarse scan).
    let mut found = None;
    'scan: for (id, d, ev) in legs(Body::Itokawa, 1.0 / 2000.0, &fac) {
        for i1 in 0..24 {
            for i3 in 0..5 {
                let x = [-3.1 + 0.26 * i1 as f64, 0.0, 0.2 + 0.2 * i3 as f64];
                if raffaello::verdict::summarize(&ev, &d, x, None).feasible() {
                    found = Some((id, d, x));
                    break 'scan;
                }
            }
        }
    }
    let (id, d, x) = found.expect("a feasible cell on some demo leg");
    let mut tight = fac.clone();
    tight.motion.max_acceleration = [1e-7; 6];
    let ev = Evaluator::new(&tight, 1.0 / 2000.0, d.hemisphere);
    let pe = evaluate(&ev, &d, x, None, BranchChoice::Best);
    let s = pe.summary();
    eprintln!(
        "leg {id} x {x:?}: worst {} = {:.3e}",
        all_names(raffaello::roles::Roles::BUILT_IN)[s.worst_row],
        s.g_max
    );
    let name = &all_names(raffaello::roles::Roles::BUILT_IN)[s.worst_row];
    assert!(
        s.worst_row >= ROWS && name.ends_with(".acceleration"),
        "worst {name} = {}",
        s.g_max
    );
    assert!(s.g_max > 0.0 && !s.feasible());
    // Every sample but the first is infeasible (its segment's acceleration exceeds 1e-7).
    assert!(s.infeasible_samples as usize >= pe.samples.len() - 1);
}
