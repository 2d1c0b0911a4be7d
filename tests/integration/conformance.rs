//! CCSDS OEM/AEM conformance: the valid files of `tests/data/ccsds_conformance/{oem,aem}`
//! (written after the ODM 502.0-B and ADM 504.0-B annex examples) and their broken variants
//! (`invalid/`: the standard forbids them; `refused/`: valid, but this reader cannot use them),
//! each with its verdict and, for a rejection, the line and field the error must name
//! (`cases.toml`, written by `make_cases.py`). Then mission-level rules: segments superseding
//! overlaps, gaps never interpolated across, mixed frames refused, leap seconds, Euler angles.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use raffaello::mission::{self, ccsds, MissionError};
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
    // A camera epoch (00:15) inside the target AEM's gap.
    let e = mission::load(&dir().join("mission/gap_target.toml")).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(matches!(e, MissionError::Gap { line: 31, .. }), "{msg}");
    assert!(
        msg.contains("target_gap.aem") && msg.contains("line 6") && msg.contains("line 21"),
        "{msg}"
    );
    // A gap in the camera OEM itself.
    let e = mission::load(&dir().join("mission/gap_camera.toml"))
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(
        e.contains("camera_gap.oem:28: field `EPOCH`: gap between segments"),
        "{e}"
    );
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
