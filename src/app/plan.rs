//! `plan`: choose the lamp pose and robot 1's rail position of every leg (the setup planner of
//! [`crate::plan`]) and write `plan.json`, `plan.md` and `plan_top.png` (drawn by
//! [`crate::plot::top_view`] from plain data built here). Positions in metres in
//! the facility frame F.

use super::{scale_label, AppError, LoadedMission};
use crate::facility::Facility;
use crate::io::write_json;
use std::path::Path;

/// Plan the setups of every leg, with progress on stderr; returns the plan.
pub fn plan_mission(
    lm: &LoadedMission,
    fac: &Facility,
    scale: f64,
    engine: &mut crate::explore::Engine,
    set: &crate::plan::PlanSettings,
) -> Result<crate::plan::Plan, AppError> {
    let t0 = std::time::Instant::now();
    let p = crate::plan::plan(engine, &lm.mission, &lm.legs, fac, scale, set, &|done, total| {
        eprintln!(
            "plan: {done}/{total} legs screened ({:.1} s)",
            t0.elapsed().as_secs_f64()
        );
    })?;
    Ok(p)
}

/// Write `plan.json`, `plan.md` and `plan_top.png` into `out`.
pub fn write_plan(out: &Path, p: &crate::plan::Plan, fac: &Facility) -> Result<(), AppError> {
    crate::io::create_dir_all(out)?;
    write_json(&out.join("plan.json"), p)?;
    crate::io::write_atomic(&out.join("plan.md"), crate::plan::markdown(p).as_bytes())?;
    crate::plot::top_view::plot_top_view(&out.join("plan_top.png"), &top_view(p, fac))?;
    Ok(())
}

/// What `plan_top.png` draws: the poses the plan uses with their legs, every candidate, the
/// cage, robot 1's rail and its bases at the rail positions used (the facility's rail position
/// when no leg gives one), robot 2's base.
fn top_view(p: &crate::plan::Plan, fac: &Facility) -> crate::plot::top_view::TopView {
    use crate::plot::top_view::{LegShown, PoseShown, TopView};
    let xy = |b: nalgebra::Vector3<f64>| (b.x, b.y);
    let mut used: Vec<usize> = p.legs.iter().map(|l| l.lamp).collect();
    used.sort();
    used.dedup();
    let poses = used
        .iter()
        .map(|&u| PoseShown {
            name: p.lamps[u].name.clone(),
            position: p.lamps[u].position,
            axis: p.lamps[u].axis,
            legs: p.legs.iter().filter(|x| x.lamp == u).map(|x| x.leg.clone()).collect(),
        })
        .collect();
    let mut rails: Vec<f64> = p.legs.iter().map(|l| l.rail).collect();
    rails.sort_by(f64::total_cmp);
    rails.dedup();
    if rails.is_empty() {
        rails.push(fac.rail.position);
    }
    let on = fac.rail_robot();
    TopView {
        cage_x: fac.cage.x,
        cage_y: fac.cage.y,
        cage_z: fac.cage.z,
        rail_travel: fac.rail.travel,
        rail_robot: on,
        roles: fac.roles,
        rail_ends: [
            xy(fac.base_position(on, 0.0)),
            xy(fac.base_position(on, fac.rail.travel)),
        ],
        rail_bases: rails.iter().map(|&r| (r, xy(fac.base_position(on, r)))).collect(),
        fixed_base: xy(fac.base_position(on.other(), 0.0)),
        candidates: p.lamps.iter().map(|l| (l.position[0], l.position[1])).collect(),
        poses,
        legs: p
            .legs
            .iter()
            .map(|l| LegShown {
                leg: l.leg.clone(),
                lamp_name: l.lamp_name.clone(),
                rail: l.rail,
                feasible: l.feasible,
            })
            .collect(),
        lamp_moves: p.lamp_moves,
        legs_mapped: p.legs.len() - p.legs_unmappable,
    }
}

/// `plan`: choose the lamp pose and the rail position of every leg.
pub fn plan_cmd(
    mission: &Path,
    scale: f64,
    facility: Option<&Path>,
    backend: crate::explore::Backend,
    set: &crate::plan::PlanSettings,
    body: Option<&crate::mission::body::TargetBody>,
    out: &Path,
) -> Result<String, AppError> {
    let loaded = super::load(&super::Inputs::new(mission, facility, body))?;
    let (lm, fac) = (loaded.mission, loaded.facility);
    let mut engine = crate::explore::Engine::new(backend)?;
    let p = plan_mission(&lm, &fac, scale, &mut engine, set)?;
    write_plan(out, &p, &fac)?;
    let o = out.display();
    Ok(format!(
        "{}\nwrote {o}/plan.json, {o}/plan.md, {o}/plan_top.png\n{}\n",
        crate::plan::markdown(&p),
        plan_verdict(&p)
    ))
}

/// The closing verdict line of a plan: FEASIBLE when every leg has a setup feasible on every
/// sample, else INFEASIBLE naming the legs without one and the least violation of the first.
pub fn plan_verdict(p: &crate::plan::Plan) -> String {
    let bad: Vec<&crate::plan::LegPlan> = p.legs.iter().filter(|l| !l.feasible).collect();
    let at = scale_label(p.scale);
    match bad.first() {
        None => {
            let least = p
                .legs
                .iter()
                .min_by(|a, b| a.margin.total_cmp(&b.margin))
                .map(|l| {
                    format!(
                        "; closest to a limit: leg {}, {}",
                        l.leg,
                        crate::constraints::g_max_text(-l.margin, &l.worst_row)
                    )
                })
                .unwrap_or_default();
            format!(
                "FEASIBLE: all {} legs have a setup feasible on every sample at {at}{least}",
                p.legs.len()
            )
        }
        Some(first) => format!(
            "INFEASIBLE: {} of {} legs have no feasible setup at {at} ({}); leg {}: {}",
            bad.len(),
            p.legs.len(),
            bad.iter().map(|l| l.leg.as_str()).collect::<Vec<_>>().join(", "),
            first.leg,
            first.reason
        ),
    }
}
