//! Fuzzing with proptest-driven byte mutators (the toolchain is stable: no cargo-fuzz).
//!
//! Each target takes a seed from `tests/data/fuzz/<target>/`, applies 1..4 random mutations
//! (byte flips, inserts, deletions, chunk duplication, line swaps, truncation, and "interesting"
//! tokens such as `nan`, `inf`, `1e308`, `1e-300`, `-0`, `4294967296`, a lone `\r`) and runs
//! the reader. A target passes when every execution returns `Ok` or `Err` — no panic, no abort
//! (a failed allocation aborts the whole test binary), no hang (the slowest execution is
//! reported and bounded) — and when what is accepted is sane (finite values, legs inside the
//! mission, a finite lamp axis).
//!
//! The normal test run executes `RAFFAELLO_FUZZ_CASES` cases per target (default 3000 for the in-memory
//! targets, 300 for the CCSDS one that goes through files: a few seconds in all); `scripts/fuzz.sh` runs many more and writes `results/fuzz.md`. Each target
//! prints one `fuzz <target>: ...` line with its executions (run with `--nocapture` to see it).
#![allow(dead_code)]

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Tokens spliced into inputs: boundary numbers, separators, line endings.
pub const TOKENS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-300",
    "1e306",
    "0",
    "-0",
    "0.0",
    "1",
    "-1",
    "4294967296",
    "18446744073709551616",
    "9999999999",
    "",
    ",",
    ",,",
    "\n",
    "\r",
    "\r\n",
    "#",
    "\"",
    "[",
    "]",
    "=",
    "{",
    "}",
    ".",
    "x",
    "1/0",
    "0x10",
    "\u{feff}",
    "\u{ff}",
    "é",
    " ",
    "\t",
    "META_START",
    "META_STOP",
    "DATA_START",
    "DATA_STOP",
    "CENTER_NAME =",
    "EPOCH =",
    "2025-03-01T12:00:00.000",
];

/// One mutation: kind, position, byte, token index.
pub type Mutation = (u8, usize, u8, usize);

/// Strategy of a mutation list.
pub fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    prop::collection::vec((0u8..9, any::<usize>(), any::<u8>(), 0..TOKENS.len()), 1..5)
}

/// Apply `muts` to `seed`.
pub fn mutate(seed: &[u8], muts: &[Mutation]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for &(kind, pos, byte, tok) in muts {
        let n = b.len();
        let at = if n == 0 { 0 } else { pos % (n + 1) };
        match kind {
            0 if n > 0 => b[at.min(n - 1)] ^= 1 << (byte % 8),
            1 => b.insert(at, byte),
            2 if n > 0 => {
                let len = 1 + (byte as usize % 16);
                let end = (at + len).min(n);
                b.drain(at.min(end)..end);
            }
            3 if n > 0 => {
                let len = 1 + (byte as usize * 7 % 200);
                let start = at.min(n - 1);
                let end = (start + len).min(n);
                let chunk: Vec<u8> = b[start..end].to_vec();
                let dest = (pos / 7) % (n + 1);
                b.splice(dest..dest, chunk);
            }
            4 | 5 => {
                // Replace the token-sized word at `at` (up to the next separator) with a token.
                let t = TOKENS[tok].as_bytes();
                let mut end = at;
                while end < n && !b" ,\n\r=[]".contains(&b[end]) {
                    end += 1;
                }
                b.splice(at..end, t.iter().copied());
            }
            6 => b.splice(at..at, TOKENS[tok].bytes()).for_each(drop),
            7 if n > 0 => {
                // Swap two lines.
                let lines: Vec<&[u8]> = b.split(|c| *c == b'\n').collect();
                if lines.len() > 2 {
                    let i = pos % lines.len();
                    let j = (pos / 3 + byte as usize) % lines.len();
                    let mut v: Vec<Vec<u8>> = lines.iter().map(|l| l.to_vec()).collect();
                    v.swap(i, j);
                    b = v.join(&b'\n');
                }
            }
            8 => b.truncate(at),
            _ => {}
        }
    }
    b
}

/// The files of a seed folder, sorted.
pub fn seeds(dir: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz").join(dir);
    let mut v: Vec<_> = std::fs::read_dir(&d)
        .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v.into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
}

