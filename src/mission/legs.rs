//! Leg segmentation (thesis §2.2.1 "Preprocessing"): a mission is cut at manoeuvres (velocity
//! discontinuities) and at changes of the target hemisphere the camera is over.
//!
//! # Hemisphere
//!
//! The hemisphere of sample k is the sign of the z (pole) component of the camera position
//! expressed in the target frame, `z_k = (C_TN,k r_k)_z = (C_NT,k^T r_k)_z`: North when
//! `z_k >= 0`, South otherwise. A hemisphere change is declared at the first sample with the new
//! sign; with [`SegmentConfig::equator_band`] `b > 0` it is confirmed only once `|z| >= b` is
//! reached on the new side before the sign flips back (hysteresis against a trajectory that
//! skims the equator; an unconfirmed excursion at the end of the mission is not a change).
//!
//! # Manoeuvres
//!
//! Within a ballistic arc the velocity is a smooth function of time; an impulsive manoeuvre is
//! a jump between samples k-1 and k. For every k two one-sided predictions are formed with
//! Lagrange polynomials of degree [`SegmentConfig::fit_order`] through the sample times (so any,
//! also non-uniform, step works):
//!
//! - left: `P_L` through `v_{k-1-d} .. v_{k-1}` (only samples of the current arc), evaluated at
//!   `t_k`, residual `e_L = |v_k - P_L(t_k)|`;
//! - right: `P_R` through `v_k .. v_{k+d}`, evaluated at `t_{k-1}`, residual
//!   `e_R = |v_{k-1} - P_R(t_{k-1})|`.
//!
//! A jump is flagged at k when both residuals exceed the threshold
//!
//! `tau_k = max(dv_floor, accel_factor * a_k * h_k, noise_factor * median(e_L))`
//!
//! where `h_k = t_k - t_{k-1}`, `a_k` is the smaller of the one-sided finite-difference
//! accelerations `|v_{k-1} - v_{k-2}| / h` and `|v_{k+1} - v_k| / h` (a jump next to k spoils
//! at most one of them; the left one uses only the current arc). This term bounds the smooth
//! trend the polynomial might miss on a coarse grid and grows with the step, so a coarse
//! resampling does not raise false alarms. The median of all left residuals over the mission estimates the
//! noise / quantisation level of the input velocities. Requiring both sides keeps the sample
//! after a jump (whose left fit is contaminated) from being flagged too. The estimated jump is
//! the mean of the two one-sided estimates. A manoeuvre flagged at sample k starts a new arc at
//! k (sample k carries the post-manoeuvre velocity).
//!
//! Defaults (see [`SegmentConfig`]): `dv_floor = 1 mm/s`, `accel_factor = 3`,
//! `noise_factor = 20`, `fit_order = 2`. On the demo (Itokawa) the smooth quadratic
//! prediction residual is below 1e-10 / 1e-9 / 8e-9 m/s at 30 / 60 / 120 s sampling and
//! `3 a h` below 3e-4 m/s at 60 s, so the 1 mm/s floor governs; the injected manoeuvres are
//! 5–8 cm/s, a margin above 50. With real ephemerides the floor must exceed the velocity
//! quantisation of the file (an OEM written in km/s with 6 decimals carries 1 mm/s steps); the
//! noise term raises the threshold automatically when the input is noisy.
//!
//! # Gaps in the input
//!
//! A reader that finds a hole in its data (a gap between CCSDS segments, or a step inside one
//! segment longer than the gap factor times its median step) records a [`DataCut`] at the first
//! sample after it. The mission is split into pieces at those cuts before anything else, and
//! manoeuvres and hemisphere changes are detected inside each piece only (the prediction
//! polynomials and the noise median never reach across a hole). A leg before a cut ends with
//! [`LegEnd::SegmentGap`] or [`LegEnd::DataGap`] and the next leg starts a new arc, as after a
//! manoeuvre.
//!
//! # Numbering
//!
//! Arcs are numbered from 1 and advance at each manoeuvre and at each gap; inside an arc parts
//! are numbered from 1 and advance at each hemisphere change; the leg id is `"ARC.PART"`. When
//! a manoeuvre and a hemisphere change fall on the same sample it counts as a manoeuvre (new
//! arc, part 1).

