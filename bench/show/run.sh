#!/usr/bin/env bash
# gpsort-show's renderer against Open3D on the same cloud and camera; see README.md.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-$(mktemp -d)}"
ours=$(cargo run --quiet --release -p gpsort-show --example bench_render -- "$out" 15)
python3 bench/show/peer_open3d.py "$out" "$ours"
