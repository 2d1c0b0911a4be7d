//! Shared helpers of the benchmarks: machine description and JSON output under results/bench.
#![allow(dead_code)]

use std::path::PathBuf;

/// CPU model and core count of this machine.
pub fn machine() -> serde_json::Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    serde_json::json!({
        "cpu": cpu,
        "threads": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
    })
}

/// Write `value` to `results/bench/NAME.json` (atomically).
pub fn write(name: &str, value: &serde_json::Value) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("results").join("bench");
    let path = dir.join(format!("{name}.json"));
    raffaello::io::write_json(&path, value).expect("write bench result");
    println!("wrote {}", path.display());
}

/// Median seconds per call of `f` over `reps` batches of `n` calls.
pub fn per_call<F: FnMut()>(mut f: F, n: usize, reps: usize) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = std::time::Instant::now();
            for _ in 0..n {
                f();
            }
            t.elapsed().as_secs_f64() / n as f64
        })
        .collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// One leg of a demo mission on the default facility at 1/2000, ready to evaluate.
pub struct DemoLeg {
    pub body: raffaello::mission::demo::Body,
    pub id: String,
    pub ev: raffaello::constraints::Evaluator,
    pub data: raffaello::mapping::LegData,
}

/// Every leg of the demo missions of `bodies` (default segmentation, default facility, 1/2000).
pub fn demo_legs(bodies: &[raffaello::mission::demo::Body]) -> Vec<DemoLeg> {
    use raffaello::mission::legs::{segment, SegmentConfig};
    let fac = raffaello::facility::Facility::default();
    let mut out = Vec::new();
    for &body in bodies {
        let m = raffaello::mission::demo::demo(body).mission;
        for leg in segment(&m, &SegmentConfig::default()) {
            let h = leg.hemisphere;
            out.push(DemoLeg {
                body,
                id: leg.id.clone(),
                ev: raffaello::constraints::Evaluator::new(&fac, 1.0 / 2000.0, h),
                data: raffaello::mapping::LegData::new(leg.samples(&m), &fac, h),
            });
        }
    }
    out
}

/// CPU seconds (user + system, all threads) of this process so far, from /proc/self/stat
/// (clock ticks of 10 ms).
pub fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// An environment variable read as a count, `d` when absent or not a number.
pub fn env_usize(k: &str, d: usize) -> usize {
    std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d)
}
