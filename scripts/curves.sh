#!/usr/bin/env bash
# Regenerate results/curves (issue 28): the free DOFs as curves and robot 1's moving rail, at the
# lab's scale 1/669, on
#   - the demo mission (Itokawa) and the same demo with Bennu (not tuned to),
#   - two close missions of our own making (scripts/close_missions.py: camera 400-800 m from the
#     centre of a Bennu-size body, legs in both hemispheres),
# each planned with `plan --curves 3` and mapped with `map --plan --curves 3`; per mission the
# plan (with its diagnoses), the per-leg table of lines against curves, and the wall times
# (`nproc` cores, CPU backend: the f64 reference). The figures of one piece that only the curves
# map (its curves, joints, margins and the replay page) are copied beside them.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${RAFFAELLO_BIN:-target/release/raffaello}"
[ -n "${RAFFAELLO_BIN:-}" ] || cargo build --release --quiet
R="${RAFFAELLO_OUT:-results/curves}"
W="$(mktemp -d)"
trap 'rm -rf "$W"' EXIT
rm -rf "$R"
mkdir -p "$R"
run() { echo "+ raffaello $*" | sed "s|$W/||g" | tee -a "$R/commands.txt" >&2; "$BIN" "$@"; }
timed() { local what=$1; shift; local t0 t1; t0=$(date +%s.%N); "$@"; t1=$(date +%s.%N);
  printf '%s: %.1f s wall on %s cores (%s)\n' "$what" "$(echo "$t1 - $t0" | bc)" "$(nproc)" "$BIN" >> "$R/timing.txt"; }
: > "$R/timing.txt"
run mission demo --out "$W/demo_itokawa.csv" > /dev/null
run mission demo --body bennu --out "$W/demo_bennu.csv" > /dev/null
python3 scripts/close_missions.py "$W" > /dev/null
echo "+ python3 scripts/close_missions.py DIR" >> "$R/commands.txt"
for m in demo_itokawa demo_bennu close_a close_b; do
  mkdir -p "$R/$m"
  timed "$m plan --curves 3" run plan "$W/$m.csv" --scale 1/669 --backend cpu --curves 3 --out "$W/plan_$m" > "$R/$m/plan.txt"
  cp "$W/plan_$m/plan.md" "$W/plan_$m/plan_top.png" "$R/$m/"
  timed "$m map --plan --curves 3" run map "$W/$m.csv" --scale 1/669 --backend cpu --plan "$W/plan_$m/plan.json" --curves 3 --out "$W/map_$m" > "$R/$m/map.txt"
  cp "$W/map_$m/lines_vs_curves.md" "$W/map_$m/lines_vs_curves.csv" "$R/$m/"
  # Pieces on curves that the lines do not map: their figures.
  for s in "$W/map_$m"/legs/*/solution.json; do
    d=$(dirname "$s"); id=$(basename "$d")
    if python3 -c "import json,sys; s=json.load(open(sys.argv[1])); sys.exit(0 if s.get('curves') and s['feasible'] and not s['lines']['feasible'] else 1)" "$s"; then
      mkdir -p "$R/$m/legs/$id"
      cp "$d"/{curves.png,joints_robot1.png,joints_robot2.png,constraints.png,solution.json} "$R/$m/legs/$id/"
    fi
  done
done
# The replay page of the demo's pieces (robot 1's rail moving where it follows a curve).
run view "$W/map_demo_itokawa" --out "$W/view_demo" > /dev/null
mkdir -p "$R/demo_itokawa/view"
for d in "$R/demo_itokawa/legs"/*/; do   # the pages of the pieces only the curves map
  [ -d "$d" ] && cp "$W/view_demo/$(basename "$d").html" "$R/demo_itokawa/view/"
done
# The robot export of the demo's pieces (JointTrajectory with r1_rail per point, INFORM with a
# base-axis value per position) held to outside libraries where Python has them: pinocchio
# (PyPI `pin`) replays every piece's URDF with the rail column, rosbags parses every trajectory.
run robot "$W/map_demo_itokawa" --out "$W/robot_demo" > "$R/demo_itokawa/robot.txt" 2>&1 || true
for f in "$W/robot_demo"/*NOT_RUNNABLE.yaml; do [ -f "$f" ] && sed -n 's/^# NOT RUNNABLE: /NOT RUNNABLE: /p' "$f" | sed "s|^|$(basename "$f"): |"; done > "$R/demo_itokawa/not_runnable.txt"
if python3 -c "import pinocchio, rosbags" 2> /dev/null; then
  python3 scripts/check_urdf_pinocchio.py "$W/map_demo_itokawa" "$W/robot_demo" --every 10 2>&1 | sed "s|$W/||g" > "$R/demo_itokawa/pinocchio.txt" || true
  python3 scripts/check_ros2.py "$W/robot_demo"/*.yaml 2>&1 | sed "s|$W/||g" > "$R/demo_itokawa/rosbags.txt" || true
else
  echo "pinocchio or rosbags not installed: checks not run" > "$R/demo_itokawa/pinocchio.txt"
fi
cat "$R/timing.txt"
