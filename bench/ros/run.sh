#!/usr/bin/env bash
# Throughput of gpsort-ros on a recorded 640x480 PointCloud2 stream, against the Python peer
# (rosbags + numpy) on the same bags, in the same run.
#
#   bash bench/ros/run.sh [SCENE.pcd] [FRAMES]
#
# SCENE defaults to the real Kinect scene mOSD learn0 (640x480) from ../shared (beside the project); FRAMES to 60
# (4 s of a 15 Hz stream). Bags are written by rosbags into a temporary directory.
set -euo pipefail
cd "$(dirname "$0")/../.."
scene=${1:-../shared/data/scenes/mosd/learn/learn0.pcd}
frames=${2:-60}
topic=/camera/depth_registered/points
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ -f "$scene" ] || { echo "no scene $scene (give a 640x480 mOSD-style PCD)"; exit 1; }

python3 bench/ros/make_bags.py --scene "$scene" --messages "$frames" --only ros2 --out "$tmp" >/dev/null
python3 bench/ros/make_bags.py --scene "$scene" --messages "$frames" --only ros1 --out "$tmp" >/dev/null
cargo build -q --release -p gpsort-ros --example bench_bag
bin=${CARGO_TARGET_DIR:-target}/release/examples/bench_bag

echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for bag in "$tmp/ros2_scene.mcap" "$tmp/ros1_scene.bag"; do
  ours=$("$bin" "$bag" "$topic")
  peer=$(python3 bench/ros/peer_decode.py "$bag" "$topic")
  python3 - "$bag" "$ours" "$peer" <<'PY'
import json, os, sys
bag, ours, peer = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
print(f"\n{os.path.basename(bag)}: {ours['frames']} frames of {ours['points_per_frame']} points, "
      f"{os.path.getsize(bag) / 1e6:.0f} MB")
print(f"  gpsort-ros  {ours['frames_per_second']:7.1f} frames/s   read+decode {ours['read_decode']['mean_ms']:6.2f} ms "
      f"(p95 {ours['read_decode']['p95_ms']:.2f})  stand-in label {ours['stand_in_label']['mean_ms']:.2f} ms  "
      f"encode outputs {ours['encode_outputs']['mean_ms']:.2f} ms  per frame {ours['per_frame']['mean_ms']:.2f} ms "
      f"(p95 {ours['per_frame']['p95_ms']:.2f}, max {ours['per_frame']['max_ms']:.2f})")
print(f"  rosbags+np  {peer['frames_per_second']:7.1f} frames/s   read+decode {peer['read_decode']['mean_ms']:6.2f} ms")
print(f"  CPU per frame: gpsort-ros {ours['cpu_ms_per_frame']:.1f} ms (read, decode, label, encode), "
      f"rosbags+np {peer['cpu_ms_per_frame']:.1f} ms (read, decode only)")
print(f"  ratio (read+decode wall, peer / gpsort-ros): {peer['read_decode']['mean_ms'] / ours['read_decode']['mean_ms']:.2f}x; "
      f"15 Hz budget 66.7 ms/frame")
PY
done

# Live: the ROS 1 node behind a real rosmaster, fed at 15 Hz (and 30 Hz to find headroom) by a
# player node publishing the recorded clouds; latency is stamp-at-publish to labelled cloud
# received back.
if command -v rosmaster >/dev/null 2>&1; then
  cargo build -q --release -p gpsort-ros --example bench_live
  port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  ROS_HOME="$tmp" rosmaster --core -p "$port" >/dev/null 2>&1 &
  master=$!
  trap 'kill $master 2>/dev/null; rm -rf "$tmp"' EXIT
  sleep 2
  for hz in 15 30; do
    out=$("${CARGO_TARGET_DIR:-target}/release/examples/bench_live" "$tmp/ros1_scene.bag" "$topic" "http://127.0.0.1:$port/" "$hz" $((hz * 6)))
    python3 - "$out" <<'PY'
import json, sys
r = json.loads(sys.argv[1])
l = r["latency_ms"]
print(f"\nlive ROS 1 node at {r['rate_hz']:.0f} Hz: sent {r['sent']}, labelled {r['processed']}, "
      f"dropped {r['dropped_by_mailbox']}, received back {r['received_labelled']}; latency mean "
      f"{l['mean']:.1f} ms, p50 {l['p50']:.1f}, p95 {l['p95']:.1f}, max {l['max']:.1f}")
PY
  done
else
  echo "(no rosmaster: apt-get install python3-rosmaster for the live measurement)"
fi
