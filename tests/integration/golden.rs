//! The f64 reference held bit for bit across refactors: per-cell summaries, per-sample rows,
//! joint paths and kinematics of the reference walk, hashed (FNV-1a over the IEEE bits) and
//! compared with `tests/data/golden/kernel.json`, which was written by the code before the
//! kernel was made generic (`RAFFAELLO_WRITE_GOLDEN=1 cargo test --release --test integration
//! golden` writes it anew; do that only for an intended change of the reference, and say so).
//!
//! Covered: both demo bodies, every leg, at 1/2000 and 1/669 on the default facility; a
//! 10 x 3 x 6 grid of cells per leg (full summaries on every sample); three x per leg with every
//! row of every sample and both robots' joint paths; FK, the Jacobian, IVK, the manipulability
//! measures and every IK branch on 2,000 seeded joint vectors.

use std::collections::BTreeMap;

use raffaello::constraints::{CellSummary, Evaluator, GROUPS};
use raffaello::explore::Grid;
use raffaello::facility::Facility;
use raffaello::kinematics::{manipulability, Arm, Joints};
use raffaello::mapping::LegData;
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::verdict::{evaluate, summarize, BranchChoice};

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/golden/kernel.json");

#[derive(Default)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn u64(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    /// NaN payloads are not part of the reference: every NaN hashes alike.
    fn f(&mut self, v: f64) {
        self.u64(if v.is_nan() { 0x7ff8_0000_0000_0000 } else { v.to_bits() });
    }
    fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

fn summary_hash(s: &CellSummary) -> String {
    let mut h = Fnv::new();
    // The thesis' groups (the golden facility judges the samples alone: the path groups are
    // -inf, checked here, and not part of the hash).
    for v in &s.group_max[..GROUPS] {
        h.f(*v);
    }
    assert!(s.group_max[GROUPS..].iter().all(|v| *v == f64::NEG_INFINITY));
    h.f(s.g_max);
    h.u64(s.worst_row as u64);
    h.u64(s.worst_sample as u64);
    h.u64(s.infeasible_samples as u64);
    h.f(s.cost);
    h.hex()
}

fn joints_hash(h: &mut Fnv, q: &Joints) {
    for v in q.iter() {
        h.f(*v);
    }
}

/// Every key and its hashes, computed by the code under test.
fn compute() -> BTreeMap<String, Vec<String>> {
    let mut out = BTreeMap::new();
    // The thesis' verdict at the samples alone (`[motion] path_rows = false`): the reference
    // of the 161 rows, unchanged since the file was written. The controller's path rows and
    // the between-samples reserve are held by tests/integration/path_rows.rs and the parity
    // tests.
    let mut fac = Facility::default();
    fac.motion.path_rows = false;
    for body in [Body::Itokawa, Body::Bennu] {
        let m = demo(body).mission;
        for (sname, scale) in [("1/2000", 1.0 / 2000.0), ("1/669", 1.0 / 669.0)] {
            for l in segment(&m, &SegmentConfig::default()) {
                if l.len() < 3 {
                    continue;
                }
                let d = LegData::new(l.samples(&m), &fac, l.hemisphere);
                let ev = Evaluator::new(&fac, scale, l.hemisphere);
                let key = format!("{body:?}/{sname}/{}", l.id);
                let grid = Grid::new(10, 3, 6, 0.01).unwrap();
                let cells: Vec<String> = grid
                    .points()
                    .iter()
                    .map(|x| summary_hash(&summarize(&ev, &d, *x, None)))
                    .collect();
                out.insert(format!("cells/{key}"), cells);
                let mut paths = Vec::new();
                for x in [[0.3, 0.0, 0.6], [-2.0, 0.004, 0.35], [2.6, -0.007, 0.9]] {
                    let pe = evaluate(&ev, &d, x, None, BranchChoice::Best);
                    let mut hr = Fnv::new();
                    let mut hq = Fnv::new();
                    for (i, g) in pe.rows.iter().enumerate() {
                        for v in g.iter() {
                            hr.f(*v);
                        }
                        hr.f(pe.mu[i][0]);
                        hr.f(pe.mu[i][1]);
                        for st in &pe.robots[i] {
                            joints_hash(&mut hq, &st.q);
                            joints_hash(&mut hq, &st.qd);
                        }
                    }
                    hq.u64(pe.failures.len() as u64);
                    paths.push(format!(
                        "{} {} {}",
                        hr.hex(),
                        hq.hex(),
                        pe.branch.map(|b| b.label()).join(",")
                    ));
                }
                out.insert(format!("paths/{key}"), paths);
            }
        }
    }
    let arm = Arm::gp12();
    let lim = arm.spec.limits();
    let mut rng = raffaello::rng::XorShift64::new(0x5eed_601d);
    let mut kin = Vec::new();
    for _ in 0..2000 {
        let q: Joints = std::array::from_fn(|i| lim[i].0 + (lim[i].1 - lim[i].0) * rng.next_f64());
        let mut h = Fnv::new();
        let p = arm.fk(&q);
        for v in p.p.iter().chain(p.r.iter()) {
            h.f(*v);
        }
        let j = arm.jacobian(&q);
        for v in j.iter() {
            h.f(*v);
        }
        let qd = arm.ivk(
            &q,
            &nalgebra::Vector3::new(0.1, -0.2, 0.05),
            &nalgebra::Vector3::new(0.01, 0.3, -0.2),
        );
        joints_hash(&mut h, &qd);
        let mp = manipulability(&j);
        for m in [mp.linear, mp.angular] {
            h.f(m.mu1);
            h.f(m.mu2);
            h.f(m.mu3);
        }
        for s in arm.ik_all(&p) {
            joints_hash(&mut h, &s.joints);
        }
        kin.push(h.hex());
    }
    out.insert("kinematics".into(), kin);
    out
}

#[test]
fn the_reference_is_unchanged_bit_for_bit() {
    let now = compute();
    if std::env::var("RAFFAELLO_WRITE_GOLDEN").as_deref() == Ok("1") {
        std::fs::write(PATH, serde_json::to_string_pretty(&now).unwrap()).unwrap();
        eprintln!("wrote {PATH}");
        return;
    }
    let text = std::fs::read_to_string(PATH).expect("tests/data/golden/kernel.json");
    let want: BTreeMap<String, Vec<String>> = serde_json::from_str(&text).unwrap();
    assert_eq!(
        want.keys().collect::<Vec<_>>(),
        now.keys().collect::<Vec<_>>(),
        "the golden keys"
    );
    let mut bad = Vec::new();
    let mut total = 0;
    for (k, w) in &want {
        let n = &now[k];
        assert_eq!(w.len(), n.len(), "{k}: entry count");
        for (i, (a, b)) in w.iter().zip(n).enumerate() {
            total += 1;
            if a != b {
                bad.push(format!("{k}[{i}]: golden {a}, now {b}"));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} of {total} golden entries differ, first: {:?}",
        bad.len(),
        &bad[..bad.len().min(10)]
    );
}
