#!/usr/bin/env bash
# An arm described in the facility file in OPW terms against the built-in preset it describes,
# end to end: examples/facility_opw_kr16.toml (the KUKA cell, its KR 16-2 written as
# `[arms.lab_kr16]`) and the built-in kuka_kr16_pair cell, each through
# scripts/feasible_vs_runnable.sh (plan -> map --plan -> robot --every 10 -> replay_coal.py,
# pinocchio + coal at 250 Hz) on the Itokawa demo at 1/978, then scripts/compare_reference.py on
# the two trees. Writes results/arms/opw_check.md. About 4 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${RAFFAELLO_BIN:-target/release/raffaello}"
[ -n "${RAFFAELLO_BIN:-}" ] || cargo build --release --quiet
BIN="$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")"
W="${WORK:-/tmp/raffaello-opw-check}"
OUT=results/arms/opw_check.md
mkdir -p "$W/opw" "$W/preset"
"$BIN" facility default --cell kuka_kr16_pair > "$W/kuka.toml"
for k in opw preset; do
  fac=examples/facility_opw_kr16.toml
  [ "$k" = opw ] || fac="$W/kuka.toml"
  RAFFAELLO="$BIN" WORK="$W/$k" FACILITY="$fac" MISSIONS=demo_itokawa SCALES=978 OUT="$W/$k/runs" \
    scripts/feasible_vs_runnable.sh > "$W/$k.log" 2>&1
done
cmp=$(python3 scripts/compare_reference.py "$W/preset/demo_itokawa_1_978" "$W/opw/demo_itokawa_1_978" 2>&1 || true)
{
  echo "# An arm described in OPW terms against its preset, end to end"
  echo
  echo "Made by \`scripts/opw_check.sh\` with $("$BIN" --version): \`examples/facility_opw_kr16.toml\` (the KUKA"
  echo "cell with its KR 16-2 described as \`[arms.lab_kr16]\`: a1, a2, b, c1-c4, offsets, signs, limits,"
  echo "speeds, capsules) and the built-in \`kuka_kr16_pair\` cell (\`arm = \"kuka_kr16_2\"\`), each through"
  echo "\`scripts/feasible_vs_runnable.sh\` on the Itokawa demo at 1/978."
  echo
  echo "| cell | pieces | feasible | runnable | replay passes (pinocchio + coal, 250 Hz) |"
  echo "|---|---|---|---|---|"
  for k in preset opw; do
    python3 - "$W/$k/runs.json" "$k" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
for x in r["runs"]:
    print(f"| {sys.argv[2]} | {x['pieces_mapped']} | {x['feasible']} | {x['runnable']} of {x['runs_exported']} | {x['replay_passed']} of {x['runs_exported']}, {x['runs_with_penetration']} with a penetration |")
PY
  done
  echo
  echo "\`scripts/compare_reference.py\` on the two output trees (preset first):"
  echo
  echo '```'
  echo "$cmp" | tail -1
  echo '```'
  echo
  echo "Each file it calls different, again with the arm's key, name and description taken out (the"
  echo "\`arm =\` lines and the \`[arms.lab_kr16]\` tables of the facility TOMLs, the URDF header comment,"
  echo "the arm's name in \`summary.json\`'s \`jobs_skipped\`; timing fields ignored as above):"
  echo
  echo "$cmp" | python3 scripts/opw_check_normalise.py "$W/preset/demo_itokawa_1_978" "$W/opw/demo_itokawa_1_978"
} > "$OUT"
echo "wrote $OUT"
