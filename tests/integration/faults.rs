//! Regression tests of issue 18 ("bad input and faults"): each reproduces one defect's input
//! and asserts the clear error (exit 2, message naming file, line and field) or the correct
//! data outcome. NaN rows inside the evaluator are tested with the verdict; here NaN and inf
//! are kept from entering at all.

use super::common::{bin, run_in};
use std::fs;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// `map-at` on leg 5.1 of the demo mission `m.csv` with the facility file `f.toml`, into `o`.
const MAP_AT_WITH_FACILITY: [&str; 14] = [
    "map-at",
    "m.csv",
    "--leg",
    "5.1",
    "--x",
    "2.79",
    "0",
    "0.7",
    "--scale",
    "1/2000",
    "--facility",
    "f.toml",
    "--out",
    "o",
];

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Exit status 2 with an `error:` line; returns stderr.
fn fails(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "expected exit 2, stderr: {err}");
    assert!(err.starts_with("error: "), "{err}");
    err
}

/// The demo mission CSV in `d` (`m.csv`), as lines.
fn demo(d: &Path) -> Vec<String> {
    ok(&run_in(d, &["mission", "demo", "--out", "m.csv", "--force"]));
    fs::read_to_string(d.join("m.csv"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// Index of the first data line.
fn first_data(lines: &[String]) -> usize {
    lines.iter().position(|l| l.starts_with("t,")).unwrap() + 1
}

/// A copy of `lines` with field `col` of data line `k` (0-based among data lines) set to `v`.
fn with_field(lines: &[String], k: usize, col: usize, v: &str) -> (Vec<String>, usize) {
    let i = first_data(lines) + k;
    let mut out = lines.to_vec();
    let mut f: Vec<String> = out[i].split(',').map(String::from).collect();
    f[col] = v.into();
    out[i] = f.join(",");
    (out, i + 1)
}

fn write_lines(p: &Path, lines: &[String]) {
    fs::write(p, lines.join("\n") + "\n").unwrap();
}

/// A short mission (the first 10 demo samples) whose last sample carries a 0.5 m/s manoeuvre:
/// its last leg has one sample.
fn last_sample_manoeuvre(d: &Path) -> String {
    let lines = demo(d);
    let h = first_data(&lines);
    let mut out: Vec<String> = lines[h - 1..h + 10].to_vec();
    let mut f: Vec<String> = out[10].split(',').map(String::from).collect();
    f[4] = format!("{}", f[4].parse::<f64>().unwrap() + 0.5);
    out[10] = f.join(",");
    write_lines(&d.join("short.csv"), &out);
    "short.csv".into()
}

fn leftovers(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    v.sort();
    v
}

#[test]
fn one_sample_leg_is_unmappable_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = last_sample_manoeuvre(d);
    let table = ok(&run_in(d, &["legs", &m, "--out", "legs"]));
    let last = table.lines().find(|l| l.starts_with("2.1 ")).unwrap();
    assert!(last.contains("unmappable: 1 sample"), "{table}");
    let j: serde_json::Value = serde_json::from_str(&fs::read_to_string(d.join("legs/legs.json")).unwrap()).unwrap();
    assert!(j["legs"][1]["unmappable"].as_str().unwrap().contains("at least 3"));
    // map-at on the short leg: a clear error, no panic (was exit 101 at mapping.rs:291).
    let e = fails(&run_in(
        d,
        &[
            "map-at", &m, "--leg", "2.1", "--x", "0", "0", "0.6", "--scale", "1/2000", "--out", "o",
        ],
    ));
    assert!(
        e.contains("short.csv") && e.contains("`2.1`") && e.contains("cannot be mapped"),
        "{e}"
    );
    assert!(!d.join("o").exists());
    // map maps the mappable leg and writes a complete set.
    ok(&run_in(d, &["map", &m, "--backend", "cpu", "--out", "mp"]));
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(d.join("mp/summary.json")).unwrap()).unwrap();
    assert_eq!(s["mapped_pieces"], 1);
    assert!(d.join("mp/legs/1.1/trajectory.csv").exists() && !d.join("mp/legs/2.1").exists());
}

#[test]
fn grid_and_image_sizes_are_limited_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    demo(d);
    for grid in ["5000x500x500", "4294967296x4294967296x1"] {
        let e = fails(&run_in(
            d,
            &["explore", "m.csv", "--leg", "5.1", "--grid", grid, "--out", "x"],
        ));
        assert!(e.contains("--grid"), "{e}");
    }
    assert!(!d.join("x").exists());
    fs::write(d.join("f.toml"), "[camera]\nwidth = 4294967295\nheight = 4294967295\n").unwrap();
    let e = fails(&run_in(d, &MAP_AT_WITH_FACILITY));
    assert!(e.contains("f.toml:2") && e.contains("camera.width"), "{e}");
}

