"""Open3D's CPU point-to-image projection on the same cloud and camera as bench_render.

Open3D 0.20's `t.geometry.PointCloud.project_to_rgbd_image` z-buffers every point into one
pixel: the same job as gpsort-show's `render_points` with a 1-pixel splat. Prints both times,
the ratio, and how many pixels the two pictures agree on.
"""

import json
import sys
import time

import numpy as np
import open3d as o3d


def main(out_dir, ours_json, repeats=15):
    ours = json.loads(ours_json)
    raw = np.fromfile(f"{out_dir}/cloud.bin", dtype=np.uint8)
    n = ours["points"]
    xyz = raw[: 12 * n].view("<f4").reshape(n, 3)
    rgb = raw[12 * n :].reshape(n, 3)
    lines = open(f"{out_dir}/camera.txt").read().split("\n")
    w, h, fx, fy, cx, cy = (float(v) for v in lines[0].split())
    w, h = int(w), int(h)
    ext = np.array([[float(v) for v in l.split()] for l in lines[1:5]])
    K = o3d.core.Tensor([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], o3d.core.float64)
    E = o3d.core.Tensor(ext, o3d.core.float64)

    pcd = o3d.t.geometry.PointCloud(o3d.core.Tensor(xyz))
    pcd.point.colors = o3d.core.Tensor(rgb.astype(np.float32) / 255.0)

    def run():
        return pcd.project_to_rgbd_image(w, h, K, E, depth_scale=1000.0, depth_max=10.0)

    run()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        img = run()
        times.append((time.perf_counter() - t) * 1e3)
    peer_ms = sorted(times)[len(times) // 2]

    theirs = (np.asarray(img.color.as_tensor().numpy()) * 255.0).round().astype(np.uint8)
    theirs = theirs.reshape(h, w, 3)
    depth = np.asarray(img.depth.as_tensor().numpy()).reshape(h, w)
    mine = np.fromfile(f"{out_dir}/ours.rgb", dtype=np.uint8).reshape(h, w, 3)
    covered_theirs = depth > 0
    covered_mine = np.any(mine != 255, axis=2)
    both = covered_theirs & covered_mine
    same = np.all(np.abs(mine.astype(int) - theirs.astype(int)) <= 1, axis=2) & both
    print(f"points                       {n}")
    print(f"gpsort-show render_points    {ours['splat_1px_ms']:8.2f} ms  (1-pixel splats, z-buffer)")
    print(f"open3d project_to_rgbd_image {peer_ms:8.2f} ms")
    print(f"ratio open3d / gpsort        {peer_ms / ours['splat_1px_ms']:8.2f}x")
    print(f"pixels covered: ours {covered_mine.sum()}, open3d {covered_theirs.sum()}, both {both.sum()}")
    print(f"same colour where both drew  {same.sum() / max(both.sum(), 1):8.4f}")
    print(f"gpsort-show, no peer: metric splats {ours['splat_metric_ms']:.2f} ms, organized "
          f"{ours['organized_ms']:.2f} ms, PNG encode {ours['png_encode_ms']:.2f} ms, "
          f"confusion plot {ours['confusion_plot_ms']:.2f} ms")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
