//! The records of a file's segments on one timeline: appending in order, coverage and lookup
//! across segments, the holes inside and between them, and interpolation at a sample's epoch
//! (positions and velocities by Hermite or as given, attitudes by slerp after each record's
//! spin). Epochs as in the parent module, angles in radians.

use super::*;

/// Append a record to a segment; epochs must increase strictly inside a segment. A record that
/// repeats the previous one exactly (same epoch, same numbers `raw`: an export artefact) is
/// dropped and noted in `dups`; the same epoch with other numbers is refused as a conflict.
pub(super) fn push_sorted<T>(
    records: &mut Vec<Record<T>>,
    rec: Record<T>,
    raw: Vec<f64>,
    dups: &mut Duplicates,
    path: &Path,
) -> Result<(), MissionError> {
    if let Some(last) = records.last() {
        if rec.epoch == last.epoch {
            if raw == dups.last_raw {
                dups.lines.push(rec.line);
                return Ok(());
            }
            return Err(err(
                path,
                rec.line,
                "EPOCH",
                format!(
                    "epoch {} repeats the previous record's (line {}) with other values: conflicting duplicate",
                    rec.epoch_text, last.line
                ),
            ));
        }
        if rec.epoch < last.epoch {
            return Err(err(
                path,
                rec.line,
                "EPOCH",
                format!(
                    "epoch {} is not after the previous record's {} (line {}) in the same segment: unsorted",
                    rec.epoch_text, last.epoch_text, last.line
                ),
            ));
        }
    }
    records.push(rec);
    dups.last_raw = raw;
    Ok(())
}

/// What a segment covers: its useable window within the span of its records.
pub(super) fn coverage<T>(meta: &SegmentMeta, recs: &[Record<T>]) -> Option<(Epoch, Epoch)> {
    let (w0, w1) = meta.window();
    let (r0, r1) = (recs.first()?.epoch, recs.last()?.epoch);
    let (lo, hi) = (w0.max(r0), w1.min(r1));
    (lo <= hi + tol()).then_some((lo, hi))
}

pub(super) fn covers(c: Option<(Epoch, Epoch)>, t: Epoch) -> bool {
    c.is_some_and(|(lo, hi)| t >= lo - tol() && t <= hi + tol())
}

/// The records that are sampled: inside their segment's coverage and not superseded by a
/// later segment (one that covers the epoch, its ends included), in time order.
pub(super) fn merged<'a, T: Clone + 'a>(
    segs: impl Iterator<Item = (&'a SegmentMeta, &'a [Record<T>])>,
) -> Vec<Record<T>> {
    let segs: Vec<_> = segs.collect();
    let covs: Vec<_> = segs.iter().map(|(m, r)| coverage(m, r)).collect();
    let mut out: Vec<Record<T>> = Vec::new();
    for (k, (_, recs)) in segs.iter().enumerate() {
        for r in recs.iter() {
            if covers(covs[k], r.epoch) && !covs[k + 1..].iter().any(|c| covers(*c, r.epoch)) {
                out.push(r.clone());
            }
        }
    }
    out.sort_by_key(|a| a.epoch);
    out
}

/// Where an epoch falls in a segmented file.
pub(super) enum Lookup {
    /// Segment index, bracketing record index and fraction.
    At(usize, usize, f64),
    /// Between two segments' coverage: descriptions of the one before and the one after.
    Gap(String, String),
    Outside,
}

pub(super) fn describe(meta: &SegmentMeta, c: (Epoch, Epoch)) -> String {
    let s = meta.time_system.scale();
    format!(
        "segment of line {} ({} .. {})",
        meta.meta_line,
        c.0.to_time_scale(s),
        c.1.to_time_scale(s)
    )
}

