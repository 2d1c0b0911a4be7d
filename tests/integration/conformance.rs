//! CCSDS OEM/AEM conformance: the valid files of `tests/data/ccsds_conformance/{oem,aem}`
//! (written after the ODM 502.0-B and ADM 504.0-B annex examples) and their broken variants
//! (`invalid/`: the standard forbids them; `refused/`: valid, but this reader cannot use them),
//! each with its verdict and, for a rejection, the line and field the error must name
//! (`cases.toml`, written by `make_cases.py`). Then mission-level rules: segments superseding
//! overlaps, gaps never interpolated across, mixed frames refused, leap seconds, Euler angles.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use raffaello::mission::{self, ccsds, GapKind, LegEnd, MissionError};
use serde::Deserialize;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ccsds_conformance")
}

#[derive(Deserialize)]
struct Cases {
    case: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    file: String,
    verdict: String,
    line: Option<usize>,
    field: Option<String>,
    why: Option<String>,
}

fn parse(path: &Path) -> Result<(), MissionError> {
    let text = std::fs::read_to_string(path).unwrap();
    match path.extension().and_then(|e| e.to_str()) {
        Some("oem") => ccsds::parse_oem(&text, path).map(|_| ()),
        Some("aem") => ccsds::parse_aem(&text, path).map(|_| ()),
        Some("xml") if text.contains("<aem") => ccsds::parse_aem(&text, path).map(|_| ()),
        Some("xml") => ccsds::parse_oem(&text, path).map(|_| ()),
        other => panic!("{}: unknown extension {other:?}", path.display()),
    }
}

#[test]
fn every_case_gets_its_verdict_line_and_field() {
    let cases: Cases = toml::from_str(&std::fs::read_to_string(dir().join("cases.toml")).unwrap()).unwrap();
    let mut failures = Vec::new();
    let mut tally = std::collections::BTreeMap::<(String, String), (usize, usize)>::new();
    for c in &cases.case {
        let path = dir().join(&c.file);
        let kind = c.file.rsplit('.').next().unwrap().to_uppercase();
        let got = parse(&path);
        let ok = match (c.verdict.as_str(), &got) {
            ("accept", Ok(())) => true,
            ("accept", Err(e)) => {
                failures.push(format!("{}: expected accept, got `{e}`", c.file));
                false
            }
            (_, Ok(())) => {
                failures.push(format!("{}: expected {} ({:?}), accepted", c.file, c.verdict, c.why));
                false
            }
            (v, Err(e)) => {
                let msg = e.to_string();
                println!("{:8} {}", v, msg.replace(&format!("{}/", dir().display()), ""));
                let want = format!(
                    "{}:{}: field `{}`",
                    path.display(),
                    c.line.expect("a rejection has a line"),
                    c.field.as_deref().expect("a rejection has a field")
                );
                let reason_ok = v != "refused"
                    || ["not supported", "does not convert", "not an inertial"]
                        .iter()
                        .any(|r| msg.contains(r));
                if !msg.contains(&want) || !reason_ok {
                    failures.push(format!("{}: want `{want}` ({:?}), got `{msg}`", c.file, c.why));
                    false
                } else {
                    true
                }
            }
        };
        let t = tally.entry((kind, c.verdict.clone())).or_default();
        t.0 += 1;
        t.1 += ok as usize;
    }
    for ((kind, verdict), (n, ok)) in &tally {
        println!("{kind} {verdict:8}: {ok} of {n} as expected");
    }
    assert!(cases.case.len() >= 100, "{} cases", cases.case.len());
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn rounded_quaternions_are_normalised_and_segments_kept() {
    let p = dir().join("aem/v1_quaternion_annex.aem");
    let a = ccsds::parse_aem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    assert_eq!(a.segments.len(), 2);
    assert_eq!(a.segments[0].records.len(), 4);
    // Only the records inside the useable windows are sampled: 2 per segment.
    let lines: Vec<usize> = a.records.iter().map(|r| r.line).collect();
    assert_eq!(lines, vec![28, 29, 52, 53]);
    for r in &a.records {
        assert!((r.value.q.coords.norm() - 1.0).abs() < 1e-15);
    }
}

#[test]
fn oem_segments_overlap_supersession_and_covariance() {
    let p = dir().join("oem/v2_overlap.oem");
    let o = ccsds::parse_oem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    let t0 = o.records[0].epoch;
    let t: Vec<f64> = o.records.iter().map(|r| ccsds::seconds_between(r.epoch, t0)).collect();
    assert_eq!(t, vec![0.0, 300.0, 600.0, 900.0, 1200.0, 1500.0, 1800.0]);
    // From 00:10 on the second segment's states (0.2 m/s) replace the first's (0.1 m/s).
    let vy: Vec<f64> = o.records.iter().map(|r| r.value.v.y).collect();
    assert!(
        (vy[1] - 0.1).abs() < 1e-12 && vy[2..].iter().all(|v| (v - 0.2).abs() < 1e-12),
        "{vy:?}"
    );
    assert_eq!(o.records[2].line, 30);

    let p = dir().join("oem/v2_accel_cov.oem");
    let o = ccsds::parse_oem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    let c = &o.segments[0].covariances;
    assert_eq!(c.len(), 2);
    assert_eq!(c[1].frame.as_deref(), Some("RTN"));
    assert_eq!(c[0].matrix[0][1], c[0].matrix[1][0]);
    assert_eq!(c[0].matrix[5][5], 6.2244443e-10);
}

#[test]
fn utc_leap_second_is_counted() {
    let p = dir().join("oem/v2_leap_second.oem");
    let o = ccsds::parse_oem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    let t0 = o.records[0].epoch;
    let t: Vec<f64> = o.records.iter().map(|r| ccsds::seconds_between(r.epoch, t0)).collect();
    // 23:59:58, :59, :60, 00:00:00, 00:00:01: five instants one SI second apart.
    assert_eq!(t, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
}

/// The ADM's Euler definition built from frame-rotation matrices: `M = M3 M2 M1`.
fn passive(axis: usize, deg: f64) -> Matrix3<f64> {
    let (s, c) = deg.to_radians().sin_cos();
    match axis {
        0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c),
        1 => Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c),
        _ => Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0),
    }
}

