//! Setup planner (docs/method.md §12, `raffaello plan`): the lamp pose and robot 1's rail position chosen
//! per leg for a whole mission.
//!
//! Candidates: the facility's lamp poses ([`Facility::lamp_candidates`]: named stands and/or a
//! family over azimuth, distance and height, each aimed at a point; the `[lamp]` pose is always
//! one) and its rail positions (`rail.candidates`, m). Scores, for every (leg, lamp, rail) on the
//! one verdict ([`crate::verdict`]):
//! 1. screening: the explorer on a coarse grid over (x1, x3) at x2 = 0 and a downsampled leg
//!    (both ends kept), giving the feasible fraction and the best cells;
//! 2. verification: the best screened cells (lowest cost among feasible, else least violation)
//!    re-evaluated on every sample; the verified best gives the leg's cost (mean mu1) and margin
//!    (`-g_max`, m/rad/rad s^-1 as the worst row's unit).
//!
//! Both stages only rank cells, so both run on [`Engine::best_cells`]: the verdict-only walk for
//! every cell, and full summaries only for the infeasible cells that can still rank among the
//! least violations. The choices are exactly those of full summaries
//! (`tests/integration/fast.rs`).
//!
//! Lamp refinement ([`PlanSettings::lamp_refine`]): for a leg no candidate maps, the 26
//! neighbours of its least-violating family poses on a lattice [`LAMP_REFINE_DIV`] times finer
//! than the family's steps are scored the same way; those that beat the leg's best candidate
//! join the candidates and every leg is scored on them.
//!
//! Assignment: legs are in mission order, so lamp poses `c_1..c_L` minimising, lexicographically,
//! (legs without a verified feasible cell, lamp moves `#{l : c_l != c_(l-1)}`, summed cost) come
//! from a dynamic programme over the candidates, O(L C^2), exact. The rail moves under program
//! control, so it is free per leg: each (leg, lamp) takes its best rail.
//!
//! Screening is a relaxation in the samples: a cell feasible on every sample is feasible on any
//! subset (the subset's rows are a subset of the rows, and its chord speeds are means of the full
//! path's). It is not one in x: a feasible region narrower than the grid spacing is missed. The
//! planner reports how many screened-infeasible setups a full-sample check of the same coarse grid
//! would have kept (`dropped_by_screening`) when asked to (`PlanSettings::audit`).

use crate::constraints::Evaluator;
use crate::explore::{downsample_indices, Engine, ExploreError, Grid};
use crate::facility::{Facility, LampPose};
use crate::mapping::LegData;
use crate::mission::legs::Leg;
use crate::mission::Mission;
use crate::roles::Robot;

/// Planner errors.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Explore(#[from] ExploreError),
    #[error(transparent)]
    Facility(#[from] crate::facility::FacilityError),
    #[error("the mission has no legs to plan")]
    NoLegs,
    #[error("{path}: {message}")]
    Read { path: std::path::PathBuf, message: String },
}

/// Planner settings (defaults documented per field).
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlanSettings {
    /// Screening grid over x (default 24x1x7 at x2 = 0: 15 deg in x1, 0.133 in x3).
    pub grid: Grid,
    /// Samples per leg in screening (default 16, both ends kept).
    pub screen_samples: usize,
    /// Screened cells verified on every sample per (leg, lamp, rail) (default 3).
    pub verify_cells: usize,
    /// Also evaluate the screening grid on every sample for the setups screening rejects, and
    /// count those that had a feasible cell (default false; the verdict-only walk,
    /// [`Engine::classify`], makes it cheap).
    pub audit: bool,
    /// Curves for the free DOFs ([`crate::curves`]): for a leg that no candidate maps with
    /// lines, the `curve_candidates` least-violating setups are refined (SQP on lines, then on
    /// curves) and a setup the curves map whole counts as feasible (default none).
    pub curves: Option<crate::curves::CurveSpec>,
    /// Setups refined with curves per leg the lines do not map (default 4).
    pub curve_candidates: usize,
    /// For a leg that no candidate maps: its this many least-violating family poses are
    /// refined on a lattice [`LAMP_REFINE_DIV`] times finer than the family's steps
    /// ([`Facility::lamp_refinements`]), and up to this many refined poses that beat its best
    /// candidate join the candidates (default 3; 0: off).
    pub lamp_refine: usize,
}

impl Default for PlanSettings {
    fn default() -> Self {
        Self {
            grid: Grid::new(24, 1, 7, 0.0).expect("valid grid"),
            screen_samples: 16,
            verify_cells: 3,
            audit: false,
            curves: None,
            curve_candidates: 4,
            lamp_refine: 3,
        }
    }
}

/// The score of one (leg, lamp, rail).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetupScore {
    pub rail: f64,
    /// Feasible fraction of the screening grid (downsampled leg).
    pub screened_fraction: f64,
    /// The verified best cell: feasible on every sample?
    pub feasible: bool,
    pub x: [f64; 3],
    /// Mean mu1 at `x` (every sample).
    pub cost: f64,
    /// `-g_max` at `x` (positive: inside every limit).
    pub margin: f64,
    /// The worst row at `x`.
    pub worst: String,
    /// The curves that map the leg on this setup (`plan --curves`; `None`: lines).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves: Option<crate::curves::Curves>,
}

