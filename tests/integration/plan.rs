//! Setup planner (src/plan/): lamp pose and rail position per leg.

use raffaello::app::{load_mission, map_mission, mission_demo, LoadedMission, MapOptions};
use raffaello::constraints::Evaluator;
use raffaello::explore::{Backend, Engine};
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::demo::Body;
use raffaello::mission::legs::Hemisphere;
use raffaello::plan::{plan, PlanSettings};
use raffaello::refine::{refine_leg, RefineSettings};
use std::path::Path;

fn demo_mission(dir: &Path, legs: &[&str]) -> LoadedMission {
    let p = dir.join("itokawa.csv");
    mission_demo(&p, Body::Itokawa).unwrap();
    let mut lm = load_mission(&p).unwrap();
    lm.legs.retain(|l| legs.contains(&l.id.as_str()));
    assert_eq!(lm.legs.len(), legs.len());
    lm
}

/// The default lamp alone (a file that sets `[lamp]` and no `[lamp_poses]`).
fn single_lamp(extra: &str) -> Facility {
    Facility::from_toml(&format!("[lamp]\nradius = 0.25\n{extra}"), Path::new("single.toml")).unwrap()
}

/// The default lamp and its mirror image across the robots' axis (y -> -y).
fn with_mirror() -> Facility {
    let l = Facility::default().lamp;
    let aim = [
        l.position[0] - 1.6 * l.axis[0],
        l.position[1] - 1.6 * l.axis[1],
        l.position[2],
    ];
    let text = format!(
        "[lamp]\nradius = 0.25\n[lamp_poses]\nstands = [{{ name = \"mirrored\", position = [{}, {}, {}], aim = [{}, {}, {}] }}]\n",
        l.position[0], -l.position[1], l.position[2], aim[0], -aim[1], aim[2]
    );
    Facility::from_toml(&text, Path::new("mirror.toml")).unwrap()
}

#[test]
fn southern_legs_unmappable_with_the_single_lamp_map_with_the_mirrored_side() {
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["1.2", "2.1"]);
    assert!(lm.legs.iter().all(|l| l.hemisphere == Hemisphere::South));
    let scale = 1.0 / 2000.0;
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let set = PlanSettings::default();
    let single = single_lamp("");
    let p1 = plan(&mut engine, &lm.mission, &lm.legs, &single, scale, &set, &|_, _| {}).unwrap();
    println!(
        "single lamp: {} of {} unmappable; {}",
        p1.legs_unmappable,
        p1.legs.len(),
        p1.legs.iter().map(|l| l.reason.clone()).collect::<Vec<_>>().join(" | ")
    );
    assert_eq!(p1.lamps.len(), 1, "a single-lamp file is a family of one");
    assert_eq!(p1.legs_unmappable, 2, "both southern legs fail with the single lamp");
    assert!(p1.legs.iter().all(|l| !l.reason.is_empty()));
    let mirror = with_mirror();
    let p2 = plan(&mut engine, &lm.mission, &lm.legs, &mirror, scale, &set, &|_, _| {}).unwrap();
    println!(
        "with the mirrored stand: {} unmappable, {} moves",
        p2.legs_unmappable, p2.lamp_moves
    );
    assert_eq!(p2.legs_unmappable, 0);
    // Mapped on every sample: the refinement on each planned setup is feasible.
    for (leg, lp) in lm.legs.iter().zip(&p2.legs) {
        assert_eq!(lp.lamp_name, "mirrored");
        let fac = p2.facility_for(&mirror, &leg.id).unwrap();
        let samples = leg.samples(&lm.mission);
        let d = LegData::new(samples, &fac, leg.hemisphere);
        let ev = Evaluator::new(&fac, scale, leg.hemisphere);
        let r = refine_leg(&mut engine, &ev, &d, &RefineSettings::default()).unwrap();
        println!("leg {}: outcome {:?}, g_max {:.4}", leg.id, r.outcome, r.g_max);
        assert!(
            r.feasible,
            "leg {} on the planned setup: {} ({})",
            leg.id, r.g_max, r.worst_name
        );
    }
}

