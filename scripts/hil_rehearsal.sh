#!/usr/bin/env bash
# The runnable runs of every demo piece at 1/2000 and 1/669 (planned setups) and their controller
# rehearsal, into results/hil/: per scale the `robot` summary, setup steps, the rehearsal reports
# and figures, the ROS 2 type-store check of every exported YAML (scripts/check_ros2.py), and one
# table (results/hil/summary.md).
#
#   RAFFAELLO=target/release/raffaello WORK=/tmp/raffaello-hil scripts/hil_rehearsal.sh
#
# RAFFAELLO: the binary (default target/release/raffaello); WORK: scratch folder for the mission,
# plans and maps (kept, default /tmp/raffaello-hil). Set SKIP_MAP=1 to reuse WORK's maps.
set -euo pipefail
cd "$(dirname "$0")/.."
B="${RAFFAELLO:-target/release/raffaello}"
W="${WORK:-/tmp/raffaello-hil}"
O=results/hil
mkdir -p "$W" "$O"
run() { echo "+ raffaello $*" >&2; "$B" "$@"; }
if [ -z "${SKIP_MAP:-}" ]; then
  run --force mission demo --out "$W/m.csv"
  for s in 2000 669; do
    run --force plan "$W/m.csv" --scale "1/$s" --backend cpu --out "$W/plan_1_$s" > "$W/plan_1_$s.txt"
    run --force map "$W/m.csv" --scale "1/$s" --plan "$W/plan_1_$s/plan.json" --backend cpu \
      --out "$W/map_1_${s}_planned" > "$W/map_1_${s}_planned.txt"
  done
fi
# The INFORM jobs' pulses at 1/2000 (placeholder pulses: where they fire does not depend on
# them), with the default `stop` placement and, on a copy of the map whose facility files say
# `[controller] trigger_placement = "zone"`, the zone-entry placement (refused where it misses
# the frame tolerance).
run --force --json robot "$W/map_1_2000_planned" --out "$W/robot_jbi_1_2000" --every 10 --allow-placeholder-pulses \
  > "$W/robot_jbi_1_2000.json" 2> /dev/null
