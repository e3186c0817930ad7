#!/usr/bin/env bash
# gpsort vs PCL's table-top pipeline on the mOSD learn scenes: segmentation quality side by
# side (same evaluator) and the time for one full 640x480 frame (no voxel grid), same run.
#
#   bash bench/segment/run.sh [SCENE_DIR] [REPEATS]
#
# SCENE_DIR defaults to ../shared/data/scenes/mosd/learn (relative to the repository root).
# Needs: libpcl-dev (1.13), g++, pkg-config; cargo.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
scenes="${1:-$root/../shared/data/scenes/mosd/learn}"
reps="${2:-20}"
frame="$scenes/learn0.pcd"
work="${TMPDIR:-/tmp}/gpsort-bench-segment"
mkdir -p "$work/pcl" "$work/euclid"

echo "== building"
pcl_libs="pcl_segmentation pcl_surface pcl_filters pcl_io pcl_search pcl_kdtree pcl_sample_consensus pcl_common"
if [[ ! -x "$work/pcl_segment" || "$root/bench/segment/pcl_segment.cpp" -nt "$work/pcl_segment" ]]; then
  # shellcheck disable=SC2046
  g++ -O2 -std=c++17 -o "$work/pcl_segment" "$root/bench/segment/pcl_segment.cpp" \
    $(pkg-config --cflags --libs $pcl_libs) 2> "$work/pcl_build.log" \
    || { cat "$work/pcl_build.log"; exit 1; }
fi
# GPSORT_BIN=path/to/gpsort skips the build (e.g. to compare two builds).
if [[ -n "${GPSORT_BIN:-}" ]]; then
  gpsort="$GPSORT_BIN"
else
  (cd "$root" && cargo build --release -p gpsort --quiet)
  gpsort="${CARGO_TARGET_DIR:-$root/target}/release/gpsort"
fi

echo "== PCL pipeline on every scene"
"$work/pcl_segment" "$work/pcl" "$scenes"/*.pcd > "$work/pcl_run.log"

echo "== gpsort Euclidean baseline (the paper's pipeline, PCL's thresholds)"
"$gpsort" eval segmentation "$scenes" --method euclidean --save "$work/euclid" --json > /dev/null

echo "== scores (percent; mean of per-scene scores)"
"$gpsort" eval segmentation "$scenes" --pred "pcl=$work/pcl" --pred "gpsort-euclid=$work/euclid"

echo "== one full frame: $(basename "$frame"), median of $reps runs, I/O excluded"
pcl_line="$("$work/pcl_segment" --time "$reps" "$frame")"
echo "$pcl_line"
gp_line="$("$gpsort" segment "$frame" --repeat "$reps" 2>&1 >/dev/null | grep median)"
echo "gpsort: $gp_line"
pcl_ms="$(sed -E 's/.*total ([0-9.]+) ms.*/\1/' <<< "$pcl_line")"
gp_ms="$(sed -E 's/.*total ([0-9.]+) ms.*/\1/' <<< "$gp_line")"
awk -v p="$pcl_ms" -v g="$gp_ms" 'BEGIN { printf "ratio: gpsort takes %.3f of PCL'"'"'s time (PCL / gpsort = %.1fx)\n", g / p, p / g }'

echo "== gpsort per stage, one thread and two (fastest of $reps runs per frame)"
(cd "$root" && cargo build --release -p gpsort-segment --example stages --quiet)
stages="${CARGO_TARGET_DIR:-$root/target}/release/examples/stages"
for t in 1 2; do
  "$stages" --threads "$t" --repeat "$reps" "$scenes"/learn{0,17,27,37}.pcd
done
