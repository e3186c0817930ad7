"""Open3D side of bench/features/run.py: best-of-N wall time of estimate_normals (radius, then
oriented towards the sensor origin, as PCL flips them) and compute_fpfh_feature (radius) on the
ASCII PCD files the PCL harness writes. Threads: set OMP_NUM_THREADS before starting Python.

    OMP_NUM_THREADS=2 python3 open3d_fpfh.py REPEATS NORMAL_R FPFH_R FILE...

prints one JSON line per file."""

import json
import sys
import time

import open3d as o3d


def main() -> None:
    repeats, nr, fr = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    for path in sys.argv[4:]:
        base = o3d.io.read_point_cloud(path)
        best_n = best_f = float("inf")
        for _ in range(repeats):
            pcd = o3d.geometry.PointCloud(base.points)
            t0 = time.perf_counter()
            pcd.estimate_normals(o3d.geometry.KDTreeSearchParamRadius(nr))
            pcd.orient_normals_towards_camera_location([0.0, 0.0, 0.0])
            t1 = time.perf_counter()
            feat = o3d.pipelines.registration.compute_fpfh_feature(
                pcd, o3d.geometry.KDTreeSearchParamRadius(fr))
            t2 = time.perf_counter()
            best_n, best_f = min(best_n, t1 - t0), min(best_f, t2 - t1)
        assert feat.data.shape == (33, len(base.points))
        print(json.dumps({"impl": "open3d", "file": path, "points": len(base.points),
                          "normals_s": round(best_n, 6), "fpfh_s": round(best_f, 6)}))


if __name__ == "__main__":
    main()
