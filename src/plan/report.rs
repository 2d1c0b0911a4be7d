//! `plan.md`, the plan as Markdown: a summary paragraph, one table row per leg, the diagnosis
//! of the unmappable legs and the screening audit.
//!
//! Units as in the file ([`super::file`]): lamp position and rail in metres (frame F), x1 in
//! degrees (x1 [rad] converted), x3 dimensionless, screened feasible fraction in percent,
//! `g_max` in its row's unit. The text depends on the plan alone.

use super::{LegPlan, Plan, LAMP_REFINE_DIV};

/// `plan.md`: one row per leg.
pub fn markdown(p: &Plan) -> String {
    let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    let mut s = format!(
        "# Setup plan — {} at 1/{:.0}\n\n{} legs: {} with a setup feasible on every sample, {} without; {}; summed cost {:.4}.\n\
         Candidates: {} (and {} more dropped for their geometry: outside the cage, on a robot base, or a target range leaving the cage){} \
         x {}; {} (leg, lamp pose, rail) setups screened in {:.1} s \
         (screening {:.1} s, verification {:.1} s).\n\n\
         | leg | samples | lamp pose | lamp position [m] | rail [m] | screened feasible [%] | x1 [deg] | x3 [-] | cost [-] | g_max (g <= 0 holds) [unit] (row) | reason |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
        p.mission,
        1.0 / p.scale,
        p.legs.len(),
        p.legs.len() - p.legs_unmappable,
        p.legs_unmappable,
        plural(p.lamp_moves, "lamp move between legs", "lamp moves between legs"),
        p.total_cost,
        plural(p.lamps.len(), "lamp pose", "lamp poses"),
        p.lamps_dropped,
        if p.lamps_refined > 0 {
            format!(
                ", the last {} of them refined family poses (a lattice {LAMP_REFINE_DIV} times finer than the family's steps around the least-violating poses of the legs no candidate maps, {:.1} s)",
                p.lamps_refined, p.timing.lamp_refinement
            )
        } else {
            String::new()
        },
        plural(p.rails.len(), "rail position", "rail positions"),
        p.setups,
        p.timing.total,
        p.timing.screening,
        p.timing.verification,
    );
    for l in &p.legs {
        let lp = &p.lamps[l.lamp].position;
        s.push_str(&format!(
            "| {} | {} | {} | ({:.2}, {:.2}, {:.2}) | {:.2} | {:.1} | {:.1} | {:.3} | {:.4} | {} | {} |\n",
            l.leg,
            l.samples,
            l.lamp_name,
            lp[0],
            lp[1],
            lp[2],
            l.rail,
            100.0 * l.screened_fraction,
            l.x[0].to_degrees(),
            l.x[2],
            l.cost,
            crate::constraints::g_max_text(-l.margin, &l.worst_row).trim_start_matches("g_max "),
            if l.reason.is_empty() { "-" } else { &l.reason },
        ));
    }
    let diagnosed: Vec<&LegPlan> = p.legs.iter().filter(|l| l.diagnosis.is_some()).collect();
    if !diagnosed.is_empty() {
        s.push_str("\n## Diagnosis of the unmappable legs\n\n| leg | class | binding row | value | DOF-independent | diagnosis |\n|---|---|---|---|---|---|\n");
        for l in diagnosed {
            let d = l.diagnosis.as_ref().expect("filtered");
            s.push_str(&format!(
                "| {} | {} | {} | {:.4} | {} | {} |\n",
                l.leg,
                match d.class {
                    crate::diagnose::DiagnosisClass::UnmappableAtThisScale => "unmappable at this scale",
                    crate::diagnose::DiagnosisClass::LeastViolationWithLines => "least violation with lines",
                },
                d.binding_row,
                d.binding_value,
                if d.binding_dof_independent { "yes" } else { "no" },
                d.summary,
            ));
        }
    }
    if let Some(d) = p.dropped_by_screening {
        s.push_str(&format!(
            "\nScreening audit: {d} of the setups screening rejected have a feasible cell on every sample of the same grid.\n"
        ));
    }
    s
}
