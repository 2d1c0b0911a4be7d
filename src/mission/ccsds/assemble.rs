//! The four parsed files combined into one [`Mission`]: the camera's epochs define the
//! samples, the other files are interpolated there; gaps are cut or refused by the gap rule;
//! warnings for an attitude that does not look at the target ([`fov_note`]).

use super::timeline::*;
use super::*;

/// Largest angle between the camera boresight and the direction to the target centre before
/// a sample counts as "target out of view" in [`fov_note`] (the default camera's field of
/// view is 30 deg across, so 15 deg from the axis, plus a margin).
pub const FOV_HALF_ANGLE_DEG: f64 = 20.0;

/// More than this many samples with the target out of view give a warning.
pub const FOV_SAMPLES: usize = 3;

/// A warning when the target centre is more than [`FOV_HALF_ANGLE_DEG`] from the camera
/// boresight (`+z` of C) on more than [`FOV_SAMPLES`] samples: the camera attitude does not
/// look at the target (a scalar-first quaternion written where scalar-last belongs, a
/// conjugated rotation, the wrong body frame).
pub fn fov_note(samples: &[Sample], camera_file: &Path) -> Option<String> {
    let lim = FOV_HALF_ANGLE_DEG.to_radians();
    let mut out = Vec::new();
    let mut worst = 0.0f64;
    for (k, s) in samples.iter().enumerate() {
        let d = s.q_nc.inverse_transform_vector(&(-s.r));
        let ang = d.z.atan2(d.xy().norm());
        let off = std::f64::consts::FRAC_PI_2 - ang;
        if off > lim {
            out.push(k);
            worst = worst.max(off);
        }
    }
    (out.len() > FOV_SAMPLES).then(|| {
        format!(
            "warning: {}: the target centre is more than {FOV_HALF_ANGLE_DEG} deg off the camera boresight on {} of {} \
             samples (first sample {}, worst {:.1} deg): check the camera AEM's quaternion order and direction \
             (QUATERNION_TYPE, ATTITUDE_DIR, REF_FRAME_A/B) and that its body frame is the camera frame",
            camera_file.display(),
            out.len(),
            samples.len(),
            out[0],
            worst.to_degrees()
        )
    })
}

/// Combine parsed files into a mission with the default gap rule ([`assemble_with`]).
pub fn assemble(name: &str, cam: &Oem, cam_att: &Aem, tgt_att: &Aem, sun: &Oem) -> Result<Mission, MissionError> {
    assemble_with(name, cam, cam_att, tgt_att, sun, &GapRule::default())
}

/// Combine parsed files into a mission (module doc); `name` becomes the mission name. The
/// phases: the notes on the inputs' provenance (duplicates, time systems, frames, centres), the
/// holes of every file (refused or cut by `rule`), the camera records kept, the cuts between
/// them, and the samples interpolated at the kept records.
pub fn assemble_with(
    name: &str,
    cam: &Oem,
    cam_att: &Aem,
    tgt_att: &Aem,
    sun: &Oem,
    rule: &GapRule,
) -> Result<Mission, MissionError> {
    let (Some(first), Some(last)) = (cam.records.first(), cam.records.last()) else {
        return Err(MissionError::TooFewSamples {
            path: cam.path.clone(),
            line: cam.segments.first().map_or(1, |s| s.meta.meta_line),
            field: "DATA".into(),
            count: 0,
        });
    };
    let src = Sources {
        cam,
        cam_att,
        tgt_att,
        sun,
    };
    let ts = cam.segments[0].meta.time_system;
    let mut notes = src.provenance_notes(first, ts)?;

    // Holes of every file (module doc, "Gaps").
    let (cs, sc, st, ss) = (oem_segs(cam), aem_segs(cam_att), aem_segs(tgt_att), oem_segs(sun));
    let files: [(&Path, Vec<Hole>); 4] = [
        (&cam.path, holes(&cs, &cam.records, rule.factor)),
        (&cam_att.path, holes(&sc, &cam_att.records, rule.factor)),
        (&tgt_att.path, holes(&st, &tgt_att.records, rule.factor)),
        (&sun.path, holes(&ss, &sun.records, rule.factor)),
    ];
    if rule.policy == GapPolicy::Refuse {
        refuse_holes(&files, rule, first.epoch, last.epoch)?;
    }
    let kept = kept_records(cam, &files, &mut notes);
    let cuts = cuts_between(&kept, &files, &mut notes);
    let segs = Segments {
        cam_att: &sc,
        tgt_att: &st,
        sun: &ss,
    };
    let samples = src.samples(&kept, &segs, first.epoch, ts.count_scale())?;
    check_count(
        samples.len(),
        &cam.path,
        kept.last().map_or(last.line, |r| r.line),
        "DATA",
    )?;
    notes.extend(fov_note(&samples, &cam_att.path));
    Ok(Mission {
        name: name.to_string(),
        samples,
        cuts,
        notes,
        time_scale: Some(ts.count_name().to_string()),
        body: None,
    })
}

