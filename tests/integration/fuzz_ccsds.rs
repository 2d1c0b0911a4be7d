//! Fuzz targets of the CCSDS reader. The file target goes through its public entry,
//! [`raffaello::mission::load`] on a manifest: one of the four files of
//! `tests/data/mission/ccsds/` (two OEM, two AEM) is mutated per execution (the manifest itself
//! too, now and then) and the mission is loaded. The in-memory target runs the same reader on
//! mutated texts without the file system (fast enough for 1e6 executions), with NDM/XML and
//! spin-state seeds too. Both pass when nothing panics or hangs and what is accepted is finite
//! with a non-zero range.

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

/// Seeds of the in-memory target beyond the mission's four files: NDM/XML and spin-state
/// conformance files, parsed alone.
const EXTRA: [&str; 5] = [
    "xml/oem_v2_accel_cov.xml",
    "xml/aem_annex_g2_spin.xml",
    "xml/aem_v1_quaternion_annex.xml",
    "aem/v2_spin_nutation_mom.aem",
    "oem/v2_duplicate_records.oem",
];

/// The same reader without the file system, so that it runs 1e6 executions in minutes
/// (`RAFFAELLO_FUZZ_CASES`, default 3000): one of the mission's four texts is mutated, read
/// from bytes as [`raffaello::mission::load`] reads it, parsed, and assembled with the other
/// three (parsed once); now and then the manifest text, or an NDM/XML or spin-state
/// conformance file parsed alone. Passes when nothing panics or hangs and what is accepted is
/// finite with a non-zero range, unit quaternions and legs inside the mission.
#[test]
fn fuzz_ccsds_reader_in_memory() {
    use raffaello::mission::ccsds;
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mission/ccsds");
    let conf = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ccsds_conformance");
    let originals: Vec<Vec<u8>> = FILES.iter().map(|f| std::fs::read(src.join(f)).unwrap()).collect();
    let extra: Vec<Vec<u8>> = EXTRA.iter().map(|f| std::fs::read(conf.join(f)).unwrap()).collect();
    let paths: Vec<std::path::PathBuf> = FILES.iter().map(|f| src.join(f)).collect();
    let text = |k: usize| String::from_utf8(originals[k].clone()).unwrap();
    let cam = ccsds::parse_oem(&text(0), &paths[0]).unwrap();
    let cam_att = ccsds::parse_aem(&text(1), &paths[1]).unwrap();
    let tgt_att = ccsds::parse_aem(&text(2), &paths[2]).unwrap();
    let sun = ccsds::parse_oem(&text(3), &paths[3]).unwrap();
    ccsds::assemble("seed", &cam, &cam_att, &tgt_att, &sun).expect("the unmutated seed assembles");
    let tally = RefCell::new(Tally::default());
    let t0 = Instant::now();
    let mut runner = TestRunner::new(Config {
        cases: super::fuzz::cases_or(3000),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&(0usize..40, mutations()), |(k, muts)| {
        let start = Instant::now();
        let outcome: Result<Option<raffaello::mission::Mission>, raffaello::mission::MissionError> = match k {
            0 => {
                let input = mutate(&originals[4], &muts);
                if let Ok(t) = std::str::from_utf8(&input) {
                    let _ = toml::from_str::<ccsds::Manifest>(t);
                }
                Ok(None)
            }
            1..=5 => {
                let p = conf.join(EXTRA[k - 1]);
                let input = mutate(&extra[k - 1], &muts);
                raffaello::mission::utf8_text(input, &p).and_then(|t| {
                    if EXTRA[k - 1].contains("oem") {
                        ccsds::parse_oem(&t, &p).map(|_| None)
                    } else {
                        ccsds::parse_aem(&t, &p).map(|_| None)
                    }
                })
            }
            _ => {
                let which = k % 4;
                let input = mutate(&originals[which], &muts);
                raffaello::mission::utf8_text(input, &paths[which]).and_then(|t| {
                    let (mut o, mut a) = (None, None);
                    if which == 0 || which == 3 {
                        o = Some(ccsds::parse_oem(&t, &paths[which])?);
                    } else {
                        a = Some(ccsds::parse_aem(&t, &paths[which])?);
                    }
                    let m = match which {
                        0 => ccsds::assemble("f", o.as_ref().unwrap(), &cam_att, &tgt_att, &sun),
                        1 => ccsds::assemble("f", &cam, a.as_ref().unwrap(), &tgt_att, &sun),
                        2 => ccsds::assemble("f", &cam, &cam_att, a.as_ref().unwrap(), &sun),
                        _ => ccsds::assemble("f", &cam, &cam_att, &tgt_att, o.as_ref().unwrap()),
                    }?;
                    raffaello::mission::check_samples(&m.samples, None, &paths[which])?;
                    Ok(Some(m))
                })
            }
        };
        let dt = start.elapsed();
        let mut t = tally.borrow_mut();
        t.execs += 1;
        t.slowest = t.slowest.max(dt);
        prop_assert!(dt < HANG, "execution took {dt:?} (hang)");
        match outcome {
            Ok(m) => {
                t.accepted += 1;
                if let Some(m) = m {
                    for s in &m.samples {
                        prop_assert!(s.t.is_finite() && s.r.norm().is_finite() && s.r.norm() > 0.0);
                        prop_assert!((s.q_nc.coords.norm() - 1.0).abs() < 1e-12);
                        prop_assert!((s.q_nt.coords.norm() - 1.0).abs() < 1e-12);
                    }
                    let legs = raffaello::mission::legs::segment(&m, &Default::default());
                    prop_assert!(legs.iter().all(|l| l.end <= m.samples.len() && l.start < l.end));
                    prop_assert!(m.cuts.iter().all(|c| c.index < m.samples.len()));
                }
            }
            Err(e) => {
                t.rejected += 1;
                let msg = e.to_string();
                prop_assert!(
                    msg.contains(".oem") || msg.contains(".aem") || msg.contains(".xml"),
                    "error must name the file: {msg}"
                );
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("fuzz ccsds-memory: finding: {e}");
    }
    tally.borrow().report("ccsds-memory", t0);
}