#[test]
fn overflowing_and_degenerate_missions_are_rejected_with_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let lines = demo(d);
    let cases: Vec<(&str, Vec<String>, usize, &str)> = {
        let (r0, l0) = {
            let (a, _) = with_field(&lines, 4, 1, "0");
            let (b, _) = with_field(&a, 4, 2, "0");
            with_field(&b, 4, 3, "0")
        };
        let (big, lb) = with_field(&lines, 6, 1, "1e308");
        let (fast, lf) = with_field(&lines, 7, 5, "1e200");
        vec![
            ("r0.csv", r0, l0, "`r`"),
            ("big.csv", big, lb, "`r`"),
            ("fast.csv", fast, lf, "`v`"),
        ]
    };
    for (name, text, line, field) in cases {
        write_lines(&d.join(name), &text);
        let e = fails(&run_in(d, &["legs", name, "--out", "l"]));
        assert!(e.contains(&format!("{name}:{line}:")) && e.contains(field), "{e}");
    }
    // dt = 1e-300: times 0, 1e-300, 2e-300, ...
    let h = first_data(&lines);
    let mut tiny = lines[h - 1..h + 20].to_vec();
    for (k, l) in tiny.iter_mut().skip(1).enumerate() {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        f[0] = format!("{:e}", k as f64 * 1e-300);
        *l = f.join(",");
    }
    write_lines(&d.join("dt.csv"), &tiny);
    let e = fails(&run_in(d, &["legs", "dt.csv", "--out", "l"]));
    assert!(
        e.contains("dt.csv:3:") && e.contains("`t`") && e.contains("time step"),
        "{e}"
    );
    assert!(!d.join("l").exists());
}

#[test]
fn huge_oem_value_is_rejected_not_a_hang() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mission/ccsds");
    for f in ["camera.oem", "camera.aem", "target.aem", "sun.oem", "handmade.toml"] {
        fs::copy(src.join(f), d.join(f)).unwrap();
    }
    let oem = fs::read_to_string(d.join("camera.oem")).unwrap();
    let line = oem
        .lines()
        .position(|l| l.starts_with("2025-03-01T12:01:00.000 "))
        .unwrap();
    let mut lines: Vec<String> = oem.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[line].split(' ').map(String::from).collect();
    f[1] = "1e306".into(); // km: inf m once converted
    lines[line] = f.join(" ");
    write_lines(&d.join("camera.oem"), &lines);
    let t0 = Instant::now();
    let e = fails(&run_in(d, &["legs", "handmade.toml", "--out", "l"]));
    assert!(t0.elapsed() < Duration::from_secs(20));
    assert!(e.contains(".oem") || e.contains("handmade.toml"), "{e}");
    assert!(!d.join("l").exists());
}