#[test]
fn a_plan_with_the_same_setup_throughout_equals_the_fixed_map() {
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["4.2", "5.1"]);
    let scale = 1.0 / 2000.0;
    let fac = single_lamp("[rail]\ncandidates = [0.0]\n");
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let p = plan(
        &mut engine,
        &lm.mission,
        &lm.legs,
        &fac,
        scale,
        &PlanSettings::default(),
        &|_, _| {},
    )
    .unwrap();
    assert!(p.legs.iter().all(|l| l.lamp == 0 && l.rail == 0.0));
    assert_eq!(p.lamp_moves, 0);
    let fixed = map_mission(
        &lm,
        &fac,
        scale,
        &mut engine,
        &MapOptions::default(),
        &dir.path().join("fixed"),
    )
    .unwrap();
    let planned = map_mission(
        &lm,
        &fac,
        scale,
        &mut engine,
        &MapOptions {
            plan: Some(p),
            ..Default::default()
        },
        &dir.path().join("planned"),
    )
    .unwrap();
    assert_eq!(fixed.len(), planned.len());
    for (a, b) in fixed.iter().zip(&planned) {
        assert_eq!(
            (a.leg.as_str(), a.x, a.cost, a.worst.value),
            (b.leg.as_str(), b.x, b.cost, b.worst.value)
        );
        for file in ["trajectory.csv", "facility.toml", "validation.csv"] {
            let fa = std::fs::read(dir.path().join("fixed/legs").join(&a.leg).join(file)).unwrap();
            let fb = std::fs::read(dir.path().join("planned/legs").join(&b.leg).join(file)).unwrap();
            assert!(fa == fb, "leg {} {file} differs", a.leg);
        }
    }
}

#[test]
fn bad_lamp_families_are_rejected_with_file_line_and_field() {
    let cases = [
        (
            "[lamp_poses]\nstands = [{ name = \"out\", position = [9.0, 0.0, 1.2], aim = [0.0, 0.0, 1.2] }]\n",
            "lamp_poses.stands[0].position",
        ),
        (
            "[lamp_poses]\nstands = [{ name = \"same\", position = [0.5, 1.5, 1.2], aim = [0.5, 1.5, 1.2] }]\n",
            "lamp_poses.stands[0].aim",
        ),
        (
            "[lamp_poses.family]\nazimuth_deg = [0.0, 330.0, 0.0]\ndistance = [1.6, 2.2, 0.3]\nheight = [0.9, 1.5, 0.3]\n",
            "lamp_poses.family.azimuth_deg",
        ),
        (
            "[lamp_poses.family]\nazimuth_deg = [0.0, 330.0, 30.0]\ndistance = [9.0, 9.0, 1.0]\nheight = [0.9, 1.5, 0.3]\n",
            "lamp_poses.family",
        ),
        ("[lamp_poses.family]\nazimuth_deg = [0.0, 30.0]\n", "lamp_poses.family"),
    ];
    for (text, field) in cases {
        let e = Facility::from_toml(text, Path::new("lamps.toml"))
            .unwrap_err()
            .to_string();
        println!("{e}");
        assert!(e.starts_with("lamps.toml:"), "names the file and a line: {e}");
        assert!(e.contains(field), "{text:?} -> {e}");
        let line: usize = e["lamps.toml:".len()..]
            .split(':')
            .next()
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or_else(|| panic!("no line in {e}"));
        assert!((1..=text.lines().count()).contains(&line), "line {line} in {e}");
    }
    // The default family and a single-lamp file are valid.
    let (lamps, dropped) = Facility::default().lamp_candidates(Path::new("default")).unwrap();
    println!("default family: {} candidates, {dropped} dropped", lamps.len());
    assert!(
        lamps.len() > 20
            && lamps
                .iter()
                .all(|l| Facility::default().lamp_pose_problem(l).is_none() || l.name == "lamp")
    );
    assert_eq!(single_lamp("").lamp_candidates(Path::new("x")).unwrap().0.len(), 1);
}