rm -rf "$W/map_1_2000_zone"
cp -r "$W/map_1_2000_planned" "$W/map_1_2000_zone"
for f in "$W"/map_1_2000_zone/legs/*/facility.toml; do
  grep -q '^\[controller\]' "$f" && { echo "$f has a [controller] table: edit it by hand" >&2; exit 1; }
  printf '\n[controller]\ntrigger_placement = "zone"\n' >> "$f"
done
run --force --json robot "$W/map_1_2000_zone" --out "$W/robot_jbi_zone_1_2000" --every 10 --allow-placeholder-pulses \
  > "$W/robot_jbi_zone_1_2000.json" 2> /dev/null
for s in 2000 669; do
  R="$W/robot_1_$s"
  run --force robot "$W/map_1_${s}_planned" --out "$R" --every 10 > "$R.json" 2> "$R.err" || { cat "$R.err"; exit 1; }
  rm -rf "$O/robot_1_$s"
  mkdir -p "$O/robot_1_$s"
  cp "$R/summary.json" "$R/setup_steps.md" "$R.err" "$O/robot_1_$s/"
  # Runs that are not runnable are in not_runnable/ (same names).
  cp "$R"/*_rehearsal.md "$O/robot_1_$s/"
  if [ -d "$R/not_runnable" ]; then
    mkdir -p "$O/robot_1_$s/not_runnable"
    cp "$R"/not_runnable/*_rehearsal.md "$O/robot_1_$s/not_runnable/"
  fi
  # Figures of two pieces per scale keep the folder small (from not_runnable/ where refused).
  case $s in 2000) figs="1.1 2.2";; *) figs="1.2 2.1";; esac
  for f in $figs; do
    if [ -f "$R/${f}_rehearsal.png" ]; then cp "$R/${f}_rehearsal.png" "$O/robot_1_$s/"
    else cp "$R/not_runnable/${f}_rehearsal.png" "$O/robot_1_$s/${f}_rehearsal.NOT_RUNNABLE.png"; fi
  done
  # The ROS 2 type store and MotoROS2's 200 points per goal, on every runnable run's files.
  python3 scripts/check_ros2.py "$R"/*.yaml | sed "s#$W/##" > "$O/check_ros2_1_$s.txt" || true
done
python3 - "$O" "$W/robot_jbi_1_2000.json" "$W/robot_jbi_zone_1_2000.json" <<'EOF'
import json, sys
out = sys.argv[1]
lines = ["# Runnable runs and controller rehearsal of the demo pieces (planned setups)", "",
         "Made by `scripts/hil_rehearsal.sh` (`raffaello robot MAP --every 10` on the planned maps of the demo "
         "mission); per scale the rehearsal reports, figures, `summary.json`, `setup_steps.md` and the ROS 2 "
         "type-store check are beside this file. Margins: the worst row over the part (<= 0 holds) [m, rad, rad/s].", ""]
for s in ("2000", "669"):
    summ = json.load(open(f"{out}/robot_1_{s}/summary.json"))
    lines += [f"## 1/{s}", "",
              "| piece | samples | runnable | approach / lead-in / lead-out / return [s] | goal points approach + run + return | "
              "worst frame label error [mm, deg] | knot deviation at dropped samples cam [mm, deg], mockup [mm, deg] | "
              "between samples cam [mm, deg], mockup [mm, deg] | worst margin approach, lead-in, mapped, lead-out, return | first refusal |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    n_ok = 0
    for p in summ["pieces"]:
        r, run = p.get("rehearsal"), p.get("run")
        n_ok += p["runnable"]
        if not run or not r:
            lines.append(f"| {p['leg']} | {p['samples']} | no | | | | | | | {'; '.join(p['refused'])} |")
            continue
        d = {x["part"]: x["t1"] - x["t0"] for x in run["parts"]}
        durs = " / ".join(f"{d[k]:.1f}" for k in ("approach", "lead_in", "lead_out", "return"))
        bs, kd = r["between_samples"], r["knots"]["at_dropped"]
        goals = " + ".join(str(g["points"]) for g in run["goals"])
        worst = ", ".join(f"{max(g['value'] for g in x['groups']):+.4f}" for x in r["parts"])
        first = p["refused"][0] if p["refused"] else ""
        deg = 57.29577951308232
        lines.append(f"| {p['leg']} | {p['samples']} | {'yes' if p['runnable'] else 'NO'} | {durs} | {goals} | "
                     f"{r['worst_frame_mm']:.1e}, {r['worst_frame_deg']:.1e} | "
                     f"{1e3*kd['camera_m']:.2e}, {kd['camera_rad']*deg:.2e}, {1e3*kd['mockup_m']:.2e}, {kd['mockup_rad']*deg:.2e} | "
                     f"{1e3*bs['camera_m']:.2e}, {bs['camera_rad']*deg:.2e}, "
                     f"{1e3*bs['mockup_m']:.2e}, {bs['mockup_rad']*deg:.2e} | {worst} | {first} |")
    lines += ["", f"{n_ok} of {len(summ['pieces'])} pieces runnable. Verdict line: `{summ['verdict']}`", ""]
    chk = open(f"{out}/check_ros2_1_{s}.txt").read().strip().splitlines()[-1]
    lines += [f"ROS 2 type store (`scripts/check_ros2.py`): {chk}.", ""]
for path, title in ((sys.argv[2], "default `stop` placement: PL=0 at each frame's pose, the pulse there, a hold through the exposure"),
                    (sys.argv[3], "`zone` placement: PL=3 throughout, each pulse by the modelled zone entry")):
    jbi = json.load(open(path))
    j0 = next((p["job"] for p in jbi["pieces"] if p["job"]), None)
    lines += [f"## INFORM pulses at 1/2000, {title}", ""]
    if j0:
        lines += [f"`--allow-placeholder-pulses`; zone model of `src/robot/inform_model.rs`: PL={j0['position_level']}, "
                  f"zone {j0['pl_zone_mm']:g} mm, pulse {j0['pulse_width_s']:g} s, exposure window {j0['exposure_s']:g} s, "
                  f"settle {j0['stop_settle_s']:g} s per stop (assumed). Error: camera-to-mockup relative pose at the modelled "
                  f"pulse against the frame's label (target origin in the camera frame [mm], relative attitude [deg]); "
                  f"tolerance {j0['frame_tolerance_mm']:g} mm, {j0['frame_tolerance_deg']:g} deg.", ""]
    lines += ["| piece | frames | JBI written | worst relative [mm] | worst relative [deg] | frames over tolerance | merged pulses | "
              "pulses after a later line | job / mapped duration [s] | VJ arrival drift [s] |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for p in jbi["pieces"]:
        j = p["job"]
        if j:
            lines.append(f"| {p['leg']} | {j['frames']} | {'yes' if j['written'] else 'NO'} | {j['worst_relative_mm']:.3f} | "
                         f"{j['worst_relative_deg']:.4f} | {j['frames_over_tolerance']} | {j['merged_pulses']} | {j['shifted_triggers']} | "
                         f"{j['duration_s']:.2f} / {j['mapped_duration_s']:.2f} | {j['max_drift_s']:.3f} |")
        else:
            lines.append(f"| {p['leg']} | no job: not runnable | | | | | | | | |")
    lines.append("")
open(f"{out}/summary.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