#[test]
fn facility_numbers_are_finite_in_range_and_named_with_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    demo(d);
    let cases = [
        ("# robot\n[robot1]\nyaw_deg = nan\n", 3, "robot1.yaw_deg"),
        ("[links]\nbase = -0.1\n", 2, "links.base"),
        ("[links]\nwrist = nan\n", 2, "links.wrist"),
        ("[camera_mount]\nbody_radius = -0.3\n", 2, "camera_mount.body_radius"),
        ("[mockup]\nplug_length = inf\n", 2, "mockup.plug_length"),
        ("[rail]\ntravel = inf\n", 2, "rail.travel"),
        ("[rail]\ncandidates = [0.0, nan]\n", 2, "rail.candidates"),
        (
            "note = \"x\"\ntarget_distance = [1.2, 1.5, 2.0]\n",
            2,
            "target_distance",
        ),
        ("[lamp]\naxis = [0.0, 0.0, 0.0]\n", 2, "lamp.axis"),
        ("time_scale = \"fast\"\n", 1, "time_scale"),
    ];
    for (k, (text, line, field)) in cases.iter().enumerate() {
        let name = format!("f{k}.toml");
        fs::write(d.join(&name), text).unwrap();
        let e = fails(&run_in(
            d,
            &[
                "map-at",
                "m.csv",
                "--leg",
                "5.1",
                "--x",
                "2.79",
                "0",
                "0.7",
                "--scale",
                "1/2000",
                "--facility",
                &name,
                "--out",
                "o",
            ],
        ));
        assert!(
            e.contains(&format!("{name}:{line}:")) && e.contains(&format!("`{field}`")),
            "{text:?}: {e}"
        );
    }
    // A tiny but non-zero lamp axis and one whose norm overflows are directions, not errors:
    // the mapping runs and writes finite numbers only.
    for (k, axis) in ["[-1e-10, 1.7320508e-10, 0]", "[-1e200, 1.7320508e200, 0]"]
        .iter()
        .enumerate()
    {
        let name = format!("axis{k}.toml");
        let out = format!("axis{k}");
        fs::write(d.join(&name), format!("[lamp]\naxis = {axis}\n")).unwrap();
        ok(&run_in(
            d,
            &[
                "map-at",
                "m.csv",
                "--leg",
                "5.1",
                "--x",
                "2.79",
                "0",
                "0.7",
                "--scale",
                "1/2000",
                "--facility",
                &name,
                "--out",
                &out,
            ],
        ));
        let traj = fs::read_to_string(d.join(&out).join("legs/5.1/trajectory.csv")).unwrap();
        assert!(!traj.contains("NaN") && !traj.contains("inf"), "{axis}");
    }
}

#[test]
fn scale_and_downsample_out_of_range_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    demo(d);
    for s in ["1e300", "0", "-1/2000", "2", "1/0"] {
        let e = fails(&run_in(
            d,
            &[
                "map-at", "m.csv", "--leg", "5.1", "--x", "2.79", "0", "0.7", "--scale", s, "--out", "o",
            ],
        ));
        assert!(e.contains("scale"), "{s}: {e}");
    }
    for m in ["0", "1"] {
        let e = fails(&run_in(d, &["map", "m.csv", "--downsample", m, "--out", "o"]));
        assert!(e.contains("--downsample"), "{e}");
        let e = fails(&run_in(
            d,
            &["explore", "m.csv", "--leg", "5.1", "--downsample", m, "--out", "o"],
        ));
        assert!(e.contains("--downsample"), "{e}");
    }
    assert!(!d.join("o").exists());
}

#[test]
fn table_rejects_wrong_schema_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (sub, file, text, needle) in [
        ("a", "summary.json", "{\"x\": 1}", "missing field"),
        (
            "b",
            "summary.json",
            "{\"scale_label\": \"1/2\", \"legs\": 1, \"seconds\": 1, \"pieces\": 3}",
            "invalid type",
        ),
        (
            "c",
            "compare_scales.json",
            "[{\"scale\": \"1/2000\"}]",
            "missing field `rail_position`",
        ),
    ] {
        fs::create_dir(d.join(sub)).unwrap();
        fs::write(d.join(sub).join(file), text).unwrap();
        let args: Vec<&str> = if file == "summary.json" {
            vec!["table", "scales", sub, sub]
        } else {
            vec!["table", "fractions", sub]
        };
        let e = fails(&run_in(d, &args));
        assert!(e.contains(&format!("{sub}/{file}:1:")) && e.contains(needle), "{e}");
    }
}

