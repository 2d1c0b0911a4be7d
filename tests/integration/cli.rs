//! The binary, run in temporary folders.

use super::common::run_in;
use std::fs;

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(out: &std::process::Output) -> String {
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit 2, stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn kin_fk_ik_jac() {
    let dir = tempfile::tempdir().unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&ok(&run_in(dir.path(), &["kin", "fk", "0", "0", "0", "0", "0", "0"]))).unwrap();
    let p = v["position"].as_array().unwrap();
    assert!((p[0].as_f64().unwrap() - 0.895).abs() < 1e-12 && (p[2].as_f64().unwrap() - 1.264).abs() < 1e-12);
    let q = v["quaternion"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().to_string())
        .collect::<Vec<_>>();
    let mut args = vec![
        "kin".to_string(),
        "ik".into(),
        "0.895".into(),
        "0".into(),
        "1.264".into(),
    ];
    args.extend(q);
    let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let ik: serde_json::Value = serde_json::from_str(&ok(&run_in(dir.path(), &a))).unwrap();
    let sols = ik["solutions"].as_array().unwrap();
    assert!(sols.iter().any(|s| s["joints"]
        .as_array()
        .unwrap()
        .iter()
        .all(|j| j.as_f64().unwrap().abs() < 1e-9)));
    let jac: serde_json::Value = serde_json::from_str(&ok(&run_in(
        dir.path(),
        &["kin", "jac", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6"],
    )))
    .unwrap();
    assert_eq!(jac["jacobian"].as_array().unwrap().len(), 6);
    assert!(jac["mu1_v"].as_f64().unwrap() >= 1.0);
}

#[test]
fn kin_rejects_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    fails(&run_in(dir.path(), &["kin", "fk", "0", "0", "0", "0", "0"]));
    let e = fails(&run_in(dir.path(), &["kin", "fk", "0", "0", "NaN", "0", "0", "0"]));
    assert!(e.contains("finite"), "{e}");
    let e = fails(&run_in(
        dir.path(),
        &["kin", "ik", "0.9", "0", "1.2", "1", "0.5", "0", "0"],
    ));
    assert!(e.contains("norm"), "{e}");
}

#[test]
fn lists_and_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let names = ok(&run_in(dir.path(), &["constraints", "list"]));
    // The thesis' 161 rows, then the 24 path rows (acceleration and jerk of 12 joints).
    assert_eq!(names.lines().count(), 185);
    assert_eq!(names.lines().nth(160), Some("no_shadow.phase"));
    assert_eq!(names.lines().nth(161), Some("robot1.joint1.acceleration"));
    assert_eq!(names.lines().last(), Some("robot2.joint6.jerk"));
    // With a facility, the same rows in the same order, each with its bound in that cell.
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/facility_opw_kr16.toml");
    let cell = ok(&run_in(dir.path(), &["constraints", "list", "--facility", example]));
    let first: Vec<&str> = cell.lines().map(|l| l.split('\t').next().unwrap()).collect();
    assert_eq!(first, names.lines().collect::<Vec<_>>());
    let row = cell.lines().find(|l| l.starts_with("robot2.joint1.upper\t")).unwrap();
    assert!(row.contains("joint_a1") && row.contains("\trad\t"), "{row}");
    let e = fails(&run_in(dir.path(), &["constraints", "list", "--scale", "1/669"]));
    assert!(e.contains("--facility"), "{e}");
    let fac = ok(&run_in(dir.path(), &["facility", "default"]));
    let f = raffaello::facility::Facility::from_toml(&fac, std::path::Path::new("stdout")).unwrap();
    assert_eq!(f, raffaello::facility::Facility::default());
    assert!(fac.contains("assumed: the lab's drawings are not public"));
}

