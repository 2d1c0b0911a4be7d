#!/usr/bin/env bash
# The price of judging the controller's path (docs/method.md §6.1): every demo mission (Itokawa,
# Bennu) and every mission of scripts/missions.py, at 1/2000 and 1/669, planned and mapped twice:
# with the default facility (`[motion] path_rows = true`: acceleration and jerk rows, the
# between-samples reserve) and with `path_rows = false` (the thesis' verdict at the samples).
# Per run: legs mapped whole, pieces, pieces feasible, mean mu1 over the feasible pieces (the
# cost, weighted by samples), and the largest reserve a piece's rows carried. Writes
# results/hil/path_rows.md and results/hil/path_rows.json.
#
#   RAFFAELLO=target/release/raffaello WORK=/tmp/raffaello-price scripts/path_rows_price.sh
#
# SKIP_DONE=1 keeps every run of WORK whose map has its summary.json (resume an interrupted set);
# VARIANTS="path" (or "thesis") maps one variant only (the table needs both).
set -euo pipefail
cd "$(dirname "$0")/.."
B="${RAFFAELLO:-target/release/raffaello}"
W="${WORK:-/tmp/raffaello-price}"
O=results/hil
mkdir -p "$W" "$O"
run() { echo "+ raffaello $*" >&2; "$B" "$@"; }
printf '[motion]\npath_rows = false\n' > "$W/thesis.toml"
missions=()
run --force mission demo --out "$W/itokawa.csv"; missions+=(itokawa)
run --force mission demo --body bennu --out "$W/bennu.csv"; missions+=(bennu)
if [ -f scripts/missions.py ]; then
  python3 scripts/missions.py "$W/own" >&2
  for f in "$W"/own/*.csv; do n=$(basename "$f" .csv); cp "$f" "$W/$n.csv"; missions+=("$n"); done
fi
for m in "${missions[@]}"; do
  for s in 2000 669; do
    for v in ${VARIANTS:-path thesis}; do
      fac=(); [ "$v" = thesis ] && fac=(--facility "$W/thesis.toml")
      d="$W/${m}_1_${s}_$v"
      # SKIP_DONE=1: keep a run whose map already has its summary (an interrupted set resumed).
      if [ -n "${SKIP_DONE:-}" ] && [ -f "$d/summary.json" ]; then continue; fi
      run --force plan "$W/$m.csv" --scale "1/$s" "${fac[@]}" --backend cpu --out "$d.plan" > "$d.plan.txt" 2>&1 || true
      run --force map "$W/$m.csv" --scale "1/$s" "${fac[@]}" --plan "$d.plan/plan.json" --backend cpu --out "$d" > "$d.txt" 2>&1 || true
    done
  done
done
python3 - "$W" "$O" "${missions[@]}" <<'PY'
import json, sys, os, csv
w, out, missions = sys.argv[1], sys.argv[2], sys.argv[3:]
rows, raw = [], {}
def stats(d):
    p = os.path.join(d, "summary.json")
    if not os.path.exists(p):
        return None
    s = json.load(open(p))
    pieces = s["pieces"]
    feas = [q for q in pieces if q["feasible"]]
    n = sum(q["samples"] for q in feas)
    cost = sum(q["cost"] * q["samples"] for q in feas) / n if n else float("nan")
    legs = {q["parent"] for q in pieces}
    whole = sum(1 for l in legs if any(q["leg"] == l and q["feasible"] for q in pieces))
    worst = {}
    for q in pieces:
        if not q["feasible"]:
            worst[q["leg"]] = (q["worst"]["name"], q["worst"]["value"])
    return dict(legs=len(legs), whole=whole, pieces=len(pieces), feasible=len(feas), cost=cost,
                infeasible={k: v for k, v in worst.items()})
for m in missions:
    for s in ("2000", "669"):
        a = stats(f"{w}/{m}_1_{s}_path"); b = stats(f"{w}/{m}_1_{s}_thesis")
        raw[f"{m}/1:{s}"] = {"path_rows": a, "thesis": b}
        if not a or not b:
            rows.append(f"| {m} | 1/{s} | (a run failed) | | | |")
            continue
        dc = (a["cost"] - b["cost"]) if a["cost"] == a["cost"] and b["cost"] == b["cost"] else float("nan")
        rows.append(f"| {m} | 1/{s} | {b['whole']}/{b['legs']}, {b['feasible']}/{b['pieces']} | "
                    f"{a['whole']}/{a['legs']}, {a['feasible']}/{a['pieces']} | {b['cost']:.4f} | {a['cost']:.4f} | {dc:+.4f} |")
md = ["# The price of judging the controller's path", "",
      "Made by `scripts/path_rows_price.sh`: each mission planned and mapped with `[motion] path_rows = false` "
      "(the thesis' verdict at the samples) and with the default `path_rows = true` (joint acceleration and jerk "
      "rows, the between-samples reserve; docs/method.md §6.1), each with its own plan. Legs whole / legs and "
      "feasible pieces / pieces; mean mu1 over the feasible pieces' samples.", "",
      "| mission | scale | thesis: whole, feasible | path rows: whole, feasible | mean mu1 thesis | mean mu1 path rows | difference |",
      "|---|---|---|---|---|---|---|"] + rows
open(f"{out}/path_rows.md", "w").write("\n".join(md) + "\n")
json.dump(raw, open(f"{out}/path_rows.json", "w"), indent=1, sort_keys=True)
print("\n".join(md))
PY
