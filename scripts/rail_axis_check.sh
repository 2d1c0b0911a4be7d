#!/usr/bin/env bash
# A rail along another horizontal axis: `examples/facility_rail_y.toml` (robot 1's rail along +y,
# across the cell) through plan -> map --plan -> robot --every 10 -> the pinocchio + coal replay
# (scripts/feasible_vs_runnable.sh), on the demo (Itokawa, Bennu; legs in both hemispheres) and two
# missions of scripts/missions.py at 1/2000 and 1/669. Writes results/cells/rail_y.{md,json}; compare with
# the built-in cell's rows of results/hil/feasible_vs_runnable.md.
#
#   RAFFAELLO=target/release/raffaello WORK=/tmp/raffaello-rail-y scripts/rail_axis_check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
RAFFAELLO="${RAFFAELLO:-target/release/raffaello}" WORK="${WORK:-/tmp/raffaello-rail-y}" \
  FACILITY=examples/facility_rail_y.toml SCALES="${SCALES:-2000 669}" \
  MISSIONS="${MISSIONS:-demo_itokawa demo_bennu itokawa_hover didymos_flyby}" \
  OUT=results/cells/rail_y scripts/feasible_vs_runnable.sh