#[test]
fn mission_legs_map_at_explore_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    let table = ok(&run_in(d, &["legs", "m.csv", "--out", "legs"]));
    assert!(table.lines().any(|l| l.starts_with("5.1 ")), "{table}");
    assert!(d.join("legs/legs.json").exists() && d.join("legs/legs.png").exists());

    // map-at: the trajectory has exactly the documented leading columns and t_mission = input t.
    let r = ok(&run_in(
        d,
        &[
            "map-at", "m.csv", "--leg", "5.1", "--x", "2.79", "0.0", "0.7", "--scale", "1/2000", "--out", "mapped",
            "--json",
        ],
    ));
    let rep: serde_json::Value = serde_json::from_str(&r).unwrap();
    assert_eq!(rep["samples"].as_u64().unwrap(), 183);
    let traj = fs::read_to_string(d.join("mapped/legs/5.1/trajectory.csv")).unwrap();
    let header = traj.lines().next().unwrap();
    assert_eq!(header, raffaello::products::TrajectoryRow::header().join(","));
    assert!(header.starts_with("t_mission,t_facility,q1_1,"));
    let m = raffaello::mission::load(&d.join("m.csv")).unwrap();
    let legs = raffaello::mission::legs::segment(&m, &Default::default());
    let leg = raffaello::mission::legs::find_leg(&legs, "5.1").unwrap();
    let first: f64 = traj.lines().nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
    assert_eq!(first, m.samples[leg.start].t);
    for f in [
        "facility.toml",
        "validation.csv",
        "validation.png",
        "joints_robot1.png",
        "joints_robot2.png",
        "solution.json",
    ] {
        assert!(d.join("mapped/legs/5.1").join(f).exists(), "{f}");
    }
    let snap = ok(&run_in(
        d,
        &["snapshot", "mapped", "--leg", "5.1", "--sample", "10", "--out", "snap"],
    ));
    assert_eq!(snap.lines().filter(|l| l.starts_with("  ")).count(), 5, "{snap}");
    // Written under its --out only (issue 39); the mapped folder is only read.
    assert!(d.join("snap/snapshot_5.1_10.png").exists());
    assert!(!d.join("mapped/legs/5.1/snapshot_10.png").exists());
    let last = snap.lines().last().unwrap();
    assert!(
        last.starts_with("FEASIBLE: sample 10") || last.starts_with("INFEASIBLE: sample 10"),
        "{last}"
    );
    let e = fails(&run_in(
        d,
        &[
            "snapshot", "mapped", "--leg", "5.1", "--sample", "999", "--out", "snap2",
        ],
    ));
    assert!(e.contains("sample 999"), "{e}");
    // dataset --no-leds: frames and labels without the LED fiducials (the piece exported whatever
    // its verdict).
    ok(&run_in(
        d,
        &[
            "dataset",
            "mapped",
            "--out",
            "ds",
            "--every",
            "90",
            "--no-leds",
            "--include-infeasible",
        ],
    ));
    let labels: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("ds/labels.json")).unwrap()).unwrap();
    let labels = labels.as_array().unwrap();
    assert_eq!(labels.len(), 3, "samples 0, 90, 180");
    assert!(labels.iter().all(|l| l["leds"].as_array().unwrap().is_empty()));
    assert_eq!(fs::read_dir(d.join("ds/frames")).unwrap().count(), 3);

    // explore on the CPU backend twice: identical grid files; summary names the backend.
    for out in ["ex1", "ex2"] {
        ok(&run_in(
            d,
            &[
                "explore",
                "m.csv",
                "--leg",
                "5.1",
                "--grid",
                "8x1x3",
                "--backend",
                "cpu",
                "--downsample",
                "20",
                "--out",
                out,
            ],
        ));
    }
    let g1 = fs::read(d.join("ex1/grid.csv")).unwrap();
    assert_eq!(g1, fs::read(d.join("ex2/grid.csv")).unwrap());
    assert_eq!(String::from_utf8_lossy(&g1).lines().count(), 1 + 24);
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(d.join("ex1/summary.json")).unwrap()).unwrap();
    assert_eq!(s["backend"]["kind"], "cpu");
    assert_eq!(s["cells"], 24);
    // Heatmap file names give the x2 value of the slice [rad/s].
    assert!(d.join("ex1/domain_x2_0.0000.png").exists() && d.join("ex1/cost_x2_0.0000.png").exists());

    // explore --adaptive: the same feasible fraction and best cell as the dense grid on the
    // default grid of this leg, fewer cells evaluated, grid.csv holding the evaluated cells only.
    for (out, extra) in [("dense", None), ("adaptive", Some("--adaptive"))] {
        let mut args = vec![
            "explore",
            "m.csv",
            "--leg",
            "5.1",
            "--backend",
            "cpu",
            "--downsample",
            "16",
            "--out",
            out,
        ];
        args.extend(extra);
        ok(&run_in(d, &args));
    }
    let read = |o: &str| -> raffaello::products::ExploreSummary {
        serde_json::from_str(&fs::read_to_string(d.join(o).join("summary.json")).unwrap()).unwrap()
    };
    let (dense, adaptive) = (read("dense"), read("adaptive"));
    let a = adaptive.adaptive.as_ref().expect("adaptive report");
    assert!(dense.adaptive.is_none());
    assert!(a.evaluations * 2 < dense.cells, "{} of {}", a.evaluations, dense.cells);
    assert_eq!(a.evaluations_per_level.iter().sum::<usize>(), a.evaluations);
    assert!((adaptive.feasible_fraction - dense.feasible_fraction).abs() <= 0.005);
    assert_eq!(
        adaptive.best_cells.first().map(|s| s.cell),
        dense.best_cells.first().map(|s| s.cell)
    );
    let rows = fs::read_to_string(d.join("adaptive/grid.csv")).unwrap().lines().count();
    assert_eq!(rows, 1 + a.evaluations);
    assert!(d.join("adaptive/domain_x2_0.0000.png").exists());

    // A grid of zero cells and an unknown leg are clear errors.
    let e = fails(&run_in(
        d,
        &["explore", "m.csv", "--leg", "5.1", "--grid", "0x1x3", "--out", "bad"],
    ));
    assert!(e.contains("at least one cell"), "{e}");
    let e = fails(&run_in(d, &["explore", "m.csv", "--leg", "9.9", "--out", "bad"]));
    assert!(e.contains("no leg `9.9`") && e.contains("5.1"), "{e}");
    assert!(!d.join("bad").exists());
}

