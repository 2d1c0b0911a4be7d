//! Constraints: per-group violated/satisfied cases, continuity across the IK-failure boundary,
//! margins applied exactly once.

use nalgebra::Vector3;
use raffaello::constraints::{names, Evaluator, GROUP_RANGES, ROWS};
use raffaello::facility::Facility;
use raffaello::kinematics::{Arm, Joints};
use raffaello::mapping::{robot_state, FlangeTarget, LegData, RobotState, ScenePose};
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::roles::Hemisphere;
use raffaello::rotation::Pose;
use raffaello::verdict::{evaluate, summarize, BranchChoice};

fn state(arm: &Arm, q: Joints, qd_scale: f64) -> RobotState {
    let f = arm.fk(&q);
    let t = FlangeTarget {
        pose: f,
        v: Vector3::new(0.0, 0.0, 0.0),
        w: Vector3::new(0.0, 0.0, 0.0),
    };
    let mut s = robot_state(arm, &t, q, None);
    s.qd = [qd_scale; 6];
    s
}

fn scene_for(ev: &Evaluator, r: &[RobotState; 2]) -> ScenePose {
    let e1 = ev.mounts.base[0].compose(&r[0].frames.flange);
    let e2 = ev.mounts.base[1].compose(&r[1].frames.flange);
    ScenePose {
        r: nalgebra::Matrix3::identity(),
        camera: e1.compose(&ev.mounts.camera_in_flange),
        target: e2.compose(&ev.mounts.flange_in_target.inverse()),
        v_camera: Vector3::zeros(),
        w_camera: Vector3::zeros(),
        w_target: Vector3::zeros(),
        w_scene: Vector3::zeros(),
        v_target: Vector3::zeros(),
        rail: 0.0,
        rail_rate: 0.0,
    }
}

fn group_max(g: &[f64; ROWS], grp: usize) -> f64 {
    let (a, b) = GROUP_RANGES[grp];
    g[a..b].iter().cloned().fold(f64::NEG_INFINITY, f64::max)
}

/// A comfortable pose for both robots (arms raised towards each other, well inside the cage).
fn nominal() -> [Joints; 2] {
    [[0.0, -0.4, -0.3, 0.0, -0.6, 0.0], [0.0, -0.4, -0.3, 0.0, -0.6, 0.0]]
}

#[test]
fn count_and_names() {
    let n = names(raffaello::roles::Roles::BUILT_IN);
    assert_eq!(n.len(), 161);
    assert!(n.contains(&"robot2.joint5.upper".to_string()));
    assert!(n.contains(&"cage.ceiling.robot1.payload".to_string()));
}

#[test]
fn each_group_has_a_violating_and_a_satisfying_case() {
    let arm = Arm::gp12();
    let fac = Facility::default();
    let ev = Evaluator::new(&fac, 1.0 / 2000.0, Hemisphere::North);
    let mut g = [0.0; ROWS];
    let base = nominal();
    let eval = |q: [Joints; 2], qd: f64, phase: f64, g: &mut [f64; ROWS]| {
        let r = [state(&arm, q[0], qd), state(&arm, q[1], qd)];
        let s = scene_for(&ev, &r);
        ev.rows(&s, &r, phase, None, g);
    };
    // Satisfying case for every group at once.
    eval(base, 0.1, 1.0, &mut g);
    for grp in 0..7 {
        assert!(
            group_max(&g, grp) < 0.0,
            "group {grp} violated in the nominal case: {}",
            group_max(&g, grp)
        );
    }
    // Joint angle: joint 5 of robot 1 within 2 deg of its limit (margin 5 deg).
    let mut q = base;
    q[0][4] = arm.spec.joints[4].upper - 2f64.to_radians();
    eval(q, 0.1, 1.0, &mut g);
    assert!(
        (g[8] - 3f64.to_radians()).abs() < 1e-12,
        "robot1.joint5.upper = {}",
        g[8]
    );
    // Joint speed: 0.5 rad/s below the max speed of joint 1 violates by 0.5 (margin 1 rad/s).
    eval(base, arm.spec.joints[0].max_speed - 0.5, 1.0, &mut g);
    assert!((g[24] - 0.5).abs() < 1e-12, "robot1.joint1.speed_pos = {}", g[24]);
    // Reach: arm stretched (q3 such that the forearm is aligned with the upper arm).
    let mut q = base;
    q[1][2] = -(0.2f64.atan2(0.64)) + std::f64::consts::FRAC_PI_2;
    eval(q, 0.1, 1.0, &mut g);
    assert!(group_max(&g, 2) > 0.0);
    // Robot-robot: both arms leaning far towards each other.
    let mut q = base;
    q[0][1] = 1.2;
    q[1][1] = 1.2;
    eval(q, 0.1, 1.0, &mut g);
    assert!(group_max(&g, 3) > 0.0);
    // Cage: robot 1 leaning forward with the forearm pointing down into the floor.
    let mut q = base;
    q[0][1] = 1.5;
    q[0][2] = -0.07;
    eval(q, 0.1, 1.0, &mut g);
    assert!(group_max(&g, 4) > 0.0);
    // Lamp: robot 1 stretched towards the lamp (68 deg to +y, 29 deg up from its shoulder).
    let mut q = base;
    q[0] = [1.19, 1.06, 1.268, 0.0, 0.0, 0.0];
    eval(q, 0.1, 1.0, &mut g);
    assert!(group_max(&g, 5) > 0.0, "lamp rows {}", group_max(&g, 5));
    // No-shadow: phase 10 deg < 20 deg.
    eval(base, 0.1, 10f64.to_radians(), &mut g);
    assert!((g[160] - 10f64.to_radians()).abs() < 1e-12);
}

