//! The setup search (docs/method.md §12, `raffaello plan`): the lamp pose and robot 1's rail
//! position chosen per leg for a whole mission. Positions in metres in the facility frame F;
//! x = (x1 [rad], x2 [rad per facility second], x3 [-]); cost: mean mu1 [-].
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

use super::{LegPlan, Plan, PlanError, PlanTiming};
use crate::constraints::Evaluator;
use crate::explore::{downsample_indices, Engine, ExploreError, Grid};
use crate::facility::{Facility, LampPose};
use crate::leg::LegModel;
use crate::mapping::LegData;
use crate::mission::legs::Leg;
use crate::mission::Mission;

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
    let inp = Inputs {
        mission,
        fac,
        scale,
        set,
    };
    let mut sc = Scorer {
        engine,
        inp,
        rails: &rails,
        points: &points,
        tally: Tally::default(),
    };
    let mut lamps = lamps;
    let mut scores = sc.score_legs(legs, &lamps, progress)?;
    // Finer lamp poses around the least-violating ones of each leg no candidate maps.
    let lamps_coarse = lamps.len();
    let coarse_feasible: Vec<bool> = scores.iter().map(|row| row.iter().any(|s| s.feasible)).collect();
    let savable = inp.savable(legs, &scores);
    if set.lamp_refine > 0 && savable.iter().any(|&s| s) {
        let tr = std::time::Instant::now();
        sc.refine_lamps(legs, &savable, &mut lamps, &mut scores)?;
        sc.tally.lamp_refinement = tr.elapsed().as_secs_f64();
    }
    let Tally {
        evaluations,
        setups,
        dropped_by_screening,
        ..
    } = sc.tally;
    timing.screening = sc.tally.screening;
    timing.verification = sc.tally.verification;
    timing.audit = sc.tally.audit;
    timing.lamp_refinement = sc.tally.lamp_refinement;
    // Curves for the legs the lines do not map: the least-violating setups, refined.
    let curve_least = match &set.curves {
        Some(spec) => {
            let tc = std::time::Instant::now();
            let least = sc.refine_with_curves(spec, legs, &savable, &lamps, &mut scores)?;
            timing.curves = tc.elapsed().as_secs_f64();
            least
        }
        None => vec![None; legs.len()],
    };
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
            let ch = LegChoice {
                leg,
                row,
                choice: c,
                refined_only: c >= lamps_coarse && !coarse_feasible[li],
                curve_least: curve_least[li].as_ref(),
            };
            inp.leg_plan(&lamps, &ch)
        })
        .collect();
    timing.total = t0.elapsed().as_secs_f64();
    let lamps_refined = lamps.len() - lamps_coarse;
    let backend = sc.engine.info().adapter;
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
        backend,
        setups,
        screening_evaluations: evaluations,
        dropped_by_screening: set.audit.then_some(dropped_by_screening),
        timing,
        facility_toml: fac.to_toml(),
    })
}

/// The fixed inputs of one planning run: the mission, the facility, the length scale
/// (facility m per mission m) and the settings.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    mission: &'a Mission,
    fac: &'a Facility,
    scale: f64,
    set: &'a PlanSettings,
}

/// Scores setups: the engine, the run's inputs, the rail candidates [m] and the screening
/// grid's points x, with the counts and wall times of every setup scored.
struct Scorer<'a> {
    engine: &'a mut Engine,
    inp: Inputs<'a>,
    rails: &'a [f64],
    points: &'a [[f64; 3]],
    tally: Tally,
}

/// One leg's scores and the assignment's choice among them.
struct LegChoice<'a> {
    leg: &'a Leg,
    /// The leg's score on every lamp candidate.
    row: &'a [SetupScore],
    /// The candidate the assignment chose (index into `row` and the plan's lamps).
    choice: usize,
    /// The choice is a refined lamp pose and no pose of the family's lattice maps the leg.
    refined_only: bool,
    /// The least violation the curves reached on the leg (`g_max`, its row), where tried.
    curve_least: Option<&'a (f64, String)>,
}

