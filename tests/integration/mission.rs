//! mission integration tests: CSV and CCSDS input, validation messages, the demo generator,
//! leg segmentation and its outputs.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};
use raffaello::mission::demo::{demo, demo_sampled, Body, DemoEvent, DemoMission};
use raffaello::mission::legs::{detect_manoeuvres, hemisphere_changes, pole_z};
use raffaello::mission::{self, ccsds, csv, Hemisphere, LegEnd, Mission, MissionError, SegmentConfig};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mission")
        .join(rel)
}

fn assert_close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64, what: &str) {
    assert!((a - b).norm() <= tol, "{what}: {a:?} vs {b:?}");
}

// ---------------------------------------------------------------- CSV

#[test]
fn csv_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let mut m = demo(Body::Itokawa).mission;
    m.name = "rt".into();
    let p = dir.path().join("rt.csv");
    csv::write(&p, &m).unwrap();
    let back = mission::load(&p).unwrap();
    assert_eq!(back, m, "read(write(m)) must equal m bit for bit");
    let p2 = dir.path().join("rt2.csv");
    csv::write(&p2, &back).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&p2).unwrap());
    // No temporary files left.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 2);
}

#[test]
fn csv_fixture_loads_and_normalises_within_tolerance() {
    let m = mission::load(&data("good.csv")).unwrap();
    assert_eq!(m.name, "good");
    assert_eq!(m.samples.len(), 4);
    assert_eq!(m.samples[3].t, 180.0);
    // qc_w = 0.5000001 is within QUAT_NORM_TOL and is normalised.
    assert!((m.samples[3].q_nc.coords.norm() - 1.0).abs() < 1e-15);
    let s = &m.samples[0];
    assert_close(&(s.q_nc * Vector3::z()), &-s.r.normalize(), 1e-15, "boresight");
}

const GOOD: &str = "t,rx,ry,rz,vx,vy,vz,qc_w,qc_x,qc_y,qc_z,qt_w,qt_x,qt_y,qt_z,sx,sy,sz
0,1000,0,0,0,0.1,0,0.5,-0.5,-0.5,0.5,1,0,0,0,0,1,0
60,1000,6,0,0,0.1,0,0.5,-0.5,-0.5,0.5,1,0,0,0,0,1,0
120,1000,12,0,0,0.1,0,0.5,-0.5,-0.5,0.5,1,0,0,0,0,1,0
180,1000,18,0,0,0.1,0,0.5,-0.5,-0.5,0.5,1,0,0,0,0,1,0
";

/// Replace field `col` of text line `line` (1-based) of GOOD.
fn set_field(line: usize, col: usize, value: &str) -> String {
    let mut lines: Vec<String> = GOOD.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[line - 1].split(',').map(String::from).collect();
    f[col] = value.into();
    lines[line - 1] = f.join(",");
    lines.join("\n") + "\n"
}

fn edit_line(line: usize, g: impl Fn(&str) -> String) -> String {
    let mut lines: Vec<String> = GOOD.lines().map(String::from).collect();
    lines[line - 1] = g(&lines[line - 1]);
    lines.join("\n") + "\n"
}

