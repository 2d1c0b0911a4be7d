#!/usr/bin/env bash
# Regenerate results/curves (issue 28): the free DOFs as curves and robot 1's moving rail, at the
# lab's scale 1/669, on
#   - the demo mission (Itokawa) and the same demo with Bennu (not tuned to),
#   - two close missions of our own making (scripts/close_missions.py: camera 400-800 m from the
#     centre of a Bennu-size body, legs in both hemispheres),
# each planned with `plan --curves 3` and mapped with `map --plan --curves 3`; per mission the
# plan (with its diagnoses), the per-leg table of lines against curves, and the wall times
# (`nproc` cores, CPU backend: the f64 reference). The demo is also planned on the lamp family's
# own lattice (`--lamp-refine 0`, folder demo_itokawa_lattice), where no lamp pose lets the lines
# map leg 1.1: the figures of the pieces only the curves map there (their curves, joints, margins
# and replay pages) are copied beside it.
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
cp "$W/demo_itokawa.csv" "$W/demo_itokawa_lattice.csv"
for m in demo_itokawa demo_bennu close_a close_b demo_itokawa_lattice; do
  mkdir -p "$R/$m"
  extra=(); [ "$m" = demo_itokawa_lattice ] && extra=(--lamp-refine 0)
  timed "$m plan --curves 3 ${extra[*]}" run plan "$W/$m.csv" --scale 1/669 --backend cpu --curves 3 "${extra[@]}" --out "$W/plan_$m" > "$R/$m/plan.txt"
  cp "$W/plan_$m/plan.md" "$W/plan_$m/plan_top.png" "$R/$m/"
  timed "$m map --plan --curves 3" run map "$W/$m.csv" --scale 1/669 --backend cpu --plan "$W/plan_$m/plan.json" --curves 3 --out "$W/map_$m" > "$R/$m/map.txt"
  cp "$W/map_$m/lines_vs_curves.md" "$W/map_$m/lines_vs_curves.csv" "$R/$m/"
  # Pieces on curves that the lines do not map: their figures and replay pages.
  for s in "$W/map_$m"/legs/*/solution.json; do
    d=$(dirname "$s"); id=$(basename "$d")
    if python3 -c "import json,sys; s=json.load(open(sys.argv[1])); sys.exit(0 if s.get('curves') and s['feasible'] and not s['lines']['feasible'] else 1)" "$s"; then
      mkdir -p "$R/$m/legs/$id"
      cp "$d"/{curves.png,joints_robot1.png,joints_robot2.png,constraints.png,solution.json} "$R/$m/legs/$id/"
    fi
  done
  if [ -d "$R/$m/legs" ]; then
    run view "$W/map_$m" --out "$W/view_$m" > /dev/null
    mkdir -p "$R/$m/view"
    for d in "$R/$m/legs"/*/; do cp "$W/view_$m/$(basename "$d").html" "$R/$m/view/"; done
  fi
done
# The robot export of the demo's pieces (JointTrajectory with the rail joint per point, INFORM with a
# base-axis value per position) held to outside libraries where Python has them: pinocchio
# (PyPI `pin`) replays every piece's URDF with the rail column, rosbags parses every trajectory.
# The planned demo (every leg whole) and the lattice-only plan (robot 1's rail moving on curves).
for m in demo_itokawa demo_itokawa_lattice; do
  # A frame every 10 samples (the run goal then fits MotoROS2's 200 points); the runs that are
  # not runnable are in not_runnable/, their reasons in a comment line.
  run robot "$W/map_$m" --out "$W/robot_$m" --every 10 > "$R/$m/robot.txt" 2>&1 || true
  for f in "$W/robot_$m"/not_runnable/*.yaml; do
    case "$f" in *_r1.yaml|*_r2.yaml) continue;; esac
    [ -f "$f" ] && sed -n 's/^# NOT RUNNABLE: /NOT RUNNABLE: /p' "$f" | sed "s|^|$(basename "$f"): |"
  done > "$R/$m/not_runnable.txt"
  if python3 -c "import pinocchio, rosbags" 2> /dev/null; then
    python3 scripts/check_urdf_pinocchio.py "$W/map_$m" "$W/robot_$m" --every 10 2>&1 | sed "s|$W/||g" > "$R/$m/pinocchio.txt" || true
    python3 scripts/check_ros2.py "$W/robot_$m"/*.yaml 2>&1 | sed "s|$W/||g" > "$R/$m/rosbags.txt" || true
  else
    echo "pinocchio or rosbags not installed: checks not run" > "$R/$m/pinocchio.txt"
  fi
done
cat "$R/timing.txt"
