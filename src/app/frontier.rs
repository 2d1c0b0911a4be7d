//! `frontier`: each leg's length-scale interval and smallest time scale ([`crate::frontier`]),
//! written as `frontier.json`, `frontier.csv`, `frontier.md` and `frontier.png`. dL in facility m
//! per mission m, dT in facility s per mission s.

use super::AppError;
use crate::frontier::{frontier, FrontierSettings};
use std::path::Path;

/// `frontier`: the planner at every scan scale and bisection of each boundary, per leg, with
/// progress on stderr.
pub fn frontier_cmd(
    mission: &Path,
    facility: Option<&Path>,
    backend: crate::explore::Backend,
    body: Option<&crate::mission::body::TargetBody>,
    set: &FrontierSettings,
    out: &Path,
) -> Result<String, AppError> {
    let loaded = super::load(&super::Inputs::new(mission, facility, body))?;
    let (lm, fac) = (loaded.mission, loaded.facility);
    set.validate()?;
    let mut engine = crate::explore::Engine::new(backend)?;
    let bar = crate::progress::bar(lm.legs.len() as u64, "frontier".into(), "legs");
    // One update per leg (a message and a position would be drawn as two states).
    let f = frontier(&mut engine, &lm.mission, &lm.legs, &fac, set, &|done, _, _| {
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    crate::io::create_dir_all(out)?;
    crate::io::write_json(&out.join("frontier.json"), &f)?;
    let md = crate::frontier::markdown(&f);
    crate::io::write_atomic(&out.join("frontier.md"), md.as_bytes())?;
    crate::io::write_atomic(&out.join("frontier.csv"), crate::frontier::csv(&f).as_bytes())?;
    crate::plot::frontier::figure(&out.join("frontier.png"), &f)?;
    let o = out.display();
    Ok(format!(
        "{md}\nwrote {o}/frontier.json, {o}/frontier.csv, {o}/frontier.md, {o}/frontier.png\n{}\n",
        frontier_verdict(&f)
    ))
}

/// The closing verdict line of `frontier`: FEASIBLE when every leg maps whole on some dL of the
/// scanned range (or at the recommended scale, checked by the planner), else INFEASIBLE naming
/// the legs that map whole at no scanned dL and not at the recommended one; both give
/// how many legs map whole at 1/2000 and at 1/669, and the largest dT_min there [facility s per
/// mission s].
pub fn frontier_verdict(f: &crate::frontier::Frontier) -> String {
    let n = f.legs.len();
    // A leg the planner maps whole at the recommended scale maps whole somewhere, even where
    // its island was narrower than the scan step.
    let at_pick = |id: &str| {
        f.recommended
            .as_ref()
            .is_some_and(|c| c.checked && c.whole.iter().any(|w| w == id))
    };
    let none: Vec<&str> = f
        .legs
        .iter()
        .filter(|l| l.intervals.is_empty() && !at_pick(&l.leg))
        .map(|l| l.leg.as_str())
        .collect();
    let at = |m: f64| {
        let whole = f
            .legs
            .iter()
            .filter(|l| l.scan.iter().any(|p| (p.scale / m - 1.0).abs() < 1e-12 && p.feasible))
            .count();
        let dt = f
            .legs
            .iter()
            .flat_map(|l| l.time.iter())
            .filter(|t| (t.scale / m - 1.0).abs() < 1e-12)
            .map(|t| t.dt_min)
            .fold(f64::NAN, f64::max);
        let dt = if dt.is_nan() {
            String::new()
        } else {
            format!(", largest dT_min {dt:.3e} facility s per mission s")
        };
        format!("{whole} of {n} legs map whole at {}{dt}", super::scale_label(m))
    };
    let marks = format!("{}; {}", at(1.0 / 2000.0), at(1.0 / 669.0));
    let range = format!(
        "{}..{}",
        super::scale_label(f.settings.from),
        super::scale_label(f.settings.to)
    );
    if none.is_empty() {
        format!("FEASIBLE: every one of the {n} legs maps whole on some dL in {range}; {marks}")
    } else {
        format!(
            "INFEASIBLE: {} of {n} legs map whole at no dL in {range} ({}); {marks}",
            none.len(),
            none.join(", ")
        )
    }
}