/// Executions per target for this run: `RAFFAELLO_FUZZ_CASES`, else `default`.
pub fn cases_or(default: u32) -> u32 {
    std::env::var("RAFFAELLO_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Executions of the file-based CCSDS target: `RAFFAELLO_FUZZ_CASES_CCSDS`, else
/// `RAFFAELLO_FUZZ_CASES`, else 300.
pub fn cases() -> u32 {
    std::env::var("RAFFAELLO_FUZZ_CASES_CCSDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| cases_or(300))
}

/// Outcome counts of one target.
#[derive(Default)]
pub struct Tally {
    pub execs: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub slowest: Duration,
}

impl Tally {
    pub fn report(&self, target: &str, t0: Instant) {
        println!(
            "fuzz {target}: {} executions, {} accepted, {} rejected with an error, 0 panics, slowest {:.1} ms, {:.1} s",
            self.execs,
            self.accepted,
            self.rejected,
            self.slowest.as_secs_f64() * 1e3,
            t0.elapsed().as_secs_f64()
        );
    }
}

/// Longest one execution may take before it counts as a hang.
pub const HANG: Duration = Duration::from_secs(5);

/// Run `exec` on `cases()` mutants of the seeds in `dir`; `exec` returns whether the input was
/// accepted and panics on an insane accepted result.
pub fn run_target(target: &str, dir: &str, exec: impl Fn(&Path, &[u8]) -> bool) {
    let corpus = seeds(dir);
    assert!(!corpus.is_empty());
    let tally = std::cell::RefCell::new(Tally::default());
    let t0 = Instant::now();
    // The seeds themselves first.
    for (p, b) in &corpus {
        exec(p, b);
    }
    let mut runner = TestRunner::new(Config {
        cases: cases_or(3000),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&(any::<usize>(), mutations()), |(k, muts)| {
        let (p, seed) = &corpus[k % corpus.len()];
        let input = mutate(seed, &muts);
        let start = Instant::now();
        let ok = exec(p, &input);
        let dt = start.elapsed();
        let mut t = tally.borrow_mut();
        t.execs += 1;
        if ok {
            t.accepted += 1;
        } else {
            t.rejected += 1;
        }
        t.slowest = t.slowest.max(dt);
        prop_assert!(dt < HANG, "execution took {dt:?} (hang)");
        Ok(())
    });
    if let Err(e) = result {
        panic!("fuzz {target}: finding: {e}");
    }
    tally.borrow().report(target, t0);
}

/// CSV reader, then segmentation and the legs table on what it accepts.
fn csv_exec(path: &Path, bytes: &[u8]) -> bool {
    let text = match raffaello::mission::utf8_text(bytes.to_vec(), path) {
        Ok(t) => t,
        Err(e) => {
            assert!(e.to_string().contains(":"), "{e}");
            return false;
        }
    };
    match raffaello::mission::csv::parse(&text, path, "fuzz") {
        Ok(m) => {
            for s in &m.samples {
                assert!(s.t.is_finite() && s.r.norm().is_finite() && s.r.norm() > 0.0 && s.v.norm().is_finite());
            }
            let legs = raffaello::mission::legs::segment(&m, &Default::default());
            let mut next = 0;
            for l in &legs {
                assert_eq!(l.start, next, "legs must tile the mission");
                assert!(l.end > l.start && l.end <= m.samples.len());
                assert_eq!(l.mappable(), l.len() >= raffaello::mission::legs::MIN_LEG_SAMPLES);
                next = l.end;
            }
            assert_eq!(next, m.samples.len());
            let _ = raffaello::mission::legs_table(&legs, &m);
            true
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with(&*path.to_string_lossy()),
                "error must name the file: {msg}"
            );
            false
        }
    }
}

/// Facility TOML, then the derived geometry of what it accepts.
fn facility_exec(path: &Path, bytes: &[u8]) -> bool {
    let text = String::from_utf8_lossy(bytes);
    match raffaello::facility::Facility::from_toml(&text, path) {
        Ok(f) => {
            let s = f.lamp_axis();
            assert!(
                s.iter().all(|x| x.is_finite()) && (s.norm() - 1.0).abs() < 1e-12,
                "{s:?}"
            );
            for r in raffaello::roles::Robot::BOTH {
                let p = f.base_pose(r);
                assert!(p.p.iter().all(|x| x.is_finite()));
            }
            assert!(f.distance_of(0.2).is_finite() && f.distance_of(1.0).is_finite());
            assert!(f.target_centre(f.distance_of(0.6)).iter().all(|x| x.is_finite()));
            true
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(&*path.to_string_lossy()),
                "error must name the file: {msg}"
            );
            false
        }
    }
}

/// The limit checks of the command line on mutated flag values.
fn limits_exec(_: &Path, bytes: &[u8]) -> bool {
    let s = String::from_utf8_lossy(bytes);
    let mut ok = false;
    for line in s.lines() {
        ok |= raffaello::limits::check_grid(line).is_ok();
        if let Ok(v) = raffaello::app::parse_scale(line) {
            ok |= raffaello::limits::check_scale(v, "--scale").is_ok();
        }
    }
    ok
}

#[test]
fn fuzz_csv_reader() {
    run_target("csv", "csv", csv_exec);
}

#[test]
fn fuzz_facility_toml() {
    run_target("facility", "facility", facility_exec);
}

#[test]
fn fuzz_cli_limits() {
    // Grid and scale strings (the argument-vector fuzzer of the parser itself is in src/cli/args.rs).
    run_target("cli-values", "values", limits_exec);
}

#[test]
fn mutator_is_deterministic_and_changes_input() {
    let seed = b"t,rx\n1,2\n";
    let m = vec![(6u8, 3usize, 0u8, 0usize)];
    assert_eq!(mutate(seed, &m), mutate(seed, &m));
    assert_eq!(mutate(seed, &m), b"t,rnanx\n1,2\n".to_vec());
}