#[test]
fn csv_bad_inputs_name_file_line_and_field() {
    let cases: Vec<(&str, String, usize, &str, &str)> = vec![
        (
            "wrong header",
            GOOD.replacen("vx,vy", "vy,vx", 1),
            1,
            "vx",
            "bad header",
        ),
        (
            "header missing column",
            edit_line(1, |l| l.trim_end_matches(",sz").to_string()),
            1,
            "sz",
            "missing column",
        ),
        (
            "header extra column",
            edit_line(1, |l| format!("{l},extra")),
            1,
            "extra",
            "extra column",
        ),
        (
            "row missing column",
            edit_line(3, |l| l.rsplit_once(',').unwrap().0.to_string()),
            3,
            "sz",
            "missing column",
        ),
        (
            "row extra column",
            edit_line(3, |l| format!("{l},7")),
            3,
            "column 19",
            "extra column",
        ),
        ("NaN", set_field(3, 5, "NaN"), 3, "vy", "not a finite number"),
        ("inf", set_field(4, 1, "inf"), 4, "rx", "not a finite number"),
        ("garbage", set_field(2, 0, "zero"), 2, "t", "not a finite number"),
        ("empty value", set_field(2, 17, ""), 2, "sz", "not a finite number"),
        ("unsorted", set_field(4, 0, "30"), 4, "t", "unsorted"),
        ("duplicate", set_field(4, 0, "60"), 4, "t", "duplicate"),
        ("camera quaternion", set_field(3, 7, "0.6"), 3, "qc", "quaternion norm"),
        (
            "target quaternion",
            set_field(5, 11, "1.00001"),
            5,
            "qt",
            "quaternion norm",
        ),
        ("sun not unit", set_field(2, 16, "1.1"), 2, "s", "Sun vector norm"),
        (
            "too few",
            GOOD.lines().take(3).collect::<Vec<_>>().join("\n"),
            3,
            "t",
            "2 samples, at least 3",
        ),
        ("no header", "# only a comment\n".to_string(), 1, "t", "no header"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (what, text, line, field, fragment) in cases {
        let p = dir.path().join("bad.csv");
        std::fs::write(&p, &text).unwrap();
        let out = dir.path().join("out.csv");
        let res = mission::load(&p).and_then(|m| csv::write(&out, &m));
        let err = res.expect_err(what);
        let msg = err.to_string();
        println!("{what}: {msg}");
        assert!(
            msg.contains(&format!("{}:{line}:", p.display())),
            "{what}: file/line missing in `{msg}`"
        );
        assert!(msg.contains(&format!("`{field}`")), "{what}: field missing in `{msg}`");
        assert!(msg.contains(fragment), "{what}: `{fragment}` missing in `{msg}`");
        assert!(!out.exists(), "{what}: nothing may be written");
    }
    // The unmodified text is accepted.
    let p = dir.path().join("ok.csv");
    std::fs::write(&p, GOOD).unwrap();
    assert_eq!(mission::load(&p).unwrap().samples.len(), 4);
    // Unknown extension and missing file.
    assert!(matches!(
        mission::load(Path::new("x.json")),
        Err(MissionError::UnknownFormat { .. })
    ));
    let e = mission::load(&dir.path().join("absent.csv")).unwrap_err().to_string();
    assert!(e.contains("absent.csv"), "{e}");
}

// ---------------------------------------------------------------- CCSDS

#[test]
fn ccsds_handmade_case_gives_the_right_frames() {
    let m = mission::load(&data("ccsds/handmade.toml")).unwrap();
    assert_eq!(m.name, "handmade");
    let t: Vec<f64> = m.samples.iter().map(|s| s.t).collect();
    assert_eq!(t, vec![0.0, 60.0, 120.0, 180.0, 240.0]);
    // km -> m; the second segment's state replaces the shared boundary epoch.
    assert_close(&m.samples[2].r, &Vector3::new(1000.0, 12.0, 0.0), 1e-9, "r");
    assert_close(&m.samples[1].v, &Vector3::new(0.0, 0.1, 0.0), 1e-12, "v before");
    assert_close(&m.samples[2].v, &Vector3::new(0.0, 0.2, 0.0), 1e-12, "v after");
    for s in &m.samples {
        // C_NC: boresight z_C at the target, x_C along +y_N, y_C along -z_N.
        let tol = if s.t == 0.0 { 1e-12 } else { 0.04 };
        assert_close(&(s.q_nc * Vector3::z()), &-s.r.normalize(), tol, "boresight");
        assert_close(&(s.q_nc * Vector3::x()), &Vector3::y(), 1e-12, "x_C");
        assert_close(&(s.q_nc * Vector3::y()), &-Vector3::z(), 1e-12, "y_C");
        // C_NT = Rz(90 deg * t / 240 s), from a B2A scalar-last AEM v2.
        let a = std::f64::consts::FRAC_PI_2 * s.t / 240.0;
        assert_close(
            &(s.q_nt * Vector3::x()),
            &Vector3::new(a.cos(), a.sin(), 0.0),
            1e-12,
            "C_NT x_T",
        );
        // Sun: linear between +x at -60 s and +y at 300 s, normalised.
        let u = (s.t + 60.0) / 360.0;
        let sun = Vector3::new(1.0 - u, u, 0.0).normalize();
        assert_close(&s.sun, &sun, 1e-12, "sun");
    }
}

const AEM_HEAD: &str = "CCSDS_AEM_VERS = 1.0
CREATION_DATE = 2025-001T00:00:00
ORIGINATOR = TEST
META_START
OBJECT_NAME = SC
OBJECT_ID = 2025-999A
CENTER_NAME = ITOKAWA
";

fn aem(frames: (&str, &str), dir: &str, qtype: &str, q: &str) -> String {
    format!(
        "{AEM_HEAD}REF_FRAME_A = {}\nREF_FRAME_B = {}\nATTITUDE_DIR = {dir}\nTIME_SYSTEM = UTC\n\
         START_TIME = 2025-001T00:00:00\nSTOP_TIME = 2025-001T00:01:00\nATTITUDE_TYPE = QUATERNION\n\
         QUATERNION_TYPE = {qtype}\nMETA_STOP\nDATA_START\n2025-001T00:00:00 {q}\n2025-001T00:01:00 {q}\nDATA_STOP\n",
        frames.0, frames.1
    )
}

#[test]
fn ccsds_quaternion_conventions_hand_made() {
    // Body frame turned +90 deg about z from N: C_NB x = y_N. Every spelling below says so.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let cases = [
        (("EME2000", "SC_BODY"), "A2B", "LAST", format!("0 0 {h} {h}")),
        (("EME2000", "SC_BODY"), "A2B", "FIRST", format!("{h} 0 0 {h}")),
        (("EME2000", "SC_BODY"), "B2A", "LAST", format!("0 0 -{h} {h}")),
        (("SC_BODY", "EME2000"), "A2B", "LAST", format!("0 0 -{h} {h}")),
        (("SC_BODY", "J2000"), "B2A", "FIRST", format!("{h} 0 0 {h}")),
    ];
    for (frames, dir, qtype, q) in cases {
        let text = aem(frames, dir, qtype, &q);
        let a = ccsds::parse_aem(&text, Path::new("case.aem")).unwrap();
        let c = a.c_n_body("EME2000").unwrap();
        assert_eq!(c.len(), 2);
        let x = c[0].1 * Vector3::x();
        assert_close(&x, &Vector3::y(), 1e-12, &format!("{frames:?} {dir} {qtype}"));
    }
    // Neither frame is N.
    let text = aem(("ICRF", "SC_BODY"), "A2B", "LAST", &format!("0 0 {h} {h}"));
    let e = ccsds::parse_aem(&text, Path::new("case.aem"))
        .unwrap()
        .c_n_body("EME2000")
        .unwrap_err();
    // Named on the REF_FRAME_A line (not the first data line).
    assert!(e.to_string().contains("case.aem:8: field `REF_FRAME_A`"), "{e}");
}

#[test]
fn ccsds_bad_inputs_name_file_line_and_field() {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let good = aem(("EME2000", "SC_BODY_1"), "A2B", "LAST", &format!("0 0 {h} {h}"));
    let p = Path::new("bad.aem");
    let cases: Vec<(String, &str)> = vec![
        (
            good.replace("ATTITUDE_TYPE = QUATERNION", "ATTITUDE_TYPE = SPIN/NUTATION_MOM"),
            "bad.aem:14: field `ATTITUDE_TYPE`",
        ),
        (
            good.replace("QUATERNION_TYPE = LAST\n", ""),
            "bad.aem:4: field `QUATERNION_TYPE`",
        ),
        (
            good.replace("ATTITUDE_DIR = A2B", "ATTITUDE_DIR = SIDEWAYS"),
            "bad.aem:10: field `ATTITUDE_DIR`",
        ),
        (
            good.replacen(&format!("0 0 {h} {h}"), "0 0 0.8 0.8", 1),
            "bad.aem:18: field `quaternion`",
        ),
        (
            good.replacen(&format!("0 0 {h} {h}"), "0 0 x 0.8", 1),
            "bad.aem:18: field `Q3`",
        ),
        (
            // The same epoch with other values: a conflicting duplicate (an exact one is dropped).
            good.replacen(
                &format!("2025-001T00:01:00 0 0 {h} {h}"),
                &format!("2025-001T00:00:00 0 {h} 0 {h}"),
                1,
            ),
            "bad.aem:19: field `EPOCH`",
        ),
        (
            good.replacen("2025-001T00:00:00 0", "2025-13-01T00:00:00 0", 1),
            "bad.aem:18: field `EPOCH`",
        ),
        (good.replace("DATA_STOP\n", ""), "field `DATA_STOP`"),
        (
            good.replace("CCSDS_AEM_VERS = 1.0", "CCSDS_AEM_VERS = 9.0"),
            "bad.aem:1: field `CCSDS_AEM_VERS`",
        ),
    ];
    for (text, want) in cases {
        let e = ccsds::parse_aem(&text, p).unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains(want), "`{want}` missing in `{e}`");
    }
    let oem = std::fs::read_to_string(data("ccsds/camera.oem")).unwrap();
    let po = Path::new("bad.oem");
    let cases: Vec<(String, &str)> = vec![
        (
            oem.replacen("1.000000 0.006000", "1.000000 nan", 1),
            "bad.oem:22: field `Y`",
        ),
        (
            oem.replacen("0.0001 0.000000\n2025-03-01T12:01", "0.0001\n2025-03-01T12:01", 1),
            "bad.oem:21: field `DATA`",
        ),
        (
            oem.replacen("2025-03-01T12:01:00.000", "2025-03-01T11:01:00.000", 1),
            "bad.oem:22: field `EPOCH`",
        ),
        (
            oem.replacen(
                "REF_FRAME = EME2000\nTIME_SYSTEM = UTC\nSTART_TIME = 2025-060",
                "REF_FRAME = ITRF2014\nTIME_SYSTEM = UTC\nSTART_TIME = 2025-060",
                1,
            ),
            "field `REF_FRAME`",
        ),
        (
            oem.replacen("TIME_SYSTEM = UTC\n", "", 1),
            "bad.oem:6: field `TIME_SYSTEM`",
        ),
    ];
    for (text, want) in cases {
        let e = ccsds::parse_oem(&text, po).unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains(want), "`{want}` missing in `{e}`");
    }
}