impl Inputs<'_> {
    /// Legs no candidate maps and a DOF could still save: no fixed row violated.
    fn savable(&self, legs: &[Leg], scores: &[Vec<SetupScore>]) -> Vec<bool> {
        legs.iter()
            .zip(scores)
            .map(|(leg, row)| {
                !row.iter().any(|s| s.feasible) && {
                    let d = LegData::new(leg.samples(self.mission), self.fac, leg.hemisphere);
                    !crate::diagnose::fixed_row_violated(&LegModel::new(self.fac, self.scale, leg.hemisphere), &d)
                }
            })
            .collect()
    }

    /// What the plan says about one leg: the chosen setup, and why it maps the leg that way
    /// (or why nothing maps it, with the diagnosis).
    fn leg_plan(&self, lamps: &[LampPose], ch: &LegChoice) -> LegPlan {
        let (leg, c) = (ch.leg, ch.choice);
        let s = &ch.row[c];
        let (reason, diagnosis) = if s.feasible {
            (feasible_reason(ch), None)
        } else {
            let (reason, dg) = self.unmappable_reason(lamps, ch);
            (reason, Some(dg))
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
    }

    /// Why no lamp pose and rail position maps a leg: the least-violating candidate says why,
    /// and [`crate::diagnose`] names the binding row.
    fn unmappable_reason(&self, lamps: &[LampPose], ch: &LegChoice) -> (String, crate::diagnose::Diagnosis) {
        let (leg, row, c) = (ch.leg, ch.row, ch.choice);
        let set = self.set;
        let (lc, least) = row
            .iter()
            .enumerate()
            .min_by(|a, b| (-a.1.margin).total_cmp(&(-b.1.margin)))
            .expect("candidates");
        let d = LegData::new(leg.samples(self.mission), self.fac, leg.hemisphere);
        let mut dg = crate::diagnose::diagnose(
            &LegModel::new(self.fac, self.scale, leg.hemisphere),
            &d,
            &least.worst,
            -least.margin,
        );
        if let (Some(spec), Some((v, row))) = (&set.curves, ch.curve_least) {
            dg.with_curves(spec, set.curve_candidates, *v, row);
        }
        let shown = if lc == c {
            String::new()
        } else {
            " (this row's setup is the assignment's: it moves no lamp for a leg nothing maps)".to_string()
        };
        let reason = format!(
            "no lamp pose and rail position has a cell feasible on every sample; least violation {} on {} with the rail at {:.2} m{shown}",
            crate::constraints::g_max_text(-least.margin, &least.worst), lamps[lc].name, least.rail
        );
        (reason, dg)
    }
}