use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{DataCut, GapKind, Mission, Sample};

pub use crate::roles::Hemisphere;

/// What ended a leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LegEnd {
    Manoeuvre,
    HemisphereChange,
    EndOfMission,
    /// A gap between two segments of the input (CCSDS).
    SegmentGap,
    /// A hole inside one segment of the input (a step longer than the gap factor times the
    /// segment's median step).
    DataGap,
}

impl std::fmt::Display for LegEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LegEnd::Manoeuvre => "manoeuvre",
            LegEnd::HemisphereChange => "hemisphere-change",
            LegEnd::EndOfMission => "end-of-mission",
            LegEnd::SegmentGap => "segment-gap",
            LegEnd::DataGap => "data-gap",
        })
    }
}

/// Segmentation settings (module doc for the math).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentConfig {
    /// Smallest velocity jump reported as a manoeuvre [m/s]. Default 1e-3 (1 mm/s).
    pub dv_floor: f64,
    /// Multiple of `local acceleration * step` a jump must exceed [-]. Default 3.
    pub accel_factor: f64,
    /// Multiple of the median smooth-prediction residual a jump must exceed [-]. Default 20.
    pub noise_factor: f64,
    /// Degree of the one-sided prediction polynomials (0..=3). Default 2.
    pub fit_order: usize,
    /// Hysteresis band on the target-frame pole coordinate for hemisphere changes [m].
    /// Default 0 (every sign change counts).
    pub equator_band: f64,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        Self {
            dv_floor: 1e-3,
            accel_factor: 3.0,
            noise_factor: 20.0,
            fit_order: 2,
            equator_band: 0.0,
        }
    }
}

/// A leg: samples `start..end` (end exclusive) of one arc part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Leg {
    /// `"ARC.PART"`, e.g. `"2.1"`.
    pub id: String,
    pub arc: usize,
    pub part: usize,
    pub start: usize,
    pub end: usize,
    pub hemisphere: Hemisphere,
    pub ended_by: LegEnd,
    /// Why the leg cannot be mapped (fewer than [`MIN_LEG_SAMPLES`] samples); `None` when it can.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unmappable: Option<String>,
}

/// Fewest samples of a mappable leg: the finite differences of the mapping (velocities,
/// angular velocities, joint speeds) need three. Shorter legs — a manoeuvre on the last or
/// next-to-last sample, two manoeuvres on consecutive samples — are kept as data with
/// [`Leg::unmappable`] set and are never mapped or explored.
pub const MIN_LEG_SAMPLES: usize = 3;

/// The reason a leg of `n` samples cannot be mapped, if any.
pub fn unmappable_reason(n: usize) -> Option<String> {
    (n < MIN_LEG_SAMPLES).then(|| {
        format!(
            "{n} sample{}: the mapping's finite differences need at least {MIN_LEG_SAMPLES}",
            if n == 1 { "" } else { "s" }
        )
    })
}

impl Leg {
    /// True when the leg has enough samples to be mapped.
    pub fn mappable(&self) -> bool {
        self.unmappable.is_none()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// True when the leg has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The leg's samples (empty if the indices do not fit `m`).
    pub fn samples<'a>(&self, m: &'a Mission) -> &'a [Sample] {
        m.samples.get(self.start..self.end).unwrap_or(&[])
    }
}

/// The leg with this id.
pub fn find_leg<'a>(legs: &'a [Leg], id: &str) -> Option<&'a Leg> {
    legs.iter().find(|l| l.id == id)
}

/// Target-frame pole coordinate `(C_TN r)_z` [m] of a sample.
pub fn pole_z(s: &Sample) -> f64 {
    s.q_nt.inverse_transform_vector(&s.r).z
}

