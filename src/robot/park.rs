//! The park scan: the pose both robots start and end every run at, chosen once per map.
//!
//! A park holds where both robots at rest there (joint speeds zero) keep every row that
//! applies outside the mapped span (all but the no-shadow row) at every piece's setup (lamp
//! pose, mockup scale and hemisphere) with robot 1's rail at every 0.1 m of its travel
//! `[0, rail.travel]` [m] ([`crate::robot::verdict::rows_on_rail`]). The facility's
//! `[motion] park_r1, park_r2` [rad] where it holds; else a scan of joints L, U and B of one arm
//! (steps of 0.1 rad within 1 rad of it, nearest first in the largest joint change) for poses
//! that keep [`PARK_MARGIN`] inside every row, of which the one from which the most pieces'
//! straight approach and return pass the verdict ([`choose_park`]). Deterministic: the scan's
//! order is fixed.

use crate::constraints::{names, Group, GROUP_RANGES};
use crate::kinematics::Joints;
use crate::leg::LegModel;
use crate::products::MappedPiece;
use crate::robot::poly::{rest_move, AxisLimits, Segment, AXES};
use crate::robot::run::{blends_holding, park_axes};
use crate::robot::verdict::{at_rest_along_rail, first_violation};

/// How far inside every row a park pose chosen by [`choose_park`] keeps both robots (the
/// default park's own margin in the default facility: the unit test below) [m or rad].
pub const PARK_MARGIN: f64 = 0.05;

/// Step of the park scan over joints L, U and B [rad], its half-width about the configured park
/// [rad], and how many poses that keep the margin (nearest first) have their runs' approach and
/// return checked.
const PARK_SCAN_STEP: f64 = 0.1;
const PARK_SCAN_HALF: f64 = 1.0;
const PARK_SHORTLIST: usize = 48;

/// The park pose an export uses, with its verdict over every piece's setup (lamp pose, mockup
/// scale and hemisphere) and the whole rail travel.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ParkChoice {
    /// Lab robot 1's and lab robot 2's park (the `[motion]` keys' numbering).
    pub park_r1: Joints,
    pub park_r2: Joints,
    /// The worst row at park over the setups and the travel (<= 0: it holds; > 0: the runs
    /// from it are refused).
    pub worst_row: String,
    pub worst_value: f64,
    /// Set where the built-in default park (`[motion]` not set in the facility file) violates
    /// a row for these setups and a scanned park replaced it: the default's row and value.
    pub replaced: Option<String>,
    /// Where the facility file's own park violates a row: a scanned park that holds, which the
    /// export does not use (the lab's park is never replaced) but suggests (lab order: robot 1,
    /// robot 2).
    pub suggested: Option<[Joints; 2]>,
    /// For a scanned park (used or suggested): of how many pieces the approach from it and the
    /// return to it hold (pieces, of which held), the count the choice maximised.
    pub approaches_hold: Option<[usize; 2]>,
    /// Whether the configured park is the built-in one of the facility's arm (`[motion]` not
    /// set in the facility file), which a scanned park may replace; `false`: the file's own.
    /// For the messages only (not written).
    #[serde(skip)]
    pub built_in: bool,
}

/// The worst row (name index, value) of both robots at rest at `q` over `models` and the rail at
/// every 0.1 m of its travel (both ends included). The no-shadow row is about a frame and does
/// not apply at park.
fn park_worst(models: &[LegModel], q: &[Joints; 2]) -> (usize, f64) {
    let end = GROUP_RANGES[Group::NoShadow.index()].0;
    let mut worst = (0, f64::NEG_INFINITY);
    for model in models {
        at_rest_along_rail(model.evaluator(), q, 0.0, model.rail_travel(), 0.1, |_, g| {
            for (i, v) in g[..end].iter().enumerate() {
                let v = crate::constraints::sanitize(*v);
                if v > worst.1 {
                    worst = (i, v);
                }
            }
        });
    }
    worst
}

/// How many of `pieces` (each with its evaluator) have a straight approach from park `q` and a
/// straight return to it that pass the verdict (a piece whose blends cannot be planned counts
/// as failing; the path search is not run here: the scan prefers parks that need none).
fn approaches_holding(pieces: &[PieceEnds<'_>], q: &[Joints; 2]) -> usize {
    pieces
        .iter()
        .filter(|(p, model, ends)| {
            let m = &p.facility.motion;
            let lim = AxisLimits::of(m, &p.facility.arm_preset().spec);
            let park = park_axes(*q, p.rail);
            ends.is_some_and(|(start, end)| {
                [(park, start), (end, park)].iter().all(|(x, y)| {
                    let seg = Segment {
                        t0_ns: 0,
                        polys: rest_move(x, y, m, &lim),
                    };
                    first_violation(model.evaluator(), &[seg], m.check_step_s).is_none()
                })
            })
        })
        .count()
}

/// A piece of the park scan: its model and where its run's blends start and end
/// ([`blends_holding`]; `None` where they cannot be planned). Independent of the park, so
/// computed once per piece.
type PieceEnds<'a> = (&'a MappedPiece, LegModel, Option<([f64; AXES], [f64; AXES])>);