#[test]
fn bad_mission_is_rejected_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    let text = fs::read_to_string(d.join("m.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let i = lines
        .iter()
        .position(|l| !l.starts_with('#') && !l.starts_with("t,"))
        .unwrap()
        + 4;
    let mut fields: Vec<String> = lines[i].split(',').map(String::from).collect();
    fields[5] = "NaN".into();
    lines[i] = fields.join(",");
    fs::write(d.join("bad.csv"), lines.join("\n") + "\n").unwrap();
    let e = fails(&run_in(
        d,
        &[
            "map-at", "bad.csv", "--leg", "1.1", "--x", "0", "0", "0.5", "--scale", "1/2000", "--out", "o",
        ],
    ));
    assert!(
        e.contains("bad.csv") && e.contains(&format!(":{}", i + 1)) && e.contains("vy"),
        "{e}"
    );
    assert!(!d.join("o").exists());
}

#[test]
fn map_at_is_deterministic() {
    // Same input and configuration give the same files, byte for byte.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    let args = [
        "map-at", "m.csv", "--leg", "4.2", "--x", "2.9", "-0.0017", "0.63", "--scale", "1/2000", "--out", "o",
    ];
    ok(&run_in(d, &args));
    let leg = d.join("o/legs/4.2");
    let mut names: Vec<_> = fs::read_dir(&leg).unwrap().map(|e| e.unwrap().file_name()).collect();
    names.sort();
    let first: Vec<Vec<u8>> = names.iter().map(|n| fs::read(leg.join(n)).unwrap()).collect();
    // The second run replaces the whole set (a non-empty folder needs --force).
    let again: Vec<&str> = args.iter().copied().chain(["--force"]).collect();
    ok(&run_in(d, &again));
    for (n, bytes) in names.iter().zip(&first) {
        assert_eq!(
            &fs::read(leg.join(n)).unwrap(),
            bytes,
            "{n:?} differs between two identical runs"
        );
    }
    assert!(names.len() >= 7, "{names:?}");
}