pub(super) fn locate<T>(segs: &[(&SegmentMeta, &[Record<T>])], t: Epoch) -> Lookup {
    let covs: Vec<_> = segs.iter().map(|(m, r)| coverage(m, r)).collect();
    for k in (0..segs.len()).rev() {
        if covers(covs[k], t) {
            let recs = segs[k].1;
            if recs.len() == 1 {
                return Lookup::At(k, 0, 0.0);
            }
            let j = recs.partition_point(|r| r.epoch <= t).clamp(1, recs.len() - 1) - 1;
            let span = seconds_between(recs[j + 1].epoch, recs[j].epoch);
            let u = (seconds_between(t, recs[j].epoch) / span).clamp(0.0, 1.0);
            return Lookup::At(k, j, u);
        }
    }
    let before = (0..segs.len())
        .filter_map(|k| covs[k].map(|c| (k, c)))
        .filter(|(_, c)| c.1 < t)
        .max_by(|a, b| a.1 .1.cmp(&b.1 .1));
    let after = (0..segs.len())
        .filter_map(|k| covs[k].map(|c| (k, c)))
        .filter(|(_, c)| c.0 > t)
        .min_by(|a, b| a.1 .0.cmp(&b.1 .0));
    match (before, after) {
        (Some((kb, cb)), Some((ka, ca))) => Lookup::Gap(describe(segs[kb].0, cb), describe(segs[ka].0, ca)),
        _ => Lookup::Outside,
    }
}

impl Aem {
    /// The sampled records as `C_N,body`, with N the frame named `n_frame` (module doc).
    pub fn c_n_body(&self, n_frame: &str) -> Result<Vec<(Epoch, UnitQuaternion<f64>)>, MissionError> {
        self.records
            .iter()
            .map(|r| c_n_body(&self.path, r, &frames::key(n_frame)).map(|q| (r.epoch, q)))
            .collect()
    }
}

pub(super) fn c_n_body(path: &Path, r: &Record<AemQuat>, n: &str) -> Result<UnitQuaternion<f64>, MissionError> {
    let a = &r.value;
    if a.src == n {
        Ok(a.q)
    } else if a.dst == n {
        Ok(a.q.inverse())
    } else {
        Err(err(
            path,
            a.frame_line,
            "REF_FRAME_A",
            format!(
                "neither REF_FRAME_A nor REF_FRAME_B ({} / {}) is the camera OEM frame {n}",
                a.src, a.dst
            ),
        ))
    }
}

/// Shortest-arc slerp from `a` (`u = 0`) to `b` (`u = 1`): the records themselves at the ends,
/// and a quaternion of unit norm to rounding (normalised, `|norm - 1| < 1e-15`) between.
pub fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, u: f64) -> UnitQuaternion<f64> {
    if u <= 0.0 {
        return *a;
    }
    if u >= 1.0 {
        return *b;
    }
    let qa = a.coords;
    let mut qb = b.coords;
    if qa.dot(&qb) < 0.0 {
        qb = -qb;
    }
    // Angle between the two 4-vectors, accurate also when they are close.
    let phi = 2.0 * (qa - qb).norm().atan2((qa + qb).norm());
    let (wa, wb) = if phi < 1e-6 {
        (1.0 - u, u)
    } else {
        let s = phi.sin();
        (((1.0 - u) * phi).sin() / s, (u * phi).sin() / s)
    };
    UnitQuaternion::new_normalize(Quaternion::from_vector(qa * wa + qb * wb))
}

pub(super) fn span_text<T>(recs: &[Record<T>]) -> String {
    match recs {
        [] => "(none: no record lies inside its segment's useable window)".into(),
        [one] => format!("{} .. {} (a single record)", one.epoch_text, one.epoch_text),
        [a, .., b] => format!("{} .. {}", a.epoch_text, b.epoch_text),
    }
}