#[test]
fn euler_angles_follow_the_rotation_sequence() {
    // (file, record index, EULER_ROT_SEQ as axis indices, angles [deg], expected source frame)
    let cases = [
        (
            "aem/v1_euler.aem",
            0,
            [2, 0, 1],
            [35.45409, -15.74726, 11.22029],
            "EME2000",
        ),
        ("aem/v1_euler_rate.aem", 0, [2, 1, 0], [10.0, 20.0, 30.0], "ICRF"),
        ("aem/v2_euler_derivative.aem", 1, [2, 0, 1], [45.0, 0.0, 0.0], "EME2000"),
    ];
    for (f, k, seq, ang, src) in cases {
        let p = dir().join(f);
        let a = ccsds::parse_aem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
        let rec = &a.segments[0].records[k];
        // M maps the rotation's source-frame coordinates to its destination frame; the
        // Hamilton matrix of the quaternion is C_src,dst = M^T.
        let m = passive(seq[2], ang[2]) * passive(seq[1], ang[1]) * passive(seq[0], ang[0]);
        let got = rec.value.q.to_rotation_matrix().matrix().transpose();
        assert!((got - m).norm() < 1e-12, "{f}: {got} vs {m}");
        // v1_euler_rate is B2A with A the body: the rotation still goes from ICRF to the body.
        assert_eq!(rec.value.src, src, "{f}");
    }
    // ZXY (45, 0, 0) A2B from EME2000: body x lies along (cos 45, sin 45, 0) in EME2000.
    let p = dir().join("aem/v2_euler_derivative.aem");
    let a = ccsds::parse_aem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    let c = a.c_n_body("EME2000").unwrap();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!((c[1].1 * Vector3::x() - Vector3::new(h, h, 0.0)).norm() < 1e-12);
}

