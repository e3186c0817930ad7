#!/usr/bin/env bash
# Latency of the real-table loop, step by step, with its peer in the same run: `gpsort
# robot-sim` (a simulated table and robot, its own process) publishes 640x480 PointCloud2 frames
# over ROS 2 and carries out instructions; `gpsort sort --live ros2:/camera/points --robot ros2`
# sorts its table through the middleware alone. Per condition it prints what the operator (here
# the robot) waits for: perception + decision per step (settled frame → instruction shown), the
# round trip of an instruction (sent → answered: the robot's work and rendering its next frame),
# and the wait for a settled frame after an answer (two agreeing frames at the robot's 2 Hz, or
# 0.7 s without a new one). Also how many objects ended in their class's bin (the robot knows).
#
#   bash bench/live/latency.sh [MODEL_DIR] [SCENES]
#
# MODEL_DIR defaults to /tmp/demo/model (the full `gpsort demo` model); SCENES to 2 per
# condition (uncluttered 5 objects, cluttered 9). GPSORT_BIN=PATH skips the build.
set -euo pipefail
cd "$(dirname "$0")/../.."
model=${1:-/tmp/demo/model}
scenes=${2:-2}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; kill $(jobs -p) 2>/dev/null || true' EXIT
target=${CARGO_TARGET_DIR:-target}
[ -n "${GPSORT_BIN:-}" ] || cargo build -q --release -p gpsort
bin=${GPSORT_BIN:-$target/release/gpsort}
[ -f "$model/bundle.json" ] || { echo "no model in $model"; exit 1; }
export ROS_DOMAIN_ID=$((100 + $$ % 50)) ROS_LOCALHOST_ONLY=1
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); model $model; ROS 2 domain $ROS_DOMAIN_ID, loopback; robot-sim at 2 Hz"
for cond in "uncluttered 5" "cluttered 9"; do
  read -r name n <<<"$cond"
  for seed in $(seq 1 "$scenes"); do
    out="$tmp/$name-$seed"
    "$bin" robot-sim --objects "$n" --condition "$name" --seed "$seed" \
      --report "$out.robot.json" --exit-when-clear 20 2>"$out.robot.log" &
    robot=$!
    "$bin" sort --live ros2:/camera/points --robot ros2 --model "$model" --page 127.0.0.1:0 \
      --answer-timeout 60 --camera-timeout 60 --out "$out" >"$out.txt" 2>"$out.log"
    kill "$robot" 2>/dev/null || true
    wait "$robot" 2>/dev/null || true
    python3 - "$out/summary.json" "$out.robot.json" "$name" "$seed" <<'PY'
import json, statistics, sys
s = json.load(open(sys.argv[1])); r = json.load(open(sys.argv[2]))
ins = s["instructions"]
lat = [i["latency"] for i in ins]; rt = [i["seconds"] for i in ins]; st = [i["settle"] for i in ins[1:]]
left = sum(o["on_table"] for o in r["objects"])
right = sum(o["bin"] == f"the {o['category']} bin" for o in r["objects"])
def q(v): return f"median {statistics.median(v):.3f} s, max {max(v):.3f} s" if v else "-"
print(f"{sys.argv[3]} seed {sys.argv[4]}: {right}/{len(r['objects'])} in their class's bin, {left} left, {len(ins)} instructions; "
      f"settled frame → instruction {q(lat)}; round trip {q(rt)}; settling {q(st)}")
PY
  done
done