/// A detected manoeuvre.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Manoeuvre {
    /// First sample of the new arc.
    pub index: usize,
    /// Estimated velocity jump [m/s] in N.
    pub dv: [f64; 3],
    /// Threshold it was compared with [m/s].
    pub threshold: f64,
}

/// Lagrange interpolation of vectors `ys` at times `ts`, evaluated at `t`.
fn lagrange(ts: &[f64], ys: &[Vector3<f64>], t: f64) -> Vector3<f64> {
    let mut out = Vector3::zeros();
    for (i, (ti, yi)) in ts.iter().zip(ys).enumerate() {
        let mut w = 1.0;
        for (j, tj) in ts.iter().enumerate() {
            if i != j {
                w *= (t - tj) / (ti - tj);
            }
        }
        out += yi * w;
    }
    out
}

fn left_residual(m: &Mission, k: usize, lo: usize, d: usize) -> Option<Vector3<f64>> {
    let s = &m.samples;
    if k == 0 || k <= lo {
        return None;
    }
    let first = (k - 1).saturating_sub(d).max(lo);
    let ts: Vec<f64> = s[first..k].iter().map(|x| x.t).collect();
    let vs: Vec<Vector3<f64>> = s[first..k].iter().map(|x| x.v).collect();
    Some(s[k].v - lagrange(&ts, &vs, s[k].t))
}

fn right_residual(m: &Mission, k: usize, d: usize) -> Option<Vector3<f64>> {
    let s = &m.samples;
    if k == 0 || k >= s.len() {
        return None;
    }
    let last = (k + d + 1).min(s.len());
    let ts: Vec<f64> = s[k..last].iter().map(|x| x.t).collect();
    let vs: Vec<Vector3<f64>> = s[k..last].iter().map(|x| x.v).collect();
    Some(lagrange(&ts, &vs, s[k - 1].t) - s[k - 1].v)
}

/// Detect manoeuvres (module doc). Returned in increasing sample order.
pub fn detect_manoeuvres(m: &Mission, cfg: &SegmentConfig) -> Vec<Manoeuvre> {
    let s = &m.samples;
    let n = s.len();
    if n < 2 {
        return Vec::new();
    }
    let d = cfg.fit_order.min(3);
    // Noise level: median of the unrestricted left residuals.
    let mut res: Vec<f64> = (1..n)
        .filter_map(|k| left_residual(m, k, 0, d).map(|e| e.norm()))
        .filter(|e| e.is_finite())
        .collect();
    res.sort_by(f64::total_cmp);
    let median = if res.is_empty() { 0.0 } else { res[res.len() / 2] };
    let noise = cfg.noise_factor * median;

    let acc = |a: usize, b: usize| -> f64 {
        let h = s[b].t - s[a].t;
        if h > 0.0 {
            (s[b].v - s[a].v).norm() / h
        } else {
            0.0
        }
    };
    let mut out = Vec::new();
    let mut arc_start = 0;
    for k in 1..n {
        let (Some(el), Some(er)) = (left_residual(m, k, arc_start, d), right_residual(m, k, d)) else {
            continue;
        };
        let h = s[k].t - s[k - 1].t;
        // Local smooth acceleration: the smaller one-sided estimate (a jump next to k spoils
        // at most one side).
        let left_a = (k >= 2 && k - 2 >= arc_start).then(|| acc(k - 2, k - 1));
        let right_a = (k + 1 < n).then(|| acc(k, k + 1));
        let a = match (left_a, right_a) {
            (Some(l), Some(r)) => l.min(r),
            (Some(x), None) | (None, Some(x)) => x,
            (None, None) => 0.0,
        };
        let tau = cfg.dv_floor.max(cfg.accel_factor * a * h).max(noise);
        if el.norm() > tau && er.norm() > tau {
            let dv = (el + er) * 0.5;
            out.push(Manoeuvre {
                index: k,
                dv: [dv.x, dv.y, dv.z],
                threshold: tau,
            });
            arc_start = k;
        }
    }
    out
}

