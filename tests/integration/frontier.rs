//! Diagnosis of unmappable legs (src/diagnose.rs) and the scale/time frontier (src/frontier.rs).

use raffaello::app::{load_mission, mission_demo, LoadedMission};
use raffaello::constraints::Evaluator;
use raffaello::diagnose::{fixed_rows, DiagnosisClass, PHASE_ROW, SEPARATION_ROW};
use raffaello::explore::{Backend, Engine};
use raffaello::facility::Facility;
use raffaello::kinematics::IkFailure;
use raffaello::mapping::LegData;
use raffaello::mission::demo::Body;
use raffaello::plan::{plan, PlanSettings};
use raffaello::verdict::{evaluate, BranchChoice};
use std::path::Path;

fn demo_mission(dir: &Path, legs: &[&str]) -> LoadedMission {
    let p = dir.join("itokawa.csv");
    mission_demo(&p, Body::Itokawa).unwrap();
    let mut lm = load_mission(&p).unwrap();
    lm.legs.retain(|l| legs.contains(&l.id.as_str()));
    assert_eq!(lm.legs.len(), legs.len());
    lm
}

fn single_lamp() -> Facility {
    Facility::from_toml("[lamp]\nradius = 0.25\n", Path::new("single.toml")).unwrap()
}

fn worst(rows: &[[f64; 2]], c: usize) -> f64 {
    rows.iter().map(|r| r[c]).fold(f64::NEG_INFINITY, f64::max)
}

/// At 1/100000 the camera sits on the mockup: every setup violates the separation row, the
/// diagnosis says "unmappable at this scale" and names scales where the row holds; at the
/// suggested scale the row holds, just below it it does not, and the planner's diagnosis there
/// no longer names the separation row.
#[test]
fn separation_row_violated_for_every_setup_is_unmappable_at_this_scale() {
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["3.2"]);
    let fac = single_lamp();
    let leg = &lm.legs[0];
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let set = PlanSettings::default();
    let tiny = 1e-5;
    let p = plan(&mut engine, &lm.mission, &lm.legs, &fac, tiny, &set, &|_, _| {}).unwrap();
    let lp = &p.legs[0];
    assert!(!lp.feasible);
    let d = lp.diagnosis.as_ref().expect("an unmappable leg is diagnosed");
    println!("{}", d.summary);
    assert_eq!(d.class, DiagnosisClass::UnmappableAtThisScale);
    let names = raffaello::constraints::names(raffaello::roles::Roles::BUILT_IN);
    let f = &d.fixed_rows[0];
    assert_eq!(f.row, names[SEPARATION_ROW]);
    assert!(f.value > 0.0);
    let data = LegData::new(leg.samples(&lm.mission), &fac, leg.hemisphere);
    // The suggested scale clears the row; 1 % below it does not.
    let lo = f.holds_on.first().expect("a scale where the separation holds")[0];
    assert!(lo > tiny);
    assert!(
        worst(
            &fixed_rows(&raffaello::leg::LegModel::new(&fac, lo, leg.hemisphere), &data),
            0
        ) <= 0.0
    );
    assert!(
        worst(
            &fixed_rows(&raffaello::leg::LegModel::new(&fac, lo / 1.01, leg.hemisphere), &data),
            0
        ) > 0.0
    );
    let lb = f.linear_bound.expect("closed form");
    println!("exact threshold {lo:.3e}, linear closed form {lb:.3e}");
    assert!((lb / lo - 1.0).abs() < 0.5, "the linear form is the same order");
    let p2 = plan(&mut engine, &lm.mission, &lm.legs, &fac, lo, &set, &|_, _| {}).unwrap();
    if let Some(d2) = &p2.legs[0].diagnosis {
        assert!(
            d2.fixed_rows.iter().all(|r| r.row != names[SEPARATION_ROW]),
            "{}",
            d2.summary
        );
    }
}