/// Copy the hand-made set into a temporary folder with one file replaced.
fn handmade_with(file: &str, edit: impl Fn(String) -> String) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for f in ["handmade.toml", "camera.oem", "camera.aem", "target.aem", "sun.oem"] {
        let mut text = std::fs::read_to_string(data(&format!("ccsds/{f}"))).unwrap();
        if f == file {
            text = edit(text);
        }
        std::fs::write(dir.path().join(f), text).unwrap();
    }
    let p = dir.path().join("handmade.toml");
    (dir, p)
}

#[test]
fn ccsds_epoch_outside_attitude_span_is_an_error() {
    let (dir, p) = handmade_with("target.aem", |t| {
        t.replace("2025-03-01T12:04:00.000 0.0", "2025-03-01T12:03:00.000 0.0")
    });
    let e = mission::load(&p).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    let cam = dir.path().join("camera.oem");
    assert!(msg.contains(&format!("{}:49: field `EPOCH`", cam.display())), "{msg}");
    assert!(msg.contains("2025-060T12:04:00.000"), "{msg}");
    assert!(msg.contains("target.aem"), "{msg}");

    let (_d, p) = handmade_with("sun.oem", |t| t.replace("CENTER_NAME = ITOKAWA", "CENTER_NAME = SUN"));
    let msg = mission::load(&p).unwrap_err().to_string();
    assert!(msg.contains("sun.oem") && msg.contains("CENTER_NAME"), "{msg}");

    // Another time system is converted (not refused): the same labels in TDB are 69 s
    // earlier than in UTC, so the camera AEM no longer covers the last camera epoch.
    let (_d, p) = handmade_with("camera.aem", |t| t.replace("TIME_SYSTEM = UTC", "TIME_SYSTEM = TDB"));
    let msg = mission::load(&p).unwrap_err().to_string();
    assert!(
        msg.contains("camera.aem") && msg.contains(".. 2025-03-01T12:05:00.000 TDB"),
        "{msg}"
    );

    let (_d, p) = handmade_with("handmade.toml", |t| t + "extra_key = 1\n");
    let msg = mission::load(&p).unwrap_err().to_string();
    assert!(
        msg.contains("handmade.toml: manifest") && msg.contains("extra_key"),
        "{msg}"
    );

    let (_d, p) = handmade_with("handmade.toml", |t| t.replace("sun.oem", "nosuch.oem"));
    let msg = mission::load(&p).unwrap_err().to_string();
    assert!(msg.contains("nosuch.oem"), "{msg}");
}

