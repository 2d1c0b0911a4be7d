#!/usr/bin/env bash
# Regenerate results/cells: the second built-in cell (`raffaello facility default --cell
# kuka_kr16_pair`, two KUKA KR 16-2, robot 1 on a 3 m rail) against the default GP12 cell, leg by
# leg, on the demo (Itokawa and Bennu) and the close Bennu passes of scripts/missions.py:
#   1. `frontier` in the KUKA cell (the recommended dL and each leg's dL intervals);
#   2. per mission, scripts/feasible_vs_runnable.sh in the KUKA cell at 1/2000 and at its
#      recommended dL: plan -> map --plan -> robot --every 10 -> scripts/replay_coal.py
#      (pinocchio + coal, 250 Hz);
#   3. the same plan -> map in the GP12 cell at 1/2000 and at the GP12's recommended dL
#      (results/frontier, made by scripts/frontier.sh);
#   4. scripts/compare_cells.py: results/cells/compare.md and compare.json;
#   5. scripts/check_cell_meshes.py: the KUKA cell's feasible pieces against the KR 16-2's
#      published collision meshes (results/cells/kuka_kr16_pair/mesh_check.md).
# CPU backend. About 40 min on 2 cores. WORK (default /tmp/raffaello-cells) keeps the maps.
# REUSE_FRONTIER=1 keeps a committed frontier_<mission>/frontier.json (the frontier depends on the
# facility and the mission only, not on the robot export) and reruns steps 2-5.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${RAFFAELLO_BIN:-target/release/raffaello}"
[ -n "${RAFFAELLO_BIN:-}" ] || cargo build --release --quiet
BIN="$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")"
R="${RAFFAELLO_OUT:-results/cells}"
W="${WORK:-/tmp/raffaello-cells}"
CELL=kuka_kr16_pair
MISSIONS="${MISSIONS:-demo_itokawa demo_bennu close_bennu_pass}"
mkdir -p "$R/$CELL" "$W"
: > "$R/commands.txt"
run() { echo "+ raffaello $*" | tee -a "$R/commands.txt" >&2; "$BIN" "$@"; }
run facility default --cell "$CELL" > "$R/$CELL/facility.toml"
FAC="$R/$CELL/facility.toml"
"$BIN" --force mission demo --body itokawa --out "$W/demo_itokawa.csv" > /dev/null
"$BIN" --force mission demo --body bennu --out "$W/demo_bennu.csv" > /dev/null
python3 scripts/missions.py "$W" > /dev/null
# The recommended dL's denominator, or "none" where no dL maps any leg whole.
rec() { python3 -c "import json,sys; r = json.load(open(sys.argv[1]))['recommended']; print(round(1 / r['scale']) if r else 'none')" "$1"; }
gp12_frontier() { case "$1" in demo_itokawa) echo itokawa ;; demo_bennu) echo bennu ;; *) echo "$1" ;; esac; }
for m in $MISSIONS; do
  if [ -n "${REUSE_FRONTIER:-}" ] && [ -f "$R/$CELL/frontier_$m/frontier.json" ]; then
    echo "+ (frontier $m kept from $R/$CELL/frontier_$m)" | tee -a "$R/commands.txt" >&2
  else
  t0=$(date +%s.%N)
  run --force frontier "$W/$m.csv" --facility "$FAC" --backend cpu --out "$R/$CELL/frontier_$m" > "$R/$CELL/frontier_$m.txt"
  t1=$(date +%s.%N)
  mv "$R/$CELL/frontier_$m.txt" "$R/$CELL/frontier_$m/frontier.txt"
  echo "frontier $CELL $m: $(echo "$t1 - $t0" | bc) s wall on $(nproc) cores" >> "$R/$CELL/timing.txt"
  fi
  k=$(rec "$R/$CELL/frontier_$m/frontier.json")
  g=$(rec "results/frontier/$(gp12_frontier "$m")/frontier.json")
  # A mission the cell maps whole at no dL is run at the GP12's recommended one, to compare pieces.
  [ "$k" != none ] || k=$g
  echo "+ FACILITY=$FAC MISSIONS=$m SCALES=\"2000 $k\" scripts/feasible_vs_runnable.sh" >> "$R/commands.txt"
  RAFFAELLO="$BIN" WORK="$W/$CELL" FACILITY="$FAC" MISSIONS="$m" SCALES="2000 $k" OUT="$R/$CELL/runs_$m" \
    scripts/feasible_vs_runnable.sh
  echo "+ NO_ROBOT=1 MISSIONS=$m SCALES=\"2000 $g\" scripts/feasible_vs_runnable.sh (the GP12 cell, maps only)" >> "$R/commands.txt"
  RAFFAELLO="$BIN" WORK="$W/raffaello" NO_ROBOT=1 MISSIONS="$m" SCALES="2000 $g" OUT="$W/raffaello/runs_$m" \
    scripts/feasible_vs_runnable.sh
done
python3 scripts/compare_cells.py --work "$W" --results "$R" --cell "$CELL" --missions $MISSIONS
# The KUKA runs against the published collision meshes (not the capsules): pinocchio + coal.
python3 scripts/check_cell_meshes.py --cells "$W/$CELL" --out "$R/$CELL"
