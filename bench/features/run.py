#!/usr/bin/env python3
"""One command for the features bench: normals + FPFH on real object points with gpsort, PCL
1.13 (NormalEstimationOMP + FPFHEstimationOMP) and Open3D 0.20 (estimate_normals +
compute_fpfh_feature), same points, same radii, same thread count, in one run.

    python3 bench/features/run.py [--threads 2] [--repeats 3]

Sets (cut from the mOSD learn scenes by their ground-truth labels, label >= 20):
  voxel: every object of learn33 after a 5 mm pcl::VoxelGrid
  full:  every object point of learn24 at full 640x480 resolution
Normals by PCA over 1 cm, FPFH over 2.5 cm. Prints best-of-N seconds and peer/gpsort ratios.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
SCENES = Path(os.environ.get("GPSORT_SCENES", REPO.parent / "shared/data/scenes/mosd/learn"))


def sh(cmd, env=None):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return out.stdout


def build(work: Path) -> Path:
    harness = work / "pcl_harness"
    src = HERE / "pcl_harness.cpp"
    if not harness.exists() or harness.stat().st_mtime < src.stat().st_mtime:
        flags = sh(["pkg-config", "--cflags", "--libs", "pcl_features", "pcl_io", "pcl_filters",
                    "pcl_search", "pcl_kdtree", "pcl_common"]).split()
        sh(["g++", "-O2", "-std=c++17", "-fopenmp", str(src), "-o", str(harness),
            "-I/usr/include/eigen3", *flags])
    target = Path(os.environ.get("CARGO_TARGET_DIR", work / "cargo"))
    env = dict(os.environ, CARGO_TARGET_DIR=str(target))
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "gpsort-features",
                    "--example", "fpfh_bench"], check=True, cwd=REPO, env=env)
    return harness, target / "release" / "examples" / "fpfh_bench"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--normal-radius", type=float, default=0.01)
    ap.add_argument("--fpfh-radius", type=float, default=0.025)
    ap.add_argument("--work", type=Path, default=REPO / "target" / "bench-features")
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    if not SCENES.is_dir():
        sys.exit(f"{SCENES}: mOSD scenes not found (set GPSORT_SCENES)")
    harness, gpsort = build(a.work)
    sets = {}
    for name, scene, voxel in [("voxel 5 mm", "learn33", "0.005"), ("full 640x480", "learn24", None)]:
        out = a.work / name.split()[0]
        out.mkdir(exist_ok=True)
        sh([str(harness), "extract", str(SCENES / f"{scene}.pcd"), str(out)] + ([voxel] if voxel else []))
        sets[name] = out / f"{scene}_objects.pcd"

    t, r, nr, fr = str(a.threads), str(a.repeats), str(a.normal_radius), str(a.fpfh_radius)
    env_omp = dict(os.environ, OMP_NUM_THREADS=t)
    rows = []
    for name, path in sets.items():
        res = {}
        res["gpsort"] = json.loads(sh([str(gpsort), t, r, nr, fr, str(path)]))
        res["pcl"] = json.loads(sh([str(harness), "time", str(path), nr, fr, t, r], env=env_omp))
        res["open3d"] = json.loads(sh([sys.executable, str(HERE / "open3d_fpfh.py"), r, nr, fr,
                                       str(path)], env=env_omp))
        rows.append((name, res))

    load = open("/proc/loadavg").read().split()[:3]
    print(f"normals r = {nr} m, FPFH r = {fr} m, {t} threads, best of {r}; load average {' '.join(load)}")
    print(f"{'set':<14}{'points':>8}  {'impl':<8}{'normals s':>11}{'fpfh s':>10}{'total s':>10}"
          f"{'fpfh ratio':>12}{'total ratio':>13}")
    for name, res in rows:
        g = res["gpsort"]
        gt = g["normals_s"] + g["fpfh_s"]
        for impl in ["gpsort", "pcl", "open3d"]:
            x = res[impl]
            tot = x["normals_s"] + x["fpfh_s"]
            print(f"{name:<14}{x['points']:>8}  {impl:<8}{x['normals_s']:>11.4f}{x['fpfh_s']:>10.4f}"
                  f"{tot:>10.4f}{x['fpfh_s'] / g['fpfh_s']:>11.1f}x{tot / gt:>12.1f}x")
        best = min(res["pcl"]["normals_s"] + res["pcl"]["fpfh_s"],
                   res["open3d"]["normals_s"] + res["open3d"]["fpfh_s"])
        print(f"{'':<14}gpsort is {best / gt:.1f}x faster than the faster peer; "
              f"{g['pairs'] / g['spfh_s'] / 1e6:.1f} M pairs/s in the SPFH pass "
              f"({g['pairs']} pairs), {g['neighbours'] / g['weight_s'] / 1e6:.1f} M neighbour rows/s "
              f"in the weighting pass")


if __name__ == "__main__":
    main()