/// At 1/669 leg 1.1 of the demo fails on a cage row on the family's own lattice: a DOF-dependent
/// row, so the diagnosis is the least violation with lines, the planner's own value. The lamp
/// refinement (the default) finds a finer family pose that maps it whole: re-judged here on
/// every sample on the plan's own setup.
#[test]
fn cage_bound_leg_is_least_violation_with_lines_and_a_finer_lamp_pose_maps_it() {
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["1.1"]);
    let fac = Facility::default();
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let scale = 1.0 / 669.0;
    let coarse = PlanSettings {
        lamp_refine: 0,
        ..Default::default()
    };
    let p = plan(&mut engine, &lm.mission, &lm.legs, &fac, scale, &coarse, &|_, _| {}).unwrap();
    assert_eq!(p.lamps_refined, 0);
    let d = p.legs[0].diagnosis.as_ref().expect("leg 1.1 is unmappable at 1/669");
    println!("family lattice: {}", d.summary);
    assert_eq!(d.class, DiagnosisClass::LeastViolationWithLines);
    assert!(d.binding_row.starts_with("cage."), "{}", d.binding_row);
    assert!(!d.binding_dof_independent);
    assert!(d.binding_value > 0.0);
    assert!(d.fixed_rows.is_empty());

    let r = plan(
        &mut engine,
        &lm.mission,
        &lm.legs,
        &fac,
        scale,
        &PlanSettings::default(),
        &|_, _| {},
    )
    .unwrap();
    let l = &r.legs[0];
    println!(
        "refined: {} lamp poses added; {} rail {} x {:?} margin {:+.4}",
        r.lamps_refined, l.lamp_name, l.rail, l.x, l.margin
    );
    assert!(l.feasible && l.diagnosis.is_none() && l.curves.is_none(), "{l:?}");
    assert!(r.lamps_refined >= 1 && r.lamps.len() == p.lamps.len() + r.lamps_refined);
    assert!(
        l.lamp >= p.lamps.len(),
        "the chosen pose is a refined one: {}",
        l.lamp_name
    );
    assert!(p.lamps.iter().all(|c| c.position != r.lamps[l.lamp].position));
    // Afresh: the verdict on every sample at the plan's x on the plan's setup.
    let f = r.facility_for(&fac, "1.1").unwrap();
    let leg = &lm.legs[0];
    let data = LegData::new(leg.samples(&lm.mission), &f, leg.hemisphere);
    let ev = Evaluator::new(&f, scale, leg.hemisphere);
    let s = evaluate(&ev, &data, l.x, None, BranchChoice::Best).summary();
    assert!(s.feasible(), "{s:?}");
    assert!((-s.g_max - l.margin).abs() < 1e-9, "{} vs {}", -s.g_max, l.margin);
}

/// The frontier's interval ends bracket a change of the planner's verdict: the end maps whole,
/// 1 % outside it does not (leg 4.2, the shortest, on the default facility); the time frontier's closed form is confirmed by the verdict.
#[test]
fn frontier_ends_bracket_a_change_of_verdict() {
    use raffaello::frontier::{frontier, FrontierSettings};
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["4.2"]);
    let fac = Facility::default();
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let set = FrontierSettings {
        from: 1.0 / 8000.0,
        to: 1.0 / 300.0,
        steps: 5,
        ..Default::default()
    };
    let f = frontier(&mut engine, &lm.mission, &lm.legs, &fac, &set, &|_, _, _| {}).unwrap();
    let l = &f.legs[0];
    println!("{}", raffaello::frontier::markdown(&f));
    assert!(!l.intervals.is_empty(), "leg 4.2 maps somewhere in the range");
    let feasible = |engine: &mut Engine, s: f64| {
        plan(
            engine,
            &lm.mission,
            &lm.legs,
            &fac,
            s,
            &PlanSettings::default(),
            &|_, _| {},
        )
        .unwrap()
        .legs[0]
            .feasible
    };
    let mut ends = 0;
    for &[a, b] in &l.intervals {
        assert!(a <= b);
        if a > set.from {
            assert!(feasible(&mut engine, a), "lower end {a} maps");
            assert!(!feasible(&mut engine, a / (1.0 + set.rel)), "1 % below {a} does not");
            ends += 1;
        }
        if b < set.to {
            assert!(feasible(&mut engine, b), "upper end {b} maps");
            assert!(!feasible(&mut engine, b * (1.0 + set.rel)), "1 % above {b} does not");
            ends += 1;
        }
    }
    assert!(ends > 0, "at least one end inside the range");
    // The recommended mockup scale: inside the leg's interval, mapped whole by the planner, and
    // stated first in frontier.md.
    let c = f.recommended.as_ref().expect("a leg that maps somewhere gives a scale");
    assert_eq!(c.whole, std::slice::from_ref(&l.leg));
    assert!(
        c.stretch[0] <= c.scale && c.scale <= c.stretch[1] && c.margin >= 0.0,
        "{c:?}"
    );
    assert!(
        feasible(&mut engine, c.scale),
        "the leg maps whole at the recommended {}",
        c.scale
    );
    let md = raffaello::frontier::markdown(&f);
    let first = md.lines().nth(2).unwrap_or_default();
    assert!(
        first.starts_with("**Mockup scale: machine this mission's mockup at 1/"),
        "{md}"
    );
    assert!(md.contains("(recommended) | 1 of 1 |"), "{md}");
    // Checked by the planner at the pick, one call for the one leg.
    assert!(
        c.checked && c.missed_by_scan.is_empty() && c.refuted.is_empty(),
        "{c:?}"
    );
    assert!(md.contains("Checked by the planner at 1/"), "{md}");
    assert!(!l.time.is_empty(), "the leg maps at a marked scale");
    for t in &l.time {
        assert!((t.dt_min - t.ratio * t.dt0).abs() < 1e-15);
        assert!(t.row.contains(".speed_"), "{}", t.row);
        assert!(t.holds_above && t.fails_below, "{t:?}");
    }
}

