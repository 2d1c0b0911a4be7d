#!/usr/bin/env bash
# The GP12 cell's products of two binaries, file by file apart from timing fields: the demo
# (Itokawa at 1/2000 and 1/669 with an invented [controller] so that the INFORM jobs are written,
# Bennu at 1/2000 with placeholder pulses) through plan, map --plan, robot --every 10 and urdf
# --map, a --scene full dataset, `facility default` and the bare `urdf`; then
# scripts/compare_reference.py on the two trees.
#
#   scripts/identity_check.sh OLD_BINARY NEW_BINARY [WORK]   (WORK default /tmp/raffaello-identity)
#
# Exits 1 when a file differs beyond timing fields (compare_reference.py's verdict). The
# commands' stderr (progress throttled by time, the verdict lines) goes to *.err, not compared.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: $0 OLD_BINARY NEW_BINARY [WORK]" >&2; exit 2; }
W="${3:-/tmp/raffaello-identity}"
products() {
  local B D
  B="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"; D="$2"
  rm -rf "$D"; mkdir -p "$D"
  (
    cd "$D"
    printf '[controller]\nsource = "identity check: invented values"\nr1_pulses_per_degree = [1435.0, 1435.0, 1300.0, 800.0, 800.0, 500.0]\nr2_pulses_per_degree = [1436.0, 1434.0, 1301.0, 801.0, 799.0, 501.0]\nr1_zero_pulses = [5, 0, 0, 0, 0, -3]\nrail_pulses_per_mm = 200.0\ncamera_output = 7\nready_input = 3\n' > cal.toml
    "$B" mission demo --out m.csv > mission.txt
    "$B" mission demo --body bennu --out b.csv > missionb.txt
    for s in 2000 669; do
      "$B" plan m.csv --scale 1/$s --backend cpu --facility cal.toml --out plan_$s > plan_$s.txt
      "$B" map m.csv --scale 1/$s --plan plan_$s/plan.json --facility cal.toml --backend cpu --out map_$s > map_$s.txt
      "$B" robot map_$s --out robot_$s --every 10 --export-violating > robot_$s.txt 2> robot_$s.err
      "$B" urdf --map map_$s --leg 2.1 --out urdf_$s > urdf_$s.txt
    done
    "$B" plan b.csv --scale 1/2000 --backend cpu --out planb > planb.txt
    "$B" map b.csv --scale 1/2000 --plan planb/plan.json --backend cpu --out mapb > mapb.txt
    "$B" robot mapb --out robotb --every 10 --allow-placeholder-pulses --export-violating > robotb.txt 2> robotb.err
    "$B" dataset map_2000 --every 40 --scene full --out ds > ds.txt 2> ds.err
    "$B" facility default > fac_default.toml
    "$B" urdf --out urdf_default > urdf_default.txt
  )
  echo "products of $B in $D" >&2
}
products "$1" "$W/old"
products "$2" "$W/new"
python3 scripts/compare_reference.py "$W/old" "$W/new" --ignore "*.err"