#[test]
fn mission_takes_the_superseding_segment() {
    let m = mission::load(&dir().join("mission/overlap.toml")).unwrap();
    let t: Vec<f64> = m.samples.iter().map(|s| s.t).collect();
    assert_eq!(t, vec![0.0, 300.0, 600.0, 900.0, 1200.0, 1500.0, 1800.0]);
    assert!((m.samples[1].v.y - 0.1).abs() < 1e-12 && (m.samples[3].v.y - 0.2).abs() < 1e-12);
    // Target: B2A scalar-first, (qc, q3) = (0.70711, 0.70711) at 00:30 rotates the body
    // frame into N by +90 deg about z, so C_NT = Rz(-90): the target's x ends along -y.
    let x = m.samples[6].q_nt * Vector3::x();
    assert!((x + Vector3::y()).norm() < 1e-4, "{x}");
    let q_ident = UnitQuaternion::identity();
    assert!(m.samples[0].q_nt.angle_to(&q_ident) < 1e-12);
}

#[test]
fn gaps_are_never_interpolated_across() {
    // A camera epoch (00:15, line 31) inside the target AEM's gap (00:12 .. 00:18): dropped with
    // a note naming both files, and the legs are cut there.
    let m = mission::load(&dir().join("mission/gap_target.toml")).unwrap();
    let t: Vec<f64> = m.samples.iter().map(|s| s.t).collect();
    assert_eq!(t, vec![0.0, 300.0, 600.0, 1200.0, 1500.0, 1800.0]);
    assert_eq!(m.cuts.len(), 1);
    assert_eq!((m.cuts[0].index, m.cuts[0].kind), (3, GapKind::Segment));
    let notes = m.notes.join("\n");
    println!("{notes}");
    assert!(
        notes.contains("v2_overlap.oem: 1 camera state (line 31) dropped") && notes.contains("target_gap.aem"),
        "{notes}"
    );
    assert!(
        m.cuts[0].note.contains("line 18") && m.cuts[0].note.contains("line 32"),
        "{:?}",
        m.cuts
    );
    let legs = mission::segment(&m, &Default::default());
    assert_eq!(legs[0].ended_by, LegEnd::SegmentGap, "{legs:?}");
    assert_eq!((legs[0].end, legs[1].start, legs[1].arc), (3, 3, 2));
    // A gap in the camera OEM itself: a leg cut at its line 28, nothing joined across.
    let m = mission::load(&dir().join("mission/gap_camera.toml")).unwrap();
    assert_eq!(m.samples.len(), 6);
    assert_eq!((m.cuts[0].index, m.cuts[0].kind), (3, GapKind::Segment));
    assert!(
        m.cuts[0].note.contains("camera_gap.oem: gap between segments"),
        "{:?}",
        m.cuts
    );
    assert!(
        m.cuts[0]
            .note
            .contains("(line 17) to 2025-03-01T00:20:00 (line 28), 600 s"),
        "{:?}",
        m.cuts
    );
}

