//! The one verdict (src/verdict.rs): continuous joint paths judged the same by the explorer (CPU
//! and shader), the SQP, the slicer and the validator.

use nalgebra::Vector3;
use raffaello::constraints::{Evaluator, GROUP_RANGES};
use raffaello::explore::gpu::GpuExplorer;
use raffaello::explore::{Backend, Engine};
use raffaello::facility::Facility;
use raffaello::kinematics::{Arm, Joints};
use raffaello::mapping::{DiffScheme, LegData, MapSettings, ScenePose};
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, Leg, SegmentConfig};
use raffaello::mission::Mission;
use raffaello::verdict::{evaluate, evaluate_scenes, solve_leg, summarize, BranchChoice, PathEval};
use std::f64::consts::PI;
use std::sync::OnceLock;

const JOINT_ANGLE: usize = 0;
const JOINT_SPEED: usize = 1;

/// The Bennu demo (`mission demo --body bennu`): a mission nobody tuned to, whose leg 1.1 has robot 1's
/// wrist winding past +-pi at 1/2000 on many cells.
fn bennu() -> &'static (Mission, Vec<Leg>) {
    static M: OnceLock<(Mission, Vec<Leg>)> = OnceLock::new();
    M.get_or_init(|| {
        let m = demo(Body::Bennu).mission;
        let legs = segment(&m, &SegmentConfig::default());
        (m, legs)
    })
}

fn itokawa() -> &'static (Mission, Vec<Leg>) {
    static M: OnceLock<(Mission, Vec<Leg>)> = OnceLock::new();
    M.get_or_init(|| {
        let m = demo(Body::Itokawa).mission;
        let legs = segment(&m, &SegmentConfig::default());
        (m, legs)
    })
}

struct Case {
    ev: Evaluator,
    d: LegData,
    fac: Facility,
    scale: f64,
}

/// The thesis' verdict at the samples (`[motion] path_rows = false`): what the shader evaluates,
/// so that these tests hold the path, the start branch and the shader's rows to the reference.
/// The controller's path rows are tested in tests/integration/path_rows.rs and explore.rs.
fn case(m: &Mission, leg: &Leg, scale: f64) -> Case {
    let mut fac = Facility::default();
    fac.motion.path_rows = false;
    let d = LegData::new(leg.samples(m), &fac, leg.hemisphere);
    let ev = Evaluator::new(&fac, scale, leg.hemisphere);
    Case { ev, d, fac, scale }
}

/// Does the path of robot `r` wind joint 4 past +-pi (relative to its principal start)?
fn winds(e: &PathEval, r: usize) -> bool {
    let q4: Vec<f64> = e.robots.iter().map(|p| p[r].q[3]).collect();
    let k = e.branch[r].k4 as f64 * 2.0 * PI;
    q4.iter().any(|q| (q - k).abs() > PI)
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn x(&mut self) -> [f64; 3] {
        [
            -PI + 2.0 * PI * self.next(),
            0.02 * (2.0 * self.next() - 1.0),
            0.2 + 0.8 * self.next(),
        ]
    }
}

/// Random cells of a leg whose robot-1 wrist winds past +-pi (feasible ones only when asked).
fn winding_cells(c: &Case, n: usize, seed: u64, feasible_only: bool) -> Vec<[f64; 3]> {
    let mut rng = Rng(seed);
    let mut out = Vec::new();
    let sub: Vec<usize> = (0..c.d.len()).step_by(3).collect();
    for _ in 0..6000 {
        let x = rng.x();
        let idx = if feasible_only { None } else { Some(sub.as_slice()) };
        let e = evaluate(&c.ev, &c.d, x, idx, BranchChoice::Best);
        if (winds(&e, 0) || winds(&e, 1)) && (!feasible_only || e.summary().feasible()) {
            out.push(x);
            if out.len() == n {
                break;
            }
        }
    }
    out
}

fn bennu_leg(id: &str) -> Case {
    let (m, legs) = bennu();
    let leg = legs.iter().find(|l| l.id == id).expect("leg");
    case(m, leg, 1.0 / 2000.0)
}

fn bennu_11() -> Case {
    bennu_leg("1.1")
}

#[test]
fn explorer_equals_validator_on_legs_whose_wrist_winds_past_pi() {
    // Bennu leg 1.1 (winding cells, all infeasible) and leg 4.2 (winding cells that are feasible
    // on the continuous path).
    for (id, n, feasible_only) in [("1.1", 24, false), ("4.2", 4, true)] {
        explorer_equals_validator(&bennu_leg(id), id, n, feasible_only);
    }
}