// ---- issue 16: help, argument checks before any work, errors printed once ----

/// Subcommand paths (e.g. `["kin", "fk"]`) listed under "Commands:" of `raffaello <path> --help`.
fn subcommands(d: &std::path::Path, path: &[&str]) -> Vec<Vec<String>> {
    let mut args: Vec<&str> = path.to_vec();
    args.push("--help");
    let help = ok(&run_in(d, &args));
    let mut out = Vec::new();
    let mut in_cmds = false;
    for line in help.lines() {
        if line.starts_with("Commands:") {
            in_cmds = true;
            continue;
        }
        if in_cmds {
            if !line.starts_with("  ") {
                in_cmds = false;
                continue;
            }
            let name = line.split_whitespace().next().unwrap().to_string();
            if name != "help" {
                let mut p: Vec<String> = path.iter().map(|s| s.to_string()).collect();
                p.push(name);
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn every_argument_has_a_help_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut todo = subcommands(d, &[]);
    let mut checked = 0;
    while let Some(path) = todo.pop() {
        let p: Vec<&str> = path.iter().map(|s| s.as_str()).collect();
        let subs = subcommands(d, &p);
        if !subs.is_empty() {
            todo.extend(subs);
            continue;
        }
        let mut args = p.clone();
        args.push("--help");
        let help = ok(&run_in(d, &args));
        let lines: Vec<&str> = help.lines().collect();
        let mut section = "";
        for (i, line) in lines.iter().enumerate() {
            if !line.starts_with(' ') && line.ends_with(':') {
                section = line;
                continue;
            }
            if !(section == "Arguments:" || section == "Options:") {
                continue;
            }
            let t = line.trim_start();
            let indent = line.len() - t.len();
            if !(indent == 2 || indent == 6) || !(t.starts_with('-') || t.starts_with('<') || t.starts_with('[')) {
                continue;
            }
            // "  --name <V>  text" or the text on the next, deeper-indented line.
            let inline = t.split("  ").skip(1).any(|s| !s.trim().is_empty());
            let next = lines.get(i + 1).is_some_and(|n| {
                let nt = n.trim_start();
                n.len() - nt.len() > indent && !nt.is_empty() && !nt.starts_with('-')
            });
            assert!(inline || next, "`raffaello {}`: no help on `{t}`\n{help}", p.join(" "));
            checked += 1;
        }
    }
    assert!(checked > 60, "only {checked} arguments found");
}

#[test]
fn help_gives_units() {
    let dir = tempfile::tempdir().unwrap();
    let h = ok(&run_in(dir.path(), &["map-at", "--help"]));
    for unit in ["[rad", "rad per facility second", "[facility m per mission m]"] {
        assert!(h.contains(unit), "missing `{unit}`:\n{h}");
    }
    let h = ok(&run_in(dir.path(), &["facility", "default", "--help"]));
    assert!(h.contains("--commented"), "{h}");
}

#[test]
fn scale_above_one_is_refused_with_a_hint_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    let e = fails(&run_in(
        d,
        &[
            "map-at", "m.csv", "--leg", "5.1", "--x", "0", "0", "0.5", "--scale", "2000", "--out", "o",
        ],
    ));
    assert!(e.contains("did you mean 1/2000?"), "{e}");
    assert!(!d.join("o").exists());
    for args in [
        vec!["map", "m.csv", "--scale", "669", "--out", "o"],
        vec![
            "explore",
            "m.csv",
            "--leg",
            "5.1",
            "--compare-scales",
            "1/2000,669",
            "--out",
            "o",
        ],
    ] {
        let e = fails(&run_in(d, &args));
        assert!(e.contains("did you mean 1/669?"), "{e}");
        assert!(!d.join("o").exists());
    }
}

#[test]
fn argument_errors_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    let cases: Vec<Vec<&str>> = vec![
        // --x is required.
        vec!["map-at", "m.csv", "--leg", "5.1", "--scale", "1/2000", "--out", "o"],
        // A unit the parser does not know.
        vec![
            "map-at", "m.csv", "--leg", "5.1", "--x", "1furlong", "0", "0.5", "--scale", "1/2000", "--out", "o",
        ],
        vec!["explore", "m.csv", "--leg", "5.1", "--grid", "0x3x3", "--out", "o"],
        vec!["explore", "m.csv", "--leg", "5.1", "--backend", "quantum", "--out", "o"],
        vec!["explore", "missing.csv", "--leg", "5.1", "--out", "o"],
        vec!["map", "m.csv", "--downsample", "1", "--out", "o"],
        vec!["dataset", "nowhere", "--out", "o"],
        vec!["dataset", ".", "--every", "0", "--out", "o"],
        vec!["validate-kinematics", "--poses", "0", "--out", "o"],
    ];
    for args in cases {
        let out = run_in(d, &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!d.join("o").exists(), "{args:?} wrote its output folder");
    }
}

#[test]
fn angles_accept_an_explicit_unit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    let x1 = 2.9f64;
    let rad = ok(&run_in(
        d,
        &[
            "map-at", "m.csv", "--leg", "5.1", "--x", "2.9", "0", "0.6", "--scale", "1/2000", "--out", "a", "--json",
        ],
    ));
    let deg_arg = format!("{}deg", x1.to_degrees());
    let deg = ok(&run_in(
        d,
        &[
            "map-at", "m.csv", "--leg", "5.1", "--x", &deg_arg, "0deg/s", "0.6", "--scale", "1/2000", "--out", "b",
            "--json",
        ],
    ));
    let xa: serde_json::Value = serde_json::from_str(&rad).unwrap();
    let xb: serde_json::Value = serde_json::from_str(&deg).unwrap();
    let a = xa["x"][0].as_f64().unwrap();
    let b = xb["x"][0].as_f64().unwrap();
    assert!((a - x1).abs() < 1e-15 && (b - x1).abs() < 1e-12, "{a} {b}");
}