/// The park pose for the pieces of a map (the export passes all of them, exported or not, so
/// that every export of one map parks alike): the facility's (`[motion] park_r1, park_r2` of the
/// first piece) where it holds at every piece's setup over the whole rail travel. Where it does
/// not, [`scan_park`] looks for one that does; the scanned pose replaces the built-in default
/// park of the facility's arm (an assumption, [`crate::facility::cells::built_in_park`]: the
/// GP12's [`crate::facility::motion::PARK`], the KUKA cell's own), so that a large
/// mockup (Bennu at 1/669) is not parked in the floor, and is only suggested for a park the
/// facility file sets (the lab's own; its runs are refused, as the verdict says). `None` only
/// without pieces.
pub fn choose_park(pieces: &[MappedPiece]) -> Option<ParkChoice> {
    let first = pieces.first()?;
    let m = &first.facility.motion;
    // One evaluator per distinct setup; the rail is scanned over its travel, so the pieces'
    // own rail positions do not tell setups apart.
    let mut seen: Vec<(crate::facility::Facility, f64, crate::roles::Hemisphere)> = Vec::new();
    for p in pieces {
        let mut f = p.facility.clone();
        f.rail.position = 0.0;
        let key = (f, p.scale, p.hemisphere);
        if !seen.contains(&key) {
            seen.push(key);
        }
    }
    let models: Vec<LegModel> = seen.iter().map(|(f, s, h)| LegModel::new(f, *s, *h)).collect();
    let roles = first.facility.roles;
    let n = names(roles);
    // In role order for the rows; the file's keys are by lab number.
    let configured = first.facility.parks();
    let (i, v) = park_worst(&models, &configured);
    let mut c = ParkChoice {
        park_r1: m.park_r1,
        park_r2: m.park_r2,
        worst_row: n[i].clone(),
        worst_value: v,
        replaced: None,
        suggested: None,
        approaches_hold: None,
        built_in: [m.park_r1, m.park_r2] == crate::facility::cells::built_in_park(first.facility.arm_preset().key),
    };
    if v <= 0.0 {
        return Some(c);
    }
    let Some((q, (j, w), held)) = scan_park(pieces, &models, configured) else {
        return Some(c);
    };
    c.approaches_hold = held;
    if c.built_in {
        c.replaced = Some(format!(
            "the built-in park of the arm ([motion] park_r1, park_r2 as the built-in cell has them) violates {} = {} for these setups",
            n[i],
            crate::constraints::value_text(v)
        ));
        [c.park_r1, c.park_r2] = roles.to_lab(q);
        c.worst_row = n[j].clone();
        c.worst_value = w;
    } else {
        c.suggested = Some(roles.to_lab(q));
    }
    Some(c)
}

/// [`choose_park`] over `pieces` (every piece of a map), and where the chosen park replaced
/// the default one, that park set in every piece's `[motion]`: what the robot export and the
/// replay page plan their runs from.
pub fn apply_park(pieces: &mut [MappedPiece]) -> Option<ParkChoice> {
    let park = choose_park(pieces);
    if let Some(c) = park.as_ref().filter(|c| c.replaced.is_some()) {
        for p in pieces.iter_mut() {
            p.facility.motion.park_r1 = c.park_r1;
            p.facility.motion.park_r2 = c.park_r2;
        }
    }
    park
}

/// A scanned park: both arms' joints, its worst row (name index, value) and, where the approach
/// and return were checked, (pieces, of which held).
type ScannedPark = ([Joints; 2], (usize, f64), Option<[usize; 2]>);