/// Indices of the first sample of each confirmed hemisphere change (module doc).
pub fn hemisphere_changes(m: &Mission, cfg: &SegmentConfig) -> Vec<usize> {
    let mut out = Vec::new();
    let Some(first) = m.samples.first() else {
        return out;
    };
    let band = cfg.equator_band.max(0.0);
    let mut current = Hemisphere::of_z(pole_z(first));
    let mut candidate: Option<usize> = None;
    for (k, s) in m.samples.iter().enumerate().skip(1) {
        let z = pole_z(s);
        let h = Hemisphere::of_z(z);
        if h == current {
            candidate = None;
            continue;
        }
        let c = *candidate.get_or_insert(k);
        if z.abs() >= band {
            out.push(c);
            current = h;
            candidate = None;
        }
    }
    out
}

/// Split a mission into legs (module doc).
pub fn segment(m: &Mission, cfg: &SegmentConfig) -> Vec<Leg> {
    let n = m.samples.len();
    if n == 0 {
        return Vec::new();
    }
    // Pieces between the data cuts (module doc: nothing is detected across a gap).
    let mut bounds: Vec<(usize, LegEnd)> = m
        .cuts
        .iter()
        .filter(|c| c.index > 0 && c.index < n)
        .map(|c: &DataCut| {
            let by = match c.kind {
                GapKind::Segment => LegEnd::SegmentGap,
                GapKind::InSegment => LegEnd::DataGap,
            };
            (c.index, by)
        })
        .collect();
    bounds.sort_by_key(|b| b.0);
    bounds.dedup_by_key(|b| b.0);
    bounds.push((n, LegEnd::EndOfMission));
    let mut legs = Vec::new();
    let mut arc = 1;
    let mut lo = 0;
    for (hi, end_by) in bounds {
        if hi <= lo {
            continue;
        }
        let piece = Mission::new(m.name.clone(), m.samples[lo..hi].to_vec());
        let mut part_legs = segment_piece(&piece, cfg, arc, end_by);
        for l in &mut part_legs {
            l.start += lo;
            l.end += lo;
        }
        arc = part_legs.last().map_or(arc, |l| l.arc) + 1;
        legs.extend(part_legs);
        lo = hi;
    }
    legs
}

/// Legs of one piece without gaps, arcs numbered from `first_arc`; the last leg ends with
/// `last_end`.
fn segment_piece(m: &Mission, cfg: &SegmentConfig, first_arc: usize, last_end: LegEnd) -> Vec<Leg> {
    let n = m.samples.len();
    let man: Vec<usize> = detect_manoeuvres(m, cfg).iter().map(|x| x.index).collect();
    let hem = hemisphere_changes(m, cfg);
    // Cuts: (index, is_manoeuvre), manoeuvre wins on a tie.
    let mut cuts: Vec<(usize, LegEnd)> = man.iter().map(|&k| (k, LegEnd::Manoeuvre)).collect();
    for &k in &hem {
        if !man.contains(&k) {
            cuts.push((k, LegEnd::HemisphereChange));
        }
    }
    cuts.sort_by_key(|c| c.0);
    let mut legs = Vec::with_capacity(cuts.len() + 1);
    let (mut arc, mut part, mut start) = (first_arc, 1, 0);
    let mut push = |arc: usize, part: usize, start: usize, end: usize, by: LegEnd| {
        let z = pole_z(&m.samples[start]);
        legs.push(Leg {
            id: format!("{arc}.{part}"),
            arc,
            part,
            start,
            end,
            hemisphere: Hemisphere::of_z(z),
            ended_by: by,
            unmappable: unmappable_reason(end - start),
        });
    };
    for (k, by) in cuts {
        if k <= start || k >= n {
            continue;
        }
        push(arc, part, start, k, by);
        if by == LegEnd::Manoeuvre {
            arc += 1;
            part = 1;
        } else {
            part += 1;
        }
        start = k;
    }
    push(arc, part, start, n, last_end);
    legs
}