#[test]
fn os_errors_are_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    // A folder where the output file should go: refused before writing (the output set never
    // replaces a folder with a file), named once.
    fs::create_dir_all(d.join("f.csv/x")).unwrap();
    let e = fails(&run_in(d, &["mission", "demo", "--out", "f.csv"]));
    assert!(e.matches("os error").count() <= 1, "{e}");
    assert_eq!(e.matches("f.csv").count(), 1, "{e}");
    assert!(d.join("f.csv/x").is_dir(), "the folder is left alone");
    let e = fails(&run_in(d, &["legs", "nothere.csv", "--out", "o"]));
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
}

#[test]
fn commented_facility_is_the_default_and_documents_every_key() {
    let dir = tempfile::tempdir().unwrap();
    let text = ok(&run_in(dir.path(), &["facility", "default", "--commented"]));
    let shipped = fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/facility.toml")).unwrap();
    assert_eq!(text, shipped);
    let f = raffaello::facility::Facility::from_toml(&text, std::path::Path::new("examples/facility.toml")).unwrap();
    assert_eq!(f, raffaello::facility::Facility::default());
    // Every key line is preceded by a comment (directly or after other keys of one comment).
    let plain = ok(&run_in(dir.path(), &["facility", "default"]));
    let keys: Vec<&str> = plain
        .lines()
        .filter_map(|l| l.split_once(" = ").map(|(k, _)| k.trim()))
        .filter(|k| !k.is_empty())
        .collect();
    for k in keys {
        assert!(
            text.lines().any(|l| l.starts_with(&format!("{k} = "))),
            "key `{k}` missing from the commented facility"
        );
    }
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        if l.starts_with('[') {
            assert!(lines[i - 1].starts_with('#'), "section {l} has no comment");
        }
    }
}

#[test]
fn shipped_ccsds_example_loads_and_splits_at_the_equator() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/ccsds/mission.toml");
    let table = ok(&run_in(dir.path(), &["legs", manifest, "--out", "legs"]));
    let legs: Vec<&str> = table.lines().filter(|l| l.starts_with("1.")).collect();
    assert_eq!(legs.len(), 2, "{table}");
    assert!(
        legs[0].contains("south") && legs[0].contains("hemisphere-change"),
        "{table}"
    );
    assert!(legs[1].contains("north"), "{table}");
}