/// What the plan chose for one leg.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LegPlan {
    pub leg: String,
    pub samples: usize,
    /// Index into [`Plan::lamps`].
    pub lamp: usize,
    pub lamp_name: String,
    pub rail: f64,
    pub feasible: bool,
    pub screened_fraction: f64,
    pub x: [f64; 3],
    pub cost: f64,
    /// `-g_max` at `x` (positive: inside every limit); kept for older readers, the surfaces
    /// print [`LegPlan::g_max`] and [`LegPlan::worst_row`] (one sign convention: g <= 0 holds).
    pub margin: f64,
    /// The largest row value at `x` over every row and sample (`<= 0`: feasible), in the unit of
    /// [`LegPlan::worst_row`]'s group (m, rad or rad/s).
    #[serde(default)]
    pub g_max: f64,
    /// The row that gives [`LegPlan::g_max`].
    #[serde(default)]
    pub worst_row: String,
    /// Why the leg cannot be mapped with any candidate (empty when it can).
    pub reason: String,
    /// For a leg with no feasible setup: the binding row and whether any DOF can move it
    /// ([`crate::diagnose`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<crate::diagnose::Diagnosis>,
    /// The curves that map the leg whole on its setup (`plan --curves`; absent: the lines do,
    /// or nothing does). `map --plan --curves` finds them again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves: Option<crate::curves::Curves>,
}

/// Wall time per stage [s].
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlanTiming {
    pub candidates: f64,
    pub screening: f64,
    pub verification: f64,
    pub assignment: f64,
    pub audit: f64,
    /// Finer lamp poses for the legs no candidate maps ([`PlanSettings::lamp_refine`]).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lamp_refinement: f64,
    /// Curve refinement of the legs the lines do not map (`plan --curves`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub curves: f64,
    pub total: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_zero_count(v: &usize) -> bool {
    *v == 0
}

/// `plan.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    pub mission: String,
    pub scale: f64,
    pub lamps: Vec<LampPose>,
    /// Family candidates dropped for their geometry (outside the cage, on a robot base, target
    /// range leaving the cage).
    pub lamps_dropped: usize,
    /// How many of `lamps` (the last ones) are refined family poses
    /// ([`PlanSettings::lamp_refine`]).
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub lamps_refined: usize,
    pub rails: Vec<f64>,
    pub legs: Vec<LegPlan>,
    pub legs_unmappable: usize,
    pub lamp_moves: usize,
    pub total_cost: f64,
    pub backend: String,
    /// (leg, lamp, rail) setups evaluated, and cell-sample evaluations in screening.
    pub setups: usize,
    pub screening_evaluations: u64,
    /// Setups screening rejected that a full-sample check of the same grid keeps (audit only).
    pub dropped_by_screening: Option<usize>,
    pub timing: PlanTiming,
    /// The facility the plan was made on (its TOML, before any leg's setup): `map --plan` and
    /// `explore --plan` refuse the plan on another facility and name the keys that differ.
    /// Empty in plans written before it existed (then not checked).
    #[serde(default)]
    pub facility_toml: String,
}

impl Plan {
    /// The facility of leg `id` under this plan (lamp pose and rail position set).
    pub fn facility_for(&self, base: &Facility, id: &str) -> Option<Facility> {
        let lp = self.legs.iter().find(|l| l.leg == id)?;
        Some(base.with_setup(&self.lamps[lp.lamp], lp.rail))
    }

    /// The difference between the facility the plan was made on and `fac` (`None`: the same,
    /// or a plan that does not record its facility): the differing keys, at most five, as
    /// `key: plan value -> this value`.
    pub fn facility_difference(&self, fac: &Facility) -> Option<String> {
        if self.facility_toml.is_empty() {
            return None;
        }
        let flat = |text: &str| -> std::collections::BTreeMap<String, String> {
            let mut out = std::collections::BTreeMap::new();
            if let Ok(v) = text.parse::<toml::Value>() {
                flatten_toml("", &v, &mut out);
            }
            out
        };
        let (a, b) = (flat(&self.facility_toml), flat(&fac.to_toml()));
        let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        let none = "(absent)".to_string();
        let diffs: Vec<String> = keys
            .into_iter()
            .filter(|k| a.get(*k) != b.get(*k))
            .map(|k| format!("{k}: {} -> {}", a.get(k).unwrap_or(&none), b.get(k).unwrap_or(&none)))
            .collect();
        match diffs.len() {
            0 => None,
            n if n > 5 => Some(format!("{}; and {} more", diffs[..5].join("; "), n - 5)),
            _ => Some(diffs.join("; ")),
        }
    }

    /// Read `plan.json`.
    pub fn load(path: &std::path::Path) -> Result<Plan, PlanError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlanError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        serde_json::from_str(&text).map_err(|e| PlanError::Read {
            path: path.to_path_buf(),
            message: format!("line {}: {e}", e.line()),
        })
    }
}

