//! `demo`: the built-in Itokawa mission at 1/2000 with the default facility, end to end:
//! mission CSV, legs, the setup plan, the mapping on the planned setups (its `map/summary.json`
//! is a [`crate::products::MapSummary`], total wall time included), explorer maps of every leg
//! on its planned setup with its mapped optima marked (x2 = 0 slice, 60 samples), and the
//! 1/2000 against 1/669 comparison on the longest leg, each scale on its own plan.

use super::explore::{explore_one, explore_with, setup_words, ExploreRequest, Marks, Sampling};
use super::map::{map_mission, map_table, write_map_summary, MapOptions};
use super::mission::{legs, mission_demo};
use super::plan::{plan_mission, write_plan};
use super::AppError;
use crate::explore::Backend;
use std::path::Path;

/// The file a demo's output set carries so that the next demo knows the folder as its own.
pub const DEMO_MARKER: &str = ".raffaello-demo";

/// Every name a demo writes at the top of its folder ([`DEMO_MARKER`] included).
pub const DEMO_ENTRIES: [&str; 9] = [
    DEMO_MARKER,
    "mission.csv",
    "legs.json",
    "legs.png",
    "plan",
    "plan_1_669",
    "map",
    "explore",
    "compare",
];

/// Whether `out` is a folder holding a previous demo's set and nothing else (its
/// [`DEMO_MARKER`] and only [`DEMO_ENTRIES`]): the demo replaces such a folder without `--force`.
/// A folder with any other entry (a file of the user's) is not, and needs `--force`.
pub fn is_demo_set(out: &Path) -> bool {
    let Ok(rd) = std::fs::read_dir(out) else {
        return false;
    };
    let names: Vec<String> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.iter().any(|n| n == DEMO_MARKER) && names.iter().all(|n| DEMO_ENTRIES.contains(&n.as_str()))
}