/// `table scales` prints each run's total time from its `summary.json` (the typed
/// `MapSummary`); a summary without `seconds` is refused with the file and the field named,
/// never shown as 0 s.
#[test]
fn table_reads_the_run_time_and_requires_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let short = last_sample_manoeuvre(d);
    ok(&run_in(d, &["map", &short, "--backend", "cpu", "--out", "mp"]));
    let text = fs::read_to_string(d.join("mp/summary.json")).unwrap();
    let s: raffaello::products::MapSummary = serde_json::from_str(&text).unwrap();
    assert!(s.seconds > 0.0, "{}", s.seconds);
    let t = ok(&run_in(d, &["table", "scales", "mp", "mp"]));
    assert!(t.contains(&format!("total {:.2} s", s.seconds)), "{t}");
    // The same file without its `seconds` line.
    let cut: Vec<&str> = text.lines().filter(|l| !l.starts_with("  \"seconds\"")).collect();
    assert_eq!(cut.len() + 1, text.lines().count());
    fs::create_dir(d.join("bad")).unwrap();
    fs::write(d.join("bad/summary.json"), cut.join("\n").replace(",\n}", "\n}")).unwrap();
    let e = fails(&run_in(d, &["table", "scales", "mp", "bad"]));
    assert!(
        e.contains("bad/summary.json:") && e.contains("missing field `seconds`"),
        "{e}"
    );
}

#[test]
fn output_sets_are_transactional() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    demo(d);
    let short = last_sample_manoeuvre(d);
    ok(&run_in(d, &["map", &short, "--backend", "cpu", "--out", "mp"]));
    // A used folder is refused; nothing in it changes.
    let before = fs::read(d.join("mp/summary.json")).unwrap();
    let e = fails(&run_in(d, &["legs", "m.csv", "--out", "mp"]));
    assert!(e.contains("mp: folder is not empty") && e.contains("--force"), "{e}");
    assert_eq!(fs::read(d.join("mp/summary.json")).unwrap(), before);
    // --force replaces the whole set: no file of the old set survives.
    ok(&run_in(d, &["legs", "m.csv", "--out", "mp", "--force"]));
    let mut names: Vec<_> = fs::read_dir(d.join("mp"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["legs.json", "legs.png"]);
    // --force never replaces the working folder (it holds the inputs).
    let e = fails(&run_in(d, &["legs", "m.csv", "--out", ".", "--force"]));
    assert!(e.contains("working folder"), "{e}");
    assert!(d.join("m.csv").exists());
    // A run that fails after it started leaves neither a target nor a staging folder or lock.
    let e = fails(&run_in(
        d,
        &[
            "map-at", "m.csv", "--leg", "9.9", "--x", "0", "0", "0.6", "--scale", "1/2000", "--out", "failed",
        ],
    ));
    assert!(e.contains("no leg `9.9`"), "{e}");
    assert!(!d.join("failed").exists());
    assert!(leftovers(d).is_empty(), "{:?}", leftovers(d));
    // An --out that is a file, a symbolic link or a device is refused, and left as it was.
    fs::write(d.join("file"), "keep").unwrap();
    let e = fails(&run_in(d, &["legs", "m.csv", "--out", "file"]));
    assert!(e.contains("file: exists and is not a folder"), "{e}");
    assert_eq!(fs::read_to_string(d.join("file")).unwrap(), "keep");
    std::os::unix::fs::symlink(d.join("mp"), d.join("link")).unwrap();
    let e = fails(&run_in(d, &["legs", "m.csv", "--out", "link", "--force"]));
    assert!(e.contains("symbolic link"), "{e}");
    let e = fails(&run_in(d, &["legs", "m.csv", "--out", "/dev/null"]));
    assert!(e.contains("/dev/null: exists and is not a folder"), "{e}");
    std::os::unix::fs::symlink(d.join("file"), d.join("m2.csv")).unwrap();
    let e = fails(&run_in(d, &["mission", "demo", "--out", "m2.csv"]));
    assert!(e.contains("symbolic link"), "{e}");
    assert_eq!(fs::read_to_string(d.join("file")).unwrap(), "keep");
}