/// A mission in two segments with a 30-minute gap, and a 945 s hole inside the second
/// (every 45 s otherwise): three legs, cut at the gap and at the hole, nothing across.
#[test]
fn segments_and_holes_cut_the_legs() {
    let m = mission::load(&dir().join("mission/segments.toml")).unwrap();
    // 41 states in the first segment, 81 - 20 in the second.
    assert_eq!(m.samples.len(), 41 + 61);
    let kinds: Vec<(usize, GapKind)> = m.cuts.iter().map(|c| (c.index, c.kind)).collect();
    assert_eq!(kinds, vec![(41, GapKind::Segment), (41 + 21, GapKind::InSegment)]);
    println!("{:#?}", m.cuts);
    assert!(
        m.cuts[1].note.contains("945 s, 21.0 times its median step of 45 s"),
        "{:?}",
        m.cuts
    );
    let legs = mission::segment(&m, &Default::default());
    let table = mission::legs_table(&legs, &m);
    println!("{table}");
    let got: Vec<(&str, usize, usize, LegEnd)> = legs
        .iter()
        .map(|l| (l.id.as_str(), l.start, l.end, l.ended_by))
        .collect();
    assert_eq!(
        got,
        vec![
            ("1.1", 0, 41, LegEnd::SegmentGap),
            ("2.1", 41, 62, LegEnd::DataGap),
            ("3.1", 62, 102, LegEnd::EndOfMission),
        ]
    );
    assert!(table.contains("segment-gap") && table.contains("data-gap"), "{table}");
    // No leg spans a gap: the largest step inside a leg is the 45 s of the data.
    for l in &legs {
        let s = l.samples(&m);
        let worst = s.windows(2).map(|w| w[1].t - w[0].t).fold(0.0, f64::max);
        assert!((worst - 45.0).abs() < 1e-9, "leg {}: step {worst}", l.id);
    }
    // Mission time counts TDB seconds (the camera OEM's TIME_SYSTEM); the camera AEM is in TT.
    assert_eq!(m.time_scale.as_deref(), Some("TDB"));
    let notes = m.notes.join("\n");
    assert!(
        notes.contains("counts TDB seconds") && notes.contains("camera_tt.aem (TT)"),
        "{notes}"
    );
    assert_eq!(m.samples[41].t, 3600.0);

    // The manifest can refuse holes inside a segment (the segment gap alone is still a cut) ...
    let e = mission::load(&dir().join("mission/segments_refuse.toml"))
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(
        e.contains("camera_segments.oem:87: field `EPOCH`: a step of 945 s after line 86")
            && e.contains("in_segment_gap = \"refuse\""),
        "{e}"
    );
    // ... or take a larger factor (945 s is 21 steps: below 25 it is no hole).
    let m = mission::load(&dir().join("mission/segments_factor.toml")).unwrap();
    assert_eq!(
        m.cuts.iter().map(|c| c.kind).collect::<Vec<_>>(),
        vec![GapKind::Segment]
    );
}

#[test]
fn a_hole_in_an_aem_drops_the_camera_states_inside_it() {
    // Target AEM every 45 s but 00:45:00 .. 01:00:45; the camera OEM is continuous.
    let m = mission::load(&dir().join("mission/aem_hole.toml")).unwrap();
    assert_eq!(m.samples.len(), 161 - 20);
    assert_eq!(m.cuts.len(), 1);
    assert_eq!((m.cuts[0].index, m.cuts[0].kind), (61, GapKind::InSegment));
    assert_eq!((m.samples[60].t, m.samples[61].t), (2700.0, 3645.0));
    let notes = m.notes.join("\n");
    assert!(
        notes.contains("20 camera states") && notes.contains("target_hole.aem"),
        "{notes}"
    );
}

#[test]
fn exact_duplicates_are_dropped_with_a_note() {
    let p = dir().join("oem/v2_duplicate_records.oem");
    let o = ccsds::parse_oem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    assert_eq!(o.records.len(), 7);
    assert_eq!(o.segments[0].records.len(), 5);
    assert_eq!(o.duplicates, vec![17, 33]);
    let note = ccsds::duplicates_note(&o.path, &o.duplicates).unwrap();
    assert!(
        note.contains("2 exact duplicate records dropped (lines 17, 33)"),
        "{note}"
    );
}

/// Largest angle between two rotations [rad].
fn angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