fn explorer_equals_validator(c: &Case, id: &str, n: usize, feasible_only: bool) {
    let cells = winding_cells(c, n, 0xbe22, feasible_only);
    println!("Bennu leg {id}: {} samples, {} winding cells", c.d.len(), cells.len());
    assert!(cells.len() * 4 >= n * 3, "too few winding cells found: {}", cells.len());
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let all: Vec<usize> = (0..c.d.len()).collect();
    let explorer = engine.evaluate(&c.ev, &c.d, &cells, &all, &|_| {}).unwrap();
    let mut feasible = 0;
    for (x, ex) in cells.iter().zip(&explorer) {
        // The validator: `map-at`'s evaluation (every sample, the thesis scheme).
        let set = MapSettings {
            scale: c.scale,
            scheme: DiffScheme::Thesis,
        };
        let v = solve_leg(&c.ev, &c.d, *x, &set);
        let vs = v.summary();
        // The explorer's full summaries come from the lane walk: the validator's verdict, worst
        // row and sample and count exactly, values to rounding.
        assert_eq!(
            (ex.feasible(), ex.worst_row, ex.worst_sample, ex.infeasible_samples),
            (vs.feasible(), vs.worst_row, vs.worst_sample, vs.infeasible_samples),
            "explorer and validator differ at x = {x:?}"
        );
        let near = |a: f64, b: f64, tol: f64| a == b || (a - b).abs() <= tol * b.abs().max(1.0);
        assert!(
            ex.group_max.iter().zip(&vs.group_max).all(|(a, b)| near(*a, *b, 1e-12)) && near(ex.cost, vs.cost, 1e-9),
            "explorer and validator differ beyond rounding at x = {x:?}: {ex:?} against {vs:?}"
        );
        feasible += vs.feasible() as usize;
        // Per-sample IK would hide the winding; the path carries it: q4 leaves (-pi, pi].
        assert!(winds(&v, 0) || winds(&v, 1));
    }
    println!("  {feasible} of {} winding cells feasible", cells.len());
    if feasible_only {
        assert_eq!(feasible, cells.len());
    }
}

/// The wgpu explorer, or `None` after printing "skipped: no adapter" (a failure when
/// `RAFFAELLO_REQUIRE_ADAPTER=1`).
fn gpu_or_skip() -> Option<GpuExplorer> {
    let required = std::env::var("RAFFAELLO_REQUIRE_ADAPTER")
        .map(|v| v == "1")
        .unwrap_or(false);
    match GpuExplorer::new(false) {
        Ok(Some(g)) => Some(g),
        _ => {
            assert!(!required, "RAFFAELLO_REQUIRE_ADAPTER=1 but no wgpu adapter");
            println!("skipped: no adapter");
            None
        }
    }
}

#[test]
fn shader_equals_cpu_equals_validator_on_a_winding_leg() {
    let Some(mut gpu) = gpu_or_skip() else { return };
    let c = bennu_11();
    let cells = winding_cells(&c, 48, 0x5eed, false);
    shader_vs_validator(&mut gpu, &c, &cells, "1.1");
    let c42 = bennu_leg("4.2");
    let cells = winding_cells(&c42, 3, 0x42, true);
    assert!(!cells.is_empty());
    shader_vs_validator(&mut gpu, &c42, &cells, "4.2 (feasible winding cells)");
}

fn shader_vs_validator(gpu: &mut GpuExplorer, c: &Case, cells: &[[f64; 3]], label: &str) {
    // Every sample (the validator's), on software adapters too (walked in slices).
    let all: Vec<usize> = (0..c.d.len()).collect();
    let (outs, _) = gpu.evaluate_raw(&c.ev, &c.d, cells, &all, None).unwrap();
    let mut worst = (0.0f64, 0usize);
    let mut same_branch = 0;
    let mut feasible = 0;
    for (i, (x, o)) in cells.iter().zip(&outs).enumerate() {
        let cpu = solve_leg(
            &c.ev,
            &c.d,
            *x,
            &MapSettings {
                scale: c.scale,
                scheme: DiffScheme::Thesis,
            },
        );
        let cs = cpu.summary();
        let gs = o.to_summary(&all);
        if cs.g_max.abs() > 1e-3 {
            assert_eq!(
                cs.feasible(),
                gs.feasible(),
                "classification differs at {x:?}: cpu {} gpu {}",
                cs.g_max,
                gs.g_max
            );
        }
        feasible += gs.feasible() as usize;
        let ja = (cs.group_max[JOINT_ANGLE] - gs.group_max[JOINT_ANGLE]).abs();
        if ja > worst.0 {
            worst = (ja, i);
        }
        same_branch += (o.branch() == cpu.branch) as usize;
    }
    println!(
        "leg {label} ({} of {} samples): {} winding cells ({feasible} feasible on the GPU); worst joint-angle difference {:.2e} at cell {} ({:?}); start branch equal on {same_branch}",
        all.len(),
        c.d.len(),
        cells.len(),
        worst.0,
        worst.1,
        cells[worst.1]
    );
    assert!(worst.0 < 2e-3, "joint-angle group differs by {}", worst.0);
    assert!(
        same_branch * 10 >= cells.len() * 9,
        "start branch equal on only {same_branch} of {}",
        cells.len()
    );
}