/// Start `validate-kinematics` with many poses (tens of seconds) into `out` and wait until its
/// staging folder exists.
fn start_long_run(d: &Path, out: &str) -> std::process::Child {
    let child = Command::new(bin())
        .args(["validate-kinematics", "--poses", "5000000", "--out", out])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !leftovers(d).iter().any(|n| n.contains(".staging-")) {
        assert!(t0.elapsed() < Duration::from_secs(20), "no staging folder appeared");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

fn signal(child: &std::process::Child, sig: &str) {
    let st = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

#[test]
fn a_lock_stops_a_second_run_and_signals_clean_the_staging_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for sig in ["-INT", "-TERM"] {
        let mut child = start_long_run(d, "vk");
        assert!(leftovers(d).contains(&".vk.lock".to_string()));
        // A second run into the same folder is refused while the first holds the lock.
        let e = fails(&run_in(d, &["validate-kinematics", "--poses", "10", "--out", "vk"]));
        assert!(e.contains("another run") && e.contains(&child.id().to_string()), "{e}");
        signal(&child, sig);
        let st = child.wait().unwrap();
        assert_eq!(st.code(), Some(130), "{sig}");
        assert!(leftovers(d).is_empty(), "{sig}: {:?}", leftovers(d));
        assert!(!d.join("vk").exists());
    }
    // A run killed outright leaves a stale lock: the next run takes it over and cleans up.
    let mut child = start_long_run(d, "vk");
    child.kill().unwrap();
    child.wait().unwrap();
    ok(&run_in(d, &["validate-kinematics", "--poses", "10", "--out", "vk"]));
    assert!(leftovers(d).is_empty(), "{:?}", leftovers(d));
    assert!(d.join("vk/kinematics.json").exists());
}

#[test]
fn clearer_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let lines = demo(d);
    // Invalid UTF-8: the line and column, said once.
    let mut bytes = fs::read(d.join("m.csv")).unwrap();
    let h = first_data(&lines);
    let at: usize = lines[..h + 2].iter().map(|l| l.len() + 1).sum::<usize>() + 3;
    bytes[at] = 0xff;
    fs::write(d.join("bad.csv"), &bytes).unwrap();
    let e = fails(&run_in(d, &["legs", "bad.csv", "--out", "l"]));
    assert!(
        e.contains(&format!("bad.csv:{}:", h + 3)) && e.contains("invalid UTF-8"),
        "{e}"
    );
    assert_eq!(e.matches("invalid UTF-8").count(), 1, "said once: {e}");
    // An OS error is printed once.
    let e = fails(&run_in(d, &["legs", "missing.csv", "--out", "l"]));
    assert_eq!(e.matches("os error 2").count(), 1, "{e}");
    // CR-only line endings read like LF.
    fs::write(d.join("cr.csv"), lines.join("\r") + "\r").unwrap();
    let a = ok(&run_in(d, &["legs", "cr.csv", "--out", "cr"]));
    let b = ok(&run_in(d, &["legs", "m.csv", "--out", "lf"]));
    assert_eq!(a.lines().next(), b.lines().next());
    assert_eq!(
        a.lines().filter(|l| !l.starts_with("wrote")).collect::<Vec<_>>(),
        b.lines().filter(|l| !l.starts_with("wrote")).collect::<Vec<_>>()
    );
    // Invalid UTF-8 in a facility file names the line.
    fs::write(d.join("f.toml"), b"time_scale = 0.01\nnote = \"\xff\"\n").unwrap();
    let e = fails(&run_in(d, &MAP_AT_WITH_FACILITY));
    assert!(e.contains("f.toml:2:") && e.contains("UTF-8"), "{e}");
}