#[test]
fn spin_states_match_their_quaternion_twins() {
    // The twins sample the same motion every 45 s as quaternions (make_missions.py, from the
    // definition); the spin AEMs have one record every 15 min, carried by the spin rates.
    for (spin, twin) in [
        ("spin", "spin_q"),
        ("spin_v1", "spin_q"),
        ("nutation", "nutation_q"),
        ("nutation_v1", "nutation_q"),
        ("nutation_mom", "nutation_q"),
    ] {
        let a = mission::load(&dir().join(format!("mission/{spin}.toml"))).unwrap();
        let b = mission::load(&dir().join(format!("mission/{twin}.toml"))).unwrap();
        assert_eq!(a.samples.len(), 161);
        let mut worst = 0.0f64;
        for (x, y) in a.samples.iter().zip(&b.samples) {
            worst = worst.max(angle(&x.q_nt, &y.q_nt));
            assert!((x.q_nt.coords.norm() - 1.0).abs() <= 1e-15);
        }
        println!("{spin}: largest angle to {twin} {worst:e} rad");
        assert!(worst < 1e-12, "{spin}: {worst:e}");
    }
}

#[test]
fn quaternions_are_unit_at_and_between_records() {
    // Records every 45 s (at every camera epoch) and every 15 min (between).
    for (f, between) in [("spin_q", false), ("nutation", true), ("overlap", true)] {
        let m = mission::load(&dir().join(format!("mission/{f}.toml"))).unwrap();
        for s in &m.samples {
            for q in [&s.q_nc, &s.q_nt] {
                assert!(
                    (q.coords.norm() - 1.0).abs() <= 1e-15,
                    "{f} t = {}: {:e}",
                    s.t,
                    q.coords.norm() - 1.0
                );
            }
        }
        assert!(between || m.samples.len() == 161);
    }
    // Exactly on a record, the sample is the record.
    let p = dir().join("mission/spin_q.aem");
    let a = ccsds::parse_aem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    let m = mission::load(&dir().join("mission/spin_q.toml")).unwrap();
    assert_eq!(m.samples[7].q_nt, a.records[7].value.q);
    let h = ccsds::slerp(&a.records[0].value.q, &a.records[1].value.q, 0.0);
    assert_eq!(h, a.records[0].value.q);
}

#[test]
fn mixed_frames_are_valid_but_not_converted() {
    let e = mission::load(&dir().join("mission/mixed.toml"))
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(
        e.contains("v2_mixed_frames.oem:23: field `REF_FRAME`") && e.contains("does not convert"),
        "{e}"
    );
}

#[test]
fn damaged_copies_never_panic_and_errors_point_inside_the_file() {
    // Every valid file with one line deleted, or two neighbouring lines swapped.
    let mut runs = 0;
    let mut rejected = 0;
    for kind in ["oem", "aem"] {
        let mut files: Vec<_> = std::fs::read_dir(dir().join(kind))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for path in files {
            let text = std::fs::read_to_string(&path).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            for i in 0..lines.len() {
                for swap in [false, true] {
                    if swap && i + 1 == lines.len() {
                        continue;
                    }
                    let mut l = lines.clone();
                    if swap {
                        l.swap(i, i + 1);
                    } else {
                        l.remove(i);
                    }
                    let damaged = l.join("\n");
                    let r = if kind == "oem" {
                        ccsds::parse_oem(&damaged, &path).map(|_| ())
                    } else {
                        ccsds::parse_aem(&damaged, &path).map(|_| ())
                    };
                    runs += 1;
                    if let Err(e) = r {
                        rejected += 1;
                        let msg = e.to_string();
                        let prefix = format!("{}:", path.display());
                        let line: usize = msg
                            .strip_prefix(&prefix)
                            .and_then(|s| s.split(':').next())
                            .and_then(|s| s.parse().ok())
                            .unwrap_or_else(|| panic!("no line in `{msg}`"));
                        assert!(line >= 1 && line <= l.len().max(1), "line {line} of {}: {msg}", l.len());
                    }
                }
            }
        }
    }
    println!("{runs} damaged copies, {rejected} rejected");
    assert!(runs > 900 && rejected > runs / 4, "{runs} {rejected}");
}

