"""Peer for the world bench: Open3D's RaycastingScene (Embree BVH) on the same triangles and
camera as gpsort's ray caster; prints its time, the ratio, and how well the depths agree.

Usage: python3 open3d_raycast.py DIR   (DIR written by the world_bench example)
"""
import json
import sys
import time

import numpy as np
import open3d as o3d


def main(d):
    cam = json.load(open(f"{d}/camera.json"))
    mesh = o3d.io.read_triangle_mesh(f"{d}/scene.obj")
    w, h = cam["width"], cam["height"]
    k = np.array([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]], dtype=np.float64)
    ext = np.array(cam["extrinsic"], dtype=np.float64).reshape(4, 4)
    # Rays through pixel centres, as gpsort casts them (d = R (x', y', 1): t is depth).
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    d_cam = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], -1)
    rot_wc = ext[:3, :3].T
    origin = -rot_wc @ ext[:3, 3]
    dirs = d_cam.reshape(-1, 3) @ rot_wc.T
    rays = np.concatenate([np.broadcast_to(origin, dirs.shape), dirs], 1).astype(np.float32)
    rays = o3d.core.Tensor(rays)

    build0 = time.perf_counter()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    scene.cast_rays(rays[:1])  # Embree builds its BVH lazily, on the first query.
    build = time.perf_counter() - build0
    times = []
    for _ in range(15):
        t = time.perf_counter()
        ans = scene.cast_rays(rays)
        t_hit = ans["t_hit"].numpy()
        times.append(time.perf_counter() - t)
    ms = 1e3 * float(np.median(times))
    ours = np.fromfile(f"{d}/depth_f32.raw", dtype="<f4")
    # Compare on the objects only (the peer has no table): where both see something.
    theirs = np.where(np.isfinite(t_hit), t_hit, np.nan)
    both = np.isfinite(theirs) & np.isfinite(ours) & (ours < theirs + 0.05)
    agree = np.abs(ours[both] - theirs[both]) < 1e-3
    print(f"open3d RaycastingScene: {cam['triangles']} triangles, BVH build {1e3 * build:.1f} ms, "
          f"cast {w}x{h} rays {ms:.1f} ms (median of 15, {o3d.core.Device('CPU:0')}, all threads)")
    print(f"  depth agreement on object pixels: {agree.mean() * 100:.2f}% of {both.sum()} within 1 mm")
    print(f"  gpsort exact ray cast / open3d: {cam['rust_exact_ms'] / ms:.2f}x the time")


if __name__ == "__main__":
    main(sys.argv[1])