/// One line per leg: id, samples, start and end time [s], hemisphere, what ended it; with a
/// header line.
pub fn legs_table(legs: &[Leg], m: &Mission) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<8} {:>8} {:>12} {:>12} {:<10} ended_by",
        "leg", "samples", "t_start[s]", "t_end[s]", "hemisphere"
    );
    for l in legs {
        let s = l.samples(m);
        let (t0, t1) = match (s.first(), s.last()) {
            (Some(a), Some(b)) => (a.t, b.t),
            _ => (f64::NAN, f64::NAN),
        };
        let _ = writeln!(
            out,
            "{:<8} {:>8} {:>12.1} {:>12.1} {:<10} {}{}",
            l.id,
            l.len(),
            t0,
            t1,
            l.hemisphere.to_string(),
            l.ended_by,
            l.unmappable
                .as_ref()
                .map(|r| format!("  (unmappable: {r})"))
                .unwrap_or_default()
        );
    }
    out
}

#[derive(Serialize)]
struct LegJson<'a> {
    #[serde(flatten)]
    leg: &'a Leg,
    samples: usize,
    t_start: f64,
    t_end: f64,
}

#[derive(Serialize)]
struct LegsJson<'a> {
    mission: &'a str,
    samples: usize,
    /// The time scale the times count in, when known.
    #[serde(skip_serializing_if = "Option::is_none")]
    time_scale: Option<&'a str>,
    legs: Vec<LegJson<'a>>,
    /// Gaps in the input where the legs are cut.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    cuts: &'a [DataCut],
    /// What the reader noted about the input.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    notes: &'a [String],
}

