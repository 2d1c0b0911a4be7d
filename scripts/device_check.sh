#!/usr/bin/env bash
# One short, prepared device check for a machine with a real GPU (the `device` tool of a session
# that has one): builds, runs the GPU parity tests (explore::, verdict::) on the adapter, the
# explorer bench, and times a 128x33x65 grid over every sample of leg 7.1 (202 samples; issue
# target: at most 1 s, aim 50 ms) on the GPU (twice: the first run includes the pipeline's
# compilation) and on the CPU. Everything it measures is written under $OUT (default:
# results/device); $OUT/summary.txt gathers the card and the figures.
#
# Options (environment): GRID=N1xN2xN3 (default 128x33x65; e.g. GRID=16x3x9 to try the script
# end to end on a software adapter), SKIP_BENCH=1 (no criterion bench).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-results/device}"
GRID="${GRID:-128x33x65}"
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv > "$OUT/gpu.csv" 2>/dev/null || echo "no nvidia-smi" > "$OUT/gpu.csv"
nproc > "$OUT/cores.txt"
cargo build --release --quiet
status=0
RAFFAELLO_REQUIRE_ADAPTER=1 cargo test --release --test integration -- --nocapture explore:: verdict:: > "$OUT/parity.txt" 2>&1 || status=$?
B=target/release/raffaello
$B mission demo --out "$OUT/itokawa.csv" > /dev/null
for i in 1 2; do
  $B explore "$OUT/itokawa.csv" --leg 7.1 --scale 1/2000 --grid "$GRID" --backend gpu --out "$OUT/explore_gpu_$i" > "$OUT/explore_gpu_$i.txt" 2>&1
done
$B explore "$OUT/itokawa.csv" --leg 7.1 --scale 1/2000 --grid "$GRID" --backend cpu --out "$OUT/explore_cpu" > "$OUT/explore_cpu.txt" 2>&1
$B explore "$OUT/itokawa.csv" --leg 7.1 --scale 1/2000 --grid "$GRID" --backend auto --out "$OUT/explore_auto" > "$OUT/explore_auto.txt" 2>&1
# The GPU and CPU grids must classify the same cells (f32 against f64 parity, see parity.txt).
cmp_line=$(python3 - "$OUT" <<'PY' 2>&1 || true
import csv, sys
out = sys.argv[1]
def rows(p):
    with open(p) as f:
        return list(csv.DictReader(f))
g, c = rows(f"{out}/explore_gpu_2/grid.csv"), rows(f"{out}/explore_cpu/grid.csv")
diff = sum(1 for a, b in zip(g, c) if a["feasible"] != b["feasible"] and abs(float(b["g_max"])) >= 1e-3)
band = sum(1 for a, b in zip(g, c) if a["feasible"] != b["feasible"])
worst = max(abs(float(a["g_max"]) - float(b["g_max"])) for a, b in zip(g, c) if abs(float(b["g_max"])) <= 50)
print(f"gpu vs cpu grid: {len(c)} cells, {diff} classified differently outside |g_max| < 1e-3 ({band} in all), worst |g_max diff| {worst:.3e} (|g_max| <= 50)")
PY
)
if [ "${SKIP_BENCH:-0}" != 1 ]; then
  cargo bench --bench explore -- --warm-up-time 1 > "$OUT/bench_explore.txt" 2>&1 || status=$?
  cp results/bench/explore.json "$OUT/bench_explore.json" 2>/dev/null || true
fi
rm -f "$OUT"/explore_*/grid.csv
{
  echo "card: $(tail -n +2 "$OUT/gpu.csv" | head -1 | grep . || cat "$OUT/gpu.csv")"
  echo "cores: $(cat "$OUT/cores.txt")"
  grep -h "^backend" "$OUT/explore_gpu_1.txt" | sed 's/^/gpu /'
  for f in explore_gpu_1 explore_gpu_2 explore_cpu explore_auto; do
    echo "$f: $(grep -h "cells x" "$OUT/$f.txt")"
  done
  grep -h "^backend" "$OUT/explore_auto.txt" | sed 's/^/auto /'
  echo "$cmp_line"
  echo "parity tests: $(grep -h "^test result" "$OUT/parity.txt" || echo "no result")"
} > "$OUT/summary.txt"
cat "$OUT/summary.txt"
exit $status