/// A park that holds where `configured` does not: a scan of joints L, U and B of one arm
/// (robot 2 first, then robot 1; `PARK_SCAN_STEP` apart within `PARK_SCAN_HALF` of the
/// configured values) takes the nearest `PARK_SHORTLIST` poses (in the largest joint change)
/// that keep [`PARK_MARGIN`] inside every row over `models`, and of those the one from which the
/// most pieces' approach and return pass the verdict (ties: the nearest; the count is returned
/// with it). Where no scanned pose keeps the margin, the one with the largest margin that holds
/// at all. The scan's order is fixed, so the choice is deterministic.
fn scan_park(pieces: &[MappedPiece], models: &[LegModel], configured: [Joints; 2]) -> Option<ScannedPark> {
    use rayon::prelude::*;
    let k = (PARK_SCAN_HALF / PARK_SCAN_STEP).round() as i32;
    let mut offsets: Vec<[i32; 3]> = Vec::new();
    for a in -k..=k {
        for b in -k..=k {
            for c in -k..=k {
                offsets.push([a, b, c]);
            }
        }
    }
    let ring_of = |o: &[i32; 3]| o.iter().map(|x| x.unsigned_abs()).max().unwrap_or(0);
    // Nearest first (the largest joint change, then the sum of changes).
    offsets.sort_by_key(|o| (ring_of(o), o.iter().map(|x| x.abs()).sum::<i32>()));
    let mut shortlist: Vec<([Joints; 2], (usize, f64))> = Vec::new();
    let mut best: Option<([Joints; 2], (usize, f64))> = None;
    'arms: for arm in [1usize, 0] {
        for ring in 1..=k.unsigned_abs() {
            let poses: Vec<[Joints; 2]> = offsets
                .iter()
                .filter(|o| ring_of(o) == ring)
                .map(|o| {
                    let mut q = configured;
                    for (j, d) in [1usize, 2, 4].into_iter().zip(o) {
                        // Rounded to 1e-6 rad, so that the pose prints as the scan's values.
                        q[arm][j] = ((q[arm][j] + *d as f64 * PARK_SCAN_STEP) * 1e6).round() / 1e6;
                    }
                    q
                })
                .collect();
            let worst: Vec<(usize, f64)> = poses.par_iter().map(|q| park_worst(models, q)).collect();
            for (q, w) in poses.into_iter().zip(worst) {
                if best.is_none_or(|(_, (_, b))| w.1 < b) {
                    best = Some((q, w));
                }
                if w.1 <= -PARK_MARGIN {
                    shortlist.push((q, w));
                }
            }
            if shortlist.len() >= PARK_SHORTLIST {
                break 'arms;
            }
        }
        if !shortlist.is_empty() {
            break;
        }
    }
    shortlist.truncate(PARK_SHORTLIST);
    if shortlist.is_empty() {
        return best.filter(|(_, (_, w))| *w <= 0.0).map(|(q, w)| (q, w, None));
    }
    let runs: Vec<PieceEnds<'_>> = pieces
        .par_iter()
        .map(|p| {
            let model = p.model();
            let ends = blends_holding(model.evaluator(), p).ok().map(|b| (b.start, b.end));
            (p, model, ends)
        })
        .collect();
    let held: Vec<usize> = shortlist
        .par_iter()
        .map(|(q, _)| approaches_holding(&runs, q))
        .collect();
    // The most pieces held; the first (nearest) among equals.
    let (j, h) = held
        .iter()
        .enumerate()
        .fold((0, 0), |acc, (j, h)| if *h > acc.1 { (j, *h) } else { acc });
    let (q, w) = shortlist[j];
    Some((q, w, Some([pieces.len(), h])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::Evaluator;
    use crate::robot::verdict::rows_at;

    #[test]
    fn default_park_passes_the_verdict_in_the_default_facility() {
        use crate::facility::Facility;
        use crate::roles::Hemisphere;
        let base = Facility::default();
        let m = &base.motion;
        for rail in [0.0, 1.0, 2.0] {
            for scale in [0.0005, 1.0 / 669.0] {
                for h in [Hemisphere::North, Hemisphere::South] {
                    let mut f = base.clone();
                    f.rail.position = rail;
                    let ev = Evaluator::new(&f, scale, h);
                    let (g, _) = rows_at(&ev, &[m.park_r1, m.park_r2], &[[0.0; 6]; 2], None);
                    let end = GROUP_RANGES[Group::NoShadow.index()].0;
                    let (i, w) =
                        g[..end]
                            .iter()
                            .enumerate()
                            .fold((0, f64::NEG_INFINITY), |a, (i, v)| if *v > a.1 { (i, *v) } else { a });
                    assert!(
                        w < -0.05,
                        "rail {rail}, scale {scale}, {h:?}: {} = {w}",
                        names(f.roles)[i]
                    );
                }
            }
        }
        // A park of both arms reaching for each other is caught (robot-robot rows).
        let ev = Evaluator::new(&base, 0.0005, Hemisphere::North);
        let (g, _) = rows_at(&ev, &[[0.0; 6]; 2], &[[0.0; 6]; 2], None);
        let (a, b) = GROUP_RANGES[Group::RobotRobot.index()];
        assert!(g[a..b].iter().any(|v| *v > 0.0));
    }
}
