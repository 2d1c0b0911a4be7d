#!/usr/bin/env bash
# The rail under robot 2 (the mockup arm): `examples/facility_rail_r2.toml` (robot 1 fixed at its
# built-in place, robot 2 on a rail along +y across the cell, at the built-in robot 2's place in the
# middle of its travel) through plan -> map --plan -> robot --every 10 -> the pinocchio + coal
# replay (scripts/feasible_vs_runnable.sh), on the demo (Itokawa, Bennu; legs in both hemispheres)
# and two missions of scripts/missions.py at 1/2000 and 1/669; then the per-piece URDFs in
# pinocchio and the full-scene masks in OpenCV. Writes results/cells/rail_r2.{md,json},
# rail_r2_urdf.txt and rail_r2_masks_1_{669,2000}.json; compare with results/cells/rail_y.md (the
# same rail under robot 1) and the built-in cell's rows of results/hil/feasible_vs_runnable.md.
#
#   RAFFAELLO=target/release/raffaello WORK=/tmp/raffaello-rail-r2 scripts/rail_robot2_check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
RAFFAELLO="${RAFFAELLO:-target/release/raffaello}" WORK="${WORK:-/tmp/raffaello-rail-r2}" \
  FACILITY=examples/facility_rail_r2.toml SCALES="${SCALES:-2000 669}" \
  MISSIONS="${MISSIONS:-demo_itokawa demo_bennu itokawa_hover didymos_flyby}" \
  OUT=results/cells/rail_r2 scripts/feasible_vs_runnable.sh
# Outside checks of the robot-2 rail on the maps above (the command lines are in the files):
# the URDFs in pinocchio with the r2_rail column, and the full-scene masks in OpenCV, on the
# Bennu maps (at 1/669 their feasible pieces stand at rail 0 m, a metre from the built-in place).
W="${WORK:-/tmp/raffaello-rail-r2}"
B="${RAFFAELLO:-target/release/raffaello}"
for m in demo_itokawa_1_669 demo_bennu_1_669 itokawa_hover_1_669 didymos_flyby_1_669; do
  echo "+ scripts/check_urdf_pinocchio.py $m/map $m/robot --every 5"
  python3 scripts/check_urdf_pinocchio.py "$W/$m/map" "$W/$m/robot" --every 5 | tail -n 1
done > results/cells/rail_r2_urdf.txt
for s in 669 2000; do
  python3 scripts/check_masks.py "$W/demo_bennu_1_$s/map" --bin "$B" --work "$W/masks_$s" \
    --every $(( s == 669 ? 10 : 20 )) --json "results/cells/rail_r2_masks_1_$s.json" > /dev/null \
    || echo "check_masks.py at 1/$s exited $? (a target missed, or a failure): see its JSON" >&2
done
