//! A newcomer's path through the README (issue 39), as the README itself says it: the
//! own-mission code block (extracted between its `newcomer:begin` / `newcomer:end` markers, so
//! the test follows the README) runs top to bottom in a fresh folder on a mission this test
//! writes, with `raffaello` on the PATH; the demo runs twice in a row; a closed pipe ends a run
//! quietly; every command the README shows parses; the README stays a front door (at most 300
//! lines, the two opening commands) and CONTRIBUTING names only files that exist.

use crate::common::{bin, run_in};
use std::path::Path;
use std::process::{Command, Stdio};

const README: &str = include_str!("../../README.md");
const CONTRIBUTING: &str = include_str!("../../CONTRIBUTING.md");

/// The verdict lines of a command's stdout (`WORD: ...` with WORD one of the verdict words).
fn verdict_lines(stdout: &str) -> Vec<&str> {
    stdout
        .lines()
        .filter(|l| {
            ["FEASIBLE: ", "INFEASIBLE: ", "LEGS: ", "RUNNABLE: "]
                .iter()
                .any(|w| l.starts_with(w))
        })
        .collect()
}

/// The shell block between the README's newcomer markers (without its fence lines).
fn newcomer_block() -> String {
    let a = README
        .find("<!-- newcomer:begin -->")
        .expect("README has the newcomer:begin marker");
    let b = README
        .find("<!-- newcomer:end -->")
        .expect("README has the newcomer:end marker");
    let block = &README[a..b];
    let lines: Vec<&str> = block.lines().skip(1).collect();
    assert!(
        lines[0].starts_with("```"),
        "the block opens with a fence: {:?}",
        lines[0]
    );
    let close = lines.iter().rposition(|l| l.trim() == "```").expect("a closing fence");
    lines[1..close].join("\n") + "\n"
}

/// Every `raffaello ...` command line in the README's code blocks, comments cut off.
fn readme_commands() -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for l in README.lines() {
        if l.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if !in_code {
            continue;
        }
        let t = l.trim();
        let cmd = t.split(" #").next().unwrap_or(t).trim();
        if let Some(rest) = cmd.strip_prefix("cargo run --release -- ") {
            out.push(format!("raffaello {rest}"));
        } else if cmd.starts_with("raffaello ") || cmd == "raffaello" {
            out.push(cmd.to_string());
        }
    }
    out
}

/// A short mission of two legs (the built-in Itokawa mission's first 420 samples, every third),
/// which names its body (`# body: itokawa`), as a newcomer's own file would.
fn write_mission(path: &Path) {
    let dm = raffaello::mission::demo::demo(raffaello::mission::demo::Body::Itokawa);
    let mut m = dm.mission;
    m.name = "my_mission".into();
    m.samples = m.samples.into_iter().take(420).step_by(3).collect();
    m.body = Some(raffaello::mission::body::TargetBody::builtin(
        raffaello::mission::demo::Body::Itokawa,
    ));
    raffaello::mission::csv::write(path, &m).expect("write the mission");
}

#[test]
fn the_readme_is_a_front_door() {
    let n = README.lines().count();
    assert!(n <= 300, "README.md has {n} lines; the front door keeps at most 300");
    let head: String = README.lines().take(30).collect::<Vec<_>>().join("\n");
    assert!(
        head.contains("cargo run --release -- demo"),
        "the first command near the top"
    );
    assert!(head.contains("cargo test --release"), "the test command near the top");
    for page in [
        "docs/commands.md",
        "docs/formats.md",
        "docs/handover.md",
        "docs/method.md",
    ] {
        assert!(README.contains(page), "the README links {page}");
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(page);
        assert!(p.exists(), "{page} exists");
    }
    // The glossary names what every number means.
    for term in [
        "**g**",
        "**x1**",
        "**x2**",
        "**x3**",
        "**dL**",
        "**dT**",
        "**runnable**",
        "**feasible fraction**",
        "**injected events**",
    ] {
        assert!(README.contains(term), "the glossary defines {term}");
    }
}

