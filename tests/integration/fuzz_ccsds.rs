//! Fuzz target of the CCSDS reader through its public entry, [`raffaello::mission::load`] on a
//! manifest: one of the four files of `tests/data/mission/ccsds/` (two OEM, two AEM) is mutated
//! per execution (the manifest itself too, now and then) and the mission is loaded. Passes when
//! nothing panics or hangs and what is accepted is finite with a non-zero range.

use super::fuzz::{cases, mutate, mutations, Tally, HANG};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::cell::RefCell;
use std::path::Path;
use std::time::Instant;

const FILES: [&str; 5] = ["camera.oem", "camera.aem", "target.aem", "sun.oem", "handmade.toml"];

#[test]
fn fuzz_ccsds_reader() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mission/ccsds");
    let originals: Vec<Vec<u8>> = FILES.iter().map(|f| std::fs::read(src.join(f)).unwrap()).collect();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (f, b) in FILES.iter().zip(&originals) {
        std::fs::write(d.join(f), b).unwrap();
    }
    let manifest = d.join("handmade.toml");
    raffaello::mission::load(&manifest).expect("the unmutated CCSDS seed loads");
    let tally = RefCell::new(Tally::default());
    let t0 = Instant::now();
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&(0usize..FILES.len() * 4, mutations()), |(k, muts)| {
        // The manifest is mutated in 1 of 20 executions, each data file in the rest.
        let which = if k == 0 { 4 } else { k % 4 };
        let input = mutate(&originals[which], &muts);
        std::fs::write(d.join(FILES[which]), &input).unwrap();
        let start = Instant::now();
        let r = raffaello::mission::load(&manifest);
        let dt = start.elapsed();
        std::fs::write(d.join(FILES[which]), &originals[which]).unwrap();
        let mut t = tally.borrow_mut();
        t.execs += 1;
        t.slowest = t.slowest.max(dt);
        prop_assert!(dt < HANG, "execution took {dt:?} (hang)");
        match r {
            Ok(m) => {
                t.accepted += 1;
                for s in &m.samples {
                    prop_assert!(s.t.is_finite() && s.r.norm().is_finite() && s.r.norm() > 0.0);
                    prop_assert!(s.v.norm().is_finite() && s.sun.norm().is_finite());
                }
            }
            Err(e) => {
                t.rejected += 1;
                let msg = e.to_string();
                prop_assert!(msg.contains(&*d.to_string_lossy()), "error must name the file: {msg}");
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("fuzz ccsds: finding: {e}");
    }
    tally.borrow().report("ccsds", t0);
}