/// `mission export` writes what the reader read: the CSV read back is the CCSDS mission, bit
/// for bit (same samples, same t, r, v, quaternions and Sun), and names the reader's notes.
#[test]
fn mission_export_writes_the_samples_as_read() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/ccsds/mission.toml");
    let out = ok(&run_in(dir.path(), &["mission", "export", manifest, "--out", "m.csv"]));
    assert!(out.contains("m.csv (121 samples)"), "{out}");
    let text = fs::read_to_string(dir.path().join("m.csv")).unwrap();
    assert!(text.contains("# note: time: mission time counts TDB seconds"), "{text}");
    let from_csv = raffaello::mission::load(&dir.path().join("m.csv")).unwrap();
    let from_ccsds = raffaello::mission::load(std::path::Path::new(manifest)).unwrap();
    assert_eq!(from_csv.samples, from_ccsds.samples);
}

#[test]
fn a_bare_oem_gets_a_manifest_hint() {
    let dir = tempfile::tempdir().unwrap();
    let oem = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/ccsds/camera.oem");
    let e = fails(&run_in(dir.path(), &["legs", oem, "--out", "o"]));
    assert!(
        e.contains("manifest") && e.contains("examples/ccsds/mission.toml"),
        "{e}"
    );
    assert!(!dir.path().join("o").exists());
}

/// Issue 30: a plain x1 beyond one turn gets the degrees hint; an infeasible `map-at` says
/// INFEASIBLE as its last line, writes `"feasible": false`, and `dataset` exports no frame of it
/// without `--include-infeasible`.
#[test]
fn an_infeasible_map_at_says_so_and_yields_no_dataset_frames() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv"]));
    let e = fails(&run_in(
        d,
        &[
            "map-at", "m.csv", "--leg", "5.1", "--x", "85.77", "0", "0.5", "--scale", "1/2000", "--out", "o",
        ],
    ));
    assert!(
        e.contains("85.77 rad = 4914°") && e.contains("did you mean `85.77deg`?"),
        "{e}"
    );
    assert!(!d.join("o").exists());
    // Taken as radians when the unit is written: one far pose of the scene, infeasible.
    let run = run_in(
        d,
        &[
            "map-at", "m.csv", "--leg", "5.1", "--x", "85.77rad", "0", "1.0", "--scale", "1/2000", "--out", "bad",
        ],
    );
    let text = ok(&run);
    let last = text.lines().last().unwrap();
    assert!(last.starts_with("INFEASIBLE: worst row "), "{text}");
    assert!(!text.trim_start().starts_with('{'), "no JSON without --json: {text}");
    let hint = String::from_utf8_lossy(&run.stderr);
    assert!(
        hint.contains("raffaello explore") && !hint.contains("raffaello dataset"),
        "{hint}"
    );
    let sol: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("bad/legs/5.1/solution.json")).unwrap()).unwrap();
    assert_eq!(sol["feasible"], false);
    // The dataset skips it: no frame, no label, and its one verdict line says so.
    // 0 frames: the run produced nothing it was asked for and exits 1 with the reason (issue 39).
    let run = run_in(d, &["dataset", "bad", "--out", "ds", "--every", "50"]);
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stderr).contains("nothing produced: dataset: 0 frames"));
    let out = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        out.lines()
            .last()
            .unwrap()
            .starts_with("NOT RUNNABLE: 0 of 0 runs: no piece exported, every piece INFEASIBLE"),
        "{out}"
    );
    let frames = fs::read_dir(d.join("ds/frames")).map(|r| r.count()).unwrap_or(0);
    assert_eq!(frames, 0);
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(d.join("ds/summary.json")).unwrap()).unwrap();
    assert_eq!(s["frames"], 0);
    assert_eq!(s["skipped_infeasible"], serde_json::json!(["5.1"]));
    // Nor a trajectory, a job or a cell for the robots.
    let robot_files = |p: &std::path::Path| -> Vec<String> {
        fs::read_dir(p)
            .map(|r| {
                r.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default()
    };
    let skipped = robot_files(&d.join("ds/robot"));
    assert!(
        skipped.iter().all(|f| !f.contains("5.1") && !f.contains("5_1")),
        "{skipped:?}"
    );
    // With --include-infeasible it is exported (and still said to be infeasible); --json prints
    // the summary instead of the human lines.
    let out = ok(&run_in(
        d,
        &[
            "dataset",
            "bad",
            "--out",
            "all",
            "--every",
            "90",
            "--include-infeasible",
            "--json",
        ],
    ));
    let s: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(s["frames"].as_u64().unwrap() >= 1, "{out}");
    let mut included = robot_files(&d.join("all/robot"));
    // (its run, refused by the robot verdict, is in not_runnable/)
    included.extend(robot_files(&d.join("all/robot/not_runnable")));
    assert!(included.iter().any(|f| f.ends_with(".urdf")), "{included:?}");
    assert!(included.iter().any(|f| f.ends_with(".yaml")), "{included:?}");
    // An old product without the verdict field reads as infeasible, with a warning.
    let p = d.join("bad/legs/5.1/solution.json");
    let mut v: serde_json::Value = serde_json::from_str(&fs::read_to_string(&p).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("feasible");
    fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    let run = run_in(d, &["dataset", "bad", "--out", "old", "--every", "50"]);
    assert_eq!(run.status.code(), Some(1), "0 frames: exit 1");
    let out = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(out.lines().last().unwrap().contains("INFEASIBLE"), "{out}");
    let warn = String::from_utf8_lossy(&run.stderr);
    assert!(
        warn.contains("without a `feasible` verdict") && warn.contains("5.1"),
        "{warn}"
    );
    assert_eq!(fs::read_dir(d.join("old/frames")).map(|r| r.count()).unwrap_or(0), 0);
}

/// `explore --plan` on a mission that names its body checks the plan against the facility with
/// that body as its mockup, as `plan` and `map --plan` do (it compared with the default
/// Itokawa mockup and refused every Bennu plan).
#[test]
fn explore_takes_the_plan_of_a_mission_with_its_own_body() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&run_in(d, &["mission", "demo", "--body", "bennu", "--out", "m.csv"]));
    ok(&run_in(
        d,
        &["plan", "m.csv", "--scale", "1/2000", "--backend", "cpu", "--out", "p"],
    ));
    let out = ok(&run_in(
        d,
        &[
            "explore",
            "m.csv",
            "--leg",
            "6.1",
            "--scale",
            "1/2000",
            "--plan",
            "p/plan.json",
            "--grid",
            "8x1x3",
            "--backend",
            "cpu",
            "--out",
            "e",
        ],
    ));
    assert!(d.join("e/grid.csv").is_file(), "{out}");
}