/// The two DOF-independent rows recomputed by the diagnosis are the verdict's rows wherever
/// robot 1 reaches its pose (leg 4.2 mapped at 1/2000), and do not change with the lamp pose.
#[test]
fn fixed_rows_are_the_verdicts_rows() {
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["4.2"]);
    let fac = Facility::default();
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let p = plan(
        &mut engine,
        &lm.mission,
        &lm.legs,
        &fac,
        1.0 / 2000.0,
        &PlanSettings::default(),
        &|_, _| {},
    )
    .unwrap();
    assert!(p.legs[0].feasible);
    let leg = &lm.legs[0];
    let scale = 1.0 / 2000.0;
    let fac = p.facility_for(&fac, &leg.id).unwrap();
    let data = LegData::new(leg.samples(&lm.mission), &fac, leg.hemisphere);
    // The fixed row is the verdict's row wherever robot 1 reaches its pose.
    let ev = Evaluator::new(&fac, scale, leg.hemisphere);
    let pe = evaluate(&ev, &data, p.legs[0].x, None, BranchChoice::Best);
    let fixed = fixed_rows(&raffaello::leg::LegModel::new(&fac, scale, leg.hemisphere), &data);
    let mut compared = 0;
    for (i, &k) in pe.samples.iter().enumerate() {
        let out_of_reach = |f: &IkFailure| matches!(f, IkFailure::OutOfReach { .. });
        if pe
            .failures
            .iter()
            .any(|(s, r, f)| *s == k && *r == 1 && out_of_reach(f))
        {
            continue;
        }
        // The verdict's rows carry the between-samples reserve; the fixed rows are the rows at
        // the sample.
        let res = |row: usize| pe.reserve[i][raffaello::constraints::group_of(row)];
        assert!(
            (pe.rows[i][SEPARATION_ROW] - res(SEPARATION_ROW) - fixed[k][0]).abs() < 1e-9,
            "sample {k}"
        );
        assert!(
            (pe.rows[i][PHASE_ROW] - res(PHASE_ROW) - fixed[k][1]).abs() < 1e-12,
            "sample {k}"
        );
        compared += 1;
    }
    assert!(compared > 0, "robot 1 reaches its pose on some sample");
    // Invariant under the lamp pose: the default lamp gives the same rows.
    let f0 = Facility::default();
    let d0 = LegData::new(leg.samples(&lm.mission), &f0, leg.hemisphere);
    for (a, b) in fixed_rows(&raffaello::leg::LegModel::new(&f0, scale, leg.hemisphere), &d0)
        .iter()
        .zip(&fixed)
    {
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-12);
    }
}