// ---------------------------------------------------------------- demo and legs

fn injected(d: &DemoMission) -> (BTreeSet<usize>, BTreeSet<usize>) {
    let mut man = BTreeSet::new();
    let mut eq = BTreeSet::new();
    for e in &d.events {
        match e {
            DemoEvent::Manoeuvre { index, .. } => man.insert(*index),
            DemoEvent::EquatorCrossing { index, .. } => eq.insert(*index),
        };
    }
    (man, eq)
}

#[test]
fn demo_is_deterministic_and_physical() {
    for body in [Body::Itokawa, Body::Bennu] {
        let a = demo(body);
        let b = demo(body);
        assert_eq!(a, b, "{body}: two runs must be equal");
        let m = &a.mission;
        assert_eq!(m.name, format!("demo-{body}"));
        assert!(m.samples.windows(2).all(|w| w[1].t - w[0].t == 60.0));
        let d: Vec<f64> = m.samples.iter().map(|s| s.r.norm()).collect();
        let (dmin, dmax) = d
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        println!("{body}: {} samples, distance {dmin:.0}..{dmax:.0} m", m.samples.len());
        assert!(dmin >= 600.0 && dmax <= 3000.0);
        let within = d.iter().filter(|&&x| (1000.0..=2500.0).contains(&x)).count();
        assert!(within as f64 >= 0.9 * d.len() as f64);
        for s in &m.samples {
            assert!(
                (s.q_nc * Vector3::z() + s.r.normalize()).norm() < 1e-12,
                "camera points at the target"
            );
            assert!((s.sun.norm() - 1.0).abs() < 1e-12);
        }
        // Ballistic between manoeuvres: velocity change over a sample matches point-mass gravity.
        let gm = body.gm();
        let (man, _) = injected(&a);
        for k in 1..m.samples.len() {
            if man.contains(&k) {
                continue;
            }
            let (s0, s1) = (&m.samples[k - 1], &m.samples[k]);
            let acc = |r: &Vector3<f64>| -gm * r / r.norm().powi(3);
            let pred = s0.v + (acc(&s0.r) + acc(&s1.r)) * 30.0;
            assert!((pred - s1.v).norm() < 1e-7, "sample {k}");
        }
        let dvs: Vec<f64> = a
            .events
            .iter()
            .filter_map(|e| match e {
                DemoEvent::Manoeuvre { dv, .. } => Some(Vector3::from(*dv).norm()),
                _ => None,
            })
            .collect();
        println!("{body}: manoeuvres |dv| [m/s] = {dvs:.4?}");
        assert!(dvs.len() >= 5 && dvs.iter().all(|&x| (0.01..0.1).contains(&x)));
    }
}

