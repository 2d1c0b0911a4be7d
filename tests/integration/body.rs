//! The mission names its target body: CSV `# body:` / `# shape:` lines, the CCSDS manifest's
//! `body` key, the `--body` flag; `map` maps with it and records it, the dataset refuses a
//! mockup that is not it.

use crate::common::run_in;
use raffaello::facility::Facility;
use raffaello::mission::demo::Body;
use std::path::Path;

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn fails(o: &std::process::Output) -> String {
    assert!(!o.status.success(), "expected a failure");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The first `n` samples of the demo mission of `body` as `root/name`, with `header` lines
/// (e.g. `# body: bennu`) in place of the demo's own body line.
fn short_mission(root: &Path, body: &str, n: usize, header: &[&str], name: &str) {
    ok(&run_in(
        root,
        &["mission", "demo", "--body", body, "--out", "full.csv", "--force"],
    ));
    let text = std::fs::read_to_string(root.join("full.csv")).unwrap();
    assert!(
        text.contains(&format!("# body: {body}")),
        "the demo mission names its body"
    );
    let mut out: Vec<String> = header.iter().map(|s| s.to_string()).collect();
    let mut data = 0;
    for l in text.lines().filter(|l| !l.starts_with("# body:")) {
        if !l.starts_with('#') && !l.starts_with("t,") {
            data += 1;
            if data > n {
                break;
            }
        }
        out.push(l.to_string());
    }
    std::fs::write(root.join(name), out.join("\n") + "\n").unwrap();
}

#[test]
fn a_csv_mission_names_its_body_and_map_uses_and_records_it() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    short_mission(root, "bennu", 40, &["# body: bennu"], "b.csv");
    let m = raffaello::mission::load(&root.join("b.csv")).unwrap();
    assert_eq!(m.body.as_ref().map(|b| b.semi_axes), Some(Body::Bennu.semi_axes()));
    let err = ok(&run_in(root, &["map", "b.csv", "--backend", "cpu", "--out", "mp"]));
    assert!(!err.contains("names no target body"), "{err}");
    let s = raffaello::products::MapSummary::read(&root.join("mp")).unwrap();
    let b = s.body.expect("summary.json records the body");
    assert_eq!((b.mission.as_str(), b.mockup.as_str()), ("bennu", "bennu"));
    assert_eq!(b.semi_axes, Body::Bennu.semi_axes());
    // Every leg was mapped with the Bennu mockup: its facility.toml, and so its clearance rows.
    let legs: Vec<_> = std::fs::read_dir(root.join("mp/legs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(!legs.is_empty());
    for l in &legs {
        let f = Facility::load(&l.join("facility.toml")).unwrap();
        assert_eq!(f.mockup.semi_axes, Body::Bennu.semi_axes());
        let ev = raffaello::constraints::Evaluator::new(&f, s.scale, raffaello::roles::Hemisphere::North);
        assert_eq!(ev.mockup_radius, 267.5 * s.scale, "the mockup capsule is Bennu's");
    }
    // The dataset refuses a leg whose mockup is not the mission's body, unless allowed.
    let fac = legs[0].join("facility.toml");
    let mut f = Facility::load(&fac).unwrap();
    f.mockup = raffaello::facility::Mockup::default();
    std::fs::write(&fac, f.to_toml()).unwrap();
    let e = fails(&run_in(root, &["dataset", "mp", "--out", "ds", "--every", "20"]));
    assert!(
        e.contains("facility.toml")
            && e.contains("mockup")
            && e.contains("bennu")
            && e.contains("--allow-body-mismatch"),
        "{e}"
    );
    ok(&run_in(
        root,
        &["dataset", "mp", "--out", "ds", "--every", "20", "--allow-body-mismatch"],
    ));
    // A flag naming another body than the file's is an error naming the file.
    let e = fails(&run_in(root, &["map", "b.csv", "--body", "itokawa", "--out", "m2"]));
    assert!(
        e.contains("b.csv") && e.contains("bennu") && e.contains("itokawa"),
        "{e}"
    );
}

#[test]
fn a_mission_without_a_body_warns_and_records_unspecified() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    short_mission(root, "itokawa", 40, &[], "n.csv");
    let err = ok(&run_in(root, &["map", "n.csv", "--backend", "cpu", "--out", "mp"]));
    assert!(
        err.contains("names no target body") && err.contains("unspecified"),
        "{err}"
    );
    let b = raffaello::products::MapSummary::read(&root.join("mp"))
        .unwrap()
        .body
        .unwrap();
    assert_eq!((b.mission.as_str(), b.mockup.as_str()), ("unspecified", "itokawa"));
    // The flag names it for a CSV without the line.
    let err = ok(&run_in(
        root,
        &[
            "map",
            "n.csv",
            "--backend",
            "cpu",
            "--body",
            "1000 500 400",
            "--out",
            "mf",
        ],
    ));
    assert!(!err.contains("names no target body"), "{err}");
    let b = raffaello::products::MapSummary::read(&root.join("mf"))
        .unwrap()
        .body
        .unwrap();
    assert_eq!((b.mission.as_str(), b.semi_axes), ("semi-axes", [1000.0, 500.0, 400.0]));
    // `plan` takes the same flag (so a planned map screens the body it maps), and says nothing.
    let err = ok(&run_in(
        root,
        &["plan", "n.csv", "--backend", "cpu", "--body", "bennu", "--out", "pl"],
    ));
    assert!(!err.contains("names no target body"), "{err}");
    let err = ok(&run_in(root, &["plan", "n.csv", "--backend", "cpu", "--out", "pl2"]));
    assert!(err.contains("names no target body"), "{err}");
}

#[test]
fn bad_bodies_name_the_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    short_mission(root, "itokawa", 5, &["# note", "# body: ceres"], "c.csv");
    let e = raffaello::mission::load(&root.join("c.csv")).unwrap_err().to_string();
    assert!(
        e.contains("c.csv:2") && e.contains("field `body`") && e.contains("ceres"),
        "{e}"
    );
    short_mission(root, "itokawa", 5, &["# shape: nowhere.obj"], "s.csv");
    let e = raffaello::mission::load(&root.join("s.csv")).unwrap_err().to_string();
    assert!(
        e.contains("s.csv:1") && e.contains("field `shape`") && e.contains("nowhere.obj"),
        "{e}"
    );
    // The CCSDS manifest's `body` key.
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mission/ccsds");
    for f in ["camera.oem", "camera.aem", "target.aem", "sun.oem"] {
        std::fs::copy(src.join(f), root.join(f)).unwrap();
    }
    let man = std::fs::read_to_string(src.join("handmade.toml")).unwrap();
    std::fs::write(root.join("good.toml"), format!("{man}body = \"didymos 390 390 305\"\n")).unwrap();
    let m = raffaello::mission::load(&root.join("good.toml")).unwrap();
    let b = m.body.unwrap();
    assert_eq!((b.name.as_str(), b.semi_axes), ("didymos", [390.0, 390.0, 305.0]));
    let text = format!("{man}body = \"390 -1 305\"\n");
    let line = text.lines().count();
    std::fs::write(root.join("bad.toml"), text).unwrap();
    let e = raffaello::mission::load(&root.join("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("bad.toml:{line}")) && e.contains("field `body`") && e.contains("semi-axis 2"),
        "{e}"
    );
}
