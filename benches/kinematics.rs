//! FK, IK (all branches) and Jacobian per call. Target: IK at most 1 µs on one core.
//! Writes results/bench/kinematics.json.

use criterion::{black_box, criterion_group, Criterion};
use raffaello::kinematics::{Arm, IkTracker};

#[path = "common.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let arm = Arm::gp12();
    let q = [0.3, 0.2, -0.4, 1.0, -0.7, 2.5];
    let pose = arm.fk(&q);
    let mut g = c.benchmark_group("kinematics");
    g.sample_size(30).measurement_time(std::time::Duration::from_secs(2));
    g.bench_function("fk", |b| b.iter(|| arm.fk(black_box(&q))));
    g.bench_function("ik_all_branches", |b| b.iter(|| arm.ik_all(black_box(&pose))));
    let mut tr = IkTracker::starting_at(Default::default(), q);
    g.bench_function("ik_path_step", |b| b.iter(|| tr.next(&arm, black_box(&pose))));
    g.bench_function("jacobian", |b| b.iter(|| arm.jacobian(black_box(&q))));
    g.finish();
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    // A plain timing pass for the record (median of batches, one core).
    let arm = Arm::gp12();
    let q = [0.3, 0.2, -0.4, 1.0, -0.7, 2.5];
    let pose = arm.fk(&q);
    let fk = common::per_call(
        || {
            black_box(arm.fk(black_box(&q)));
        },
        20000,
        15,
    );
    let ik = common::per_call(
        || {
            black_box(arm.ik_all(black_box(&pose)));
        },
        20000,
        15,
    );
    let mut tr = IkTracker::starting_at(Default::default(), q);
    let iks = common::per_call(
        || {
            black_box(tr.next(&arm, black_box(&pose)));
        },
        20000,
        15,
    );
    let jac = common::per_call(
        || {
            black_box(arm.jacobian(black_box(&q)));
        },
        20000,
        15,
    );
    let n = arm.ik_all(&pose).len();
    let v = serde_json::json!({
        "machine": common::machine(),
        "fk_ns": fk * 1e9,
        "ik_all_branches_ns": ik * 1e9,
        "ik_all_branches_solutions": n,
        "ik_path_step_ns": iks * 1e9,
        "jacobian_ns": jac * 1e9,
        "target_ik_ns": 1000.0,
    });
    println!("{}", serde_json::to_string_pretty(&v).unwrap());
    common::write("kinematics", &v);
}