/// The files of `mission/segments.toml` (continuous camera) in a temporary folder, with
/// `edits` (file, old, new) applied (old `"*"`: the whole file); returns the folder and its
/// manifest.
fn variant(edits: &[(&str, &str, &str)]) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let files = [
        "camera_continuous.oem",
        "camera_tt.aem",
        "target_fixed.aem",
        "sun_tdb.oem",
    ];
    for f in files {
        let mut text = std::fs::read_to_string(dir().join("mission").join(f)).unwrap();
        for (g, old, new) in edits {
            if *g == f && *old == "*" {
                text = new.to_string();
            } else if *g == f {
                assert!(text.contains(old), "{f}: {old}");
                text = text.replacen(old, new, 1);
            }
        }
        std::fs::write(tmp.path().join(f), text).unwrap();
    }
    let man = tmp.path().join("m.toml");
    std::fs::write(
        &man,
        "camera_oem = \"camera_continuous.oem\"\ncamera_aem = \"camera_tt.aem\"\n\
         target_aem = \"target_fixed.aem\"\nsun_oem = \"sun_tdb.oem\"\n",
    )
    .unwrap();
    (tmp, man)
}

#[test]
fn small_defects_of_the_first_round() {
    // The frame error names REF_FRAME_A's line, not the first data line.
    let (_t, man) = variant(&[("camera_tt.aem", "REF_FRAME_A = EME2000", "REF_FRAME_A = ICRF")]);
    let e = mission::load(&man).unwrap_err().to_string();
    assert!(e.contains("camera_tt.aem:10: field `REF_FRAME_A`"), "{e}");
    // An AEM with another CENTER_NAME is used (an attitude does not depend on it), with a note.
    let (_t, man) = variant(&[("camera_tt.aem", "CENTER_NAME = ITOKAWA", "CENTER_NAME = EARTH")]);
    let m = mission::load(&man).unwrap();
    assert!(
        m.notes
            .iter()
            .any(|n| n.contains("camera_tt.aem:6: CENTER_NAME EARTH differs")),
        "{:?}",
        m.notes
    );
    // A single-record AEM names its one epoch.
    let (_t, man) = variant(&[("target_fixed.aem", "2025-03-01T02:00:00 0.0 0.0 0.0 1.0\n", "")]);
    let e = mission::load(&man).unwrap_err().to_string();
    assert!(
        e.contains("outside the span 2025-03-01T00:00:00 .. 2025-03-01T00:00:00 (a single record)"),
        "{e}"
    );
    // Unknown manifest keys and a gap factor of 1 or less are refused.
    let (t, man) = variant(&[]);
    let text = std::fs::read_to_string(&man).unwrap();
    for (extra, want) in [
        ("gap_factor = 1.0\n", "gap_factor"),
        ("in_segment_gap = \"warn\"\n", "in_segment_gap"),
    ] {
        let m2 = t.path().join("m2.toml");
        std::fs::write(&m2, format!("{text}{extra}")).unwrap();
        let e = mission::load(&m2).unwrap_err().to_string();
        assert!(e.contains("manifest") && e.contains(want), "{e}");
    }
}

