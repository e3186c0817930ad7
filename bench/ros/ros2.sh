#!/usr/bin/env bash
# Throughput of `gpsort serve --ros2` end to end, with its ROS 2 peer in the same run: Cyclone
# DDS's Python binding publishes real 640x480 Kinect scenes (six mOSD scenes, 15 frames each in
# turn, or data/io/learn0.pcd) as sensor_msgs/PointCloud2 at a fixed rate over loopback, gpsort
# labels them with the full model and publishes the labelled cloud and markers back, and the
# peer counts what comes back and the latency from publication.
#
#   bash bench/ros/ros2.sh [MODEL_DIR] [SECONDS]
#
# MODEL_DIR defaults to /tmp/demo/model (the full `gpsort demo` model); SECONDS to 6 per run.
# Needs `pip install cyclonedds`. GPSORT_BIN=PATH skips the build and runs that binary.
# ROS2_RUNS="HZ QOS BUFFER [MODE];..." replaces the list of runs (QOS reliable | sensor-data,
# BUFFER the socket buffer both sides ask for, MODE e.g. --threads 2).
# Prints, per run: how many frames came back labelled (ratio, Hz) and the latency from the stamp
# to the peer receiving the result; the input transfer's share (stamp to taken by gpsort, from
# the node's debug log); the node's frames, latency, replaced frames and stage times; the CPU
# time per frame of gpsort and of the peer, and their ratio.
set -euo pipefail
cd "$(dirname "$0")/../.."
model=${1:-/tmp/demo/model}
seconds=${2:-6}
topic=/camera/depth_registered/points
learn=${MOSD_LEARN:-../shared/data/scenes/mosd/learn}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
target=${CARGO_TARGET_DIR:-target}
if [ -z "${GPSORT_BIN:-}" ]; then  # GPSORT_BIN=path: use that build as it is
  cargo build -q --release -p gpsort
  cargo build -q --release -p gpsort-ros --example binary_pcd --example ros2_transport
fi
bin=${GPSORT_BIN:-$target/release/gpsort}
[ -f "$model/bundle.json" ] || { echo "no model in $model"; exit 1; }
python3 -c "import cyclonedds.domain" || { echo "pip install cyclonedds"; exit 1; }

scenes=()
for n in 0 12 15 17 19 21; do
  [ -f "$learn/learn$n.pcd" ] && scenes+=("$learn/learn$n.pcd")