/// Resample one segmented file at a camera record (error names the camera line and the file).
pub(super) fn sample_at<T>(
    cam: &Oem,
    rec: &Record<State>,
    other: &Path,
    segs: &[(&SegmentMeta, &[Record<T>])],
    merged: &[Record<T>],
) -> Result<(usize, usize, f64), MissionError> {
    match locate(segs, rec.epoch) {
        Lookup::At(k, j, u) => Ok((k, j, u)),
        Lookup::Gap(before, after) => Err(MissionError::Gap {
            path: cam.path.clone(),
            line: rec.line,
            epoch: rec.epoch_text.clone(),
            other: other.to_path_buf(),
            between: format!("between the {before} and the {after}"),
        }),
        Lookup::Outside => Err(MissionError::OutOfSpan {
            path: cam.path.clone(),
            line: rec.line,
            epoch: rec.epoch_text.clone(),
            other: other.to_path_buf(),
            span: format!(
                "{}{}",
                span_text(merged),
                segs.first()
                    .map_or(String::new(), |(m, _)| format!(" {}", m.time_system.name()))
            ),
        }),
    }
}

pub(super) fn aem_segs(a: &Aem) -> Vec<(&SegmentMeta, &[Record<AemQuat>])> {
    a.segments.iter().map(|s| (&s.meta, s.records.as_slice())).collect()
}

pub(super) fn oem_segs(o: &Oem) -> Vec<(&SegmentMeta, &[Record<State>])> {
    o.segments.iter().map(|s| (&s.meta, s.records.as_slice())).collect()
}

/// Frame and centre of every segment of `oem` must be `frame` / `center` (role for messages).
pub(super) fn same_frame(oem: &Oem, frame: &str, center: &str, role: &str) -> Result<(), MissionError> {
    for s in &oem.segments {
        if s.ref_frame != frame {
            return Err(err(
                &oem.path,
                s.ref_frame_line,
                "REF_FRAME",
                format!(
                    "{} differs from {role}'s {frame}: this reader does not convert between frames",
                    s.ref_frame
                ),
            ));
        }
        let c = s.meta.center_name.as_deref().unwrap_or("");
        if c != center {
            return Err(err(
                &oem.path,
                s.meta.meta_line,
                "CENTER_NAME",
                format!("{c} differs from {role}'s {center} (every position must be relative to the target)"),
            ));
        }
    }
    Ok(())
}

/// A stretch of a file with nothing to interpolate across (module doc, "Gaps"): from the
/// record at `a` to the record at `b`.
#[derive(Debug, Clone)]
pub(super) struct Hole {
    pub(super) kind: GapKind,
    pub(super) a: Epoch,
    pub(super) b: Epoch,
    pub(super) a_line: usize,
    pub(super) b_line: usize,
    /// `"from 2025-.. (line 30) to 2025-.. (line 31), 945 s"` and, inside a segment, the
    /// median step.
    pub(super) what: String,
    /// For a hole inside a segment: its step and the segment's median step [s].
    pub(super) step: Option<(f64, f64)>,
}

pub(super) fn hole_text<T>(a: &Record<T>, b: &Record<T>) -> String {
    format!(
        "from {} (line {}) to {} (line {}), {} s",
        a.epoch_text,
        a.line,
        b.epoch_text,
        b.line,
        seconds_in(b.epoch, a.epoch, a.epoch.time_scale)
    )
}

