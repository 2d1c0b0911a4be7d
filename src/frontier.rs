//! Each leg's frontier (issue #28, `raffaello frontier`): the length scales dL at which the setup
//! planner ([`crate::plan`]) maps the leg whole, and the smallest time scale dT at which its
//! joint-speed rows hold.
//!
//! **Length scale.** dL acts both ways (clearance to the mockup grows with dL; reach, cage and
//! lamp rows tighten), so the feasible set need not be an interval. The search: the planner on
//! the leg alone (every lamp pose and rail candidate, the same screening and verification as
//! `plan`) at `steps` log-spaced scales from `from` to `to`, plus 1/2000 and 1/669; each change
//! of verdict between neighbours is bisected in log dL until the bracket is within `rel` (1 %,
//! [`crate::diagnose::scale_intervals`]). Assumed: at most one change of verdict between two scan
//! points (an island narrower than the scan step is missed) and the planner's verdict at a scale
//! is the truth (screening is a relaxation in the samples, not in x: see [`crate::plan`]).
//!
//! **Time scale.** Facility time is `tau = dT (t - t0)` (dT in facility s per mission s). For a
//! fixed path in F (x1, x3, setup fixed and `x2 dT` fixed: x2 is per facility second) every
//! joint speed, the IVK one and the chord one, is a derivative with respect to tau, so it scales
//! as `1/dT`. With `rho = max_{k, robot, j} |qdot_j| / (vmax_j - m_v)` at the mapped solution
//! and the facility's dT0, the speed rows hold iff `dT >= dT_min = rho dT0`. The closed form is
//! checked with the verdict at `dT_min (1 +- rel)`. Robot 1's rail stands still during a leg, so
//! there is no rail-speed row.
//!
//! **The mockup's scale.** A lab machines its mockup once, so a mission needs one dL.
//! [`choose_scale`] takes the dL at which the most legs map whole (inside one of their
//! intervals); the others map in pieces or not at all there. Among the stretches of dL between
//! consecutive interval ends with that count, it takes the widest in log dL and its log-midpoint,
//! so the margin to the nearest interval end, `sqrt(hi / lo) - 1`, is the largest; then the
//! nearest `1/N` with N whole (a scale a lab can name) where it stays in the stretch, with its
//! margin `min(dL / lo, hi / dL) - 1`. The ends are
//! the last feasible scales the bisection found (within `rel` of the true boundary), so the
//! margin is a lower bound to that precision. The planner then checks every leg once at that
//! scale ([`check_choice`]): the legs whole there are its verdicts, and a leg whose island (or
//! hole) is narrower than the scan step is named as such.

use crate::constraints::{Group, GROUP_RANGES};
use crate::diagnose::{log_scales, scale_intervals};
use crate::explore::Engine;
use crate::facility::Facility;
use crate::leg::LegModel;
use crate::mission::legs::Leg;
use crate::mission::Mission;
use crate::plan::{plan, LegPlan, PlanError, PlanSettings};
use crate::verdict::{evaluate, BranchChoice};

/// Frontier errors.
#[derive(Debug, thiserror::Error)]
pub enum FrontierError {
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error("frontier scan: need 0 < from < to <= 1, got from {from} and to {to}")]
    Range { from: f64, to: f64 },
    #[error("frontier scan: need at least 2 steps, got {0}")]
    Steps(usize),
    #[error("frontier: relative tolerance must be in (0, 1), got {0}")]
    Tolerance(f64),
}

/// The thesis' two scales, always scanned and marked.
pub const MARKS: [f64; 2] = [1.0 / 2000.0, 1.0 / 669.0];

/// Search settings.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FrontierSettings {
    /// Scan range of dL (default 1/10000 to 1/200).
    pub from: f64,
    pub to: f64,
    /// Log-spaced scan points (default 13, a ratio of about 1.38 between neighbours).
    pub steps: usize,
    /// Relative width of a bisected boundary (default 0.01).
    pub rel: f64,
    pub plan: PlanSettings,
}

