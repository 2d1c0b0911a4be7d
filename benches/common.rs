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