/// Every leaf of a TOML value as `section.key = value` text (arrays whole).
fn flatten_toml(prefix: &str, v: &toml::Value, out: &mut std::collections::BTreeMap<String, String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten_toml(&key, x, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// Lexicographic objective of an assignment: (unmappable legs, lamp moves, summed cost).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Objective {
    pub unmappable: usize,
    pub moves: usize,
    pub cost: f64,
}

impl Objective {
    fn key(&self) -> (usize, usize, f64) {
        (self.unmappable, self.moves, self.cost)
    }
    fn less(&self, o: &Objective) -> bool {
        self.key().partial_cmp(&o.key()) == Some(std::cmp::Ordering::Less)
    }
}

/// Exact assignment of one candidate per leg by dynamic programming. `score[l][c]` is
/// `Some(cost)` when leg `l` maps with candidate `c`, `None` when it does not. Ties go to the
/// lower candidate index (earlier legs first), so the result is deterministic.
pub fn assign(score: &[Vec<Option<f64>>]) -> (Vec<usize>, Objective) {
    let legs = score.len();
    if legs == 0 {
        return (
            Vec::new(),
            Objective {
                unmappable: 0,
                moves: 0,
                cost: 0.0,
            },
        );
    }
    let c = score[0].len();
    let step = |s: Option<f64>| match s {
        Some(v) => (0usize, v),
        None => (1usize, 0.0),
    };
    let mut best: Vec<Objective> = (0..c)
        .map(|j| {
            let (u, v) = step(score[0][j]);
            Objective {
                unmappable: u,
                moves: 0,
                cost: v,
            }
        })
        .collect();
    let mut back: Vec<Vec<usize>> = vec![vec![0; c]];
    for row in score.iter().skip(1) {
        let mut next = Vec::with_capacity(c);
        let mut from = Vec::with_capacity(c);
        for (j, s) in row.iter().enumerate() {
            let (u, v) = step(*s);
            let mut bo: Option<(Objective, usize)> = None;
            for (i, prev) in best.iter().enumerate() {
                let o = Objective {
                    unmappable: prev.unmappable + u,
                    moves: prev.moves + (i != j) as usize,
                    cost: prev.cost + v,
                };
                if bo.as_ref().is_none_or(|(b, _)| o.less(b)) {
                    bo = Some((o, i));
                }
            }
            let (o, i) = bo.expect("at least one candidate");
            next.push(o);
            from.push(i);
        }
        best = next;
        back.push(from);
    }
    let (mut j, obj) = best
        .iter()
        .enumerate()
        .fold(None::<(usize, Objective)>, |acc, (j, o)| match acc {
            Some((_, b)) if !o.less(&b) => acc,
            _ => Some((j, *o)),
        })
        .expect("at least one candidate");
    let mut out = vec![0; legs];
    for l in (0..legs).rev() {
        out[l] = j;
        j = back[l][j];
    }
    (out, obj)
}

/// Plan every leg of a mission at length scale `scale`. `progress(done, total)` is called per
/// leg.
pub fn plan(
    engine: &mut Engine,
    mission: &Mission,
    legs: &[Leg],
    fac: &Facility,
    scale: f64,
    set: &PlanSettings,
    progress: &dyn Fn(usize, usize),
) -> Result<Plan, PlanError> {
    if legs.is_empty() {
        return Err(PlanError::NoLegs);
    }
    let t0 = std::time::Instant::now();
    let (lamps, dropped) = fac.lamp_candidates(std::path::Path::new("facility"))?;
    let rails = fac.rail.candidate_positions();
    let mut timing = PlanTiming {
        candidates: t0.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let points = set.grid.points();
    let mut tally = Tally::default();
    let mut lamps = lamps;
    let mut scores: Vec<Vec<SetupScore>> = Vec::with_capacity(legs.len());
    for (li, leg) in legs.iter().enumerate() {
        let mut per_lamp = Vec::with_capacity(lamps.len());
        for lamp in &lamps {
            per_lamp.push(score_lamp(
                engine, mission, leg, lamp, fac, scale, &rails, &points, set, &mut tally,
            )?);
        }
        scores.push(per_lamp);
        progress(li + 1, legs.len());
    }
    // Finer lamp poses around the least-violating ones of each leg no candidate maps.
    let lamps_coarse = lamps.len();
    let coarse_feasible: Vec<bool> = scores.iter().map(|row| row.iter().any(|s| s.feasible)).collect();
    // Legs no candidate maps and a DOF could still save: no fixed row violated.
    let savable: Vec<bool> = legs
        .iter()
        .zip(&scores)
        .map(|(leg, row)| {
            !row.iter().any(|s| s.feasible) && {
                let d = LegData::new(leg.samples(mission), fac, leg.hemisphere);
                !crate::diagnose::fixed_row_violated(&crate::leg::LegModel::new(fac, scale, leg.hemisphere), &d)
            }
        })
        .collect();
    if set.lamp_refine > 0 && savable.iter().any(|&s| s) {
        let tr = std::time::Instant::now();
        let mut added: Vec<LampPose> = Vec::new();
        let mut known: std::collections::HashMap<(usize, usize), SetupScore> = Default::default();
        for (li, leg) in legs.iter().enumerate() {
            if !savable[li] {
                continue;
            }
            let mut order: Vec<usize> = (0..lamps.len()).collect();
            order.sort_by(|&a, &b| rank(&scores[li][a], &scores[li][b]));
            let mut found: Vec<(usize, SetupScore)> = Vec::new();
            for &c in order.iter().take(set.lamp_refine) {
                for l in fac.lamp_refinements(&lamps[c], LAMP_REFINE_DIV) {
                    let same = |o: &LampPose| o.position == l.position && o.axis == l.axis;
                    if lamps.iter().any(same) {
                        continue;
                    }
                    // One entry per refined pose, shared by the legs that reach it.
                    let i = added.iter().position(same).unwrap_or(added.len());
                    if found.iter().any(|(j, _)| *j == i) {
                        continue;
                    }
                    let sc = score_lamp(engine, mission, leg, &l, fac, scale, &rails, &points, set, &mut tally)?;
                    if i == added.len() {
                        added.push(l);
                    }
                    found.push((i, sc));
                }
            }
            // Keep the refined poses that beat the leg's best candidate, best first.
            let best = &scores[li][order[0]];
            found.retain(|(_, s)| better(s, best));
            found.sort_by(|a, b| rank(&a.1, &b.1));
            for (i, sc) in found.into_iter().take(set.lamp_refine) {
                known.insert((li, i), sc);
            }
        }
        // Only the poses some leg keeps join the candidates; every leg is scored on them, so
        // the assignment stays exact over the enlarged set.
        let mut kept: Vec<usize> = known.keys().map(|&(_, i)| i).collect();
        kept.sort_unstable();
        kept.dedup();
        for &i in &kept {
            for (li, leg) in legs.iter().enumerate() {
                let sc = match known.remove(&(li, i)) {
                    Some(sc) => sc,
                    None => score_lamp(
                        engine, mission, leg, &added[i], fac, scale, &rails, &points, set, &mut tally,
                    )?,
                };
                scores[li].push(sc);
            }
            lamps.push(added[i].clone());
        }
        tally.lamp_refinement = tr.elapsed().as_secs_f64();
    }
    let Tally {
        evaluations,
        setups,
        dropped_by_screening,
        ..
    } = tally;
    timing.screening = tally.screening;
    timing.verification = tally.verification;
    timing.audit = tally.audit;
    timing.lamp_refinement = tally.lamp_refinement;
    // Curves for the legs the lines do not map: the least-violating setups, refined.
    let mut curve_least: Vec<Option<(f64, String)>> = vec![None; legs.len()];
    if let Some(spec) = &set.curves {
        let tc = std::time::Instant::now();
        for (li, leg) in legs.iter().enumerate() {
            if !savable[li] || scores[li].iter().any(|s| s.feasible) {
                continue;
            }
            let mut order: Vec<usize> = (0..lamps.len()).collect();
            order.sort_by(|&a, &b| scores[li][b].margin.total_cmp(&scores[li][a].margin));
            for &c in order.iter().take(set.curve_candidates.max(1)) {
                let s = &scores[li][c];
                let f = fac.with_setup(&lamps[c], s.rail);
                let ev = Evaluator::new(&f, scale, leg.hemisphere);
                let d = LegData::new(leg.samples(mission), &f, leg.hemisphere);
                let rset = crate::refine::RefineSettings {
                    curves: Some(*spec),
                    ..Default::default()
                };
                let lines = crate::refine::refine_leg(engine, &ev, &d, &rset)?;
                let r = crate::refine::with_curves_if_better(&ev, &d, lines, &rset);
                let least = curve_least[li].get_or_insert((f64::INFINITY, String::new()));
                if r.g_max < least.0 {
                    *least = (r.g_max, r.worst_name.clone());
                }
                if r.feasible {
                    let rail = s.rail;
                    scores[li][c] = SetupScore {
                        rail,
                        screened_fraction: s.screened_fraction,
                        feasible: true,
                        x: r.x,
                        cost: r.cost,
                        margin: -r.g_max,
                        worst: r.worst_name.clone(),
                        curves: r.curves.clone(),
                    };
                    break;
                }
            }
        }
        timing.curves = tc.elapsed().as_secs_f64();
    }
    let ta = std::time::Instant::now();
    let table: Vec<Vec<Option<f64>>> = scores
        .iter()
        .map(|row| row.iter().map(|s| s.feasible.then_some(s.cost)).collect())
        .collect();
    let (choice, obj) = assign(&table);
    timing.assignment = ta.elapsed().as_secs_f64();
    let leg_plans: Vec<LegPlan> = legs
        .iter()
        .zip(&choice)
        .zip(&scores)
        .enumerate()
        .map(|(li, ((leg, &c), row))| {
            let s = &row[c];
            let mut diagnosis = None;
            let reason = if s.feasible {
                let refined = if c >= lamps_coarse && !coarse_feasible[li] {
                    "no pose of the family's lattice maps this leg; a refined lamp pose does"
                } else {
                    ""
                };
                let how = match &s.curves {
                    Some(_) => "the lines map no setup; curves map this one whole (plan --curves)",
                    None if s.screened_fraction == 0.0 => {
                        "no screened cell is feasible; the SQP on lines maps this setup whole (plan --curves refines)"
                    }
                    None => "",
                };
                [refined, how].iter().filter(|t| !t.is_empty()).cloned().collect::<Vec<_>>().join("; ")
            } else {
                // The least-violating candidate says why.
                let (lc, least) = row
                    .iter()
                    .enumerate()
                    .min_by(|a, b| (-a.1.margin).total_cmp(&(-b.1.margin)))
                    .expect("candidates");
                let d = LegData::new(leg.samples(mission), fac, leg.hemisphere);
                let mut dg = crate::diagnose::diagnose(&crate::leg::LegModel::new(fac, scale, leg.hemisphere), &d, &least.worst, -least.margin);
                if let (Some(spec), Some((v, row))) = (&set.curves, &curve_least[li]) {
                    dg.with_curves(spec, set.curve_candidates, *v, row);
                }
                diagnosis = Some(dg);
                let shown = if lc == c {
                    String::new()
                } else {
                    " (this row's setup is the assignment's: it moves no lamp for a leg nothing maps)".to_string()
                };
                format!(
                    "no lamp pose and rail position has a cell feasible on every sample; least violation {} on {} with the rail at {:.2} m{shown}",
                    crate::constraints::g_max_text(-least.margin, &least.worst), lamps[lc].name, least.rail
                )
            };
            LegPlan {
                leg: leg.id.clone(),
                samples: leg.len(),
                lamp: c,
                lamp_name: lamps[c].name.clone(),
                rail: s.rail,
                feasible: s.feasible,
                screened_fraction: s.screened_fraction,
                x: s.x,
                cost: s.cost,
                margin: s.margin,
                g_max: -s.margin,
                worst_row: s.worst.clone(),
                reason,
                diagnosis,
                curves: s.curves.clone(),
            }
        })
        .collect();
    timing.total = t0.elapsed().as_secs_f64();
    let lamps_refined = lamps.len() - lamps_coarse;
    Ok(Plan {
        mission: mission.name.clone(),
        scale,
        lamps,
        lamps_dropped: dropped,
        lamps_refined,
        rails,
        legs: leg_plans,
        legs_unmappable: obj.unmappable,
        lamp_moves: obj.moves,
        total_cost: obj.cost,
        backend: engine.info().adapter,
        setups,
        screening_evaluations: evaluations,
        dropped_by_screening: set.audit.then_some(dropped_by_screening),
        timing,
        facility_toml: fac.to_toml(),
    })
}

/// Feasible first, then lower cost; among infeasible ones the larger margin.
fn better(a: &SetupScore, b: &SetupScore) -> bool {
    match (a.feasible, b.feasible) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => a.cost < b.cost,
        (false, false) => a.margin > b.margin,
    }
}

/// The order of [`better`] (best first).
fn rank(a: &SetupScore, b: &SetupScore) -> std::cmp::Ordering {
    if better(a, b) {
        std::cmp::Ordering::Less
    } else if better(b, a) {
        std::cmp::Ordering::Greater
    } else {
        std::cmp::Ordering::Equal
    }
}

/// Refined lamp poses lie on a lattice this many times finer than the family's steps.
pub const LAMP_REFINE_DIV: u32 = 3;

/// Counts and wall times summed over every setup scored.
#[derive(Default)]
struct Tally {
    evaluations: u64,
    setups: usize,
    dropped_by_screening: usize,
    screening: f64,
    verification: f64,
    audit: f64,
    lamp_refinement: f64,
}

/// Score one (leg, lamp pose) over every rail candidate: screening, verification, the best rail.
#[allow(clippy::too_many_arguments)]
fn score_lamp(
    engine: &mut Engine,
    mission: &Mission,
    leg: &Leg,
    lamp: &LampPose,
    fac: &Facility,
    scale: f64,
    rails: &[f64],
    points: &[[f64; 3]],
    set: &PlanSettings,
    tally: &mut Tally,
) -> Result<SetupScore, ExploreError> {
    let samples = leg.samples(mission);
    let hem = leg.hemisphere;
    let idx = downsample_indices(samples.len(), Some(set.screen_samples));
    let mut best: Option<SetupScore> = None;
    // The leg data depend on the lamp axis only (once per lamp); the evaluator on the whole
    // setup (once per rail position).
    let d = LegData::new(samples, &fac.with_setup(lamp, fac.rail.position), hem);
    for &rail in rails {
        tally.setups += 1;
        let f = fac.with_setup(lamp, rail);
        let ev = Evaluator::new(&f, scale, hem);
        let ts = std::time::Instant::now();
        // Verification takes the feasible cells by cost, then the least violations.
        let screened = engine.best_cells(&ev, &d, points, &idx, set.verify_cells)?;
        let cells = &screened.verdicts;
        tally.evaluations += (points.len() * idx.len()) as u64;
        tally.screening += ts.elapsed().as_secs_f64();
        let tv = std::time::Instant::now();
        let fraction = cells.iter().filter(|c| c.feasible()).count() as f64 / cells.len().max(1) as f64;
        let s = verify(&ev, &d, points, &screened.picks, rail, fraction)?;
        tally.verification += tv.elapsed().as_secs_f64();
        if set.audit && fraction == 0.0 {
            let ta = std::time::Instant::now();
            let all: Vec<usize> = (0..d.len()).collect();
            let full = engine.classify(&ev, &d, points, &all)?;
            tally.dropped_by_screening += full.iter().any(|c| c.feasible()) as usize;
            tally.audit += ta.elapsed().as_secs_f64();
        }
        if best.as_ref().is_none_or(|b| better(&s, b)) {
            best = Some(s);
        }
    }
    Ok(best.expect("at least one rail position"))
}

/// Verify the best screened cells on every sample: the best of them by the verdict on every
/// sample (feasible by cost, else least violation; the screening order breaks ties), by the
/// bounded search of [`Engine::best_cells`] on the CPU: full summaries only where they decide.
fn verify(
    ev: &Evaluator,
    d: &LegData,
    points: &[[f64; 3]],
    picked: &[usize],
    rail: f64,
    fraction: f64,
) -> Result<SetupScore, ExploreError> {
    let xs: Vec<[f64; 3]> = picked.iter().map(|&c| points[c]).collect();
    let all: Vec<usize> = (0..d.len()).collect();
    let found = Engine::Cpu.best_cells(ev, d, &xs, &all, 1)?;
    let i = found.picks[0];
    let v = &found.verdicts[i];
    Ok(SetupScore {
        rail,
        screened_fraction: fraction,
        feasible: v.feasible(),
        x: xs[i],
        cost: v.cost,
        margin: -v.g_max,
        worst: crate::constraints::all_names()[v.worst_row].clone(),
        curves: None,
    })
}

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

/// Characters per line of the top view's key.
const KEY_WRAP: usize = 52;

/// `t` broken at spaces into lines of at most `width` characters (a longer word stands alone).
fn wrap_words(t: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in t.split(' ') {
        let line = lines.last_mut().expect("one line");
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            lines.push(word.to_string());
        } else {
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
    }
    lines
}

/// Top view of the cage with the lamp poses the plan uses and the legs each one serves.
pub fn plot_top_view(path: &std::path::Path, p: &Plan, fac: &Facility) -> Result<(), crate::plot::PlotError> {
    use crate::plot::{render_png, series_color, FONT};
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let c = &fac.cage;
    let used: Vec<usize> = {
        let mut v: Vec<usize> = p.legs.iter().map(|l| l.lamp).collect();
        v.sort();
        v.dedup();
        v
    };
    // Equal scales on x and y: the chart's pixel size follows the cage.
    let (span_x, span_y) = (c.x[1] - c.x[0], c.y[1] - c.y[0]);
    let px_per_m = (900.0 / span_x).min(640.0 / span_y);
    let (pw, ph) = (
        (span_x * px_per_m) as u32 + 30 + 60,
        (span_y * px_per_m) as u32 + 30 + 50 + 40,
    );
    let list_w = 430u32;
    // The key below the list: three fixed rows and one per pose used (with its legs), wrapped.
    let pose_keys: Vec<String> = used
        .iter()
        .map(|&u| {
            let legs: Vec<&str> = p.legs.iter().filter(|x| x.lamp == u).map(|x| x.leg.as_str()).collect();
            format!("{}: legs {}", p.lamps[u].name, legs.join(", "))
        })
        .collect();
    let fixed_keys = [
        "robot 1 base (camera), at each rail position used",
        "robot 2 base (mockup)",
        "lamp candidates (every height at one dot)",
    ];
    let key_h: u32 = fixed_keys
        .iter()
        .copied()
        .chain(pose_keys.iter().map(String::as_str))
        .map(|t| 22 + 19 * (wrap_words(t, KEY_WRAP).len() as u32 - 1))
        .sum();
    let list_h = 60 + 24 * (p.legs.len() as u32 + 9) + 20 + key_h;
    let size = (pw + list_w, ph.max(list_h));
    // Used poses at (nearly) the same x, y (stacked in height) are drawn apart: each later one
    // is moved by a fixed step along the direction away from the cage centre.
    let mut shown: Vec<(f64, f64)> = Vec::new();
    for &u in &used {
        let l = &p.lamps[u];
        let (mut x, mut y) = (l.position[0], l.position[1]);
        let same = shown
            .iter()
            .zip(&used)
            .filter(|(_, &v)| {
                let q = &p.lamps[v].position;
                (q[0] - l.position[0]).hypot(q[1] - l.position[1]) < 0.05
            })
            .count();
        if same > 0 {
            let (cx, cy) = ((c.x[0] + c.x[1]) / 2.0, (c.y[0] + c.y[1]) / 2.0);
            let (dx, dy) = (x - cx, y - cy);
            let n = dx.hypot(dy).max(1e-9);
            let step = 28.0 / px_per_m * same as f64;
            x += dx / n * step;
            y += dy / n * step;
        }
        shown.push((x, y));
    }
    render_png(path, size, |root| {
        let (plot, legend) = root.split_horizontally(pw);
        let mut chart = ChartBuilder::on(&plot)
            .caption(
                format!(
                    "Setup plan, top view: {} lamp pose(s), {} move(s), {} of {} legs mapped",
                    used.len(),
                    p.lamp_moves,
                    p.legs.len() - p.legs_unmappable,
                    p.legs.len()
                ),
                (FONT, 22),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(c.x[0]..c.x[1], c.y[0]..c.y[1])?;
        chart
            .configure_mesh()
            .x_desc("x [m] (facility frame F)")
            .y_desc("y [m]")
            .label_style((FONT, 16))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()?;
        let text = |size: u32, h: HPos, v: VPos| TextStyle::from((FONT, size).into_font()).pos(Pos::new(h, v));
        // Cage outline, labelled.
        chart.draw_series(std::iter::once(PathElement::new(
            vec![
                (c.x[0], c.y[0]),
                (c.x[1], c.y[0]),
                (c.x[1], c.y[1]),
                (c.x[0], c.y[1]),
                (c.x[0], c.y[0]),
            ],
            BLACK.stroke_width(3),
        )))?;
        chart.draw_series(std::iter::once(
            EmptyElement::at((c.x[0], c.y[1]))
                + Text::new(
                    format!(
                        "cage wall: x {:.2} to {:.2} m, y {:.2} to {:.2} m, z {:.2} to {:.2} m",
                        c.x[0], c.x[1], c.y[0], c.y[1], c.z[0], c.z[1]
                    ),
                    (8, 8),
                    text(15, HPos::Left, VPos::Top),
                ),
        ))?;
        // Robot 1's rail (travel) with its two ends labelled, the bases at the rail positions
        // the plan uses.
        let r1a = fac.base_position(Robot::Camera, 0.0);
        let r1b = fac.base_position(Robot::Camera, fac.rail.travel);
        let grey = RGBColor(120, 120, 120);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(r1a.x, r1a.y), (r1b.x, r1b.y)],
            grey.stroke_width(8),
        )))?;
        for (pt, label) in [
            (r1a, "rail 0 m".to_string()),
            (r1b, format!("rail {:.2} m", fac.rail.travel)),
        ] {
            chart.draw_series(std::iter::once(
                EmptyElement::at((pt.x, pt.y))
                    + PathElement::new(vec![(0, -10), (0, 10)], grey.stroke_width(3))
                    + Text::new(label, (0, 14), text(15, HPos::Center, VPos::Top)),
            ))?;
        }
        let mut rails: Vec<f64> = p.legs.iter().map(|l| l.rail).collect();
        rails.sort_by(f64::total_cmp);
        rails.dedup();
        if rails.is_empty() {
            rails.push(fac.rail.position);
        }
        let c1 = series_color(Robot::Camera.index());
        for (i, r) in rails.iter().enumerate() {
            let b = fac.base_position(Robot::Camera, *r);
            // One name per base, stacked upwards so that neighbouring bases do not share a line.
            let label = if i == 0 {
                format!("robot 1 (camera) at rail {r:.2} m")
            } else {
                format!("robot 1 at rail {r:.2} m")
            };
            chart.draw_series(std::iter::once(
                EmptyElement::at((b.x, b.y))
                    + Circle::new((0, 0), 14, c1.filled())
                    + Text::new(label, (0, -20 - 20 * i as i32), text(15, HPos::Center, VPos::Bottom)),
            ))?;
        }
        let c2 = series_color(Robot::Mockup.index());
        let b2 = fac.base_position(Robot::Mockup, 0.0);
        chart.draw_series(std::iter::once(
            EmptyElement::at((b2.x, b2.y))
                + Circle::new((0, 0), 14, c2.filled())
                + Text::new("robot 2 (mockup)", (0, -20), text(15, HPos::Center, VPos::Bottom)),
        ))?;
        // Every candidate (grey), the used ones coloured with an arrow along the lamp axis
        // (horizontal part, towards the scene) and their name.
        chart.draw_series(
            p.lamps
                .iter()
                .map(|l| Circle::new((l.position[0], l.position[1]), 4, RGBColor(170, 170, 170).filled())),
        )?;
        // Arrows and markers first; the names after, each placed where it overlaps no marker,
        // arrow or earlier name (the first of a few offsets around its marker that fits).
        let mut names: Vec<(String, (f64, f64), RGBColor)> = Vec::new();
        let mut obstacles: Vec<(i32, i32)> = Vec::new();
        let mut key_rows: Vec<(RGBColor, u32, &str)> = vec![
            (c1, 6, fixed_keys[0]),
            (c2, 6, fixed_keys[1]),
            (RGBColor(170, 170, 170), 4, fixed_keys[2]),
        ];
        for (k, (&u, &(x, y))) in used.iter().zip(&shown).enumerate() {
            let l = &p.lamps[u];
            // The robots keep the first two colours.
            let color = series_color(2 + k % 8);
            let (ax, ay) = (-l.axis[0], -l.axis[1]);
            let horiz = ax.hypot(ay);
            let at = chart.backend_coord(&(x, y));
            if horiz > 1e-6 {
                let len = 0.6 * horiz / l.axis.iter().map(|a| a * a).sum::<f64>().sqrt().max(1e-12);
                let (ux, uy) = (ax / horiz, ay / horiz);
                let tip = (x + len * ux, y + len * uy);
                let head = 0.14f64.min(0.5 * len);
                let back = (tip.0 - head * ux, tip.1 - head * uy);
                let (nx, ny) = (-uy * head * 0.45, ux * head * 0.45);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x, y), back],
                    color.stroke_width(4),
                )))?;
                chart.draw_series(std::iter::once(Polygon::new(
                    vec![tip, (back.0 + nx, back.1 + ny), (back.0 - nx, back.1 - ny)],
                    color.filled(),
                )))?;
                let end = chart.backend_coord(&tip);
                for i in 0..=20 {
                    let f = i as f64 / 20.0;
                    obstacles.push((
                        at.0 + ((end.0 - at.0) as f64 * f) as i32,
                        at.1 + ((end.1 - at.1) as f64 * f) as i32,
                    ));
                }
            }
            chart.draw_series(std::iter::once(Circle::new((x, y), 10, color.filled())))?;
            for (dx, dy) in [(-10, -10), (10, -10), (-10, 10), (10, 10), (0, 0)] {
                obstacles.push((at.0 + dx, at.1 + dy));
            }
            key_rows.push((color, 6, pose_keys[k].as_str()));
            names.push((format!("{} (z {:.2} m)", l.name, l.position[2]), (x, y), color));
        }
        let name_style = TextStyle::from((FONT, 14).into_font());
        let (tl, br) = (
            chart.backend_coord(&(c.x[0], c.y[1])),
            chart.backend_coord(&(c.x[1], c.y[0])),
        );
        let mut placed: Vec<[i32; 4]> = Vec::new();
        for (label, (x, y), color) in &names {
            let (w, h) = plot.estimate_text_size(label, &name_style)?;
            let (w, h) = (w as i32, h as i32);
            let at = chart.backend_coord(&(*x, *y));
            let rect = |dx: i32, dy: i32, hp: HPos, vp: VPos| {
                let x0 = if matches!(hp, HPos::Left) {
                    at.0 + dx
                } else {
                    at.0 + dx - w
                };
                let y0 = if matches!(vp, VPos::Top) {
                    at.1 + dy
                } else {
                    at.1 + dy - h
                };
                [x0, y0, x0 + w, y0 + h]
            };
            // Right-below, right-above, left-below, left-above, then further out; the first
            // that hits nothing, else the one that hits least (a name over a name, or outside
            // the cage, counts most).
            let mut best: Option<(usize, (i32, i32, HPos, VPos))> = None;
            for (dx, dy, hp, vp) in [
                (14, 12, HPos::Left, VPos::Top),
                (14, -12, HPos::Left, VPos::Bottom),
                (-14, 12, HPos::Right, VPos::Top),
                (-14, -12, HPos::Right, VPos::Bottom),
                (14, 30, HPos::Left, VPos::Top),
                (14, -30, HPos::Left, VPos::Bottom),
                (-14, 30, HPos::Right, VPos::Top),
                (-14, -30, HPos::Right, VPos::Bottom),
            ] {
                let r = rect(dx, dy, hp, vp);
                let inside = r[0] >= tl.0 && r[2] <= br.0 && r[1] >= tl.1 && r[3] <= br.1;
                let hits = obstacles
                    .iter()
                    .filter(|(ox, oy)| *ox >= r[0] && *ox <= r[2] && *oy >= r[1] && *oy <= r[3])
                    .count()
                    + 100
                        * placed
                            .iter()
                            .filter(|o| o[0] < r[2] && r[0] < o[2] && o[1] < r[3] && r[1] < o[3])
                            .count()
                    + if inside { 0 } else { 10_000 };
                if best.is_none_or(|(b, _)| hits < b) {
                    best = Some((hits, (dx, dy, hp, vp)));
                }
                if hits == 0 {
                    break;
                }
            }
            let (_, (dx, dy, hp, vp)) = best.expect("offsets");
            placed.push(rect(dx, dy, hp, vp));
            chart.draw_series(std::iter::once(
                // In the pose's colour, so that a name placed away from its marker still says whose.
                EmptyElement::at((*x, *y)) + Text::new(label.clone(), (dx, dy), text(14, hp, vp).color(color)),
            ))?;
        }
        let style = TextStyle::from((FONT, 15).into_font());
        let mut y = 30;
        legend.draw(&Text::new("Legs: lamp pose, rail [m]", (10, y), style.clone()))?;
        for l in &p.legs {
            y += 24;
            legend.draw(&Text::new(
                format!(
                    "{:<8} {:<18} {:.2} {}",
                    l.leg,
                    l.lamp_name,
                    l.rail,
                    if l.feasible { "" } else { "UNMAPPABLE" }
                ),
                (10, y),
                style.clone(),
            ))?;
        }
        y += 36;
        for line in [
            "Pose names azA-dD-hH: azimuth A deg about",
            "the robots' midpoint (from +x towards +y),",
            "horizontal distance D m from it, height H m",
            "(named stands keep the facility's names).",
            "Arrows: the lamp axis towards the scene,",
            "horizontal part (length 0.6 m x its share).",
            "Poses at one x, y drawn apart, outwards.",
        ] {
            legend.draw(&Text::new(line, (10, y), style.clone()))?;
            y += 22;
        }
        // The key: robots, candidates, then every pose used with its legs (wrapped).
        y += 20;
        let key_style = TextStyle::from((FONT, 14).into_font());
        for (color, r, t) in key_rows {
            legend.draw(&Circle::new((18, y + 8), r, color.filled()))?;
            let lines = wrap_words(t, KEY_WRAP);
            for (i, line) in lines.iter().enumerate() {
                if i > 0 {
                    y += 19;
                }
                legend.draw(&Text::new(line.clone(), (32, y), key_style.clone()))?;
            }
            y += 22;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(score: &[Vec<Option<f64>>]) -> Objective {
        let (l, c) = (score.len(), score[0].len());
        let mut best: Option<Objective> = None;
        for code in 0..c.pow(l as u32) {
            let mut a = Vec::with_capacity(l);
            let mut k = code;
            for _ in 0..l {
                a.push(k % c);
                k /= c;
            }
            let mut o = Objective {
                unmappable: 0,
                moves: 0,
                cost: 0.0,
            };
            for (i, &j) in a.iter().enumerate() {
                match score[i][j] {
                    Some(v) => o.cost += v,
                    None => o.unmappable += 1,
                }
                if i > 0 && a[i - 1] != j {
                    o.moves += 1;
                }
            }
            if best.as_ref().is_none_or(|b| o.less(b)) {
                best = Some(o);
            }
        }
        best.expect("assignments")
    }

    #[test]
    fn dynamic_programme_equals_brute_force_on_4_legs_and_3_candidates() {
        let mut rng = crate::rng::XorShift64::new(2026);
        for _ in 0..500 {
            let score: Vec<Vec<Option<f64>>> = (0..4)
                .map(|_| {
                    (0..3)
                        .map(|_| (rng.uniform(0.0, 1.0) < 0.6).then(|| (rng.uniform(1.0, 3.0) * 8.0).round() / 8.0))
                        .collect()
                })
                .collect();
            let (a, o) = assign(&score);
            let b = brute(&score);
            assert_eq!(o.key(), b.key(), "{score:?}: dp {a:?}");
            // The assignment achieves its objective.
            let mut check = Objective {
                unmappable: 0,
                moves: 0,
                cost: 0.0,
            };
            for (i, &j) in a.iter().enumerate() {
                match score[i][j] {
                    Some(v) => check.cost += v,
                    None => check.unmappable += 1,
                }
                check.moves += (i > 0 && a[i - 1] != j) as usize;
            }
            assert_eq!(check.key(), o.key());
        }
    }

    #[test]
    fn one_candidate_never_moves() {
        let (a, o) = assign(&[vec![Some(1.0)], vec![None], vec![Some(2.0)]]);
        assert_eq!(a, vec![0, 0, 0]);
        assert_eq!((o.unmappable, o.moves, o.cost), (1, 0, 3.0));
    }
}