#[test]
fn demo_legs_are_100_to_330_samples_from_both_causes() {
    for body in [Body::Itokawa, Body::Bennu] {
        let d = demo(body);
        let legs = mission::segment(&d.mission, &SegmentConfig::default());
        print!("{body}\n{}", mission::legs_table(&legs, &d.mission));
        let lens: Vec<usize> = legs.iter().map(|l| l.len()).collect();
        let outside: Vec<(&str, usize)> = legs
            .iter()
            .filter(|l| !(100..=330).contains(&l.len()))
            .map(|l| (l.id.as_str(), l.len()))
            .collect();
        assert!(
            outside.is_empty(),
            "{body}: legs outside 100..=330: {outside:?} (all: {lens:?})"
        );
        assert!(legs.iter().any(|l| l.ended_by == LegEnd::Manoeuvre));
        assert!(legs.iter().any(|l| l.ended_by == LegEnd::HemisphereChange));
        assert!(legs.iter().any(|l| l.hemisphere == Hemisphere::North));
        assert!(legs.iter().any(|l| l.hemisphere == Hemisphere::South));
        assert_eq!(legs.last().map(|l| l.ended_by), Some(LegEnd::EndOfMission));
        // Legs tile the mission; ids and hemispheres are consistent.
        assert_eq!(legs[0].start, 0);
        assert_eq!(legs.last().unwrap().end, d.mission.samples.len());
        for w in legs.windows(2) {
            assert_eq!(w[0].end, w[1].start);
            match w[0].ended_by {
                LegEnd::Manoeuvre => assert_eq!((w[1].arc, w[1].part), (w[0].arc + 1, 1)),
                _ => assert_eq!((w[1].arc, w[1].part), (w[0].arc, w[0].part + 1)),
            }
        }
        for l in &legs {
            assert_eq!(l.id, format!("{}.{}", l.arc, l.part));
            assert!(l
                .samples(&d.mission)
                .iter()
                .all(|s| pole_z(s).signum() == l.hemisphere.sign()));
        }
        let l = mission::find_leg(&legs, "2.1").expect("leg 2.1");
        assert_eq!(l.samples(&d.mission).len(), l.len());
        assert!(mission::find_leg(&legs, "99.1").is_none());
    }
}