/// How a mapped leg is mapped, where it is not by the lines on a screened cell of a coarse pose
/// (empty then).
fn feasible_reason(ch: &LegChoice) -> String {
    let s = &ch.row[ch.choice];
    let refined = if ch.refined_only {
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
    [refined, how]
        .iter()
        .filter(|t| !t.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join("; ")
}

impl Scorer<'_> {
    /// Every leg on every lamp pose, in mission order; `progress(done, total)` per leg.
    fn score_legs(
        &mut self,
        legs: &[Leg],
        lamps: &[LampPose],
        progress: &dyn Fn(usize, usize),
    ) -> Result<Vec<Vec<SetupScore>>, PlanError> {
        let mut scores: Vec<Vec<SetupScore>> = Vec::with_capacity(legs.len());
        for (li, leg) in legs.iter().enumerate() {
            let mut per_lamp = Vec::with_capacity(lamps.len());
            for lamp in lamps {
                per_lamp.push(self.score_lamp(leg, lamp)?);
            }
            scores.push(per_lamp);
            progress(li + 1, legs.len());
        }
        Ok(scores)
    }

    /// Lamp refinement ([`PlanSettings::lamp_refine`]) for the `savable` legs: the refined
    /// poses some leg keeps join `lamps`, and every leg is scored on each (a new column of
    /// `scores`), so the assignment stays exact over the enlarged set.
    fn refine_lamps(
        &mut self,
        legs: &[Leg],
        savable: &[bool],
        lamps: &mut Vec<LampPose>,
        scores: &mut [Vec<SetupScore>],
    ) -> Result<(), PlanError> {
        let mut added: Vec<LampPose> = Vec::new();
        let mut known: std::collections::HashMap<(usize, usize), SetupScore> = Default::default();
        for (li, leg) in legs.iter().enumerate() {
            if !savable[li] {
                continue;
            }
            for (i, sc) in self.refined_for_leg(leg, lamps, &scores[li], &mut added)? {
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
                    None => self.score_lamp(leg, &added[i])?,
                };
                scores[li].push(sc);
            }
            lamps.push(added[i].clone());
        }
        Ok(())
    }

    /// The refined poses around one leg's [`PlanSettings::lamp_refine`] least-violating
    /// candidates (scores `row`) that beat its best candidate, best first, at most
    /// `lamp_refine`, as (index into `added`, score). A pose new to `added` is appended: one
    /// entry per refined pose, shared by the legs that reach it.
    fn refined_for_leg(
        &mut self,
        leg: &Leg,
        lamps: &[LampPose],
        row: &[SetupScore],
        added: &mut Vec<LampPose>,
    ) -> Result<Vec<(usize, SetupScore)>, PlanError> {
        let set = self.inp.set;
        let mut order: Vec<usize> = (0..lamps.len()).collect();
        order.sort_by(|&a, &b| rank(&row[a], &row[b]));
        let mut found: Vec<(usize, SetupScore)> = Vec::new();
        for &c in order.iter().take(set.lamp_refine) {
            for l in self.inp.fac.lamp_refinements(&lamps[c], LAMP_REFINE_DIV) {
                let same = |o: &LampPose| o.position == l.position && o.axis == l.axis;
                if lamps.iter().any(same) {
                    continue;
                }
                // One entry per refined pose, shared by the legs that reach it.
                let i = added.iter().position(same).unwrap_or(added.len());
                if found.iter().any(|(j, _)| *j == i) {
                    continue;
                }
                let sc = self.score_lamp(leg, &l)?;
                if i == added.len() {
                    added.push(l);
                }
                found.push((i, sc));
            }
        }
        // Keep the refined poses that beat the leg's best candidate, best first.
        let best = &row[order[0]];
        found.retain(|(_, s)| better(s, best));
        found.sort_by(|a, b| rank(&a.1, &b.1));
        found.truncate(set.lamp_refine);
        Ok(found)
    }

    /// Curves ([`PlanSettings::curves`]) for the `savable` legs the lines do not map: each
    /// one's [`PlanSettings::curve_candidates`] setups of largest margin are refined, and the
    /// first the curves map whole replaces its score. Returns each leg's least violation with
    /// curves (`g_max`, its row; `None`: not refined).
    fn refine_with_curves(
        &mut self,
        spec: &crate::curves::CurveSpec,
        legs: &[Leg],
        savable: &[bool],
        lamps: &[LampPose],
        scores: &mut [Vec<SetupScore>],
    ) -> Result<Vec<Option<(f64, String)>>, PlanError> {
        let Inputs {
            mission,
            fac,
            scale,
            set,
        } = self.inp;
        let mut curve_least: Vec<Option<(f64, String)>> = vec![None; legs.len()];
        for (li, leg) in legs.iter().enumerate() {
            if !savable[li] || scores[li].iter().any(|s| s.feasible) {
                continue;
            }
            let mut order: Vec<usize> = (0..lamps.len()).collect();
            order.sort_by(|&a, &b| scores[li][b].margin.total_cmp(&scores[li][a].margin));
            for &c in order.iter().take(set.curve_candidates.max(1)) {
                let s = &scores[li][c];
                let f = fac.with_setup(&lamps[c], s.rail);
                let model = LegModel::new(&f, scale, leg.hemisphere);
                let (ev, d) = (model.evaluator(), model.data(leg.samples(mission)));
                let rset = crate::refine::RefineSettings {
                    curves: Some(*spec),
                    ..Default::default()
                };
                let lines = crate::refine::refine_leg(self.engine, ev, &d, &rset)?;
                let r = crate::refine::with_curves_if_better(ev, &d, lines, &rset);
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
        Ok(curve_least)
    }

    /// Score one (leg, lamp pose) over every rail candidate: screening, verification, the best
    /// rail.
    fn score_lamp(&mut self, leg: &Leg, lamp: &LampPose) -> Result<SetupScore, ExploreError> {
        let Inputs {
            mission,
            fac,
            scale,
            set,
        } = self.inp;
        let (engine, rails, points, tally) = (&mut *self.engine, self.rails, self.points, &mut self.tally);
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
            let model = LegModel::new(&f, scale, hem);
            let ev = model.evaluator();
            let ts = std::time::Instant::now();
            // Verification takes the feasible cells by cost, then the least violations.
            let screened = engine.best_cells(ev, &d, points, &idx, set.verify_cells)?;
            let cells = &screened.verdicts;
            tally.evaluations += (points.len() * idx.len()) as u64;
            tally.screening += ts.elapsed().as_secs_f64();
            let tv = std::time::Instant::now();
            let fraction = cells.iter().filter(|c| c.feasible()).count() as f64 / cells.len().max(1) as f64;
            let s = verify(ev, &d, points, &screened.picks, rail, fraction)?;
            tally.verification += tv.elapsed().as_secs_f64();
            if set.audit && fraction == 0.0 {
                let ta = std::time::Instant::now();
                let all: Vec<usize> = (0..d.len()).collect();
                let full = engine.classify(ev, &d, points, &all)?;
                tally.dropped_by_screening += full.iter().any(|c| c.feasible()) as usize;
                tally.audit += ta.elapsed().as_secs_f64();
            }
            if best.as_ref().is_none_or(|b| better(&s, b)) {
                best = Some(s);
            }
        }
        Ok(best.expect("at least one rail position"))
    }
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
        worst: crate::constraints::all_names(ev.facility().roles)[v.worst_row].clone(),
        curves: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The objective of assignment `a` (candidate per leg), counted directly.
    fn objective_of(score: &[Vec<Option<f64>>], a: &[usize]) -> Objective {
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
            o.moves += (i > 0 && a[i - 1] != j) as usize;
        }
        o
    }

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
            let o = objective_of(score, &a);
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
            assert_eq!(objective_of(&score, &a).key(), o.key());
        }
    }

    #[test]
    fn one_candidate_never_moves() {
        let (a, o) = assign(&[vec![Some(1.0)], vec![None], vec![Some(2.0)]]);
        assert_eq!(a, vec![0, 0, 0]);
        assert_eq!((o.unmappable, o.moves, o.cost), (1, 0, 3.0));
    }
}