#[test]
fn values_are_finite_and_continuous_across_the_ik_failure_boundary() {
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    let leg = &legs[0];
    let scale = 1.0 / 2000.0;
    let fac = Facility::default();
    let d = LegData::new(leg.samples(&m), &fac, leg.hemisphere);
    let ev = Evaluator::new(&fac, scale, leg.hemisphere);
    // Sweep x3 finely; the reach rows cross zero somewhere (IK failure boundary) while every value
    // stays finite and changes by a bounded amount per step.
    let mut prev: Option<[f64; ROWS]> = None;
    let mut crossed = false;
    let mut worst_jump = 0.0f64;
    for i in 0..=400 {
        let x1 = -3.0 + 6.0 * i as f64 / 400.0;
        let g = evaluate(&ev, &d, [x1, 0.0, 0.6], Some(&[10]), BranchChoice::Best).rows[0];
        assert!(g.iter().all(|v| v.is_finite()));
        if let Some(p) = prev {
            if (p[48] > 0.0) != (g[48] > 0.0) || (p[50] > 0.0) != (g[50] > 0.0) {
                crossed = true;
            }
            // angle and geometry rows (not speeds, which legitimately spike near singularities)
            for r in (0..24).chain(48..ROWS) {
                worst_jump = worst_jump.max((g[r] - p[r]).abs());
            }
        }
        prev = Some(g);
    }
    println!("largest row change per 0.86 deg step of x1: {worst_jump:.4}");
    assert!(crossed, "the sweep never crossed the reach boundary");
    // The verdict may switch the start branch of a one-sample path (joints 4/6 by pi); nothing
    // else jumps.
    assert!(worst_jump < 2.0 * std::f64::consts::PI + 0.1);
}

#[test]
fn summary_matches_the_rows() {
    let m = demo(Body::Itokawa).mission;
    let legs = segment(&m, &SegmentConfig::default());
    let leg = &legs[1];
    let fac = Facility::default();
    let d = LegData::new(leg.samples(&m), &fac, leg.hemisphere);
    let ev = Evaluator::new(&fac, 1.0 / 2000.0, leg.hemisphere);
    let x = [1.0, 0.0, 0.5];
    let rows = evaluate(&ev, &d, x, None, BranchChoice::Best).rows;
    let s = summarize(&ev, &d, x, None);
    let gmax = rows
        .iter()
        .flat_map(|r| r.iter())
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(s.g_max, gmax);
    let infeasible = rows.iter().filter(|r| r.iter().any(|v| *v > 0.0)).count() as u32;
    assert_eq!(s.infeasible_samples, infeasible);
    let _ = Pose::identity();
}