/// The four parsed files of a mission.
struct Sources<'a> {
    cam: &'a Oem,
    cam_att: &'a Aem,
    tgt_att: &'a Aem,
    sun: &'a Oem,
}

/// The segments of the files interpolated at the camera's records.
struct Segments<'s, 'a> {
    cam_att: &'s [(&'a SegmentMeta, &'a [Record<AemQuat>])],
    tgt_att: &'s [(&'a SegmentMeta, &'a [Record<AemQuat>])],
    sun: &'s [(&'a SegmentMeta, &'a [Record<State>])],
}

impl Sources<'_> {
    /// The notes on where the inputs come from: dropped duplicates, the mission's time (in the
    /// camera OEM's time system `ts`, from its `first` record) and the files converted to it,
    /// and attitude files whose centre differs. A Sun OEM in another frame or centre is an
    /// error.
    fn provenance_notes(&self, first: &Record<State>, ts: TimeSystem) -> Result<Vec<String>, MissionError> {
        let Sources {
            cam,
            cam_att,
            tgt_att,
            sun,
        } = *self;
        let mut notes: Vec<String> = [(&cam.path, &cam.duplicates), (&sun.path, &sun.duplicates)]
            .into_iter()
            .chain([
                (&cam_att.path, &cam_att.duplicates),
                (&tgt_att.path, &tgt_att.duplicates),
            ])
            .filter_map(|(p, d)| duplicates_note(p, d))
            .collect();
        let mut systems: Vec<String> = Vec::new();
        let all_metas = cam
            .segments
            .iter()
            .map(|s| (&cam.path, &s.meta))
            .chain(sun.segments.iter().map(|s| (&sun.path, &s.meta)))
            .chain(cam_att.segments.iter().map(|s| (&cam_att.path, &s.meta)))
            .chain(tgt_att.segments.iter().map(|s| (&tgt_att.path, &s.meta)));
        for (p, m) in all_metas {
            if m.time_system != ts {
                let t = format!("{} ({})", p.display(), m.time_system.name());
                if !systems.contains(&t) {
                    systems.push(t);
                }
            }
        }
        notes.push(format!(
            "time: mission time counts {} seconds from the first camera epoch {} {} (the camera OEM's TIME_SYSTEM{}), \
             and facility time is mission time times the facility's time_scale{}",
            ts.count_name(),
            first.epoch_text,
            ts.name(),
            if ts == TimeSystem::Utc {
                ", leap seconds counted"
            } else {
                ""
            },
            if systems.is_empty() {
                String::new()
            } else {
                format!("; epochs of {} converted to it with hifitime", systems.join(", "))
            }
        ));
        same_frame(cam, &cam.ref_frame, &cam.center_name, "the first segment")?;
        same_frame(sun, &cam.ref_frame, &cam.center_name, "the camera OEM")?;
        for a in [cam_att, tgt_att] {
            for s in &a.segments {
                if let Some(c) = s.meta.center_name.as_deref() {
                    if c != cam.center_name {
                        let n = format!(
                            "note: {}:{}: CENTER_NAME {c} differs from the camera OEM's {}; an attitude does not \
                             depend on the centre, so the file is used, but check that it is the right one",
                            a.path.display(),
                            s.meta.meta_line,
                            cam.center_name
                        );
                        if !notes.contains(&n) {
                            notes.push(n);
                        }
                    }
                }
            }
        }
        Ok(notes)
    }

    /// The samples at the kept camera records: mission time from `e0` in `scale`, the camera
    /// state, both attitudes and the Sun direction interpolated there.
    fn samples(
        &self,
        kept: &[&Record<State>],
        segs: &Segments,
        e0: Epoch,
        scale: hifitime::TimeScale,
    ) -> Result<Vec<Sample>, MissionError> {
        let Sources {
            cam,
            cam_att,
            tgt_att,
            sun,
        } = *self;
        let n = cam.ref_frame.as_str();
        let att = |a: &Aem| -> Result<Vec<Vec<UnitQuaternion<f64>>>, MissionError> {
            a.segments
                .iter()
                .map(|s| s.records.iter().map(|r| c_n_body(&a.path, r, n)).collect())
                .collect()
        };
        let (qc, qt) = (att(cam_att)?, att(tgt_att)?);
        let mut samples = Vec::with_capacity(kept.len());
        for rec in kept {
            let t = seconds_in(rec.epoch, e0, scale);
            let (kc, jc, uc) = sample_at(cam, rec, &cam_att.path, segs.cam_att, &cam_att.records)?;
            let (kt, jt, ut) = sample_at(cam, rec, &tgt_att.path, segs.tgt_att, &tgt_att.records)?;
            let (ks, js, us) = sample_at(cam, rec, &sun.path, segs.sun, &sun.records)?;
            let srec = &sun.segments[ks].records;
            let s = if us <= 0.0 {
                srec[js].value.r
            } else {
                srec[js].value.r * (1.0 - us) + srec[(js + 1).min(srec.len() - 1)].value.r * us
            };
            let norm = s.norm();
            if !(norm > 0.0 && norm.is_finite()) {
                return Err(err(&sun.path, srec[js].line, "X", "Sun position is zero"));
            }
            samples.push(Sample {
                t,
                r: rec.value.r,
                v: rec.value.v,
                q_nc: attitude_at(&cam_att.segments[kc].records, &qc[kc], jc, uc, rec.epoch),
                q_nt: attitude_at(&tgt_att.segments[kt].records, &qt[kt], jt, ut, rec.epoch),
                sun: s / norm,
            });
        }
        Ok(samples)
    }
}