/// `kin --facility` takes the arm a facility file describes in OPW terms: `kin arms` lists it
/// after the presets, its FK equals the preset it describes, and a refused description names
/// the file, the line and the field.
#[test]
fn kin_takes_an_arm_the_facility_file_describes() {
    let dir = tempfile::tempdir().unwrap();
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/facility_opw_kr16.toml");
    let arms: serde_json::Value =
        serde_json::from_str(&ok(&run_in(dir.path(), &["kin", "--facility", example, "arms"]))).unwrap();
    let last = arms["arms"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(last["key"], "lab_kr16", "{last}");
    assert!(last["source"].as_str().unwrap().contains("kuka_kr16_support"), "{last}");
    let q = ["0.3", "-1.2", "0.9", "0.4", "-0.8", "2.0"];
    let fk = |args: &[&str]| -> serde_json::Value {
        let mut a = vec!["kin"];
        a.extend_from_slice(args);
        a.push("fk");
        a.extend_from_slice(&q);
        serde_json::from_str(&ok(&run_in(dir.path(), &a))).unwrap()
    };
    let (o, k) = (fk(&["--facility", example]), fk(&["--arm", "kuka_kr16_2"]));
    for key in ["position", "quaternion"] {
        let (a, b) = (o[key].as_array().unwrap(), k[key].as_array().unwrap());
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x.as_f64().unwrap() - y.as_f64().unwrap()).abs() < 1e-12,
                "{key}: {o} vs {k}"
            );
        }
    }
    let text = fs::read_to_string(example).unwrap();
    let line = text.lines().position(|l| l == "b = 0.0").unwrap() + 1;
    fs::write(dir.path().join("bad.toml"), text.replace("\nb = 0.0\n", "\nb = 0.1\n")).unwrap();
    let e = fails(&run_in(dir.path(), &["kin", "--facility", "bad.toml", "arms"]));
    assert!(
        e.contains(&format!("bad.toml:{line}: field `arms.lab_kr16.b`")) && e.contains("lateral"),
        "{e}"
    );
}

