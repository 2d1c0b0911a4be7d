#!/usr/bin/env bash
# The roles as data (issue 41): `examples/facility_roles_r2.toml` (lab robot 2 carries the camera
# and the rail at the built-in robot 1's place, lab robot 1 the mockup at the built-in robot 2's)
# against the built-in cell with the same controller rows on the same arms, through plan ->
# map --plan -> robot --every 10 -> the pinocchio + coal replay (scripts/feasible_vs_runnable.sh)
# on the demo (Itokawa, Bennu; legs in both hemispheres) and two missions of scripts/missions.py;
# then scripts/compare_roles.py on the two trees (every summary, run verdict, trajectory.csv and
# INFORM job the same apart from the lab numbers), the swapped cell's per-piece URDFs in
# pinocchio (FK of r2_camera and r1_mockup) and its full-scene masks in OpenCV. Writes
# $OUT.{md,json} (the feasible-vs-runnable table of the swapped cell), ${OUT}_compare.{md,json},
# ${OUT}_urdf.txt, ${OUT}_masks_1_<scale>.json and ${OUT}_masks_built_in_1_<scale>.json (OUT
# default results/cells/roles_r2).
#
#   RAFFAELLO=target/release/raffaello WORK=/tmp/raffaello-roles scripts/roles_check.sh
#   SCALES=669 MISSIONS="demo_itokawa demo_bennu" OUT=results/cells/roles_r2_669 \
#     WORK=/tmp/raffaello-roles669 scripts/roles_check.sh
#
# SCALES (default "2000"), MISSIONS (default "demo_itokawa demo_bennu itokawa_hover
# didymos_flyby"); SKIP_RUN=1 reuses WORK's runs (the comparison and the outside checks only).
# About 15 min on 2 busy cores at 1/2000.
set -euo pipefail
cd "$(dirname "$0")/.."
B="${RAFFAELLO:-target/release/raffaello}"
W="${WORK:-/tmp/raffaello-roles}"
SCALES="${SCALES:-2000}"
MISSIONS="${MISSIONS:-demo_itokawa demo_bennu itokawa_hover didymos_flyby}"
O="${OUT:-results/cells/roles_r2}"
mkdir -p "$W"
# The built-in cell with the example's calibration, each row on the same arm: the example's r2_*
# rows (the camera arm's) become r1_*, its r1_* (the mockup arm's) r2_*.
sed -n '/^\[controller\]/,$p' examples/facility_roles_r2.toml \
  | sed -e 's/^r1_/rX_/' -e 's/^r2_/r1_/' -e 's/^rX_/r2_/' > "$W/built_in_same_rows.toml"
if [ -z "${SKIP_RUN:-}" ]; then
  RAFFAELLO="$B" WORK="$W/built_in" FACILITY="$W/built_in_same_rows.toml" SCALES="$SCALES" \
    MISSIONS="$MISSIONS" OUT="$W/built_in_table" scripts/feasible_vs_runnable.sh
  RAFFAELLO="$B" WORK="$W/swapped" FACILITY=examples/facility_roles_r2.toml SCALES="$SCALES" \
    MISSIONS="$MISSIONS" OUT="$O" scripts/feasible_vs_runnable.sh
fi
set +e
{
  echo "# The roles swapped against the built-in cell"
  echo
  echo "Made by \`scripts/roles_check.sh\` with \`$("$B" --version)\` (\`scripts/compare_roles.py $W/built_in $W/swapped --missions \"$MISSIONS\" --scales \"$SCALES\"\`): the built-in cell (\`$W/built_in_same_rows.toml\`: the example's controller rows on the same arms) and \`examples/facility_roles_r2.toml\` (\`[roles] camera = 2\`, the \`[robot*]\` tables and \`rail.robot\` swapped) through plan, map --plan, robot --every 10 and the pinocchio + coal replay. Every file is compared with the lab numbers swapped (robot1 <-> robot2, r1_ <-> r2_, q1_ <-> q2_, R1 <-> R2, ...): map and robot summaries and every run's verdict (JSON, every number exact apart from timing fields), every trajectory.csv (column by column, as text), every INFORM job (GROUP1's positions against the built-in GROUP2's and back, every other line) and the replay's pass or fail per run."
  echo
  python3 scripts/compare_roles.py "$W/built_in" "$W/swapped" --missions "$MISSIONS" --scales "$SCALES" \
    --json "${O}_compare.json"
} > "${O}_compare.md"
echo "compare_roles.py exited $?" >&2
for s in $SCALES; do
  for m in $MISSIONS; do
    echo "+ scripts/check_urdf_pinocchio.py ${m}_1_$s/map ${m}_1_$s/robot --every 5"
    python3 scripts/check_urdf_pinocchio.py "$W/swapped/${m}_1_$s/map" "$W/swapped/${m}_1_$s/robot" --every 5 | tail -n 1
  done
done > "${O}_urdf.txt"
# The full-scene masks in OpenCV on the Bennu map (it crosses the equator: both hemispheres), in
# the swapped cell and, on the same frames, in the built-in one (BUILT_IN_MASKS=0 skips it).
for s in $SCALES; do
  python3 scripts/check_masks.py "$W/swapped/demo_bennu_1_$s/map" --bin "$B" --work "$W/masks_$s" \
    --every $(( s == 669 ? 10 : 20 )) --json "${O}_masks_1_$s.json" > /dev/null \
    || echo "check_masks.py at 1/$s exited $? (a target missed, or a failure): see its JSON" >&2
  [ "${BUILT_IN_MASKS:-1}" = 0 ] && continue
  python3 scripts/check_masks.py "$W/built_in/demo_bennu_1_$s/map" --bin "$B" --work "$W/masks_${s}_built_in" \
    --every $(( s == 669 ? 10 : 20 )) --json "${O}_masks_built_in_1_$s.json" > /dev/null \
    || echo "check_masks.py (built-in cell) at 1/$s exited $?: see its JSON" >&2
done