/// Under `in_segment_gap = "refuse"`: the first hole inside a segment, strictly within the
/// camera's span `(first, last)`, is an error naming its file and line.
fn refuse_holes(files: &[(&Path, Vec<Hole>)], rule: &GapRule, first: Epoch, last: Epoch) -> Result<(), MissionError> {
    for (p, hs) in files {
        for h in hs {
            let Some((step, median)) = h.step else { continue };
            if h.b > first + tol() && h.a < last - tol() {
                return Err(err(
                    p,
                    h.b_line,
                    "EPOCH",
                    format!(
                        "a step of {step} s after line {} is {:.1} times the segment's median step of {median} s \
                         (gap factor {}): a hole inside a segment, refused because the manifest says \
                         in_segment_gap = \"refuse\"",
                        h.a_line,
                        step / median,
                        rule.factor
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The camera records outside every other file's holes; the dropped runs go to `notes`.
fn kept_records<'a>(cam: &'a Oem, files: &[(&Path, Vec<Hole>)], notes: &mut Vec<String>) -> Vec<&'a Record<State>> {
    let mut kept: Vec<&Record<State>> = Vec::with_capacity(cam.records.len());
    let mut dropped: Vec<(usize, usize, usize, String)> = Vec::new(); // (first line, last line, count, why)
    for rec in &cam.records {
        let why = files[1..]
            .iter()
            .find_map(|(p, hs)| hole_around(hs, rec.epoch).map(|h| format!("{}: {}", p.display(), h.what)));
        match why {
            Some(w) => match dropped.last_mut() {
                Some(d) if d.3 == w => {
                    d.1 = rec.line;
                    d.2 += 1;
                }
                _ => dropped.push((rec.line, rec.line, 1, w)),
            },
            None => kept.push(rec),
        }
    }
    for (l0, l1, n, why) in &dropped {
        notes.push(format!(
            "{}: {n} camera state{} (line{} {l0}{}) dropped: no attitude or Sun data to interpolate there ({why})",
            cam.path.display(),
            if *n == 1 { "" } else { "s" },
            if *n == 1 { "" } else { "s" },
            if l1 != l0 { format!("..{l1}") } else { String::new() }
        ));
    }
    kept
}

/// The cuts between kept records that have a hole of any file between them (each also a note).
fn cuts_between(kept: &[&Record<State>], files: &[(&Path, Vec<Hole>)], notes: &mut Vec<String>) -> Vec<DataCut> {
    let mut cuts = Vec::new();
    for k in 1..kept.len() {
        let (t0, t1) = (kept[k - 1].epoch, kept[k].epoch);
        let found: Vec<(GapKind, String)> = files
            .iter()
            .filter_map(|(p, hs)| hole_within(hs, t0, t1).map(|h| (h.kind, format!("{}: {}", p.display(), h.what))))
            .collect();
        if found.is_empty() {
            continue;
        }
        let kind = if found.iter().any(|f| f.0 == GapKind::Segment) {
            GapKind::Segment
        } else {
            GapKind::InSegment
        };
        let note = found.into_iter().map(|f| f.1).collect::<Vec<_>>().join("; ");
        notes.push(format!(
            "legs cut before sample {k} (camera OEM line {}): {note}",
            kept[k].line
        ));
        cuts.push(DataCut { index: k, kind, note });
    }
    cuts
}
