#!/usr/bin/env bash
# Fuzz the PCD and PLY readers, one after the other, on one core.
#   fuzz/run.sh [SECONDS_PER_TARGET]   (default 600)
# Needs cargo-fuzz (`cargo install cargo-fuzz`) and a nightly toolchain, or stable with
# RUSTC_BOOTSTRAP=1. The corpus starts from fuzz/seeds (small windows of the real scenes in
# data/io, in every encoding) plus the real PLY mesh; crashes land in fuzz/artifacts/.
set -euo pipefail
cd "$(dirname "$0")"
secs=${1:-600}
toolchain=+nightly
rustup toolchain list | grep -q nightly || { toolchain=; export RUSTC_BOOTSTRAP=1; }
for target in pcd ply; do
  mkdir -p "corpus/$target"
  cp -n seeds/"$target"/* "corpus/$target/"
  [ "$target" = ply ] && cp -n ../data/io/fuze_bottle_pr.ply corpus/ply/
  # -malloc_limit_mb: any single allocation above 64 MB from inputs of at most 20 kB means a
  # size was taken from a header without checking it against the input.
  cargo $toolchain fuzz run -O "$target" "corpus/$target" -- \
    -max_total_time="$secs" -max_len=20000 -malloc_limit_mb=64 -timeout=10 -print_final_stats=1
done