#[test]
fn a_camera_that_does_not_look_at_the_target_is_warned_about() {
    // A camera at a fixed, oblique position, looking at the target centre (with a roll about
    // its boresight so that nothing is symmetric); its quaternion written right
    // (Q1 Q2 Q3 QC), then scalar first by mistake.
    let r = Vector3::new(0.6, -0.5, 0.3);
    let look = UnitQuaternion::rotation_between(&Vector3::z(), &(-r)).unwrap();
    // (The swap moves the boresight by 78 deg at this roll; at some rolls it moves it by a few
    // degrees only, which the check cannot tell from a pointing offset.)
    let q = look * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2.5);
    assert!((q * Vector3::z() + r.normalize()).norm() < 1e-12);
    let oem = std::fs::read_to_string(dir().join("mission/camera_continuous.oem")).unwrap();
    let oem: String = oem
        .lines()
        .map(|l| match l.strip_prefix("2025-") {
            Some(_) => format!("{} {} {} {} 0.0 0.0 0.0\n", &l[..19], r.x, r.y, r.z),
            None => format!("{l}\n"),
        })
        .collect();
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let mut warnings = Vec::new();
    for text in [format!("{x} {y} {z} {w}"), format!("{w} {x} {y} {z}")] {
        let a = format!("23:59:00 {text}");
        let b = format!("02:01:00 {text}");
        let (_t, man) = variant(&[
            ("camera_continuous.oem", "*", &oem),
            ("camera_tt.aem", "23:59:00 -0.5 -0.5 0.5 0.5", &a),
            ("camera_tt.aem", "02:01:00 -0.5 -0.5 0.5 0.5", &b),
        ]);
        let m = mission::load(&man).unwrap();
        warnings.push(
            m.notes
                .iter()
                .filter(|n| n.starts_with("warning"))
                .cloned()
                .collect::<Vec<_>>(),
        );
    }
    println!("{warnings:?}");
    assert!(warnings[0].is_empty(), "{:?}", warnings[0]);
    assert_eq!(warnings[1].len(), 1);
    assert!(
        warnings[1][0].contains("161 of 161 samples") && warnings[1][0].contains("QUATERNION_TYPE"),
        "{}",
        warnings[1][0]
    );
}

/// A `<COMMENT>` is free text in NDM/XML as in KVN: units in brackets and line breaks in it are
/// words of the comment, not KVN constructs (ccsds-ndm writes such comments; found by
/// `scripts/check_ccsds_ndm.py`). The records and their lines are those of the file without them.
#[test]
fn xml_comments_are_free_text() {
    let p = dir().join("xml/oem_v1_annex.xml");
    let text = std::fs::read_to_string(&p).unwrap();
    let commented = text
        .replacen(
            "<header>",
            "<header><COMMENT>units: x y z [km], vx vy vz [km/s]</COMMENT>",
            1,
        )
        .replacen(
            "<metadata>",
            "<metadata><COMMENT>GM = 398600.4415 [km**3/s**2]</COMMENT>",
            1,
        )
        .replacen(
            "<COMMENT>to be used for DSN scheduling purposes only.</COMMENT>",
            "<COMMENT>to be used for DSN scheduling purposes only. [km]\n   second line of it</COMMENT>",
            1,
        );
    assert_ne!(text, commented);
    let a = ccsds::parse_oem(&text, &p).unwrap();
    let b = ccsds::parse_oem(&commented, &p).unwrap();
    let ra: Vec<_> = a.records.iter().map(|r| (r.epoch, r.line, r.value)).collect();
    let rb: Vec<_> = b.records.iter().map(|r| (r.epoch, r.line, r.value)).collect();
    // The multi-line comment moves every later element down by one line.
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        assert_eq!((x.0, x.2), (y.0, y.2));
        assert_eq!(y.1, x.1 + 1, "record lines follow the XML");
    }
    let p = dir().join("xml/aem_v2_quaternion.xml");
    let text = std::fs::read_to_string(&p).unwrap();
    let commented = text.replacen("<data>", "<data><COMMENT>Q1 Q2 Q3 QC [-], rates [deg/s]</COMMENT>", 1);
    assert_ne!(text, commented);
    let a = ccsds::parse_aem(&text, &p).unwrap();
    let b = ccsds::parse_aem(&commented, &p).unwrap();
    let qa: Vec<_> = a.records.iter().map(|r| (r.epoch, r.line, r.value.q)).collect();
    let qb: Vec<_> = b.records.iter().map(|r| (r.epoch, r.line, r.value.q)).collect();
    assert_eq!(qa, qb);
    // A unit in brackets in a value stays refused.
    let bad = text.replacen("PROBE</OBJECT_NAME>", "PROBE [km]</OBJECT_NAME>", 1);
    assert_ne!(bad, text);
    let e = ccsds::parse_aem(&bad, &p).unwrap_err().to_string();
    assert!(e.contains("field `OBJECT_NAME`") && e.contains("KVN-only"), "{e}");
}