#[test]
fn segmentation_finds_exactly_the_injected_events() {
    for body in [Body::Itokawa, Body::Bennu] {
        let d = demo(body);
        let cfg = SegmentConfig::default();
        let (man, eq) = injected(&d);
        let det = detect_manoeuvres(&d.mission, &cfg);
        let found: BTreeSet<usize> = det.iter().map(|x| x.index).collect();
        assert_eq!(found, man, "{body}: manoeuvres");
        let hem: BTreeSet<usize> = hemisphere_changes(&d.mission, &cfg).into_iter().collect();
        assert_eq!(hem, eq, "{body}: equator crossings");
        // Estimated jumps match the injected ones.
        for (x, e) in det
            .iter()
            .zip(d.events.iter().filter(|e| matches!(e, DemoEvent::Manoeuvre { .. })))
        {
            if let DemoEvent::Manoeuvre { dv, .. } = e {
                let err = (Vector3::from(x.dv) - Vector3::from(*dv)).norm();
                assert!(err < 1e-6, "{body}: dv estimate off by {err}");
            }
            println!(
                "{body}: manoeuvre at {} |dv| {:.4} m/s, threshold {:.2e} m/s",
                x.index,
                Vector3::from(x.dv).norm(),
                x.threshold
            );
        }
        let legs = mission::segment(&d.mission, &cfg);
        let cuts: BTreeSet<usize> = legs.iter().skip(1).map(|l| l.start).collect();
        let all: BTreeSet<usize> = man.union(&eq).copied().collect();
        assert_eq!(cuts, all);
        for l in legs.iter().skip(1) {
            let prev_end = legs.iter().find(|p| p.end == l.start).unwrap().ended_by;
            assert_eq!(prev_end == LegEnd::Manoeuvre, man.contains(&l.start));
        }
    }
}

/// Which samples of the 30 s demo to keep.
type Keep = Box<dyn Fn(usize) -> bool>;

fn subsample(m: &Mission, keep: impl Fn(usize) -> bool) -> (Mission, Vec<usize>) {
    let idx: Vec<usize> = (0..m.samples.len()).filter(|&k| keep(k)).collect();
    let samples = idx.iter().map(|&k| m.samples[k].clone()).collect();
    (Mission::new(m.name.clone(), samples), idx)
}

/// First index of each sign change of the pole coordinate.
fn crossings(m: &Mission) -> BTreeSet<usize> {
    (1..m.samples.len())
        .filter(|&k| Hemisphere::of_z(pole_z(&m.samples[k - 1])) != Hemisphere::of_z(pole_z(&m.samples[k])))
        .collect()
}

#[test]
fn segmentation_is_robust_to_the_sampling_step() {
    let fine = demo_sampled(Body::Itokawa, 30.0).unwrap();
    // The 60 s demo is the 30 s one subsampled, bit for bit.
    let (every2, _) = subsample(&fine.mission, |k| k % 2 == 0);
    assert_eq!(every2.samples, demo(Body::Itokawa).mission.samples);
    let (man30, _) = injected(&fine);
    let cfg = SegmentConfig::default();
    let man_kept = man30.clone();
    let variants: Vec<(&str, Keep)> = vec![
        ("30 s", Box::new(|_| true)),
        ("60 s", Box::new(|k| k % 2 == 0)),
        ("120 s", Box::new(|k| k % 4 == 0)),
        // Non-uniform: 60 s grid with every 7th and 11th sample dropped (manoeuvres kept).
        (
            "60 s with gaps",
            Box::new(move |k| {
                let dropped = (k / 2) % 7 == 3 || (k / 2) % 11 == 5;
                k % 2 == 0 && (!dropped || man_kept.contains(&k))
            }),
        ),
    ];
    for (what, keep) in variants {
        let (m, idx) = subsample(&fine.mission, &keep);
        let expect_man: BTreeSet<usize> = man30.iter().filter_map(|k| idx.iter().position(|i| i == k)).collect();
        assert_eq!(expect_man.len(), man30.len(), "{what}: manoeuvre samples must be kept");
        let found: BTreeSet<usize> = detect_manoeuvres(&m, &cfg).iter().map(|x| x.index).collect();
        assert_eq!(found, expect_man, "{what}: manoeuvres");
        let hem: BTreeSet<usize> = hemisphere_changes(&m, &cfg).into_iter().collect();
        assert_eq!(hem, crossings(&m), "{what}: crossings");
        let legs = mission::segment(&m, &cfg);
        println!(
            "{what}: {} samples, {} legs: {:?}",
            m.samples.len(),
            legs.len(),
            legs.iter().map(|l| l.len()).collect::<Vec<_>>()
        );
        assert_eq!(legs.len(), 14, "{what}");
    }
}

