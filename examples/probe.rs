use raffaello::constraints::*;
use raffaello::facility::Facility;
use raffaello::mapping::LegData;
use raffaello::mission::{demo, legs};
fn main() {
    let dm = demo::demo(demo::Body::Itokawa);
    let m = &dm.mission;
    let ls = legs::segment(m, &legs::SegmentConfig::default());
    println!("{}", legs::legs_table(&ls, m));
    let scale: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1.0/2000.0);
    let fac = Facility::default().resolved_for(scale);
    let names = names();
    for leg in &ls {
        let d = LegData::new(leg.samples(m), &fac, leg.hemisphere.sign());
        let ev = Evaluator::new(&fac, scale, leg.hemisphere.sign());
        let (n1, n3) = (72, 17);
        let mut feas = 0; let mut best = (f64::INFINITY, [0.0;3], 0usize, 0usize);
        let mut gcount = [0usize; GROUPS];
        for i in 0..n1 { for j in 0..n3 {
            let x = [-std::f64::consts::PI + 2.0*std::f64::consts::PI*i as f64/n1 as f64, 0.0, 0.2 + 0.8*j as f64/(n3-1) as f64];
            let c = summarize(&ev, &d, x, None);
            if c.feasible() { feas += 1; if c.cost < best.0 { best = (c.cost, x, 0, 0); } }
            for g in 0..GROUPS { if c.group_max[g] > 0.0 { gcount[g] += 1; } }
            let _ = &names;
        }}
        println!("leg {} n={} phase {:.0}-{:.0} deg feasible {}/{} best {:?} violating-per-group {:?}", leg.id, d.len(),
          d.phase.iter().cloned().fold(f64::INFINITY,f64::min).to_degrees(), d.phase.iter().cloned().fold(0.0,f64::max).to_degrees(), feas, n1*n3, best, gcount);
    }
}