#[test]
fn kin_runs_on_every_built_in_arm_and_on_csv_batches() {
    let dir = tempfile::tempdir().unwrap();
    let arms: serde_json::Value = serde_json::from_str(&ok(&run_in(dir.path(), &["kin", "arms"]))).unwrap();
    let keys: Vec<&str> = arms["arms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["key"].as_str().unwrap())
        .collect();
    assert_eq!(keys[0], "gp12");
    assert!(keys.len() >= 4 && keys.contains(&"abb_irb2400") && keys.contains(&"kuka_kr6_r900_sixx"));
    for a in arms["arms"].as_array().unwrap() {
        assert!(a["source"].as_str().unwrap().contains("ros-industrial/"), "{a}");
    }
    // The ABB IRB 2400 at zero: tool0 at the chain's sums of the published offsets.
    let v: serde_json::Value = serde_json::from_str(&ok(&run_in(
        dir.path(),
        &["kin", "--arm", "abb_irb2400", "fk", "0", "0", "0", "0", "0", "0"],
    )))
    .unwrap();
    let p: Vec<f64> = v["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (p[0] - 0.94).abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 1.455).abs() < 1e-12,
        "{p:?}"
    );
    // A batch through FK and back through IK finds the joints it came from (KUKA: joint 2 past -pi).
    let q = [[0.3, -3.2, 1.0, 0.4, -0.8, 2.0], [-1.0, 0.2, -0.5, 1.5, 0.6, -4.0]];
    let mut csv = String::from("q1,q2,q3,q4,q5,q6\n");
    for r in &q {
        csv.push_str(&r.map(|x| x.to_string()).join(","));
        csv.push('\n');
    }
    fs::write(dir.path().join("q.csv"), csv).unwrap();
    let poses = ok(&run_in(
        dir.path(),
        &["kin", "--arm", "kuka_kr6_r900_sixx", "fk-batch", "q.csv"],
    ));
    assert_eq!(poses.lines().count(), 3, "{poses}");
    fs::write(dir.path().join("p.csv"), &poses).unwrap();
    let sols = ok(&run_in(
        dir.path(),
        &["kin", "--arm", "kuka_kr6_r900_sixx", "ik-batch", "p.csv"],
    ));
    for (i, r) in q.iter().enumerate() {
        let found = sols.lines().skip(1).any(|l| {
            let f: Vec<&str> = l.split(',').collect();
            f[0] == i.to_string()
                && f[2..8]
                    .iter()
                    .zip(r)
                    .all(|(a, b)| (a.parse::<f64>().unwrap() - b).abs() < 1e-9)
        });
        assert!(found, "pose {i}: {r:?} not among\n{sols}");
    }
    assert!(
        sols.contains("-q2-1"),
        "joint 2 a turn below its principal value is named: {sols}"
    );
    // Bad input names the file, the line and the field; an unknown arm names the known ones.
    fs::write(
        dir.path().join("bad.csv"),
        "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0,0,0,x,0,0\n",
    )
    .unwrap();
    let e = fails(&run_in(dir.path(), &["kin", "fk-batch", "bad.csv"]));
    assert!(e.contains("bad.csv: line 3, field `q4`"), "{e}");
    let e = fails(&run_in(
        dir.path(),
        &["kin", "--arm", "ur5", "fk", "0", "0", "0", "0", "0", "0"],
    ));
    assert!(e.contains("unknown arm") && e.contains("fanuc_lrmate200id"), "{e}");
}