#[test]
fn smooth_arcs_and_small_jumps_are_not_manoeuvres() {
    let d = demo(Body::Bennu);
    let cfg = SegmentConfig::default();
    // One ballistic arc only.
    let (arc, _) = subsample(&d.mission, |k| k < 420);
    assert!(detect_manoeuvres(&arc, &cfg).is_empty());
    // A 0.5 mm/s jump is below the 1 mm/s floor; 2 mm/s is found.
    for (dv, found) in [(5e-4, false), (2e-3, true)] {
        let mut m = arc.clone();
        for s in m.samples.iter_mut().skip(200) {
            s.v.x += dv;
        }
        let det = detect_manoeuvres(&m, &cfg);
        assert_eq!(det.iter().any(|x| x.index == 200), found, "dv {dv}");
        assert!(det.len() <= 1);
    }
    // Velocity noise (quantisation at 1e-5 m/s) raises the threshold, no false alarms.
    let mut m = arc.clone();
    for s in m.samples.iter_mut() {
        s.v = s.v.map(|c| (c * 1e5).round() / 1e5);
    }
    assert!(detect_manoeuvres(&m, &cfg).is_empty());
    // Hysteresis: a band larger than the excursion suppresses the change.
    let big = SegmentConfig {
        equator_band: 1e5,
        ..cfg.clone()
    };
    assert!(hemisphere_changes(&d.mission, &big).is_empty());
    // Tiny missions do not panic.
    let (tiny, _) = subsample(&d.mission, |k| k < 2);
    assert_eq!(mission::segment(&tiny, &cfg).len(), 1);
    let empty = Mission::new("e", vec![]);
    assert!(mission::segment(&empty, &cfg).is_empty());
    let _ = UnitQuaternion::<f64>::identity();
}

#[test]
fn segment_config_toml_defaults() {
    let cfg: SegmentConfig = toml::from_str("dv_floor = 0.002").unwrap();
    assert_eq!(cfg.dv_floor, 0.002);
    assert_eq!(cfg.fit_order, SegmentConfig::default().fit_order);
    assert!(toml::from_str::<SegmentConfig>("dv_flor = 1").is_err());
}

#[test]
fn legs_outputs_table_json_and_png() {
    let d = demo(Body::Itokawa);
    let legs = mission::segment(&d.mission, &SegmentConfig::default());
    let table = mission::legs_table(&legs, &d.mission);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), legs.len() + 1);
    assert!(lines[0].starts_with("leg"));
    assert!(lines[1].starts_with("1.1 "));
    assert!(lines[1].contains("north") || lines[1].contains("south"));
    let dir = tempfile::tempdir().unwrap();
    let pj = dir.path().join("legs.json");
    mission::write_legs_json(&pj, &d.mission, &legs).unwrap();
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&pj).unwrap()).unwrap();
    assert_eq!(v["mission"], "demo-itokawa");
    assert_eq!(v["legs"].as_array().unwrap().len(), legs.len());
    assert_eq!(v["legs"][0]["id"], "1.1");
    assert_eq!(v["legs"][0]["samples"], legs[0].len());
    let pp = dir.path().join("legs.png");
    raffaello::plot::trajectory::legs_png(&d.mission, &legs, &pp).unwrap();
    let png = std::fs::read(&pp).unwrap();
    assert!(png.len() > 10_000 && png.starts_with(b"\x89PNG"));
    if let Ok(out) = std::env::var("RAFFAELLO_TEST_PLOT_DIR") {
        std::fs::copy(&pp, Path::new(&out).join("legs.png")).unwrap();
    }
}

// ---- The units and geometry check (issue 39, `mission::sanity`). ----

/// The demo mission's first 420 samples (every third) with r and v scaled by `r_factor` and
/// `v_factor` (1e-3: written in km), naming `body` in a `# body:` line when given.
fn scaled_mission(dir: &Path, name: &str, r_factor: f64, v_factor: f64, body: Option<&str>) -> PathBuf {
    let mut m = demo(Body::Itokawa).mission;
    m.samples = m.samples.into_iter().take(420).step_by(3).collect();
    for s in &mut m.samples {
        s.r *= r_factor;
        s.v *= v_factor;
    }
    m.body = body.map(|b| raffaello::mission::body::TargetBody::parse(b, Path::new("")).unwrap());
    let p = dir.join(name);
    csv::write(&p, &m).unwrap();
    p
}

fn cli(dir: &Path, args: &[&str]) -> std::process::Output {
    crate::common::run_in(dir, args)
}

