"""Times Open3D's read_point_cloud the way bench/io/gpsort-read times gpsort.

usage: open3d_read.py REPS FILE...   prints: open3d <median ms per file> <valid points>
"""
import statistics
import sys
import time

import numpy as np
import open3d as o3d


def main() -> None:
    reps = int(sys.argv[1])
    files = sys.argv[2:]
    valid = 0
    for f in files:  # warm-up pass, and the valid-point count
        pts = np.asarray(o3d.io.read_point_cloud(f).points)
        valid += int(np.isfinite(pts).all(axis=1).sum())
    ms = []
    for _ in range(reps):
        for f in files:
            t0 = time.perf_counter()
            o3d.io.read_point_cloud(f)
            ms.append((time.perf_counter() - t0) * 1e3)
    print(f"open3d {statistics.median(ms):.3f} {valid}")


if __name__ == "__main__":
    main()
