#!/usr/bin/env python3
"""Write the test recordings of gpsort-ros with the tools robotics people use.

  python3 bench/ros/make_bags.py --out data/ros                 # the committed test bags
  python3 bench/ros/make_bags.py --scene learn0.pcd --stride 1 \
      --messages 150 --only ros2 --out /tmp/bench                 # a 640x480 stream for the bench
  python3 bench/ros/make_bags.py --scene learn0.pcd learn12.pcd ... --messages 90 \
      --only ros1 --out /tmp/bench     # a stream cycling through several real scenes

The input is a PCD with fields `label x y z rgba` (the mOSD layout), binary or binary_compressed
(compressed files are first expanded with PCL's `pcl_convert_pcd_ascii_binary`). ROS 2 MCAP and
ROS 1 bags are written with `rosbags` (PyPI); the Debian `rosbag` bag is written by
`make_bag_debian.py` under Debian's /usr/bin/python3, which this script calls when
`--debian` is given. Nothing here uses gpsort.
"""
import argparse
import json
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
from rosbags.typesys import Stores, get_typestore

HERE = Path(__file__).resolve().parent
TOPIC = "/camera/depth_registered/points"
FRAME = "camera_rgb_optical_frame"
PERIOD_NS = 66_666_667  # 15 Hz
T0_NS = 1_700_000_000_000_000_000


def read_pcd(path: Path):
    """(width, height, structured array) of a binary PCD; expands binary_compressed with PCL."""
    raw = path.read_bytes()
    end = raw.index(b"\nDATA ") + 1
    data_line_end = raw.index(b"\n", end) + 1
    header = raw[:data_line_end].decode()
    if "DATA binary_compressed" in header:
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "plain.pcd"
            subprocess.run(["pcl_convert_pcd_ascii_binary", str(path), str(out), "1"],
                           check=True, stdout=subprocess.DEVNULL)
            return read_pcd(out)
    if "DATA binary" not in header:
        sys.exit(f"{path}: need a binary PCD")
    h = {}
    for line in header.splitlines():
        k, _, v = line.partition(" ")
        h[k] = v.split()
    kinds = {("F", "4"): "<f4", ("U", "4"): "<u4", ("I", "4"): "<i4"}
    dtype = np.dtype([(n, kinds[(t, s)]) for n, t, s in zip(h["FIELDS"], h["TYPE"], h["SIZE"])])
    w, hgt = int(h["WIDTH"][0]), int(h["HEIGHT"][0])
    arr = np.frombuffer(raw[data_line_end:], dtype=dtype, count=w * hgt)
    return w, hgt, arr


def write_pcd(path: Path, w: int, h: int, arr):
    """The subsampled scene as an uncompressed binary PCD (fields as in the source)."""
    names = arr.dtype.names
    types = ["U" if arr.dtype[n].kind == "u" else "F" for n in names]
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(names)}\nSIZE {' '.join('4' for _ in names)}\n"
        f"TYPE {' '.join(types)}\nCOUNT {' '.join('1' for _ in names)}\n"
        f"WIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {w * h}\nDATA binary\n"
    )
    path.write_bytes(header.encode() + arr.tobytes())


def subsample(w, h, arr, stride):
    grid = arr.reshape(h, w)[::stride, ::stride]
    return grid.shape[1], grid.shape[0], np.ascontiguousarray(grid).reshape(-1)