impl Default for FrontierSettings {
    fn default() -> Self {
        Self {
            from: 1.0 / 10000.0,
            to: 1.0 / 200.0,
            steps: 13,
            rel: 0.01,
            plan: PlanSettings::default(),
        }
    }
}

impl FrontierSettings {
    pub fn validate(&self) -> Result<(), FrontierError> {
        if !(self.from > 0.0 && self.from < self.to && self.to <= 1.0) {
            return Err(FrontierError::Range {
                from: self.from,
                to: self.to,
            });
        }
        if self.steps < 2 {
            return Err(FrontierError::Steps(self.steps));
        }
        if !(self.rel > 0.0 && self.rel < 1.0) {
            return Err(FrontierError::Tolerance(self.rel));
        }
        Ok(())
    }

    /// The scan: `steps` log-spaced scales and the marks inside the range, increasing.
    pub fn scan(&self) -> Vec<f64> {
        let mut v = log_scales(self.from, self.to, self.steps);
        v.extend(MARKS.iter().filter(|&&m| m >= self.from && m <= self.to));
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-12);
        v
    }
}

/// The planner's verdict on the leg at one scale.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScalePoint {
    pub scale: f64,
    pub feasible: bool,
    /// The chosen setup's margin (`-g_max`) and, for an unmappable leg, its diagnosis line.
    pub margin: f64,
    pub reason: String,
}

/// The time-scale frontier of a leg mapped at one scale.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimeFrontier {
    pub scale: f64,
    /// Facility dT0 of the plan [facility s per mission s] and the worst speed ratio rho there.
    pub dt0: f64,
    pub ratio: f64,
    /// `rho dT0`: the smallest dT with every joint-speed row holding.
    pub dt_min: f64,
    /// The joint-speed row that sets it.
    pub row: String,
    /// The verdict's speed rows hold at `dt_min (1 + rel)` and fail at `dt_min (1 - rel)`.
    pub holds_above: bool,
    pub fails_below: bool,
}

/// One leg's frontier.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LegFrontier {
    pub leg: String,
    pub samples: usize,
    pub scan: Vec<ScalePoint>,
    /// dL intervals on which the leg maps whole (ends the last feasible scales found).
    pub intervals: Vec<[f64; 2]>,
    /// Planner calls the bisection made.
    pub bisections: usize,
    /// dT at the marked scales where the leg maps whole.
    pub time: Vec<TimeFrontier>,
}

/// The mockup scale for the mission ([`choose_scale`], module doc).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScaleChoice {
    /// The recommended dL [facility m per mission m].
    pub scale: f64,
    /// The legs that map whole at `scale`, in mission order.
    pub whole: Vec<String>,
    /// The legs that do not (they map in pieces, or not at all, there).
    pub not_whole: Vec<String>,
    /// The stretch of dL around `scale` on which the same legs map whole: between the two
    /// nearest interval ends (of any leg).
    pub stretch: [f64; 2],
    /// Relative distance to the nearer end of the stretch: `min(scale / lo, hi / scale) - 1`
    /// (0 when the most legs map whole at a single scale only).
    pub margin: f64,
    /// Whether `whole` and `not_whole` are the planner's verdicts at `scale`, one call per leg
    /// ([`check_choice`]), rather than read off the intervals.
    pub checked: bool,
    /// Legs the planner maps whole at `scale` although none of their intervals holds it: an
    /// island narrower than the scan step, found by the check.
    pub missed_by_scan: Vec<String>,
    /// Legs inside one of their intervals that the planner does not map whole at `scale`: a hole
    /// narrower than the scan step, found by the check.
    pub refuted: Vec<String>,
}

/// The legs (ids) whose intervals contain `s`.
pub fn legs_whole_at(legs: &[LegFrontier], s: f64) -> Vec<String> {
    legs.iter()
        .filter(|l| l.intervals.iter().any(|[a, b]| *a <= s && s <= *b))
        .map(|l| l.leg.clone())
        .collect()
}