/// The refined lamp poses around a family pose: the 26 neighbours on the lattice three times
/// finer than the family's steps, within its ranges (the azimuth wraps: the family covers the
/// circle), each fitting the facility and on no coarse pose; none around a pose that is not a
/// family member.
#[test]
fn refined_lamp_poses_are_the_fine_lattice_neighbours_within_the_family() {
    let fac = Facility::default();
    let (lamps, _) = fac.lamp_candidates(Path::new("default")).unwrap();
    let fam = fac.lamp_poses.as_ref().and_then(|l| l.family.clone()).unwrap();
    let step = |r: [f64; 3]| r[2] / f64::from(raffaello::plan::LAMP_REFINE_DIV);
    assert!(
        fac.lamp_refinements(&lamps[0], 3).is_empty(),
        "`[lamp]` is not a family pose"
    );
    let mut checked = 0;
    for seed in lamps.iter().filter(|l| l.family.is_some()) {
        let [a0, d0, h0] = seed.family.unwrap();
        let fine = fac.lamp_refinements(seed, raffaello::plan::LAMP_REFINE_DIV);
        assert!(fine.len() <= 26);
        let mut names: Vec<&str> = fine.iter().map(|l| l.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), fine.len(), "distinct names around {}", seed.name);
        for l in &fine {
            let [a, d, h] = l.family.unwrap();
            let da = (a - a0 + 540.0).rem_euclid(360.0) - 180.0;
            for (delta, st) in [
                (da, step(fam.azimuth_deg)),
                (d - d0, step(fam.distance)),
                (h - h0, step(fam.height)),
            ] {
                let k = delta / st;
                assert!(
                    (k - k.round()).abs() < 1e-9 && k.round().abs() <= 1.0,
                    "{} around {}",
                    l.name,
                    seed.name
                );
            }
            assert!((0.0..360.0).contains(&a), "{}", l.name);
            assert!(d >= fam.distance[0] - 1e-9 && d <= fam.distance[1] + 1e-9, "{}", l.name);
            assert!(h >= fam.height[0] - 1e-9 && h <= fam.height[1] + 1e-9, "{}", l.name);
            assert!(fac.lamp_pose_problem(l).is_none(), "{}", l.name);
            assert!(
                !lamps.iter().any(|c| c.name == l.name),
                "{} is a coarse pose's name",
                l.name
            );
        }
        // Interior in distance and height: all 26 unless the facility drops some.
        if d0 > fam.distance[0] && d0 < fam.distance[1] && h0 > fam.height[0] && h0 < fam.height[1] {
            checked += 1;
        }
    }
    assert!(checked > 0, "some seed is interior in distance and height");
    // Azimuth 0 wraps to 350 and 10.
    let seed = lamps
        .iter()
        .find(|l| l.name == "az0-d1.90-h1.20")
        .expect("a pose at azimuth 0");
    let fine = fac.lamp_refinements(seed, 3);
    assert!(
        fine.iter().any(|l| l.name.starts_with("az350-")),
        "{:?}",
        fine.iter().map(|l| &l.name).collect::<Vec<_>>()
    );
    assert!(fine.iter().any(|l| l.name.starts_with("az10-")));
}

