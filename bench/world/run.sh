#!/usr/bin/env bash
# World bench: settle and render a cluttered 15-object scene (gpsort, 2 threads), then cast the
# same rays at the same triangles with Open3D's RaycastingScene, and print times and ratio.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$(mktemp -d)}"
cd "$here/../.."
cargo run --quiet --release -p gpsort-world --example world_bench -- "$out"
python3 "$here/open3d_raycast.py" "$out"
