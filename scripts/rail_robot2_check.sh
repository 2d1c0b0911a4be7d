#!/usr/bin/env bash
# The rail under robot 2 (the mockup arm): `examples/facility_rail_r2.toml` (robot 1 fixed at its
# built-in place, robot 2 on a rail along +y across the cell, starting at the built-in robot 2's
# place) through plan -> map --plan -> robot --every 10 -> the pinocchio + coal replay
# (scripts/feasible_vs_runnable.sh), on the demo (Itokawa, Bennu; legs in both hemispheres) and two
# missions of scripts/missions.py at 1/2000 and 1/669. Writes results/cells/rail_r2.{md,json};
# compare with results/cells/rail_y.md (the same rail under robot 1) and the built-in cell's rows of
# results/hil/feasible_vs_runnable.md.
#
#   RAFFAELLO=target/release/raffaello WORK=/tmp/raffaello-rail-r2 scripts/rail_robot2_check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
RAFFAELLO="${RAFFAELLO:-target/release/raffaello}" WORK="${WORK:-/tmp/raffaello-rail-r2}" \
  FACILITY=examples/facility_rail_r2.toml SCALES="${SCALES:-2000 669}" \
  MISSIONS="${MISSIONS:-demo_itokawa demo_bennu itokawa_hover didymos_flyby}" \
  OUT=results/cells/rail_r2 scripts/feasible_vs_runnable.sh
