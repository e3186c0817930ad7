#!/usr/bin/env bash
# gpsort's segmentation on simulated cluttered scenes (14 objects dropped into a heap, as
# `gpsort scene --clutter objects`), scored against the renderer's per-pixel truth: scene
# F-measure and, per category, matched F, over-segmentation (split into fragments) and
# under-segmentation (merged with a neighbour). Needs only cargo.
#
#   bash bench/segment/sim.sh [SCENES] [FIRST_SEED] [extra flags, e.g. --verbose]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
scenes="${1:-20}"
first="${2:-0}"
shift $(( $# > 2 ? 2 : $# ))
cd "$root"
cargo run --release --quiet -p gpsort-segment --example sim_clutter -- \
  --scenes "$scenes" --first-seed "$first" "$@"