/// The dL at which the most legs map whole, with the widest margin to an interval end (module
/// doc); `None` when no leg maps whole anywhere in the range.
pub fn choose_scale(legs: &[LegFrontier]) -> Option<ScaleChoice> {
    let mut ends: Vec<f64> = legs
        .iter()
        .flat_map(|l| l.intervals.iter().flatten().copied())
        .collect();
    ends.sort_by(f64::total_cmp);
    ends.dedup();
    // Candidates: every end (a leg whole at one scale only), and the log-midpoint of every
    // stretch between consecutive ends; (count, log width, scale, stretch).
    let mut best: Option<(usize, f64, f64, [f64; 2])> = None;
    let mut consider = |s: f64, stretch: [f64; 2]| {
        let n = legs_whole_at(legs, s).len();
        let w = (stretch[1] / stretch[0]).ln();
        if n > 0 && best.is_none_or(|(bn, bw, _, _)| n > bn || (n == bn && w > bw)) {
            best = Some((n, w, s, stretch));
        }
    };
    for &e in &ends {
        consider(e, [e, e]);
    }
    for w in ends.windows(2) {
        consider((w[0] * w[1]).sqrt(), [w[0], w[1]]);
    }
    let (_, _, mid, stretch) = best?;
    // A scale a lab can name: 1/N with N whole, where it stays inside the stretch.
    let round = 1.0 / (1.0 / mid).round();
    let scale = if stretch[0] <= round && round <= stretch[1] {
        round
    } else {
        mid
    };
    let whole = legs_whole_at(legs, scale);
    Some(ScaleChoice {
        scale,
        not_whole: legs
            .iter()
            .map(|l| l.leg.clone())
            .filter(|l| !whole.contains(l))
            .collect(),
        whole,
        stretch,
        margin: (scale / stretch[0]).min(stretch[1] / scale) - 1.0,
        checked: false,
        missed_by_scan: Vec::new(),
        refuted: Vec::new(),
    })
}

/// The planner's verdict on every leg at the chosen scale (`maps_whole(leg)`, one call each, in
/// mission order): `whole` and `not_whole` become the verdicts, and the legs where they differ
/// from the intervals are named ([`ScaleChoice::missed_by_scan`], [`ScaleChoice::refuted`]).
/// The scale itself stays the one [`choose_scale`] took from the intervals. Returns the calls.
pub fn check_choice<E>(
    c: &mut ScaleChoice,
    legs: &[LegFrontier],
    mut maps_whole: impl FnMut(&LegFrontier) -> Result<bool, E>,
) -> Result<usize, E> {
    let by_intervals = legs_whole_at(legs, c.scale);
    let (mut whole, mut not_whole, mut missed, mut refuted) = (vec![], vec![], vec![], vec![]);
    for l in legs {
        let inside = by_intervals.contains(&l.leg);
        if maps_whole(l)? {
            if !inside {
                missed.push(l.leg.clone());
            }
            whole.push(l.leg.clone());
        } else {
            if inside {
                refuted.push(l.leg.clone());
            }
            not_whole.push(l.leg.clone());
        }
    }
    (c.whole, c.not_whole, c.missed_by_scan, c.refuted, c.checked) = (whole, not_whole, missed, refuted, true);
    Ok(legs.len())
}

/// `frontier.json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Frontier {
    pub mission: String,
    pub settings: FrontierSettings,
    /// The mockup scale for the mission ([`choose_scale`]).
    pub recommended: Option<ScaleChoice>,
    pub legs: Vec<LegFrontier>,
    pub planner_calls: usize,
    pub seconds: f64,
}