/// Issue 30: the heatmap of a planned leg is drawn on the leg's planned setup, and its mapped
/// optimum lies in the feasible region there. Leg 1.2 of the Itokawa demo cannot be mapped with
/// the default lamp (robot 2 out of reach), so on the default setup the same x is infeasible:
/// the heatmap on the wrong setup is what showed the optimum in solid red.
#[test]
fn the_heatmap_of_a_planned_leg_shows_its_mapped_optimum_in_the_feasible_region() {
    use raffaello::app::explore::{explore_one, setup_words, Marks, Sampling};
    use raffaello::app::LegSetup;
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["1.2"]);
    let scale = 1.0 / 2000.0;
    let fac = Facility::default();
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let p = plan(
        &mut engine,
        &lm.mission,
        &lm.legs,
        &fac,
        scale,
        &PlanSettings::default(),
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(p.legs_unmappable, 0, "{:?}", p.legs);
    let reports = map_mission(
        &lm,
        &fac,
        scale,
        &mut engine,
        &MapOptions {
            plan: Some(p.clone()),
            ..Default::default()
        },
        &dir.path().join("map"),
    )
    .unwrap();
    assert_eq!(reports.len(), 1, "mapped whole");
    let r = &reports[0];
    assert!(r.feasible, "{:?}", r.worst);
    let leg = &lm.legs[0];
    let samples = leg.samples(&lm.mission);
    let grid = raffaello::explore::Grid::new(72, 1, 33, 0.0).unwrap();
    let sampling = Sampling {
        grid,
        downsample: None,
        adaptive: None,
    };
    let planned = raffaello::app::leg_setup(&fac, Some(&p), leg, samples, scale).unwrap();
    let marks = Marks {
        optima: vec![r.x],
        setup: setup_words(Some(&p), &leg.id, planned.facility()),
    };
    assert!(marks.setup.starts_with("planned setup: lamp "), "{}", marks.setup);
    let out = dir.path().join("explore");
    let (summary, ex) = explore_one(&mut engine, &lm.mission.name, leg, &planned, &sampling, &marks, &out).unwrap();
    assert!(out.join("domain_x2_0.0000.png").is_file() && out.join("cost_x2_0.0000.png").is_file());
    // The optimum is drawn on the slice, at its (x1, x3).
    let slice = ex.slice(grid.centre_slice()).unwrap();
    let (dom, _) = raffaello::plot::slices::slice_panels(&ex, slice, "t", &summary.best_cells, &marks.optima);
    assert_eq!(dom.points.len(), 1);
    let (px, py) = dom.points[0];
    assert!(
        (px.to_radians() - r.x[0])
            .rem_euclid(std::f64::consts::TAU)
            .min((r.x[0] - px.to_radians()).rem_euclid(std::f64::consts::TAU))
            < 1e-9
    );
    assert_eq!(py, r.x[2]);
    // The optimum's own x on the heatmap's setup and samples is feasible, and so is one of the
    // (up to) four cells whose centres bracket it (x1 periodic): the SQP's optimum sits on an
    // active constraint, so it is drawn on the contoured boundary of the feasible region.
    let f1 = (r.x[0] + std::f64::consts::PI) / std::f64::consts::TAU * grid.n1 as f64;
    let f3 = (r.x[2] - 0.2) / 0.8 * (grid.n3 - 1) as f64;
    let around: Vec<(usize, usize)> = [f1.floor(), f1.ceil()]
        .iter()
        .flat_map(|&a| [f3.floor(), f3.ceil()].map(|b| (a, b)))
        .map(|(a, b)| {
            (
                (a as i64).rem_euclid(grid.n1 as i64) as usize,
                (b as usize).min(grid.n3 - 1),
            )
        })
        .collect();
    let feasible_around: Vec<&(usize, usize)> = around
        .iter()
        .filter(|(i1, i3)| slice.cells[i1 + grid.n1 * i3].feasible)
        .collect();
    let (i1, i3) = around[0];
    let cell = &slice.cells[i1 + grid.n1 * i3];
    let all: Vec<usize> = (0..planned.data().len()).collect();
    let at_x2_0 = [r.x[0], 0.0, r.x[2]];
    let on_plan = Engine::Cpu
        .evaluate(planned.evaluator(), planned.data(), &[r.x, at_x2_0], &all, &|_| {})
        .unwrap();
    println!(
        "leg 1.2 mapped x = ({:.2} deg, {:.5}, {:.3}) on {}: g_max {:.4} at x, {:.4} at x2 = 0, cell ({i1}, {i3}) g_max {:.4}, {:.1} % feasible",
        r.x[0].to_degrees(),
        r.x[1],
        r.x[2],
        marks.setup,
        on_plan[0].g_max,
        on_plan[1].g_max,
        cell.brief.g_max,
        100.0 * summary.feasible_fraction
    );
    assert!(on_plan[0].feasible(), "the mapped optimum on its planned setup");
    println!("cells around the optimum {around:?}, feasible: {feasible_around:?}");
    assert!(
        !feasible_around.is_empty(),
        "no feasible cell next to the mapped optimum"
    );
    // On the default setup (what `explore` drew before issue 30) the same x fails.
    let default = LegSetup::new(&fac, scale, leg.hemisphere, samples);
    let on_default = Engine::Cpu
        .evaluate(default.evaluator(), default.data(), &[r.x], &all, &|_| {})
        .unwrap();
    println!("on the default setup: g_max {:.4}", on_default[0].g_max);
    assert!(!on_default[0].feasible());
}

/// `map --plan` refuses a plan made for another facility and names the difference.
#[test]
fn a_plan_for_another_facility_is_refused_naming_the_difference() {
    let dir = tempfile::tempdir().unwrap();
    let lm = demo_mission(dir.path(), &["5.1"]);
    let scale = 1.0 / 2000.0;
    let fac = single_lamp("[rail]\ncandidates = [0.0]\n");
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let p = plan(
        &mut engine,
        &lm.mission,
        &lm.legs,
        &fac,
        scale,
        &PlanSettings::default(),
        &|_, _| {},
    )
    .unwrap();
    assert!(p.facility_difference(&fac).is_none());
    let other = single_lamp("[rail]\ncandidates = [0.0]\n[cage]\nz = [0.0, 3.2]\n");
    let diff = p.facility_difference(&other).expect("a difference");
    assert!(diff.contains("cage.z"), "{diff}");
    let e = map_mission(
        &lm,
        &other,
        scale,
        &mut engine,
        &MapOptions {
            plan: Some(p.clone()),
            ..Default::default()
        },
        &dir.path().join("m"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("another facility") && e.contains("cage.z"), "{e}");
    // Another mission (a leg of other length) is refused too.
    let mut q = p.clone();
    q.legs[0].samples += 1;
    let e = raffaello::app::check_plan(&q, &lm, &fac, scale)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another mission"), "{e}");
    // A plan written before plans recorded their facility is not checked.
    q = p;
    q.facility_toml.clear();
    assert!(raffaello::app::check_plan(&q, &lm, &other, scale).is_ok());
}