def cloud_msg(ts, w, h, arr, stamp_ns, layout):
    """A sensor_msgs/msg/PointCloud2 in one of three layouts (see data/ros/README.md)."""
    PF = ts.types["sensor_msgs/msg/PointField"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    PC2 = ts.types["sensor_msgs/msg/PointCloud2"]
    FLOAT32, UINT32 = 7, 6
    if layout == "mosd":  # label x y z rgba, as the mOSD files, organized, little-endian
        fields = [PF(name="label", offset=0, datatype=UINT32, count=1),
                  PF(name="x", offset=4, datatype=FLOAT32, count=1),
                  PF(name="y", offset=8, datatype=FLOAT32, count=1),
                  PF(name="z", offset=12, datatype=FLOAT32, count=1),
                  PF(name="rgba", offset=16, datatype=UINT32, count=1)]
        data, step, row = arr.tobytes(), 20, 20 * w
        height, width, dense, big = h, w, False, False
    elif layout == "shuffled_be":  # valid points only, big-endian, rgb float first, padding
        valid = arr[np.isfinite(arr["z"])]
        n = len(valid)
        rec = np.zeros(n, dtype=np.dtype({
            "names": ["rgb", "z", "y", "x", "label"],
            "formats": [">u4", ">f4", ">f4", ">f4", ">u4"],
            "offsets": [0, 8, 12, 16, 20], "itemsize": 28}))
        rec["rgb"] = valid["rgba"] | 0xFF000000
        for k in ("x", "y", "z", "label"):
            rec[k] = valid[k]
        data = rec.tobytes() + b"\0" * 4  # row padding
        fields = [PF(name="rgb", offset=0, datatype=FLOAT32, count=1),
                  PF(name="z", offset=8, datatype=FLOAT32, count=1),
                  PF(name="y", offset=12, datatype=FLOAT32, count=1),
                  PF(name="x", offset=16, datatype=FLOAT32, count=1),
                  PF(name="label", offset=20, datatype=UINT32, count=1)]
        step, row, height, width, dense, big = 28, 28 * n + 4, 1, n, True, True
    elif layout == "no_xyz":
        fields = [PF(name="a", offset=0, datatype=FLOAT32, count=1),
                  PF(name="b", offset=4, datatype=FLOAT32, count=1)]
        data, step, row, height, width, dense, big = bytes(8 * 4), 8, 32, 1, 4, True, False
    else:
        raise ValueError(layout)
    stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    ros1 = "seq" in Header.__dataclass_fields__
    header = Header(seq=0, stamp=stamp, frame_id=FRAME) if ros1 else Header(stamp=stamp, frame_id=FRAME)
    return PC2(
        header=header,
        height=height, width=width, fields=fields, is_bigendian=big, point_step=step,
        row_step=row, data=np.frombuffer(data, dtype=np.uint8), is_dense=dense)


def note(ts, text):
    return ts.types["std_msgs/msg/String"](data=text)


HOLD = 1  # messages per scene when several are cycled through (--hold)


def pick(arr, i):
    """Message i's scene: one array, or a list of arrays cycled through, HOLD messages each."""
    return arr[(i // HOLD) % len(arr)] if isinstance(arr, list) else arr


def write_ros2(path: Path, ts, w, h, arr, messages, layout, extras):
    """A ROS 2 bag with the MCAP storage plugin; the .mcap file is moved to `path`."""
    with tempfile.TemporaryDirectory() as d:
        bagdir = Path(d) / "bag"
        with Writer2(bagdir, version=9, storage_plugin=StoragePlugin.MCAP) as wr:
            c = wr.add_connection(TOPIC if layout == "mosd" else "/points",
                                  "sensor_msgs/msg/PointCloud2", typestore=ts)
            if extras:
                notes = wr.add_connection("/notes", "std_msgs/msg/String", typestore=ts)
                bad = wr.add_connection("/no_xyz", "sensor_msgs/msg/PointCloud2", typestore=ts)
                wr.write(notes, T0_NS, ts.serialize_cdr(note(ts, "recorded by rosbags"), "std_msgs/msg/String"))
                wr.write(bad, T0_NS, ts.serialize_cdr(cloud_msg(ts, w, h, pick(arr, 0), T0_NS, "no_xyz"), "sensor_msgs/msg/PointCloud2"))
            for i in range(messages):
                t = T0_NS + i * PERIOD_NS
                wr.write(c, t, ts.serialize_cdr(cloud_msg(ts, w, h, pick(arr, i), t, layout), "sensor_msgs/msg/PointCloud2"))
        (mcap,) = bagdir.glob("*.mcap")
        shutil.move(str(mcap), path)


def write_ros1(path: Path, ts, w, h, arr, messages, compression):
    path.unlink(missing_ok=True)
    wr = Writer1(path)
    if compression:
        wr.set_compression(compression)
    with wr:
        c = wr.add_connection(TOPIC, "sensor_msgs/msg/PointCloud2", typestore=ts)
        notes = wr.add_connection("/notes", "std_msgs/msg/String", typestore=ts)
        wr.write(notes, T0_NS, ts.serialize_ros1(note(ts, "recorded by rosbags"), "std_msgs/msg/String"))
        for i in range(messages):
            t = T0_NS + i * PERIOD_NS
            wr.write(c, t, ts.serialize_ros1(cloud_msg(ts, w, h, pick(arr, i), t, "mosd"), "sensor_msgs/msg/PointCloud2"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", type=Path, nargs="+", default=[HERE.parent.parent / "data/ros/learn0_160x120.pcd"],
                    help="one scene, or several (of one size) that the messages cycle through (--only modes)")
    ap.add_argument("--hold", type=int, default=1,
                    help="with several scenes: messages per scene before the next (a camera watching a table that changes)")
    ap.add_argument("--stride", type=int, default=1, help="keep every n-th pixel in each direction")
    ap.add_argument("--messages", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--only", choices=["all", "ros2", "ros1"], default="all",
                    help="ros2 / ros1: just one plain bag of --messages clouds (for the bench)")
    ap.add_argument("--save-scene", type=Path, help="also write the (subsampled) scene as PCD")
    ap.add_argument("--debian", action="store_true", help="also write debian_rosbag.bag with python3-rosbag")
    a = ap.parse_args()
    global HOLD
    HOLD = max(a.hold, 1)
    a.out.mkdir(parents=True, exist_ok=True)
    scenes = [subsample(*read_pcd(p), a.stride) for p in a.scene]
    if len({(w, h) for w, h, _ in scenes}) != 1:
        sys.exit("all scenes must have the same size")
    if len(scenes) > 1 and a.only == "all":
        sys.exit("several scenes need --only ros1 or --only ros2")
    w, h, arr = scenes[0]
    if len(scenes) > 1:
        arr = [s[2] for s in scenes]
    if a.save_scene:
        write_pcd(a.save_scene, w, h, arr)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts1 = get_typestore(Stores.ROS1_NOETIC)
    if a.only == "ros1":
        write_ros1(a.out / "ros1_scene.bag", ts1, w, h, arr, a.messages, None)
    else:
        write_ros2(a.out / "ros2_scene.mcap", ts, w, h, arr, a.messages, "mosd", extras=a.only == "all")
    if a.only == "all":
        write_ros2(a.out / "ros2_unorganized_be.mcap", ts, w, h, arr, 1, "shuffled_be", extras=False)
        write_ros1(a.out / "ros1_scene_bz2.bag", ts1, w, h, arr, a.messages, Writer1.CompressionFormat.BZ2)
        write_ros1(a.out / "ros1_scene_lz4.bag", ts1, w, h, arr, 1, Writer1.CompressionFormat.LZ4)
    if a.debian:
        raw = a.out / ".scene.raw"
        raw.write_bytes(arr.tobytes())
        meta = {"width": w, "height": h, "messages": a.messages, "t0_ns": T0_NS,
                "period_ns": PERIOD_NS, "topic": TOPIC, "frame": FRAME}
        subprocess.run(["/usr/bin/python3", str(HERE / "make_bag_debian.py"), str(raw),
                        json.dumps(meta), str(a.out / "debian_rosbag.bag")], check=True)
        raw.unlink()
    print(f"wrote {w}x{h} scene bags to {a.out}")


if __name__ == "__main__":
    main()
