//! Curves for the free DOFs (docs/method.md §13): natural constraints for any coefficients, the
//! lines reproduced bit for bit with K = 0, the inverse map closing with curves, the leg rows,
//! and the curve refinement mapping a leg the lines cannot.

use proptest::prelude::*;
use raffaello::constraints::Evaluator;
use raffaello::curves::Curves;
use raffaello::facility::Facility;
use raffaello::mapping::{scene_of, DiffScheme, LegData, LegX, MapSettings};
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, Leg, SegmentConfig};
use raffaello::mission::Mission;
use raffaello::rotation::{angle_between, quat_to_matrix};
use raffaello::validate::inverse_map;
use raffaello::verdict::{evaluate, evaluate_lx, solve_leg_lx, BranchChoice};
use std::sync::OnceLock;

fn mission() -> &'static (Mission, Vec<Leg>) {
    static M: OnceLock<(Mission, Vec<Leg>)> = OnceLock::new();
    M.get_or_init(|| {
        let m = demo(Body::Itokawa).mission;
        let legs = segment(&m, &SegmentConfig::default());
        (m, legs)
    })
}

fn curves_of(duration: f64, b: &[f64], e: &[f64], c: &[f64]) -> Curves {
    Curves {
        duration,
        rotation: b.to_vec(),
        distance: e.to_vec(),
        rail: c.to_vec(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn natural_constraints_hold_for_any_curve_coefficients(
        x1 in -7.0f64..7.0, x2 in -0.05f64..0.05, x3 in 0.2f64..1.0,
        b in prop::collection::vec(-3.0f64..3.0, 0..5),
        e in prop::collection::vec(-0.5f64..0.5, 0..5),
        c in prop::collection::vec(-1.0f64..1.0, 0..5),
        leg_pick in 0usize..100,
        inv in prop::sample::select(vec![2000.0, 669.0]),
    ) {
        let (m, legs) = mission();
        let leg = &legs[leg_pick % legs.len()];
        let samples = leg.samples(m);
        let scale = 1.0 / inv;
        let fac = Facility::default();
        let d = LegData::new(samples, &fac, leg.hemisphere);
        let set = MapSettings { scale, scheme: DiffScheme::Thesis };
        let duration = raffaello::refine::leg_duration(&d);
        let lx = LegX::with_curves(&fac, [x1, x2, x3], &curves_of(duration, &b, &e, &c));
        let sc = scene_of(&d, &fac, &lx, &set);
        let s_f = fac.lamp_axis();
        let mut worst = [0.0f64; 6];
        for (k, s) in samples.iter().enumerate() {
            let p = &sc[k];
            worst[0] = worst[0].max((p.r * s.sun - s_f).norm());
            let rel = p.camera.p - p.target.p;
            let phase_f = rel.normalize().dot(&s_f).clamp(-1.0, 1.0).acos();
            let phase_n = s.r.normalize().dot(&s.sun).clamp(-1.0, 1.0).acos();
            worst[1] = worst[1].max((phase_f - phase_n).abs());
            let c_tc_f = p.target.r.transpose() * p.camera.r;
            let c_tc_n = quat_to_matrix(&s.q_nt).transpose() * quat_to_matrix(&s.q_nc);
            worst[2] = worst[2].max(angle_between(&c_tc_f, &c_tc_n));
            let rt_f = p.target.r.transpose() * rel / scale;
            let rt_n = quat_to_matrix(&s.q_nt).transpose() * s.r;
            worst[3] = worst[3].max((rt_f - rt_n).norm() / s.r.norm());
            let sc_f = p.camera.r.transpose() * s_f;
            let sc_n = quat_to_matrix(&s.q_nc).transpose() * s.sun;
            worst[4] = worst[4].max((sc_f - sc_n).norm());
            // The target stays on the lamp axis: p_T = p_L - d(tau) s_F.
            let off = fac.lamp_position() - p.target.p;
            worst[5] = worst[5].max((off - s_f * off.dot(&s_f)).norm());
        }
        for (i, w) in worst.iter().enumerate() {
            prop_assert!(*w < 1e-12, "natural constraint {i} broken by {w:e}, leg {}, b {b:?} e {e:?} c {c:?}", leg.id);
        }
    }
}

/// A leg of the demo with its data and evaluator at 1/2000 on the default facility.
fn leg_setup(id: &str) -> (&'static [raffaello::mission::Sample], Facility, LegData, Evaluator, Leg) {
    let (m, legs) = mission();
    let leg = legs.iter().find(|l| l.id == id).expect("demo leg").clone();
    let samples = leg.samples(m);
    let fac = Facility::default();
    let d = LegData::new(samples, &fac, leg.hemisphere);
    let ev = Evaluator::new(&fac, 1.0 / 2000.0, leg.hemisphere);
    (samples, fac, d, ev, leg)
}

fn bits(e: &raffaello::verdict::PathEval) -> Vec<u64> {
    let mut v = Vec::new();
    for (r, rob) in e.rows.iter().zip(&e.robots) {
        v.extend(r.iter().map(|x| x.to_bits()));
        for st in rob {
            v.extend(st.q.iter().chain(st.qd.iter()).map(|x| x.to_bits()));
        }
    }
    for s in &e.scene {
        v.extend(s.camera.p.iter().chain(s.v_camera.iter()).map(|x| x.to_bits()));
    }
    v
}

#[test]
fn lines_and_zero_coefficient_curves_give_the_same_bits() {
    let (_, fac, d, ev, _) = leg_setup("5.1");
    let x = [0.7, 0.002, 0.55];
    let lines = evaluate(&ev, &d, x, None, BranchChoice::Best);
    let duration = raffaello::refine::leg_duration(&d);
    for curves in [
        Curves {
            duration,
            ..Curves::default()
        },
        curves_of(duration, &[0.0; 3], &[0.0; 3], &[0.0; 3]),
    ] {
        let e = evaluate_lx(&ev, &d, &LegX::with_curves(&fac, x, &curves), None, BranchChoice::Best);
        assert_eq!(bits(&lines), bits(&e), "curves {curves:?}");
    }
    assert!(lines.leg_rows.is_empty());
    // Non-zero coefficients do change the scene (the test can fail).
    let moved = evaluate_lx(
        &ev,
        &d,
        &LegX::with_curves(&fac, x, &curves_of(duration, &[0.1], &[0.05], &[0.2])),
        None,
        BranchChoice::Best,
    );
    assert_ne!(bits(&lines), bits(&moved));
    assert_eq!(moved.leg_rows.len(), 7, "{:?}", moved.leg_rows);
}

#[test]
fn inverse_map_closes_with_curves_on_every_dof() {
    let (samples, fac, d, ev, _) = leg_setup("5.1");
    // The best cell of a coarse grid (as the mapping test): every sample reachable.
    let mut x = [0.0; 3];
    let mut best = f64::INFINITY;
    for i in 0..36 {
        for j in 0..9 {
            let c = [-3.1 + 6.2 * i as f64 / 36.0, 0.001, 0.2 + 0.1 * j as f64];
            let s = raffaello::verdict::summarize(&ev, &d, c, None);
            if s.g_max < best {
                best = s.g_max;
                x = c;
            }
        }
    }
    let duration = raffaello::refine::leg_duration(&d);
    let set = MapSettings {
        scale: 1.0 / 2000.0,
        scheme: DiffScheme::Thesis,
    };
    let lines = LegX::new(&fac, x);
    let curved = LegX::with_curves(
        &fac,
        x,
        &curves_of(duration, &[0.05, -0.03], &[0.03, 0.02], &[0.05, 0.02]),
    );
    let mut vel = Vec::new();
    for lx in [
        lines,
        curved,
        LegX::with_curves(&fac, x, &curves_of(duration, &[0.05, -0.03], &[], &[])),
        LegX::with_curves(&fac, x, &curves_of(duration, &[], &[0.03, 0.02], &[])),
        LegX::with_curves(&fac, x, &curves_of(duration, &[], &[], &[0.05, 0.02])),
    ] {
        let sol = solve_leg_lx(&ev, &d, &lx, &set);
        assert!(sol.failures.is_empty(), "IK failures {:?}", &sol.failures[..1]);
        let series = inverse_map(samples, &d, &ev, &lx, &set, &sol);
        let v = series.summary();
        let n = series.velocity.len();
        let interior = series.velocity[2..n - 2].iter().copied().fold(0.0, f64::max);
        println!(
            "position {:.2e} m, velocity {:.2e} m/s (interior {:.2e}), attitudes {:.2e} / {:.2e} rad, sun {:.2e} rad",
            v.position_max, v.velocity_max, interior, v.camera_attitude_max, v.target_attitude_max, v.sun_max
        );
        assert!(v.position_max < 1e-8, "position {:e}", v.position_max);
        assert!(v.camera_attitude_max < 1e-12 && v.target_attitude_max < 1e-12 && v.sun_max < 1e-12);
        vel.push((v.velocity_max, interior));
    }
    // The distance and rail curves close exactly as the lines do: the target's velocity (from
    // robot 2's joint speeds) and the base's (the rail speed) are subtracted exactly.
    for (i, what) in [(3, "distance"), (4, "rail")] {
        assert!(
            (vel[i].0 - vel[0].0).abs() <= 1e-3 * vel[0].0 + 1e-12,
            "{what}: {:e} vs lines {:e}",
            vel[i].0,
            vel[0].0
        );
    }
    // Without subtracting the target's motion the check would fail: the distance curve moves the
    // target at about e / T, far above that error.
    let e_speed = 0.03 / duration * fac.time_scale * 2000.0;
    assert!(
        vel[3].0 < 0.01 * e_speed,
        "velocity error {:e} vs the target's speed {e_speed:e}",
        vel[3].0
    );
    // The rotation curve's rate enters exactly (c' s_F + Rot(s_F, c) W_line): the error stays
    // the lines' (the thesis scheme's on B_line A), also at the leg's ends where the scheme is
    // one-sided.
    for i in [1, 2] {
        assert!(
            vel[i].0 < 10.0 * vel[0].0 + 1e-9,
            "rotation curve {:?} vs lines {:?}",
            vel[i],
            vel[0]
        );
    }
    // The higher-order scheme differentiates the whole rotation sequence numerically, and
    // closes as well.
    let high = MapSettings {
        scheme: DiffScheme::HigherOrder,
        ..set
    };
    let lx = LegX::with_curves(&fac, x, &curves_of(duration, &[0.05, -0.03], &[], &[]));
    let sol = solve_leg_lx(&ev, &d, &lx, &high);
    let h = inverse_map(samples, &d, &ev, &lx, &high, &sol).summary();
    println!(
        "rotation curve, higher-order scheme: velocity {:.2e} m/s",
        h.velocity_max
    );
    assert!(h.velocity_max < 1e-6, "{:e}", h.velocity_max);
}

#[test]
fn leg_rows_name_the_rail_travel_and_the_exposure_ratio() {
    let (_, fac, d, ev, _) = leg_setup("5.1");
    let x = [0.7, 0.002, 0.55];
    let duration = raffaello::refine::leg_duration(&d);
    // A rail excursion of several metres leaves the travel; a distance doubling the exposure
    // ratio breaks the lamp's bound.
    let lx = LegX::with_curves(&fac, x, &curves_of(duration, &[], &[0.9], &[6.0]));
    let e = evaluate_lx(&ev, &d, &lx, None, BranchChoice::Best);
    let row = |n: &str| e.leg_rows.iter().find(|r| r.name == n).map(|r| r.value).expect(n);
    assert!(row("rail.position.max") > 0.0);
    let d_ref = fac.distance_of(x[2]);
    let d_top = d_ref + 0.9 * 0.5; // phi_1 of K = 1 peaks at 1/2 (2 s (1 - s) = 0.5)
    let want = (d_top / d_ref).powi(2) - fac.lamp.max_exposure_ratio;
    assert!(
        (row("curves.exposure") - want).abs() < 1e-3,
        "{} vs {want}",
        row("curves.exposure")
    );
    assert_eq!(e.leg_worst().map(|r| r.name), Some("rail.position.max"));
}

/// The second half of the demo's leg 1.1 at 1/669 on its planned setup (lamp az60-d1.60-h0.90,
/// rail at 2 m): the lines do not map it; curves on the three DOFs do (found by `map --plan
/// --curves 3`).
#[test]
fn curves_map_a_piece_the_lines_cannot() {
    let (m, legs) = mission();
    let leg = legs.iter().find(|l| l.id == "1.1").expect("demo leg 1.1");
    let samples = &leg.samples(m)[122..245];
    let base = Facility::default();
    let (lamps, _) = base.lamp_candidates(std::path::Path::new("facility")).unwrap();
    let lamp = lamps
        .iter()
        .find(|l| l.name == "az60-d1.60-h0.90")
        .expect("candidate lamp pose");
    let fac = base.with_setup(lamp, 2.0);
    let scale = 1.0 / 669.0;
    let ev = Evaluator::new(&fac, scale, leg.hemisphere);
    let d = LegData::new(samples, &fac, leg.hemisphere);
    let mut engine = raffaello::explore::Engine::new(raffaello::explore::Backend::Cpu).unwrap();
    let spec = raffaello::curves::CurveSpec::new(3, raffaello::curves::CurveDofs::ALL).unwrap();
    let set = raffaello::refine::RefineSettings {
        curves: Some(spec),
        ..Default::default()
    };
    let lines = raffaello::refine::refine_leg(&mut engine, &ev, &d, &set).unwrap();
    println!("lines: {} = {:.4}", lines.worst_name, lines.g_max);
    assert!(!lines.feasible);
    let r = raffaello::refine::with_curves_if_better(&ev, &d, lines.clone(), &set);
    let c = r.curves.as_ref().expect("the curves' result");
    println!("curves: {} = {:.4e}, cost {:.4}, {c:?}", r.worst_name, r.g_max, r.cost);
    assert!(r.feasible, "{} = {}", r.worst_name, r.g_max);
    assert_eq!(r.lines.as_ref().map(|l| l.g_max), Some(lines.g_max));
    // The verdict of the result, judged afresh on every sample (rows and leg rows).
    let lx = LegX::with_curves(&fac, r.x, c);
    let e = evaluate_lx(&ev, &d, &lx, None, BranchChoice::Best);
    let s = e.summary();
    assert!(s.feasible(), "{s:?}");
    assert!(e.leg_rows.iter().all(|row| row.value <= 0.0), "{:?}", e.leg_rows);
}

fn files_under(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(p) = stack.pop() {
        for e in std::fs::read_dir(&p).unwrap() {
            let e = e.unwrap().path();
            if e.is_dir() {
                stack.push(e);
            } else {
                out.push(e.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// `map --curves 3` on legs the lines map whole writes the products of `map` byte for byte
/// (only wall times differ, in `seconds` and `qp_seconds`): curves are tried only where lines fail, and nothing
/// of them is written for a piece on lines.
#[test]
fn map_with_curves_on_legs_the_lines_map_writes_the_same_files() {
    use crate::common::run_in;
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let ok = |o: std::process::Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    ok(run_in(root, &["mission", "demo", "--out", "full.csv"]));
    // The first 60 samples (leg 1.1's start): a short leg that maps at 1/2000.
    let text = std::fs::read_to_string(root.join("full.csv")).unwrap();
    let mut lines = Vec::new();
    let mut data = 0;
    for l in text.lines() {
        if !l.starts_with('#') && !l.starts_with("t,") {
            data += 1;
            if data > 60 {
                break;
            }
        }
        lines.push(l);
    }
    std::fs::write(root.join("m.csv"), lines.join("\n") + "\n").unwrap();
    ok(run_in(root, &["map", "m.csv", "--backend", "cpu", "--out", "lines"]));
    ok(run_in(
        root,
        &["map", "m.csv", "--backend", "cpu", "--curves", "3", "--out", "curves"],
    ));
    let (a, b) = (root.join("lines"), root.join("curves"));
    let fa = files_under(&a);
    let fb: Vec<_> = files_under(&b)
        .into_iter()
        .filter(|f| !f.to_string_lossy().starts_with("lines_vs_curves"))
        .collect();
    assert_eq!(fa, fb);
    let strip = |v: &mut serde_json::Value| {
        fn walk(v: &mut serde_json::Value) {
            match v {
                serde_json::Value::Object(o) => {
                    o.remove("seconds");
                    o.remove("qp_seconds");
                    o.remove("folder");
                    o.values_mut().for_each(walk);
                }
                serde_json::Value::Array(a) => a.iter_mut().for_each(walk),
                _ => {}
            }
        }
        walk(v);
    };
    let s: raffaello::products::MapSummary = raffaello::products::MapSummary::read(&a).unwrap();
    assert!(s.pieces.iter().all(|p| p.feasible), "the short leg maps with lines");
    for f in &fa {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        if f.extension().is_some_and(|e| e == "json") {
            let mut vx: serde_json::Value = serde_json::from_slice(&x).unwrap();
            let mut vy: serde_json::Value = serde_json::from_slice(&y).unwrap();
            strip(&mut vx);
            strip(&mut vy);
            assert_eq!(vx, vy, "{}", f.display());
        } else {
            assert!(x == y, "{} differs", f.display());
        }
    }
    // The comparison is written, and says the lines map the leg whole.
    let cmp = std::fs::read_to_string(b.join("lines_vs_curves.csv")).unwrap();
    assert!(cmp.lines().nth(1).is_some_and(|l| l.contains(",true,1,1,")), "{cmp}");
}