/// The planner on one leg at one scale.
fn plan_leg(
    engine: &mut Engine,
    mission: &Mission,
    leg: &Leg,
    fac: &Facility,
    scale: f64,
    set: &PlanSettings,
) -> Result<(crate::plan::Plan, LegPlan), PlanError> {
    let p = plan(engine, mission, std::slice::from_ref(leg), fac, scale, set, &|_, _| {})?;
    let lp = p.legs[0].clone();
    Ok((p, lp))
}

/// Smallest dT of the leg's mapped solution `lp` at `scale` (module doc), checked by the verdict.
pub fn time_frontier(fac: &Facility, mission: &Mission, leg: &Leg, lp: &LegPlan, scale: f64, rel: f64) -> TimeFrontier {
    let f0 = fac.clone();
    let dt0 = f0.time_scale;
    let speed = |dt: f64| -> (f64, usize) {
        let mut f = f0.clone();
        f.time_scale = dt;
        // A fixed path: x2 dT fixed.
        let x = [lp.x[0], lp.x[1] * dt0 / dt, lp.x[2]];
        let model = LegModel::new(&f, scale, leg.hemisphere);
        let ev = model.evaluator();
        let d = model.data(leg.samples(mission));
        let pe = evaluate(ev, &d, x, None, BranchChoice::Best);
        let (a, b) = GROUP_RANGES[Group::JointSpeed.index()];
        let mut worst = (f64::NEG_INFINITY, a);
        for g in &pe.rows {
            for (i, &v) in g[a..b].iter().enumerate() {
                let vl = ev.v_lim[(i / 2) % 6];
                let r = crate::constraints::sanitize(v + vl) / vl;
                if r > worst.0 {
                    worst = (r, a + i);
                }
            }
        }
        worst
    };
    let (ratio, row) = speed(dt0);
    let dt_min = ratio * dt0;
    TimeFrontier {
        scale,
        dt0,
        ratio,
        dt_min,
        row: crate::constraints::names(fac.roles)[row].clone(),
        holds_above: speed(dt_min * (1.0 + rel)).0 <= 1.0,
        fails_below: speed(dt_min * (1.0 - rel)).0 > 1.0,
    }
}