/// NDM/XML twins (make_xml.py) read to the same records as their KVN originals, and the
/// annex examples of the NDM/XML standard are read.
#[test]
fn xml_twins_read_as_their_kvn() {
    for (kvn, xml) in [
        ("oem/v1_annex.oem", "xml/oem_v1_annex.xml"),
        ("oem/v2_accel_cov.oem", "xml/oem_v2_accel_cov.xml"),
    ] {
        let (pk, px) = (dir().join(kvn), dir().join(xml));
        let a = ccsds::parse_oem(&std::fs::read_to_string(&pk).unwrap(), &pk).unwrap();
        let b = ccsds::parse_oem(&std::fs::read_to_string(&px).unwrap(), &px).unwrap();
        let va: Vec<_> = a.records.iter().map(|r| (r.epoch, r.value)).collect();
        let vb: Vec<_> = b.records.iter().map(|r| (r.epoch, r.value)).collect();
        assert_eq!(va, vb, "{xml}");
        assert_eq!(a.segments.len(), b.segments.len());
        let ca: Vec<_> = a
            .segments
            .iter()
            .flat_map(|s| s.covariances.iter().map(|c| c.matrix))
            .collect();
        let cb: Vec<_> = b
            .segments
            .iter()
            .flat_map(|s| s.covariances.iter().map(|c| c.matrix))
            .collect();
        assert_eq!(ca, cb, "{xml}");
    }
    for (kvn, xml) in [
        ("aem/v1_quaternion_annex.aem", "xml/aem_v1_quaternion_annex.xml"),
        ("aem/v1_quaternion_first_b2a.aem", "xml/aem_v1_quaternion_first_b2a.xml"),
        ("aem/v2_quaternion.aem", "xml/aem_v2_quaternion.xml"),
        ("aem/v1_euler.aem", "xml/aem_v1_euler.xml"),
        ("aem/v2_spin_nutation.aem", "xml/aem_v2_spin_nutation.xml"),
        ("aem/v2_spin_nutation_mom.aem", "xml/aem_v2_spin_nutation_mom.xml"),
    ] {
        let (pk, px) = (dir().join(kvn), dir().join(xml));
        let a = ccsds::parse_aem(&std::fs::read_to_string(&pk).unwrap(), &pk).unwrap();
        let b = ccsds::parse_aem(&std::fs::read_to_string(&px).unwrap(), &px).unwrap();
        assert_eq!(a.records.len(), b.records.len(), "{xml}");
        for (x, y) in a.records.iter().zip(&b.records) {
            assert_eq!(
                (x.epoch, &x.value.q, &x.value.spin),
                (y.epoch, &y.value.q, &y.value.spin),
                "{xml}"
            );
        }
    }
    // Annex G2 (spin) and G3 (Euler angles and rates, the axes named by the angle attributes).
    let p = dir().join("xml/aem_annex_g2_spin.xml");
    let a = ccsds::parse_aem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    assert_eq!(a.records.len(), 8);
    assert_eq!(a.records[0].line, 35);
    // Body z is the spin axis at (268.62511, 68.448486) deg.
    let (al, de) = (268.62511f64.to_radians(), 68.448486f64.to_radians());
    let axis = Vector3::new(al.cos() * de.cos(), al.sin() * de.cos(), de.sin());
    assert!((a.records[0].value.q * Vector3::z() - axis).norm() < 1e-12);
    let p = dir().join("xml/aem_annex_g3_euler_rate.xml");
    let a = ccsds::parse_aem(&std::fs::read_to_string(&p).unwrap(), &p).unwrap();
    let m = passive(2, 15.0) * passive(1, 0.9) * passive(0, 45.0);
    let got = a.records[0].value.q.to_rotation_matrix().matrix().transpose();
    assert!((got - m).norm() < 1e-12, "{got} vs {m}");
}