done
[ ${#scenes[@]} -gt 0 ] || scenes=(data/io/learn0.pcd)
# The peer sends the binary PCD's data block as the PointCloud2 data: expand compressed PCDs.
plain=()
for s in "${scenes[@]}"; do
  out="$tmp/$(basename "$s")"
  "$target/release/examples/binary_pcd" "$s" "$out"
  plain+=("$out")
done

domain=$((150 + $$ % 50))
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); net.core.rmem_max $(cat /proc/sys/net/core/rmem_max); ${#plain[@]} real scenes, 15 frames each in turn; model $model; ROS 2 domain $domain, loopback"
# rate, node QoS, socket buffer of both sides (bytes), thread mode
runs=${ROS2_RUNS-"15 reliable 8388608 --threads 1;15 reliable 8388608 --threads 2;30 reliable 8388608 --threads 2;15 reliable 262144;15 sensor-data 8388608;30 sensor-data 8388608 --threads 2"}
IFS=";" read -ra runs <<<"$runs"
for run in "${runs[@]}"; do
  read -r hz qos buf mode <<<"$run"
  frames=$((hz * seconds))
  # The node's debug log has each sample's stamp-to-take age (the peer stamps at publication).
  RUST_LOG="info,gpsort_ros=debug,rustdds=off,ros2_client::distributions=error" \
  ROS_DOMAIN_ID=$domain ROS_LOCALHOST_ONLY=1 /usr/bin/time -f "%U %S" -o "$tmp/cpu" \
    "$bin" serve --ros2 --ros2-qos "$qos" --ros2-socket-buffer "$buf" --topic "$topic" \
    --model "$model" --idle-timeout 5 $mode --stats-json "$tmp/live.json" 2>"$tmp/node.log" &
  node=$!
  peer_qos=$([ "$qos" = reliable ] && echo reliable || echo best-effort)
  peer=$(CYCLONEDDS_SOCKET_BUFFER=$buf CYCLONEDDS_MAX_MESSAGE=${CYCLONEDDS_MAX_MESSAGE:-} /usr/bin/time -f "%U %S" -o "$tmp/peer_cpu" \
    python3 bench/ros/ros2_peer.py --domain "$domain" --rate "$hz" --frames "$frames" \
    --qos "$peer_qos" --scene "${plain[@]}" 2>"$tmp/peer.log") \
    || { echo "peer failed:"; cat "$tmp/peer.log"; kill $node; exit 1; }
  wait $node || { echo "node failed:"; cat "$tmp/node.log"; exit 1; }
  python3 - "$tmp/live.json" "$(awk '{print $1 + $2}' "$tmp/cpu")" "$(awk '{print $1 + $2}' "$tmp/peer_cpu")" \
    "$peer" "$tmp/node.log" "ROS 2 at $hz Hz, $qos, socket buffers $buf B, ${mode:-1 thread}" <<'PY'
import json, re, sys
r, cpu, peer_cpu = json.load(open(sys.argv[1])), float(sys.argv[2]), float(sys.argv[3])
p, log, label = json.loads(sys.argv[4]), open(sys.argv[5]).read(), sys.argv[6]
l, s, n = r["latency_ms"], r["stage_ms"], max(r["frames"], 1)
pl = p["latency_ms"]
ages = sorted(float(a) for a in re.findall(r"taken ([0-9.-]+) ms after its stamp", log))
pct = lambda v, q: v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")
print(f"\n{label}:")
print(f"  end to end: {p['received_labelled']} of {p['sent']} frames came back labelled "
      f"({p['received_labelled'] / p['sent']:.2f}), {p['received_labelled'] / p['send_seconds']:.1f} Hz "
      f"(sent at {p['sent'] / p['send_seconds']:.1f} Hz), {p['received_markers']} marker arrays; "
      f"stamp-to-received latency p50 {pl['p50']:.0f} ms, p95 {pl['p95']:.0f}, max {pl['max']:.0f}")
print(f"  input transfer (stamp to taken by gpsort): p50 {pct(ages, .5):.0f} ms, p95 {pct(ages, .95):.0f}, "
      f"max {ages[-1] if ages else float('nan'):.0f} ({len(ages)} taken)")
print(f"  node: {r['frames']} frames labelled, {r['frames_per_second']:.1f} frames/s; take-to-publish p50 {l['p50']:.0f} ms, "
      f"p95 {l['p95']:.0f}; replaced unread {r['dropped_in_handoff'] + r['dropped_by_mailbox']}, failed {r['failed']}")
print(f"  stages (mean ms): decode {s['decode']['mean']:.1f} | segment {s['segment']['mean']:.1f} | waiting {s['queued']['mean']:.1f} | "
      f"describe {s['describe']['mean']:.1f} | classify {s['classify']['mean']:.1f} | output {s['output']['mean']:.1f}")
print(f"  CPU: gpsort {1e3 * cpu / n:.1f} ms per labelled frame ({1e3 * cpu / max(p['sent'], 1):.1f} per frame sent), "
      f"peer {1e3 * peer_cpu / max(p['sent'], 1):.1f} ms per frame sent; gpsort/peer {cpu / max(peer_cpu, 1e-9):.2f}")
PY
done

# The transport alone: the same ROS 2 source, hand-off and outputs, the ground-truth stand-in in
# place of the pipeline (crates/ros/examples/ros2_transport.rs), the same peer.
for hz in ${ROS2_TRANSPORT_RATES-15 30}; do
  frames=$((hz * seconds))
  ROS_DOMAIN_ID=$domain ROS_LOCALHOST_ONLY=1 /usr/bin/time -f "%U %S" -o "$tmp/cpu" \
    "$target/release/examples/ros2_transport" "$topic" 5 >"$tmp/transport.json" 2>"$tmp/node.log" &
  node=$!
  peer=$(CYCLONEDDS_SOCKET_BUFFER=8388608 /usr/bin/time -f "%U %S" -o "$tmp/peer_cpu" \
    python3 bench/ros/ros2_peer.py --domain "$domain" --rate "$hz" --frames "$frames" \
    --scene "${plain[@]}" 2>"$tmp/peer.log") \
    || { echo "peer failed:"; cat "$tmp/peer.log"; kill $node; exit 1; }
  wait $node || { echo "transport node failed:"; cat "$tmp/node.log"; exit 1; }
  python3 - "$tmp/transport.json" "$(awk '{print $1 + $2}' "$tmp/cpu")" "$(awk '{print $1 + $2}' "$tmp/peer_cpu")" "$peer" "$hz" <<'PY'
import json, sys
r, cpu, peer_cpu, p, hz = json.load(open(sys.argv[1])), float(sys.argv[2]), float(sys.argv[3]), json.loads(sys.argv[4]), sys.argv[5]
pl, sent = p["latency_ms"], max(p["sent"], 1)
print(f"\nROS 2 transport only (ground-truth stand-in, reliable, 1 thread) at {hz} Hz:")
print(f"  end to end: {p['received_labelled']} of {p['sent']} came back ({p['received_labelled'] / sent:.2f}), "
      f"{p['received_labelled'] / p['send_seconds']:.1f} Hz; stamp-to-received latency p50 {pl['p50']:.0f} ms, "
      f"p95 {pl['p95']:.0f}, max {pl['max']:.0f}")
print(f"  node: {r['frames']} frames, {r['frames_per_second']:.1f} frames/s, {r['received']} samples taken, "
      f"{r['replaced_unread']} replaced unread")
print(f"  CPU per frame sent: gpsort {1e3 * cpu / sent:.1f} ms (one 6 MB sample in, two results out per frame labelled), "
      f"peer {1e3 * peer_cpu / sent:.1f} ms; gpsort/peer {cpu / max(peer_cpu, 1e-9):.2f}")
PY
done