/// `text` without its verdict lines (`FEASIBLE: ...`, `INFEASIBLE: ...`): the demo ends with
/// one verdict of its own.
fn without_verdict(text: &str) -> String {
    text.lines()
        .filter(|l| !(l.starts_with("FEASIBLE: ") || l.starts_with("INFEASIBLE: ")))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// `demo`: the built-in Itokawa mission at 1/2000 with the default facility, end to end.
pub fn demo(out: &Path, backend: Backend) -> Result<String, AppError> {
    let t0 = std::time::Instant::now();
    crate::io::create_dir_all(out)?;
    let mission_path = out.join("mission.csv");
    mission_demo(&mission_path, crate::mission::demo::Body::Itokawa)?;
    let (legs_text, _) = legs(&mission_path, None, out)?;
    let mut loaded = super::load(&super::Inputs::mission(&mission_path))?;
    let (lm, fac) = (&loaded.mission, &loaded.facility);
    let mut engine = crate::explore::Engine::new(backend)?;
    let scale = 1.0 / 2000.0;
    // The setup of every leg (lamp pose, rail), then the mapping on it.
    let plan = plan_mission(lm, fac, scale, &mut engine, &crate::plan::PlanSettings::default())?;
    write_plan(&out.join("plan"), &plan, fac)?;
    let lamps_used = {
        let mut v: Vec<usize> = plan.legs.iter().map(|l| l.lamp).collect();
        v.sort();
        v.dedup();
        v.len()
    };
    let plan_line = format!(
        "{} of {} legs have a feasible setup; {} lamp pose(s) used, {} lamp move(s); planned in {:.1} s
",
        plan.legs.len() - plan.legs_unmappable,
        plan.legs.len(),
        lamps_used,
        plan.lamp_moves,
        plan.timing.total
    );
    let opts = MapOptions {
        refine: crate::refine::RefineSettings::default(),
        plan: Some(plan),
    };
    let map_dir = out.join("map");
    let reports = map_mission(lm, fac, scale, &mut engine, &opts, &map_dir)?;
    let legs_mapped = lm
        .legs
        .iter()
        .filter(|l| reports.iter().any(|r| r.leg == l.id && r.feasible))
        .count();
    let plan = opts.plan.as_ref().expect("planned");
    // Explorer maps (x2 = 0 slice, thesis figs. 8-9) of every leg on its planned setup, on 60
    // samples, with the leg's mapped optima marked.
    let grid = crate::explore::Grid::new(72, 1, 33, 0.0)?;
    let mut explore_lines = String::new();
    for leg in &lm.legs {
        let dir = out.join("explore").join(&leg.id);
        let setup = super::leg_setup(fac, Some(plan), leg, leg.samples(&lm.mission), scale)?;
        let marks = Marks {
            optima: reports.iter().filter(|r| r.parent == leg.id).map(|r| r.x).collect(),
            setup: setup_words(Some(plan), &leg.id, setup.facility()),
        };
        let (s, _) = explore_one(
            &mut engine,
            &lm.mission.name,
            leg,
            &setup,
            &Sampling {
                grid,
                downsample: Some(60),
                adaptive: None,
            },
            &marks,
            &dir,
        )?;
        explore_lines.push_str(&format!(
            "  leg {:<5} feasible fraction of the grid {:>5.1} %  ({})\n",
            leg.id,
            100.0 * s.feasible_fraction,
            marks.setup
        ));
    }
    // The thesis' central comparison on the longest leg, each scale on its own planned setup.
    let longest = lm
        .legs
        .iter()
        .max_by_key(|l| (l.len(), std::cmp::Reverse(l.start)))
        .expect("legs")
        .id
        .clone();
    let plan_669 = plan_mission(lm, fac, 1.0 / 669.0, &mut engine, &crate::plan::PlanSettings::default())?;
    write_plan(&out.join("plan_1_669"), &plan_669, fac)?;
    let optima: Vec<(f64, [f64; 3])> = reports
        .iter()
        .filter(|r| r.parent == longest)
        .map(|r| (r.scale, r.x))
        .collect();
    loaded.plans = vec![plan.clone(), plan_669];
    let cmp = explore_with(
        &mut engine,
        &ExploreRequest {
            mission: mission_path.clone(),
            leg: longest.clone(),
            scales: vec![1.0 / 2000.0, 1.0 / 669.0],
            grid,
            backend,
            downsample: Some(60),
            adaptive: None,
            facility: None,
            body: None,
            plans: vec![],
            map_dir: None,
            out: out.join("compare").join(&longest),
        },
        &loaded,
        &optima,
    )?;
    let cmp = without_verdict(&cmp);
    crate::io::write_atomic(
        &out.join(DEMO_MARKER),
        b"raffaello demo output set: a later `raffaello demo` with the same --out replaces this folder\n",
    )?;
    // The robot export's verdict on the feasible pieces' runs (said in the closing lines).
    let runs = super::map::feasible_runs(&map_dir, &reports)?;
    let secs = t0.elapsed().as_secs_f64();
    let (lm, fac) = (&loaded.mission, &loaded.facility);
    let summary = write_map_summary(&map_dir, lm, fac, scale, &engine, reports, secs)?;
    let (reports, feasible) = (&summary.pieces, summary.feasible_pieces);
    let info = engine.info();
    Ok(format!(
        "raffaello demo — custom mission around 25143 Itokawa at 1/2000, default facility (assumed)\n\n\
         Legs:\n{legs_text}\nSetup plan (lamp pose and rail per leg):\n{plan_line}\n\
         Mapping (seed, SQP, slicer, continuity IK, validation) on the planned setups:\n{}\n\
         Explorer ({}) on the planned setups (red dot: the mapped optimum), feasible fraction of each leg's grid (72 x 1 x 33 cells: the one x2 = 0 slice, so the grid's fraction is the slice's):\n{explore_lines}\n\
         Scale comparison on leg {longest}, each scale on its own planned setup:\n{cmp}\n\
         {} legs -> {} mapped pieces, {} feasible on every sample; {legs_mapped} of {} legs mapped whole; {} lamp move(s). Total {:.1} s.\n\n\
         Where everything is:\n  {}/mission.csv            the mission\n  {}/legs.json, legs.png    segmentation (fig. 2)\n  \
         {}/explore/ID/            grid.csv, summary.json, domain/cost heatmaps (figs. 8-9)\n  {}/compare/{longest}/       1/2000 vs 1/669\n  \
         {}/plan/                  plan.json, plan.md, plan_top.png (lamp pose and rail per leg; the 1/669 plan in plan_1_669/ beside it)\n  \
         {}/map/legs/ID/           trajectory.csv, solution.json, validation.csv/png (fig. 6), joints_robot1/2.png (figs. 4-5), facility.toml\n\n{}",
        map_table(reports),
        info,
        lm.legs.len(),
        reports.len(),
        feasible,
        lm.legs.len(),
        opts.plan.as_ref().map(|p| p.lamp_moves).unwrap_or(0),
        secs,
        out.display(),
        out.display(),
        out.display(),
        out.display(),
        out.display(),
        out.display(),
        super::map::closing_lines(reports, &runs)
    ))
}
