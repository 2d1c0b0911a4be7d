#!/usr/bin/env bash
# results/hil/end_reserve.md: runnable runs of the demo's planned pieces without and with
# `[motion] end_reserve` (the mapping's reserve at each piece's first and last sample), at
# 1/2000 and 1/669, for Itokawa and Bennu; CPU backend, `raffaello robot --every 10`.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${RAFFAELLO_BIN:-target/release/raffaello}"
[ -n "${RAFFAELLO_BIN:-}" ] || cargo build --release --quiet
W="$(mktemp -d)"
trap 'rm -rf "$W"' EXIT
O=results/hil/end_reserve.md
{
  echo "# Runnable runs with and without \`[motion] end_reserve\`"
  echo
  echo "Made by \`scripts/end_reserve.sh\`: per body, scale and reserve, \`plan\`, \`map --plan\` and"
  echo "\`robot --every 10\` on the demo mission with the default facility and \`[motion] end_reserve = R\` (0.002 is the default)."
  echo "Runnable: the run (approach, lead-in, mapped span, lead-out, return) and its rehearsal pass the"
  echo "verdict at every check step. Cost: mean mu1 over the pieces."
  echo
  echo "| body | scale | end_reserve | pieces mapped whole | runnable | mean cost | first refusal of the first refused piece |"
  echo "|---|---|---|---|---|---|---|"
  for body in itokawa bennu; do
    "$BIN" mission demo --body "$body" --out "$W/$body.csv" > /dev/null
    for s in 2000 669; do
      for r in 0 0.002; do
        f="$W/f_$r.toml"; printf '[motion]\nend_reserve = %s\n' "$r" > "$f"
        k="${body}_${s}_$r"
        "$BIN" plan "$W/$body.csv" --scale "1/$s" --backend cpu --facility "$f" --out "$W/p_$k" > /dev/null 2>&1
        "$BIN" map "$W/$body.csv" --scale "1/$s" --backend cpu --facility "$f" --plan "$W/p_$k/plan.json" --out "$W/m_$k" > /dev/null 2>&1
        "$BIN" robot "$W/m_$k" --out "$W/r_$k" --every 10 > /dev/null 2>&1 || true
        python3 - "$W/m_$k" "$W/r_$k/summary.json" "$body" "$s" "$r" <<'P'
import glob, json, sys
m, summ, body, s, r = sys.argv[1:]
sols = [json.load(open(f)) for f in sorted(glob.glob(m + "/legs/*/solution.json"))]
p = json.load(open(summ))["pieces"]
ok = sum(1 for x in p if x["runnable"])
whole = sum(1 for x in sols if x["feasible"] and x["leg"].count(".") == 1)
cost = sum(x["cost"] for x in sols) / max(1, len(sols))
bad = [x for x in p if not x["runnable"]]
why = f"{bad[0]['leg']}: {bad[0]['refused'][0]}" if bad else ""
print(f"| {body} | 1/{s} | {r} | {whole} of 14 | {ok} of {len(p)} | {cost:.4f} | {why} |")
P
      done
    done
  done
} > "$O"
cat "$O"
