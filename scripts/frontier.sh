#!/usr/bin/env bash
# Regenerate results/frontier: each leg's length-scale and time-scale frontier (raffaello
# frontier) for the demo mission (Itokawa), the same demo with Bennu and the close Bennu passes of
# scripts/missions.py, and the setup plans at 1/669 with their diagnoses of the unmappable legs. Wall times go to results/frontier/timing.txt
# (`nproc` cores, the CPU backend: the f64 reference).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${RAFFAELLO_BIN:-target/release/raffaello}"
[ -n "${RAFFAELLO_BIN:-}" ] || cargo build --release --quiet
R="${RAFFAELLO_OUT:-results/frontier}"
rm -rf "$R"
mkdir -p "$R"
run() { echo "+ raffaello $*" | tee -a "$R/commands.txt" >&2; "$BIN" "$@"; }
: > "$R/timing.txt"
for body in itokawa bennu; do
  M="$R/demo_$body.csv"
  run mission demo --body "$body" --out "$M" > /dev/null
  run plan "$M" --scale 1/669 --backend cpu --out "$R/plan_1_669_$body" > "$R/plan_1_669_$body.txt"
  mv "$R/plan_1_669_$body.txt" "$R/plan_1_669_$body/plan.txt"
  t0=$(date +%s.%N)
  run frontier "$M" --backend cpu --out "$R/$body" > "$R/$body.txt"
  t1=$(date +%s.%N)
  mv "$R/$body.txt" "$R/$body/frontier.txt"
  echo "frontier $body: $(echo "$t1 - $t0" | bc) s wall on $(nproc) cores ($BIN)" >> "$R/timing.txt"
done
# A close mission of our own making (not tuned to the mapping): three fly-over passes of Bennu at
# 420-800 m, both hemispheres (scripts/missions.py).
python3 scripts/missions.py "$R/own" > /dev/null
t0=$(date +%s.%N)
run frontier "$R/own/close_bennu_pass.csv" --backend cpu --out "$R/close_bennu_pass" > "$R/close_bennu_pass.txt"
t1=$(date +%s.%N)
mv "$R/close_bennu_pass.txt" "$R/close_bennu_pass/frontier.txt"
echo "frontier close_bennu_pass: $(echo "$t1 - $t0" | bc) s wall on $(nproc) cores ($BIN)" >> "$R/timing.txt"
rm -rf "$R/own"
rm -f "$R"/demo_*.csv   # inputs, rebuilt by `mission demo`
cat "$R/timing.txt"