#[test]
fn a_mission_in_km_is_refused_with_units_and_km() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A Didymos-sized body named in the file, r and v written in km: the camera sits ~2 m from
    // the centre of a 390 m body.
    scaled_mission(d, "km.csv", 1e-3, 1e-3, Some("didymos 390 390 305"));
    let out = cli(d, &["legs", "km.csv", "--out", "legs"]);
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("km.csv:5: field `r`: sample 0"),
        "names the file, line, field, sample: {e}"
    );
    assert!(e.contains("inside the target body didymos"), "{e}");
    assert!(e.contains("units") && e.contains("km"), "{e}");
    assert!(!d.join("legs").exists(), "nothing written");
    // The same file without a body line, with the body from --body: refused the same way, and
    // by every command that reads a mission (plan here).
    scaled_mission(d, "km_nobody.csv", 1e-3, 1e-3, None);
    for args in [
        &["legs", "km_nobody.csv", "--body", "didymos 390 390 305", "--out", "l2"][..],
        &["plan", "km_nobody.csv", "--body", "didymos 390 390 305", "--out", "p2"][..],
    ] {
        let out = cli(d, args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains("inside the target body didymos") && e.contains("km"), "{e}");
    }
    // Without any body: a warning that every range is tiny and r may be in km.
    let out = cli(d, &["legs", "km_nobody.csv", "--out", "l3"]);
    assert!(out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("warning") && e.contains("below 50 m") && e.contains("km"),
        "{e}"
    );
    // The library check itself, on the samples: an error naming sample 0, none in metres.
    let m = mission::load(&d.join("km_nobody.csv")).unwrap();
    let f = mission::sanity::inside_body(&m.samples, [390.0, 390.0, 305.0], "didymos", true).unwrap();
    assert_eq!(
        (f.severity, f.sample, f.field),
        (mission::sanity::Severity::Error, 0, "r")
    );
    assert!(f.message.contains("r looks like km"), "{}", f.message);
    let ok = demo(Body::Itokawa).mission;
    assert!(mission::sanity::inside_body(&ok.samples, Body::Itokawa.semi_axes(), "itokawa", true).is_none());
}

#[test]
fn velocities_in_the_wrong_unit_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // r in m, v in km/s: the positions change 1000 times faster than v says.
    scaled_mission(d, "v_km.csv", 1.0, 1e-3, Some("itokawa"));
    let out = cli(d, &["legs", "v_km.csv", "--out", "legs"]);
    assert!(out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("v_km.csv:") && e.contains("field `v`"), "{e}");
    assert!(
        e.contains("1.000e3") && e.contains("km/s") && e.contains("units"),
        "{e}"
    );
    // The demo itself is consistent: no finding.
    let m = demo(Body::Itokawa).mission;
    assert!(mission::sanity::velocity_consistency(&m.samples).is_none());
    assert!(mission::sanity::ranges_and_speeds(&m.samples, true).is_empty());
    // Swapped velocity columns (vx <-> vz): the direction no longer follows dr/dt.
    let mut w = m.samples.clone();
    for s in &mut w {
        s.v = Vector3::new(s.v.z, -s.v.y, s.v.x);
    }
    let f = mission::sanity::velocity_consistency(&w);
    assert!(f.as_ref().is_some_and(|f| f.message.contains("column")), "{f:?}");
}

#[test]
fn ranges_and_speeds_outside_a_proximity_mission_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // r and v in mm: ranges of 1e6..2e6 m are still plausible, so use a heliocentric-sized
    // offset instead: r in units of 1e5 m (a km mission multiplied twice by 1000, say).
    scaled_mission(d, "far.csv", 1e6, 1e6, Some("itokawa"));
    let out = cli(d, &["legs", "far.csv", "--out", "legs"]);
    assert!(out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("field `r`") && e.contains("farther than a proximity mission"),
        "{e}"
    );
    assert!(
        e.contains("field `v`") && e.contains("faster than a proximity mission"),
        "{e}"
    );
    assert!(e.contains("units"), "{e}");
}

#[test]
fn a_body_too_large_for_every_scale_is_warned_about() {
    use mission::sanity::{hopeless_scales, scale_window};
    let m = demo(Body::Itokawa).mission;
    let s = &m.samples[..200];
    // Itokawa (a = 267 m) at 1.1-2.2 km: a window of scales exists.
    let w = scale_window(s, 267.5, 0.11, 7.8);
    assert!(w.lower < w.upper, "{w:?}");
    assert!(hopeless_scales(s, &[("1.1".into(), 0..200)], 267.5, 0.11, 7.8).is_none());
    // A body whose largest semi-axis reaches within metres of the closest sample: the clearance
    // needs a dL that the farthest sample cannot fit in the cage.
    let closest = s.iter().map(|x| x.r.norm()).fold(f64::INFINITY, f64::min);
    let f = hopeless_scales(s, &[("1.1".into(), 0..200)], closest - 5.0, 0.11, 7.8).expect("hopeless");
    assert!(f.message.contains("no length scale dL"), "{}", f.message);
    assert!(
        f.message.contains("km vs m") && f.message.contains("units"),
        "{}",
        f.message
    );
    assert_eq!(f.severity, mission::sanity::Severity::Warning);
}