/// Write `legs.json`: mission name, sample count, the time scale when known, and each leg with
/// its sample count and start and end time [s] (times of its first and last sample); then the
/// data cuts and the reader's notes, when there are any.
pub fn write_legs_json(path: &Path, m: &Mission, legs: &[Leg]) -> Result<(), crate::io::IoError> {
    let doc = LegsJson {
        mission: &m.name,
        samples: m.samples.len(),
        time_scale: m.time_scale.as_deref(),
        cuts: &m.cuts,
        notes: &m.notes,
        legs: legs
            .iter()
            .map(|l| {
                let s = l.samples(m);
                LegJson {
                    leg: l,
                    samples: l.len(),
                    t_start: s.first().map_or(0.0, |x| x.t),
                    t_end: s.last().map_or(0.0, |x| x.t),
                }
            })
            .collect(),
    };
    crate::io::write_json(path, &doc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// Straight line from z = -z0 upwards; velocity jump `dv` (along x) at sample `jump`.
    fn line(n: usize, z0: f64, jump: usize, dv: f64) -> Mission {
        let mut r = Vector3::new(1000.0, 0.0, -z0);
        let mut v = Vector3::new(0.0, 0.0, 1.0);
        let mut samples = Vec::new();
        for k in 0..n {
            if k == jump {
                v.x += dv;
            }
            samples.push(Sample {
                t: 60.0 * k as f64,
                r,
                v,
                q_nc: UnitQuaternion::identity(),
                q_nt: UnitQuaternion::identity(),
                sun: Vector3::x(),
            });
            r += v * 60.0;
        }
        Mission::new("line", samples)
    }

    #[test]
    fn short_legs_are_marked_unmappable() {
        // A manoeuvre on the last sample leaves a 1-sample leg; on the next-to-last, 2 samples.
        for (jump, n) in [(59, 1), (58, 2)] {
            let legs = segment(&line(60, 5000.0, jump, 0.05), &SegmentConfig::default());
            let last = legs.last().unwrap();
            assert_eq!(last.len(), n, "{legs:?}");
            assert!(!last.mappable());
            assert!(last.unmappable.as_ref().unwrap().contains("at least 3"));
            assert!(legs[..legs.len() - 1].iter().all(|l| l.mappable()));
            let table = legs_table(&legs, &line(60, 5000.0, jump, 0.05));
            assert!(table.contains("unmappable"), "{table}");
        }
    }

    #[test]
    fn data_cuts_start_new_arcs_and_nothing_is_detected_across() {
        // A velocity jump exactly at a gap is the gap, not also a manoeuvre; a hole cuts a leg
        // that nothing else would cut.
        let mut m = line(60, 5000.0, 20, 0.05);
        m.cuts.push(DataCut {
            index: 20,
            kind: GapKind::Segment,
            note: "gap".into(),
        });
        m.cuts.push(DataCut {
            index: 40,
            kind: GapKind::InSegment,
            note: "hole".into(),
        });
        let legs = segment(&m, &SegmentConfig::default());
        let got: Vec<(&str, usize, usize, LegEnd)> = legs
            .iter()
            .map(|l| (l.id.as_str(), l.start, l.end, l.ended_by))
            .collect();
        assert_eq!(
            got,
            vec![
                ("1.1", 0, 20, LegEnd::SegmentGap),
                ("2.1", 20, 40, LegEnd::DataGap),
                ("3.1", 40, 60, LegEnd::EndOfMission),
            ]
        );
        assert!(legs_table(&legs, &m).contains("segment-gap"));
        // Without the cuts the jump is a manoeuvre and the rest one arc.
        m.cuts.clear();
        let legs = segment(&m, &SegmentConfig::default());
        assert_eq!(legs.len(), 2);
        assert_eq!(legs[0].ended_by, LegEnd::Manoeuvre);
    }

    #[test]
    fn lagrange_is_exact_on_quadratics() {
        let ts = [0.0, 1.0, 3.0];
        let f = |t: f64| Vector3::new(t * t, 2.0 * t - 1.0, 5.0);
        let ys: Vec<_> = ts.iter().map(|&t| f(t)).collect();
        assert!((lagrange(&ts, &ys, 4.5) - f(4.5)).norm() < 1e-12);
    }

    #[test]
    fn manoeuvre_on_a_crossing_counts_as_manoeuvre() {
        // z passes from -1470 + 60 k: sample 25 is the first with z >= 0 (z = 30).
        let m = line(60, 1470.0, 25, 0.05);
        let legs = segment(&m, &SegmentConfig::default());
        assert_eq!(legs.len(), 2, "{legs:?}");
        assert_eq!(legs[0].ended_by, LegEnd::Manoeuvre);
        assert_eq!((legs[1].id.as_str(), legs[1].start), ("2.1", 25));
        assert_eq!(legs[0].hemisphere, Hemisphere::South);
        assert_eq!(legs[1].hemisphere, Hemisphere::North);
        // Without the jump it is a hemisphere change inside arc 1.
        let legs = segment(&line(60, 1470.0, usize::MAX, 0.0), &SegmentConfig::default());
        assert_eq!(legs[1].id, "1.2");
        assert_eq!(legs[0].ended_by, LegEnd::HemisphereChange);
    }

    #[test]
    fn manoeuvres_next_to_the_ends_and_each_other() {
        for jump in [1, 2, 58, 59] {
            let m = line(60, 5000.0, jump, 0.02);
            let det = detect_manoeuvres(&m, &SegmentConfig::default());
            assert_eq!(det.iter().map(|d| d.index).collect::<Vec<_>>(), vec![jump]);
        }
        let mut m = line(60, 5000.0, 30, 0.02);
        for s in m.samples.iter_mut().skip(31) {
            s.v.y += 0.03;
        }
        let det: Vec<usize> = detect_manoeuvres(&m, &SegmentConfig::default())
            .iter()
            .map(|d| d.index)
            .collect();
        assert_eq!(det, vec![30, 31]);
    }
}