#[test]
fn contributing_names_only_files_that_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut checked = 0;
    for (i, piece) in CONTRIBUTING.split('`').enumerate() {
        // Odd pieces are inside backticks; a path is a word with a folder and no spaces.
        if i % 2 == 0 || piece.contains(' ') || piece.contains('<') || piece.contains('*') {
            continue;
        }
        let p = piece.trim_end_matches('/');
        let top = [
            "src/",
            "tests/",
            "docs/",
            "scripts/",
            "benches/",
            "shaders/",
            "examples/",
            "results/",
            ".ci/",
        ];
        if top.iter().any(|t| p.starts_with(t)) || p.ends_with(".md") && !p.contains('/') {
            assert!(
                root.join(p).exists(),
                "CONTRIBUTING.md names `{piece}`, which does not exist"
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} paths found in CONTRIBUTING.md");
}

#[test]
fn every_command_the_readme_shows_parses() {
    let cmds = readme_commands();
    assert!(cmds.len() >= 10, "README commands: {cmds:?}");
    let dir = tempfile::tempdir().unwrap();
    for c in &cmds {
        // The subcommand words (up to the first argument that is a value or a flag), then --help:
        // clap answers 0 for a command and subcommand that exist.
        // Commands with subcommands take two words (`mission demo`), the others one.
        let all: Vec<&str> = c.split_whitespace().skip(1).collect();
        let depth = match all.first() {
            Some(&("kin" | "mission" | "facility" | "constraints" | "table")) => 2,
            Some(w) if !w.starts_with('-') => 1,
            _ => 0,
        };
        let words: Vec<&str> = all.into_iter().take(depth).collect();
        let mut args: Vec<&str> = words.clone();
        args.push("--help");
        let out = run_in(dir.path(), &args);
        assert!(
            out.status.success(),
            "README command `{c}`: `raffaello {}` is not a command\n{}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn the_newcomers_path_runs_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_mission(&d.join("my_mission.csv"));
    let block = newcomer_block();
    let steps = block
        .lines()
        .filter(|l| l.trim_start().starts_with("raffaello "))
        .count();
    assert!(steps >= 8, "the block has the whole workflow: {block}");
    for step in ["legs", "plan", "map", "explore", "dataset", "robot", "view", "frontier"] {
        assert!(block.contains(&format!("raffaello {step} ")), "the block runs `{step}`");
    }
    assert!(block.contains("--plan plan/plan.json"), "map and explore use the plan");
    let path = format!(
        "{}:{}",
        bin().parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = Command::new("bash")
        .arg("-c")
        .arg(&block)
        .current_dir(d)
        .env("PATH", &path)
        .output()
        .expect("bash");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the README block failed:\n{stdout}\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Each command ended with exactly one verdict line.
    let v = verdict_lines(&stdout);
    assert_eq!(v.len(), steps, "one verdict line per command:\n{}", v.join("\n"));
    assert!(v[0].starts_with("LEGS: 2 legs"), "{}", v[0]);
    for f in [
        "legs/legs.json",
        "legs/legs.png",
        "plan/plan.json",
        "plan/plan.md",
        "map/summary.json",
        "explore_1.1/summary.json",
        "explore_1.1/grid.csv",
        "dataset/labels.json",
        "robot/summary.json",
        "frontier/frontier.json",
    ] {
        assert!(d.join(f).exists(), "{f} written by the README's block");
    }
    assert!(
        std::fs::read_dir(d.join("view"))
            .unwrap()
            .any(|e| e.unwrap().path().extension().is_some_and(|x| x == "html")),
        "a replay page"
    );
    // The plan prints the g convention with the row's name and unit, not a margin.
    let plan_md = std::fs::read_to_string(d.join("plan/plan.md")).unwrap();
    assert!(plan_md.contains("g_max (g <= 0 holds)"), "{plan_md}");
    let plan: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("plan/plan.json")).unwrap()).unwrap();
    let leg = &plan["legs"][0];
    assert_eq!(leg["g_max"].as_f64().unwrap(), -leg["margin"].as_f64().unwrap());
    assert!(!leg["worst_row"].as_str().unwrap().is_empty());
    // Run twice, the second run is refused (the output folders are the user's now)...
    let again = run_in(d, &["legs", "my_mission.csv", "--out", "legs"]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    // ... and --json gives the report alone on stdout, the verdict on stderr.
    let j = run_in(d, &["legs", "my_mission.csv", "--out", "legs", "--force", "--json"]);
    let rep: serde_json::Value = serde_json::from_slice(&j.stdout).expect("stdout is JSON");
    assert_eq!(rep["legs"].as_array().unwrap().len(), 2);
    assert!(String::from_utf8_lossy(&j.stderr).contains("LEGS: 2 legs"));
}

#[test]
fn the_demo_runs_twice_in_a_row() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for run in 0..2 {
        let out = run_in(d, &["demo", "--backend", "cpu"]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "demo run {run}: {}\n{}",
            stdout,
            String::from_utf8_lossy(&out.stderr)
        );
        let v = verdict_lines(&stdout);
        assert_eq!(v.len(), 1, "the demo ends with exactly one verdict line: {v:?}");
        assert_eq!(stdout.lines().rev().find(|l| !l.trim().is_empty()), Some(v[0]));
    }
    // A folder with anything else in it is not the demo's own: it needs --force.
    std::fs::write(d.join("out/demo/mine.txt"), "mine").unwrap();
    let third = run_in(d, &["demo", "--backend", "cpu"]);
    assert_eq!(third.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&third.stderr).contains("--force"));
    assert!(d.join("out/demo/mine.txt").exists(), "the user's file is kept");
}

#[test]
fn a_closed_pipe_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_mission(&d.join("m.csv"));
    // The reader closes before the program writes: the write meets EPIPE.
    let mut child = Command::new(bin())
        .args(["legs", "m.csv", "--out", "legs"])
        .current_dir(d)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(141),
        "closed stdout: exit 141 (128 + SIGPIPE); {stderr}"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
        "{stderr}"
    );
    // Into `head`, as a newcomer writes it: no panic, the usual status (0 or 141).
    let out = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "{} constraints list | head -3; exit ${{PIPESTATUS[0]}}",
            bin().display()
        ))
        .current_dir(d)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(out.status.code(), Some(0 | 141)), "{:?} {stderr}", out.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 3);
}