/// The longest Itokawa demo leg (1.1, 245 samples), well beyond what one invocation of Mesa's
/// software drivers walks (65535 loop iterations, ~170 samples through lavapipe), is walked
/// whole: the shader's summaries equal the CPU verdict's on every cell.
#[test]
fn legs_beyond_the_software_loop_limit_are_walked_whole() {
    let Some(mut gpu) = gpu_or_skip() else { return };
    let (m, legs) = itokawa();
    let leg = legs.iter().max_by_key(|l| l.len()).expect("legs");
    let c = case(m, leg, 1.0 / 2000.0);
    let all: Vec<usize> = (0..c.d.len()).collect();
    assert!(all.len() > 200, "leg {} has {} samples", leg.id, all.len());
    let mut rng = Rng(0x600);
    let cells: Vec<[f64; 3]> = (0..16).map(|_| rng.x()).collect();
    let g = gpu.evaluate(&c.ev, &c.d, &cells, &all).unwrap();
    let mut worst = (0.0f64, 0usize);
    let mut same_sample = 0;
    for (i, (x, gs)) in cells.iter().zip(&g).enumerate() {
        let cs = summarize(&c.ev, &c.d, *x, Some(&all));
        if cs.g_max.abs() > 1e-3 {
            assert_eq!(cs.feasible(), gs.feasible(), "classification differs at {x:?}");
        }
        for k in [JOINT_ANGLE, 2, 3, 4, 5, 6] {
            let d = (cs.group_max[k] - gs.group_max[k]).abs() / (1.0 + cs.group_max[k].abs());
            if d > worst.0 {
                worst = (d, i);
            }
        }
        same_sample += (cs.worst_sample == gs.worst_sample) as usize;
    }
    println!(
        "leg {} ({} samples, {} per dispatch): worst relative group difference (speeds aside) {:.2e} at cell {} {:?}; worst sample equal on {same_sample}/{}",
        leg.id,
        all.len(),
        gpu.slice_samples().min(all.len()),
        worst.0,
        worst.1,
        cells[worst.1],
        cells.len()
    );
    assert!(worst.0 < 2e-3, "a group differs by {}", worst.0);
}

/// The shader's 161 rows at a few (cell, sample) pairs, and its worst row, against the CPU rows.
#[test]
fn shader_rows_match_cpu_rows_per_row() {
    let Some(mut gpu) = gpu_or_skip() else { return };
    let c = bennu_11();
    let mut cells = winding_cells(&c, 4, 0x0123, false);
    cells.extend([[0.3, 0.0, 0.5], [2.4, 0.001, 0.3]]);
    let all: Vec<usize> = (0..c.d.len()).collect();
    let mut worst = (0.0f64, 0usize, 0usize, 0usize);
    for pos in [0, 1, all.len() / 2, all.len() - 1] {
        let (outs, rows) = gpu.evaluate_raw(&c.ev, &c.d, &cells, &all, Some(pos)).unwrap();
        assert_eq!(rows.len(), cells.len() * 161);
        for (ci, x) in cells.iter().enumerate() {
            let cpu = evaluate(&c.ev, &c.d, *x, Some(&all), BranchChoice::Best);
            let s = cpu.summary();
            assert_eq!(
                outs[ci].worst_row as usize, s.worst_row,
                "worst row at cell {ci} x = {x:?}"
            );
            for r in 0..161 {
                let (gv, cv) = (rows[ci * 161 + r] as f64, cpu.rows[pos][r]);
                // joint speeds are ill-conditioned where the arm is out of reach
                if (GROUP_RANGES[JOINT_SPEED].0..GROUP_RANGES[JOINT_SPEED].1).contains(&r) && cv.abs() > 50.0 {
                    continue;
                }
                let d = (gv - cv).abs() / (1.0 + cv.abs());
                if d > worst.0 {
                    worst = (d, ci, pos, r);
                }
            }
        }
    }
    println!(
        "per-row parity ({} of {} samples): worst relative difference {:.2e} at cell {} sample position {} row {} ({})",
        all.len(),
        c.d.len(),
        worst.0,
        worst.1,
        worst.2,
        worst.3,
        raffaello::constraints::names(raffaello::roles::Roles::BUILT_IN)[worst.3]
    );
    assert!(worst.0 < 2e-3);
}

