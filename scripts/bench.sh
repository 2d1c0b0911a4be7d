#!/usr/bin/env bash
# Run the benchmarks and write their figures, with the machine and the adapter, to
# results/bench/*.json (each bench writes its own file), plus the end-to-end demo time.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p results/bench
for b in kinematics constraints explore adaptive optimize frames images; do
  echo "+ cargo bench --bench $b" >&2
  cargo bench --bench "$b" -- --warm-up-time 1 > "results/bench/$b.log" 2>&1 || { tail -30 "results/bench/$b.log"; exit 1; }
done
# The explorer again through llvmpipe's GL driver (the run above takes wgpu's default, Vulkan:
# lavapipe); each run also writes results/bench/explore_<backend>.json, explore.json is the last.
echo "+ WGPU_BACKEND=gl cargo bench --bench explore" >&2
WGPU_BACKEND=gl cargo bench --bench explore -- --warm-up-time 1 > results/bench/explore_gl.log 2>&1 \
  || { tail -30 results/bench/explore_gl.log; exit 1; }
# Every figure with the machine, the thread count and the adapter it was measured on.
python3 - <<'PY'
import json, glob, os
for f in sorted(glob.glob("results/bench/*.json")):
    d = json.load(open(f))
    m = d.get("machine", {})
    where = f"{m.get('cpu', '?')}, {d.get('threads', m.get('threads', '?'))} threads"
    adapter = d.get("gpu_adapter") or d.get("backend") or d.get("adapter")
    if adapter:
        where += f", {adapter}"
    print(f"== {os.path.basename(f)} ({where})")
    for k, v in d.items():
        if k in ("machine", "legs", "peer_comparison"):
            continue
        print(f"   {k}: {json.dumps(v) if isinstance(v, (dict, list)) else v}")
PY
# GPU-vs-CPU parity on the available adapter (worst differences and where).
RAFFAELLO_REQUIRE_ADAPTER=1 cargo test --release --test integration explore -- --nocapture > results/bench/parity.txt 2>&1 || true
cargo build --release --quiet
out=$(mktemp -d)
start=$(date +%s.%N)
target/release/raffaello demo --out "$out/demo" > "$out/demo.txt" 2>/dev/null
end=$(date +%s.%N)
secs=$(echo "$end - $start" | bc -l)
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
backend=$(grep -m1 '^Explorer' "$out/demo.txt" || true)
printf '{\n  "demo_seconds": %.3f,\n  "target_seconds": 30,\n  "cpu": "%s",\n  "threads": %s,\n  "explorer": "%s"\n}\n' \
  "$secs" "$cpu" "$(nproc)" "${backend//\"/}" > results/bench/demo.json
cat results/bench/demo.json
rm -rf "$out"