#[test]
fn json_is_printed_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for args in [
        &["facility", "default", "--json"][..],
        &["mission", "demo", "--out", "m.csv", "--json"][..],
        &["demo", "--json"][..],
    ] {
        let out = run_in(d, args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("--json has no meaning here"));
    }
    assert!(!d.join("m.csv").exists(), "nothing written when refused");
    let out = run_in(d, &["constraints", "list", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The thesis' 161 rows, then the path rows, numbered after them.
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), raffaello::constraints::ALL_ROWS);
    assert_eq!(v[0]["unit"], "rad");
    assert!(rows[raffaello::constraints::ROWS]["name"]
        .as_str()
        .unwrap()
        .contains("acc"));
}

#[test]
fn a_file_output_is_protected_like_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(run_in(d, &["mission", "demo", "--out", "m.csv"]).status.success());
    let before = std::fs::read(d.join("m.csv")).unwrap();
    let again = run_in(d, &["mission", "demo", "--body", "bennu", "--out", "m.csv"]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("file exists; pass --force"));
    assert_eq!(std::fs::read(d.join("m.csv")).unwrap(), before, "untouched");
    let forced = run_in(d, &["mission", "demo", "--body", "bennu", "--out", "m.csv", "--force"]);
    assert!(forced.status.success());
    assert_ne!(std::fs::read(d.join("m.csv")).unwrap(), before, "replaced with --force");
    // The export too.
    let e = run_in(d, &["mission", "export", "m.csv", "--out", "m.csv"]);
    assert_eq!(e.status.code(), Some(2));
}
