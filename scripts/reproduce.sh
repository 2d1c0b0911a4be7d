#!/usr/bin/env bash
# Regenerate results/reference and results/README.md from a clean checkout:
# the demo mission mapped at 1/2000 (rail at 0) and 1/669 (rail at 1 m) with the fixed default
# lamp, the setup plans at both scales and the maps on them, the downsampling table, the per-leg
# feasible fractions at both scales, and the kinematic validation figures.
# Benchmarks are separate: scripts/bench.sh (writes results/bench/*.json).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
B="$PWD/target/release/raffaello"
R=results/reference
rm -rf "$R"
mkdir -p "$R"
M="$R/itokawa.csv"
BACKEND="${RAFFAELLO_BACKEND:-cpu}"   # the CPU path is the f64 reference

run() { echo "+ raffaello $*" >&2; "$B" "$@"; }
# Each command writes its folder as one transaction (staging folder renamed into place) and
# refuses a non-empty target: the printed table goes beside the folder first, then into it.
into() { mv "$R/$1.txt" "$R/$1/$2"; }
mkdir -p "$R/explore"

run mission demo --out "$M" > "$R/mission.txt"
# The fixed-setup baseline at 1/669 keeps robot 1's rail at 1 m (the old large-scale position).
printf '# fixed-setup baseline at 1/669: robot 1 rail at 1 m\n[rail]\nposition = 1.0\n' > "$R/rail_1m.toml"
run legs "$M" --out "$R/legs" > "$R/legs.txt" && into legs legs.txt
run validate-kinematics --out "$R/kinematics" > "$R/kinematics.txt" && into kinematics kinematics.txt
run map "$M" --scale 1/2000 --backend "$BACKEND" --out "$R/map_1_2000" > "$R/map_1_2000.txt" && into map_1_2000 table.txt
run map "$M" --scale 1/669 --facility "$R/rail_1m.toml" --backend "$BACKEND" --out "$R/map_1_669" > "$R/map_1_669.txt" && into map_1_669 table.txt
# Setup planner: lamp pose and rail per leg, then the maps on the planned setups.
for s in 2000 669; do
  run plan "$M" --scale "1/$s" --backend "$BACKEND" --out "$R/plan_1_$s" > "$R/plan_1_$s.txt" && into "plan_1_$s" plan.txt
  run map "$M" --scale "1/$s" --plan "$R/plan_1_$s/plan.json" --backend "$BACKEND" --out "$R/map_1_${s}_planned" \
    > "$R/map_1_${s}_planned.txt" && into "map_1_${s}_planned" table.txt
done
run map "$M" --scale 1/2000 --downsample 54 --backend "$BACKEND" --out "$R/map_1_2000_ds54" > "$R/map_1_2000_ds54.txt" && into map_1_2000_ds54 table.txt
legs=$(sed -n '/unmappable/!s/^\([0-9][0-9.]*\) .*/\1/p' "$R/legs/legs.txt")
dirs=()
for leg in $legs; do
  run explore "$M" --leg "$leg" --grid 72x1x33 --x2-max 0 --downsample 60 --backend "$BACKEND" \
    --compare-scales 1/2000,1/669 --out "$R/explore/$leg" > "$R/explore/$leg.txt"
  dirs+=("$R/explore/$leg")
done
# Screening audit: how many setups screening rejected would a full-sample check of the same grid keep?
run plan "$M" --scale 1/2000 --audit --backend "$BACKEND" --out "$R/plan_1_2000_audit" > "$R/plan_1_2000_audit.txt" \
  && into plan_1_2000_audit plan.txt
run table scales "$R/map_1_2000" "$R/map_1_669" > "$R/scales.md"
run table scales "$R/map_1_2000_planned" "$R/map_1_669_planned" > "$R/scales_planned.md"
run table downsampling "$R/map_1_2000" "$R/map_1_2000_ds54" > "$R/downsampling.md"
run table fractions "${dirs[@]}" > "$R/fractions.md"
run dataset "$R/map_1_2000_planned" --out "$R/dataset_1_2000" --every 60 > "$R/dataset_1_2000.json"

# Keep the folder small: full per-leg products for two legs, summaries for all.
for d in "$R"/map_*/legs/*; do
  case "$d" in
    "$R"/map_1_2000/legs/2.2|"$R"/map_1_2000/legs/5.1|"$R"/map_1_2000_planned/legs/1.2) ;;
    *) rm -f "$d"/trajectory.csv "$d"/joints_robot*.png "$d"/validation.png "$d"/validation.csv "$d"/constraints.png ;;
  esac
done
for d in "$R"/explore/*/scale_*; do
  case "$d" in */5.1/*) ;; *) rm -f "$d"/grid.csv "$d"/domain_x2_*.png "$d"/cost_x2_*.png ;; esac
done
find "$R"/dataset_1_2000/frames -type f ! -name "5.1_*" -delete
find "$R"/dataset_1_2000/masks -type f ! -name "5.1_*" ! -name classes.json -delete
# The dataset's robot export: its summary and setup steps, and every file of piece 5.1.
find "$R"/dataset_1_2000/robot -type f ! -name "5.1*" ! -name summary.json ! -name setup_steps.md -delete

scripts/results_readme.sh > results/README.md
echo "regenerated $R and results/README.md" >&2