/// The frontier of every leg. `progress(done, total, leg)` is called per leg.
pub fn frontier(
    engine: &mut Engine,
    mission: &Mission,
    legs: &[Leg],
    fac: &Facility,
    set: &FrontierSettings,
    progress: &dyn Fn(usize, usize, &str),
) -> Result<Frontier, FrontierError> {
    set.validate()?;
    if legs.is_empty() {
        return Err(PlanError::NoLegs.into());
    }
    let t0 = std::time::Instant::now();
    let scan = set.scan();
    let mut calls = 0;
    let mut out = Vec::with_capacity(legs.len());
    for (li, leg) in legs.iter().enumerate() {
        let mut points = Vec::with_capacity(scan.len());
        let mut time = Vec::new();
        for &s in &scan {
            let (p, lp) = plan_leg(engine, mission, leg, fac, s, &set.plan)?;
            calls += 1;
            if lp.feasible && MARKS.iter().any(|m| (m / s - 1.0).abs() < 1e-12) {
                let f = p.facility_for(fac, &leg.id).expect("planned leg");
                time.push(time_frontier(&f, mission, leg, &lp, s, set.rel));
            }
            points.push(ScalePoint {
                scale: s,
                feasible: lp.feasible,
                margin: lp.margin,
                reason: lp.diagnosis.as_ref().map(|d| d.summary.clone()).unwrap_or_default(),
            });
        }
        let verdicts: Vec<bool> = points.iter().map(|p| p.feasible).collect();
        let mut holds =
            |s: f64| -> Result<bool, PlanError> { Ok(plan_leg(engine, mission, leg, fac, s, &set.plan)?.1.feasible) };
        let (intervals, bisections) = scale_intervals(&scan, &verdicts, set.rel, &mut holds)?;
        calls += bisections;
        out.push(LegFrontier {
            leg: leg.id.clone(),
            samples: leg.len(),
            scan: points,
            intervals,
            bisections,
            time,
        });
        progress(li + 1, legs.len(), &leg.id);
    }
    let mut recommended = choose_scale(&out);
    if let Some(c) = recommended.as_mut() {
        // Checked by the planner on every leg at the pick (an island or a hole narrower than
        // the scan step shows here).
        let scale = c.scale;
        calls += check_choice(c, &out, |l| {
            let leg = legs
                .iter()
                .find(|g| g.id == l.leg)
                .expect("a frontier leg is a mission leg");
            Ok::<bool, PlanError>(plan_leg(engine, mission, leg, fac, scale, &set.plan)?.1.feasible)
        })?;
    }
    Ok(Frontier {
        mission: mission.name.clone(),
        settings: set.clone(),
        recommended,
        legs: out,
        planner_calls: calls,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

fn label(s: f64) -> String {
    format!("1/{:.0}", 1.0 / s)
}

/// `frontier.csv`: one row per leg (intervals `lo..hi` joined by `;`, dT at the marks).
pub fn csv(f: &Frontier) -> String {
    let mut s = String::from("leg,samples,maps_at_1_2000,maps_at_1_669,dl_intervals,dt_min_1_2000,dt_min_1_669\n");
    for l in &f.legs {
        let at = |m: f64| {
            l.scan
                .iter()
                .find(|p| (p.scale / m - 1.0).abs() < 1e-12)
                .map(|p| p.feasible.to_string())
                .unwrap_or_default()
        };
        let dt = |m: f64| {
            l.time
                .iter()
                .find(|t| (t.scale / m - 1.0).abs() < 1e-12)
                .map(|t| format!("{:.6}", t.dt_min))
                .unwrap_or_default()
        };
        let iv: Vec<String> = l.intervals.iter().map(|[a, b]| format!("{a:.6e}..{b:.6e}")).collect();
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            l.leg,
            l.samples,
            at(MARKS[0]),
            at(MARKS[1]),
            iv.join(";"),
            dt(MARKS[0]),
            dt(MARKS[1])
        ));
    }
    s
}

/// The mockup-scale section of `frontier.md`: the recommendation, then the legs whole at it,
/// at 1/2000 and at 1/669.
fn scale_section(f: &Frontier) -> String {
    let n = f.legs.len();
    let Some(c) = &f.recommended else {
        return format!(
            "**Mockup scale:** none: no leg maps whole anywhere in {}..{}.\n\n",
            label(f.settings.from),
            label(f.settings.to)
        );
    };
    // The stretch is the intervals' (the legs they hold at the pick); the check may add legs.
    let held = legs_whole_at(&f.legs, c.scale);
    let same = if c.checked && (!c.missed_by_scan.is_empty() || !c.refuted.is_empty()) {
        format!(
            "The legs the scan's intervals hold there ({}) map whole on",
            held.join(", ")
        )
    } else {
        "The same legs map whole on".to_string()
    };
    let mut s = format!(
        "**Mockup scale: machine this mission's mockup at {}** (dL = {:.4e}). {} of {n} legs map whole there{}. \
         {same} {}..{}, so the nearest interval end is {:.1} % away (ends found to {:.0} %).\n\n\
         | dL | legs whole | legs not whole (in pieces or not at all) |\n|---|---|---|\n",
        label(c.scale),
        c.scale,
        c.whole.len(),
        if c.not_whole.is_empty() {
            String::new()
        } else {
            format!("; the other {} map in pieces or not at all", c.not_whole.len())
        },
        label(c.stretch[0]),
        label(c.stretch[1]),
        100.0 * c.margin,
        100.0 * f.settings.rel,
    );
    let list = |v: &[String]| if v.is_empty() { "-".to_string() } else { v.join(", ") };
    let mut row = |name: String, whole: &[String]| {
        let not: Vec<String> = f
            .legs
            .iter()
            .map(|l| l.leg.clone())
            .filter(|l| !whole.contains(l))
            .collect();
        s.push_str(&format!("| {name} | {} of {n} | {} |\n", whole.len(), list(&not)));
    };
    row(format!("{} (recommended)", label(c.scale)), &c.whole);
    for m in MARKS {
        row(label(m), &legs_whole_at(&f.legs, m));
    }
    s.push('\n');
    s.push_str(&check_line(c));
    s
}

/// What the planner's check at the recommended scale found ([`check_choice`]).
fn check_line(c: &ScaleChoice) -> String {
    if !c.checked {
        return "The legs whole at the recommended scale are read off the intervals (not checked by the planner).\n\n"
            .into();
    }
    let mut s = format!(
        "Checked by the planner at {}, one call per leg: the table's first row is its verdict.",
        label(c.scale)
    );
    if c.missed_by_scan.is_empty() && c.refuted.is_empty() {
        s.push_str(" It agrees with the intervals.");
    }
    if !c.missed_by_scan.is_empty() {
        s.push_str(&format!(
            " It maps {} whole there although the scan found no interval holding {} (an island narrower than the scan step).",
            c.missed_by_scan.join(", "),
            if c.missed_by_scan.len() == 1 { "it" } else { "them" }
        ));
    }
    if !c.refuted.is_empty() {
        s.push_str(&format!(
            " It does not map {} whole there although an interval holds {} (a hole narrower than the scan step).",
            c.refuted.join(", "),
            if c.refuted.len() == 1 { "it" } else { "them" }
        ));
    }
    s.push_str("\n\n");
    s
}

/// `frontier.md`.
pub fn markdown(f: &Frontier) -> String {
    let st = &f.settings;
    let mut s = format!("# Scale and time frontier — {}\n\n{}", f.mission, scale_section(f));
    s.push_str(&format!(
        "dL scanned at {} log-spaced scales from {} to {} plus 1/2000 and 1/669, every change of verdict bisected to {:.0} %; \
         {} planner calls in {:.1} s. dT_min = rho dT0 (rho: worst joint speed over its limit at the planned solution), checked by the verdict at dT_min (1 ± {:.0} %).\n\n\
         | leg | samples | maps whole for dL in | 1/2000 | 1/669 | dT_min at 1/2000 | dT_min at 1/669 | binding speed row | verdict check |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        st.steps,
        label(st.from),
        label(st.to),
        100.0 * st.rel,
        f.planner_calls,
        f.seconds,
        100.0 * st.rel,
    ));
    for l in &f.legs {
        let at = |m: f64| match l.scan.iter().find(|p| (p.scale / m - 1.0).abs() < 1e-12) {
            Some(p) if p.feasible => "whole".to_string(),
            Some(_) => "no".to_string(),
            None => "-".to_string(),
        };
        let dt = |m: f64| {
            l.time
                .iter()
                .find(|t| (t.scale / m - 1.0).abs() < 1e-12)
                .map(|t| format!("{:.3e}", t.dt_min))
                .unwrap_or_else(|| "-".into())
        };
        let iv = if l.intervals.is_empty() {
            "none in the range".to_string()
        } else {
            l.intervals
                .iter()
                .map(|[a, b]| format!("{}..{}", label(*a), label(*b)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let rows: Vec<String> = l
            .time
            .iter()
            .map(|t| format!("{} ({})", t.row, label(t.scale)))
            .collect();
        let check = l.time.iter().all(|t| t.holds_above && t.fails_below);
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            l.leg,
            l.samples,
            iv,
            at(MARKS[0]),
            at(MARKS[1]),
            dt(MARKS[0]),
            dt(MARKS[1]),
            if rows.is_empty() { "-".into() } else { rows.join(", ") },
            if l.time.is_empty() {
                "-"
            } else if check {
                "holds above, fails below"
            } else {
                "MISMATCH"
            },
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(id: &str, intervals: &[[f64; 2]]) -> LegFrontier {
        LegFrontier {
            leg: id.into(),
            samples: 10,
            scan: vec![],
            intervals: intervals.to_vec(),
            bisections: 0,
            time: vec![],
        }
    }

    #[test]
    fn the_scale_is_where_most_legs_map_whole_with_the_widest_margin() {
        // Legs a and b overlap on [1/1500, 1/1000]; c maps alone on [1/800, 1/400]; a and c
        // overlap nowhere. Two legs at most map whole together: on [1/1500, 1/1000] only.
        let legs = [
            leg("a", &[[1.0 / 3000.0, 1.0 / 1000.0]]),
            leg("b", &[[1.0 / 1500.0, 1.0 / 900.0]]),
            leg("c", &[[1.0 / 800.0, 1.0 / 400.0]]),
        ];
        let c = choose_scale(&legs).unwrap();
        assert_eq!(c.whole, ["a", "b"]);
        assert_eq!(c.not_whole, ["c"]);
        assert_eq!(c.stretch, [1.0 / 1500.0, 1.0 / 1000.0]);
        // The log-midpoint 1/1224.7, named as 1/1225.
        assert_eq!(c.scale, 1.0 / 1225.0);
        assert!((c.margin - (1500.0 / 1225.0 - 1.0)).abs() < 1e-12, "{c:?}");
        // The margin is the distance to the nearer end of the stretch.
        assert!(c.scale / c.stretch[0] - 1.0 >= c.margin && c.stretch[1] / c.scale - 1.0 >= c.margin);
    }

    #[test]
    fn a_single_scale_and_no_scale_are_said_as_such() {
        // Two legs whole together only at 1/1000 (a's upper end is b's lower end).
        let legs = [
            leg("a", &[[1.0 / 2000.0, 1.0 / 1000.0]]),
            leg("b", &[[1.0 / 1000.0, 1.0 / 500.0]]),
        ];
        let c = choose_scale(&legs).unwrap();
        assert_eq!((c.scale, c.margin), (1.0 / 1000.0, 0.0));
        assert_eq!(c.whole, ["a", "b"]);
        assert!(choose_scale(&[leg("a", &[]), leg("b", &[])]).is_none());
        // Ties in the count go to the widest stretch: a alone on a wide interval wins over b
        // alone on a narrow one.
        let legs = [
            leg("a", &[[1.0 / 4000.0, 1.0 / 1000.0]]),
            leg("b", &[[1.0 / 600.0, 1.0 / 500.0]]),
        ];
        assert_eq!(choose_scale(&legs).unwrap().whole, ["a"]);
    }

    #[test]
    fn the_check_replaces_the_intervals_verdicts_and_names_the_differences() {
        let legs = [
            leg("a", &[[1.0 / 1500.0, 1.0 / 1000.0]]),
            leg("b", &[[1.0 / 1500.0, 1.0 / 1000.0]]),
            leg("c", &[]),
            leg("d", &[]),
        ];
        let mut c = choose_scale(&legs).unwrap();
        assert_eq!((c.whole.len(), c.checked), (2, false));
        // The planner: b has a hole at the pick, c an island the scan missed, d maps nowhere.
        let calls = check_choice(&mut c, &legs, |l| Ok::<_, ()>(l.leg == "a" || l.leg == "c")).unwrap();
        assert_eq!(calls, 4);
        assert!(c.checked);
        assert_eq!(c.whole, ["a", "c"]);
        assert_eq!(c.not_whole, ["b", "d"]);
        assert_eq!(c.missed_by_scan, ["c"]);
        assert_eq!(c.refuted, ["b"]);
        let line = check_line(&c);
        assert!(
            line.contains("maps c whole") && line.contains("does not map b whole"),
            "{line}"
        );
        // A planner error stops the check.
        let mut c2 = choose_scale(&legs).unwrap();
        assert_eq!(check_choice(&mut c2, &legs, |_| Err::<bool, _>("no")), Err("no"));
    }
}
