#!/usr/bin/env python3
"""The Python peer of bench_bag: what a robotics engineer writes in Python to get xyz, colour
and a validity mask out of a bag — rosbags to deserialize, numpy to view the point buffer.

  python3 bench/ros/peer_decode.py BAG TOPIC      # prints one JSON line
"""
import json
import sys
import time

import numpy as np
from rosbags.typesys import Stores, get_typestore

KIND = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def to_arrays(msg):
    """xyz (N x 3 float32), rgb (N x 3 uint8) and the validity mask of a PointCloud2."""
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for f in msg.fields:
        names.append(f.name)
        formats.append(order + KIND[f.datatype])
        offsets.append(f.offset)
    dt = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step})
    rows = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.row_step)
    pts = rows[:, : msg.width * msg.point_step].copy().view(dt).reshape(-1)
    xyz = np.stack([pts["x"], pts["y"], pts["z"]], axis=1).astype(np.float32)
    valid = np.isfinite(xyz).all(axis=1)
    key = "rgba" if "rgba" in names else "rgb"
    packed = pts[key].view(np.uint32) if key in names else np.zeros(len(pts), np.uint32)
    rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=1).astype(np.uint8)
    return xyz, rgb, valid


def frames(path, topic):
    if path.endswith(".mcap"):
        from mcap.reader import make_reader
        ts = get_typestore(Stores.ROS2_HUMBLE)
        with open(path, "rb") as f:
            for _, _, m in make_reader(f).iter_messages(topics=[topic]):
                yield ts.deserialize_cdr(m.data, "sensor_msgs/msg/PointCloud2")
    else:
        from rosbags.rosbag1 import Reader
        ts = get_typestore(Stores.ROS1_NOETIC)
        with Reader(path) as r:
            conns = [c for c in r.connections if c.topic == topic]
            for _, _, raw in r.messages(connections=conns):
                yield ts.deserialize_ros1(raw, "sensor_msgs/msg/PointCloud2")


def main():
    path, topic = sys.argv[1], sys.argv[2]
    start = time.perf_counter()
    cpu0 = time.process_time()
    per = []
    t0 = time.perf_counter()
    n = 0
    for msg in frames(path, topic):
        xyz, rgb, valid = to_arrays(msg)
        t1 = time.perf_counter()
        per.append(t1 - t0)
        t0 = t1
        n = len(xyz)
    secs = time.perf_counter() - start
    cpu = time.process_time() - cpu0
    per.sort()
    print(json.dumps({"frames": len(per), "points_per_frame": n, "seconds": secs,
                      "frames_per_second": len(per) / secs,
                      "cpu_ms_per_frame": 1e3 * cpu / max(len(per), 1),
                      "read_decode": {"mean_ms": 1e3 * sum(per) / max(len(per), 1),
                                      "p50_ms": 1e3 * per[len(per) // 2] if per else 0}}))


if __name__ == "__main__":
    main()
