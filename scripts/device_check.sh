#!/usr/bin/env bash
# One short, prepared device check for a machine with a real GPU (the `device` tool of a session
# that has one): builds, runs the GPU parity tests on the hardware adapter, the explorer bench,
# and times a 128x33x65 grid over a ~200-sample leg (issue target: at most 1 s). Everything it
# measures is written under $OUT (default: results/device).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-results/device}"
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv > "$OUT/gpu.csv" 2>/dev/null || echo "no nvidia-smi" > "$OUT/gpu.csv"
cargo build --release --quiet
RAFFAELLO_REQUIRE_ADAPTER=1 cargo test --release --test integration explore -- --nocapture > "$OUT/parity.txt" 2>&1
B=target/release/raffaello
$B mission demo --out "$OUT/itokawa.csv" > /dev/null
# Leg 7.1 has 202 samples. Run twice: the first run includes pipeline compilation.
for i in 1 2; do
  $B explore "$OUT/itokawa.csv" --leg 7.1 --scale 1/2000 --grid 128x33x65 --backend gpu --out "$OUT/explore_gpu_$i" > "$OUT/explore_gpu_$i.txt" 2>&1
done
$B explore "$OUT/itokawa.csv" --leg 7.1 --scale 1/2000 --grid 128x33x65 --backend cpu --out "$OUT/explore_cpu" > "$OUT/explore_cpu.txt" 2>&1
cargo bench --bench explore -- --warm-up-time 1 > "$OUT/bench_explore.txt" 2>&1 || true
cp results/bench/explore.json "$OUT/bench_explore.json" 2>/dev/null || true
rm -f "$OUT"/explore_*/grid.csv
grep -h "cells x" "$OUT"/explore_*.txt