/// Synthetic scenes in which both robots follow given joint paths (camera and mockup poses from
/// FK, zero payload velocities), on the time base of a real leg.
fn scenes_from_joints(c: &Case, q1: &dyn Fn(f64) -> Joints, q2: Joints) -> Vec<ScenePose> {
    let arm = Arm::gp12();
    let n = c.d.len();
    (0..n)
        .map(|k| {
            let s = k as f64 / (n - 1) as f64;
            let e1 = c.ev.mounts.base[0].compose(&arm.fk(&q1(s)));
            let e2 = c.ev.mounts.base[1].compose(&arm.fk(&q2));
            ScenePose {
                r: nalgebra::Matrix3::identity(),
                camera: e1.compose(&c.ev.mounts.camera_in_flange),
                target: e2.compose(&c.ev.mounts.flange_in_target.inverse()),
                v_camera: Vector3::zeros(),
                w_camera: Vector3::zeros(),
                w_target: Vector3::zeros(),
                w_scene: Vector3::zeros(),
                v_target: Vector3::zeros(),
                rail: 0.0,
                rail_rate: 0.0,
            }
        })
        .collect()
}

fn itokawa_51() -> Case {
    let (m, legs) = itokawa();
    let leg = legs.iter().find(|l| l.id == "5.1").expect("leg 5.1");
    case(m, leg, 1.0 / 2000.0)
}

const NOMINAL: Joints = [0.0, -0.4, -0.3, 0.0, -0.6, 0.0];

#[test]
fn a_flange_turning_400_degrees_about_joint_4_violates_the_joint_4_row() {
    let c = itokawa_51();
    let turn = 400f64.to_radians();
    let q1 = |s: f64| [0.0, -0.4, -0.3, -0.5 * turn + turn * s, -0.6, 0.0];
    let scenes = scenes_from_joints(&c, &q1, NOMINAL);
    let all: Vec<usize> = (0..c.d.len()).collect();
    let e = evaluate_scenes(&c.ev, &c.d, all, scenes, BranchChoice::Best);
    let span = e.robots.iter().map(|p| p[0].q[3]).fold(f64::NEG_INFINITY, f64::max)
        - e.robots.iter().map(|p| p[0].q[3]).fold(f64::INFINITY, f64::min);
    let (lo, up) = (
        e.rows.iter().map(|g| g[7]).fold(f64::NEG_INFINITY, f64::max),
        e.rows.iter().map(|g| g[6]).fold(f64::NEG_INFINITY, f64::max),
    );
    println!(
        "joint 4 path span {:.1} deg; robot1.joint4 upper {up:.4}, lower {lo:.4} rad",
        span.to_degrees()
    );
    assert!((span - turn).abs() < 1e-6, "the path carries the whole turn: {span}");
    assert!(
        up.max(lo) > 0.0,
        "a 400 deg turn must violate a joint-4 row (limits +-195 deg with margin)"
    );
    // A 300 deg turn fits.
    let q1 = |s: f64| {
        [
            0.0,
            -0.4,
            -0.3,
            -150f64.to_radians() + 300f64.to_radians() * s,
            -0.6,
            0.0,
        ]
    };
    let scenes = scenes_from_joints(&c, &q1, NOMINAL);
    let e = evaluate_scenes(&c.ev, &c.d, (0..c.d.len()).collect(), scenes, BranchChoice::Best);
    let ja = e.summary().group_max[JOINT_ANGLE];
    assert!(ja < 0.0, "a 300 deg turn fits: joint-angle group {ja}");
}

