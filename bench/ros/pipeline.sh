#!/usr/bin/env bash
# Throughput of the full perception pipeline behind gpsort's ROS 1 node, on a recorded stream of
# real 640x480 Kinect frames (six mOSD scenes, each held for 1 s = 15 frames, as a fixed camera
# sees a table whose objects change), with a real trained model.
#
#   bash bench/ros/pipeline.sh [MODEL_DIR] [FRAMES]
#
# MODEL_DIR defaults to a model trained here with `gpsort demo --quick --scenes 0`; FRAMES to 90
# (6 s at 15 Hz). Prints, for the recording read as fast as possible and for the live node fed at
# 15 Hz through a real rosmaster: frames per second, latency percentiles, dropped frames, the
# time per stage (decode, segmentation and its sub-stages, description, classification, output)
# and the CPU time per frame.
set -euo pipefail
cd "$(dirname "$0")/../.."
model=${1:-}
frames=${2:-90}
topic=/camera/depth_registered/points
learn=${MOSD_LEARN:-../shared/data/scenes/mosd/learn}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
target=${CARGO_TARGET_DIR:-target}
cargo build -q --release -p gpsort
cargo build -q --release -p gpsort-ros --example bench_live
bin=$target/release/gpsort

scenes=()
for n in 0 12 15 17 19 21; do
  [ -f "$learn/learn$n.pcd" ] && scenes+=("$learn/learn$n.pcd")
done
if [ ${#scenes[@]} -eq 0 ]; then
  echo "no mOSD scenes in $learn; using data/io/learn0.pcd only"
  scenes=(data/io/learn0.pcd)
fi
python3 bench/ros/make_bags.py --scene "${scenes[@]}" --messages "$frames" --hold 15 --only ros2 --out "$tmp" >/dev/null
python3 bench/ros/make_bags.py --scene "${scenes[@]}" --messages "$frames" --hold 15 --only ros1 --out "$tmp" >/dev/null
if [ -z "$model" ]; then
  # The demo writes OUT/model before its report; the report's exit status does not matter here.
  "$bin" demo --quick --scenes 0 --out "$tmp/demo" >/dev/null 2>&1 || true
  model=$tmp/demo/model
fi
[ -f "$model/bundle.json" ] || { echo "no model in $model"; exit 1; }

echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); ${#scenes[@]} real scenes, 15 frames each in turn, $frames frames of 640x480"
summary() {  # stats.json, cpu seconds, label
  python3 - "$@" <<'PY'
import json, sys
r, cpu, label = json.load(open(sys.argv[1])), float(sys.argv[2]), sys.argv[3]
l, s = r["latency_ms"], r["stage_ms"]
n = max(r["frames"], 1)
print(f"\n{label}: {r['frames']} frames in {r['wall_s']:.2f} s = {r['frames_per_second']:.1f} frames/s; "
      f"latency p50 {l['p50']:.0f} ms, p95 {l['p95']:.0f}, max {l['max']:.0f}; "
      f"dropped {r['dropped_in_handoff'] + r['dropped_by_mailbox']}, failed {r['failed']}")
print(f"  stages (mean ms): decode {s['decode']['mean']:.1f} | segment {s['segment']['mean']:.1f} "
      f"(filter {s['segment_filter']['mean']:.1f}, plane {s['segment_plane']['mean']:.1f}, prism {s['segment_prism']['mean']:.1f}, "
      f"normals {s['segment_normals']['mean']:.1f}, cluster {s['segment_cluster']['mean']:.1f}) | waiting {s['queued']['mean']:.1f} | "
      f"describe {s['describe']['mean']:.1f} | classify {s['classify']['mean']:.1f} | output {s['output']['mean']:.1f}")
print(f"  CPU {1e3 * cpu / n:.1f} ms per frame (all threads) -> at most {2e3 / max(1e3 * cpu / n, 1e-9):.0f} frames/s on 2 idle cores; "
      f"table plane reused {r['table_from_prior']}x, searched {r['table_searched']}x")
PY
}
cpu_of() { awk '{print $1 + $2}' "$1"; }

for mode in "--threads 1" "--threads 2" "--threads 1 --no-table-prior"; do
  /usr/bin/time -f "%U %S" -o "$tmp/cpu" "$bin" serve --bag "$tmp/ros2_scene.mcap" --topic "$topic" \
    --model "$model" $mode --stats-json "$tmp/s.json" 2>/dev/null
  summary "$tmp/s.json" "$(cpu_of "$tmp/cpu")" "recording, as fast as possible ${mode:-(1 thread, table prior)}"
done

if command -v rosmaster >/dev/null 2>&1; then
  port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  ROS_HOME="$tmp" rosmaster --core -p "$port" >/dev/null 2>&1 &
  master=$!
  trap 'kill $master 2>/dev/null; rm -rf "$tmp"' EXIT
  sleep 2
  for run in "15 --threads 1" "15 --threads 2" "15 --threads 2 --when-behind drop-oldest" "30 --threads 1" "30 --threads 2"; do
    read -r hz mode <<<"$run"
    {
      ROS_MASTER_URI="http://127.0.0.1:$port/" ROS_HOSTNAME=127.0.0.1 /usr/bin/time -f "%U %S" -o "$tmp/cpu" \
        "$bin" serve --ros1 --topic "$topic" --model "$model" --idle-timeout 10 $mode --stats-json "$tmp/live.json" 2>/dev/null &
      node=$!
      out=$("$target/release/examples/bench_live" "$tmp/ros1_scene.bag" "$topic" "http://127.0.0.1:$port/" "$hz" $((hz * 6)) external)
      wait $node
      summary "$tmp/live.json" "$(cpu_of "$tmp/cpu")" "live ROS 1 node at $hz Hz ${mode:-(1 thread)}, node's view"
      python3 - "$out" <<'PY'
import json, sys
r = json.loads(sys.argv[1]); l = r["latency_ms"]
print(f"  player's view: sent {r['sent']} in {r['send_seconds']:.1f} s, labelled clouds received {r['received_labelled']} "
      f"({r['received_labelled'] / r['send_seconds']:.1f} per s); publish-to-receive latency p50 {l['p50']:.0f} ms, p95 {l['p95']:.0f}, max {l['max']:.0f}")
PY
    }
  done
else
  echo "(no rosmaster: apt-get install python3-rosmaster for the live measurement)"
fi
