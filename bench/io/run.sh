#!/usr/bin/env bash
# Read the same real 640x480 binary_compressed scenes with gpsort, PCL and Open3D, in one run,
# and print the median time per file and the ratios to gpsort.
#   bench/io/run.sh [REPS]        (default 5 passes over the files)
# Scenes: every 640x480 binary_compressed scene in ../shared/data/scenes if it is there,
# otherwise data/io/learn0.pcd. Needs g++, pkg-config and Debian's libpcl-dev (PCL 1.13),
# and Open3D from pip (`pip install open3d`).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
reps=${1:-5}
build="${CARGO_TARGET_DIR:-$root/target}/bench-io"
mkdir -p "$build"

scenes="$root/../shared/data/scenes"
if [ -d "$scenes" ]; then
  mapfile -t files < <(
    for f in "$scenes"/mosd/learn/*.pcd "$scenes"/pcl_tutorials/*.pcd "$scenes"/pcl_tutorials/*/*.pcd; do
      head -c 400 "$f" | grep -q '^WIDTH 640$' && head -c 400 "$f" | grep -q '^DATA binary_compressed' && echo "$f"
    done | sort)
else
  files=("$root/data/io/learn0.pcd")
fi
echo "input: ${#files[@]} real 640x480 binary_compressed scenes, $reps timed passes each"

echo "building gpsort harness (release) ..."
cargo build --release --quiet --manifest-path "$here/gpsort-read/Cargo.toml" --target-dir "$build/cargo"
# Debian names the module pcl_io; upstream builds install it as pcl_io-1.13.
pcl=pcl_io; pkg-config --exists pcl_io-1.13 && pcl=pcl_io-1.13
echo "building PCL harness (g++ -O2 against PCL $(pkg-config --modversion $pcl)) ..."
g++ -O2 -std=c++17 -o "$build/pcl_read" "$here/pcl_read.cpp" $(pkg-config --cflags --libs $pcl)

results=$(
  "$build/cargo/release/gpsort-read-bench" "$reps" "${files[@]}"
  "$build/pcl_read" "$reps" "${files[@]}"
  python3 "$here/open3d_read.py" "$reps" "${files[@]}"
)
echo "$results" | awk '
  { ms[$1] = $2; valid[$1] = $3; order[NR] = $1 }
  END {
    name["gpsort"]    = "gpsort io::read (Cloud with validity mask)"
    name["pcl_blob"]  = "PCL 1.13 loadPCDFile -> PCLPointCloud2"
    name["pcl_typed"] = "PCL 1.13 loadPCDFile -> PointCloud<PointXYZRGBA>"
    name["open3d"]    = "Open3D read_point_cloud"
    printf "%-50s %12s %14s %12s\n", "reader", "ms/file", "time/gpsort", "valid pts"
    for (i = 1; i <= NR; i++) {
      t = order[i]
      printf "%-50s %12.2f %14.2f %12d\n", name[t], ms[t], ms[t] / ms["gpsort"], valid[t]
    }
    agree = (valid["gpsort"] == valid["pcl_typed"] && valid["gpsort"] == valid["open3d"])
    print (agree ? "valid-point counts agree across all readers" : "VALID-POINT COUNTS DISAGREE")
    if (!agree) exit 1
    if (ms["gpsort"] > ms["pcl_blob"] || ms["gpsort"] > ms["pcl_typed"]) {
      print "gpsort is SLOWER than PCL"; exit 1
    }
  }'