/// The holes of one segmented file, sorted and disjoint: gaps between the segments' coverage
/// (within the span of `merged`), and steps inside a segment longer than `factor` times its
/// median step (not where a later segment covers the step).
pub(super) fn holes<T>(segs: &[(&SegmentMeta, &[Record<T>])], merged: &[Record<T>], factor: f64) -> Vec<Hole> {
    let covs: Vec<_> = segs.iter().map(|(m, r)| coverage(m, r)).collect();
    let mut out = Vec::new();
    // Between segments: holes in the union of the coverages.
    let mut cs: Vec<(Epoch, Epoch)> = covs.iter().flatten().copied().collect();
    cs.sort_by_key(|c| c.0);
    let mut reach = cs.first().map(|c| c.1);
    for c in cs.iter().skip(1) {
        let end = reach.expect("set");
        if c.0 > end + tol() {
            let prev = merged.iter().rev().find(|r| r.epoch <= end + tol());
            let next = merged.iter().find(|r| r.epoch >= c.0 - tol());
            if let (Some(p), Some(n)) = (prev, next) {
                out.push(Hole {
                    kind: GapKind::Segment,
                    a: p.epoch,
                    b: n.epoch,
                    a_line: p.line,
                    b_line: n.line,
                    what: format!("gap between segments {}", hole_text(p, n)),
                    step: None,
                });
            }
        }
        reach = Some(end.max(c.1));
    }
    // Inside each segment.
    for (k, (_, recs)) in segs.iter().enumerate() {
        let Some(c) = covs[k] else { continue };
        let inside: Vec<&Record<T>> = recs.iter().filter(|r| covers(Some(c), r.epoch)).collect();
        if inside.len() < 3 {
            continue;
        }
        // In the file's own seconds (TDB seconds for a TDB file).
        let steps: Vec<f64> = inside
            .windows(2)
            .map(|w| seconds_in(w[1].epoch, w[0].epoch, w[0].epoch.time_scale))
            .collect();
        let mut sorted = steps.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[(sorted.len() - 1) / 2];
        for (j, &h) in steps.iter().enumerate() {
            if h > factor * median {
                let (a, b) = (inside[j], inside[j + 1]);
                let later = covs[k + 1..].iter().any(|c| covers(*c, a.epoch) && covers(*c, b.epoch));
                if !later {
                    out.push(Hole {
                        kind: GapKind::InSegment,
                        a: a.epoch,
                        b: b.epoch,
                        a_line: a.line,
                        b_line: b.line,
                        what: format!(
                            "hole inside a segment {}, {:.1} times its median step of {median} s",
                            hole_text(a, b),
                            h / median
                        ),
                        step: Some((h, median)),
                    });
                }
            }
        }
    }
    out.sort_by_key(|h| h.a);
    let mut merged_holes: Vec<Hole> = Vec::with_capacity(out.len());
    for h in out {
        match merged_holes.last_mut() {
            Some(last) if h.a < last.b => {
                if h.b > last.b {
                    last.b = h.b;
                    last.b_line = h.b_line;
                }
                if h.kind == GapKind::Segment {
                    last.kind = GapKind::Segment;
                }
            }
            _ => merged_holes.push(h),
        }
    }
    merged_holes
}

/// The hole of `hs` that `t` lies strictly inside, beyond the tolerance.
pub(super) fn hole_around(hs: &[Hole], t: Epoch) -> Option<&Hole> {
    let i = hs.partition_point(|h| h.a + tol() < t);
    i.checked_sub(1).map(|i| &hs[i]).filter(|h| t < h.b - tol())
}

/// The first hole of `hs` that lies within `[t0, t1]`.
pub(super) fn hole_within(hs: &[Hole], t0: Epoch, t1: Epoch) -> Option<&Hole> {
    let i = hs.partition_point(|h| h.a < t0 - tol());
    hs.get(i).filter(|h| h.b <= t1 + tol())
}

/// The attitude `C_N,body` of one AEM segment at `t`, between records `j` and `j + 1` at
/// fraction `u`: slerp between the records, each first carried to `t` by its spin motion
/// when it has one (module doc, "Spin states").
pub(super) fn attitude_at(
    recs: &[Record<AemQuat>],
    q: &[UnitQuaternion<f64>],
    j: usize,
    u: f64,
    t: Epoch,
) -> UnitQuaternion<f64> {
    let k = (j + 1).min(q.len() - 1);
    let carry = |i: usize| match &recs[i].value.spin {
        Some(s) => {
            let dt = seconds_in(t, recs[i].epoch, recs[i].epoch.time_scale);
            s.propagate(&q[i], dt)
        }
        None => q[i],
    };
    if u <= 0.0 || k == j {
        carry(j)
    } else if u >= 1.0 {
        carry(k)
    } else {
        slerp(&carry(j), &carry(k), u)
    }
}