#[test]
fn a_path_feasible_only_from_the_flipped_wrist_is_reported_feasible() {
    let c = itokawa_51();
    // q5 > 0 (the flipped wrist) with q4 winding over 380 deg: from the noflip branch the same
    // flange path has q4 shifted by pi, which no 2 pi multiple fits in +-195 deg.
    let q1 = |s: f64| [0.0, -0.4, -0.3, (-190f64 + 380.0 * s).to_radians(), 0.6, 0.0];
    let scenes = scenes_from_joints(&c, &q1, NOMINAL);
    let all: Vec<usize> = (0..c.d.len()).collect();
    assert!(c.fac.wrist.q5_sign < 0.0, "the default prefers the noflip wrist");
    let best = evaluate_scenes(&c.ev, &c.d, all.clone(), scenes.clone(), BranchChoice::Best);
    let mut noflip_start = best.robots[0].map(|r| r.q);
    noflip_start[0] = [0.0, -0.4, -0.3, 10f64.to_radians(), -0.6, PI];
    let held = evaluate_scenes(&c.ev, &c.d, all, scenes, BranchChoice::Near(noflip_start));
    let (b, h) = (best.summary(), held.summary());
    println!(
        "best start {} (g_max {:.4}, joint angle {:.4}); noflip start {} (joint angle {:.4})",
        best.branch[0].label(),
        b.g_max,
        b.group_max[JOINT_ANGLE],
        held.branch[0].label(),
        h.group_max[JOINT_ANGLE]
    );
    assert!(best.branch[0].flip, "the verdict takes the flipped start");
    assert!(!held.branch[0].flip);
    assert!(
        h.group_max[JOINT_ANGLE] > 0.0,
        "from the noflip start the path violates joint 4"
    );
    assert!(
        b.feasible(),
        "reported feasible: g_max {} ({})",
        b.g_max,
        raffaello::constraints::all_names(raffaello::roles::Roles::BUILT_IN)[b.worst_row]
    );
}

#[test]
fn every_evaluated_path_moves_within_its_speed_rows() {
    // For random x on winding and ordinary legs: wherever a joint moves faster than its limit
    // between two samples, that sample's speed row says so; on feasible paths every step obeys
    // |q_k - q_{k-1}| <= v_max dtau.
    let mut rng = Rng(0xfeed);
    let cases = [bennu_11(), itokawa_51()];
    let vmax: Vec<f64> = Arm::gp12().spec.joints.iter().map(|j| j.max_speed).collect();
    let mut checked = 0;
    for c in &cases {
        for _ in 0..40 {
            let x = rng.x();
            let e = evaluate(&c.ev, &c.d, x, None, BranchChoice::Best);
            let feasible = e.summary().feasible();
            for k in 1..e.rows.len() {
                let dt = c.d.tau[e.samples[k]] - c.d.tau[e.samples[k - 1]];
                for r in 0..2 {
                    for (j, vm) in vmax.iter().enumerate() {
                        let v = (e.robots[k][r].q[j] - e.robots[k - 1][r].q[j]) / dt;
                        let (up, down) = (e.rows[k][24 + 12 * r + 2 * j], e.rows[k][25 + 12 * r + 2 * j]);
                        assert!(up >= v - c.ev.v_lim[j] - 1e-12 && down >= -v - c.ev.v_lim[j] - 1e-12);
                        if feasible {
                            assert!(v.abs() * dt <= vm * dt, "joint {} of robot {} jumps", j + 1, r + 1);
                        }
                        checked += 1;
                    }
                }
            }
        }
    }
    println!("{checked} joint steps checked");
}

#[test]
fn nan_rows_count_as_violated() {
    let c = itokawa_51();
    let mut e = evaluate(&c.ev, &c.d, [0.3, 0.0, 0.5], Some(&[0, 1, 2]), BranchChoice::Best);
    for g in e.rows.iter_mut() {
        for v in g.iter_mut() {
            *v = -1.0;
        }
    }
    assert!(e.summary().feasible());
    e.rows[1][100] = f64::NAN;
    let s = e.summary();
    assert!(!s.feasible(), "a NaN row must not pass");
    assert_eq!((s.worst_row, s.worst_sample, s.infeasible_samples), (100, 1, 1));
    assert_eq!(s.g_max, raffaello::verdict::NAN_VIOLATION);
}

#[test]
fn summaries_use_one_verdict() {
    // summarize = evaluate(Best).summary() on subsets too, and downsampled subsets see the same
    // path rule.
    let c = itokawa_51();
    let x = [2.4, 0.001, 0.35];
    let sub: Vec<usize> = (0..c.d.len()).step_by(4).collect();
    assert_eq!(
        summarize(&c.ev, &c.d, x, Some(&sub)),
        evaluate(&c.ev, &c.d, x, Some(&sub), BranchChoice::Best).summary()
    );
}
