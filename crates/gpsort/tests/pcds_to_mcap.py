#!/usr/bin/env python3
"""Record uncompressed binary PCD files as one ROS 2 MCAP with `rosbags` (PyPI), one
sensor_msgs/msg/PointCloud2 per file, in the order given, at 15 Hz, on TOPIC:

    python3 pcds_to_mcap.py OUT.mcap TOPIC A.pcd B.pcd ...

The tests' stand-in for a camera driver recorded with `ros2 bag record`; nothing here uses
gpsort.
"""
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

MARK = b"\nDATA binary\n"
DATATYPE = {("F", "4"): 7, ("U", "4"): 6, ("I", "4"): 5, ("U", "1"): 2}
T0_NS = 1_700_000_000_000_000_000
PERIOD_NS = 66_666_667


def cloud(ts, path, stamp_ns):
    raw = Path(path).read_bytes()
    end = raw.index(MARK) + len(MARK)
    h = {}
    for line in raw[:end].decode().splitlines():
        k, _, v = line.partition(" ")
        h[k] = v.split()
    PF = ts.types["sensor_msgs/msg/PointField"]
    fields, offset = [], 0
    for name, t, size, count in zip(h["FIELDS"], h["TYPE"], h["SIZE"], h["COUNT"]):
        fields.append(PF(name=name, offset=offset, datatype=DATATYPE[(t, size)], count=int(count)))
        offset += int(size) * int(count)
    w, hgt = int(h["WIDTH"][0]), int(h["HEIGHT"][0])
    data = np.frombuffer(raw[end:end + offset * w * hgt], dtype=np.uint8)
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    return ts.types["sensor_msgs/msg/PointCloud2"](
        header=Header(stamp=stamp, frame_id="camera_depth_optical_frame"),
        height=hgt, width=w, fields=fields, is_bigendian=False, point_step=offset,
        row_step=offset * w, data=data, is_dense=False)


def main():
    out, topic, pcds = Path(sys.argv[1]), sys.argv[2], sys.argv[3:]
    ts = get_typestore(Stores.ROS2_HUMBLE)
    with tempfile.TemporaryDirectory() as d:
        bag = Path(d) / "bag"  # rosbags writes a bag directory; the .mcap in it is the recording
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as wr:
            conn = wr.add_connection(topic, "sensor_msgs/msg/PointCloud2", typestore=ts)
            for k, p in enumerate(pcds):
                t = T0_NS + k * PERIOD_NS
                wr.write(conn, t, ts.serialize_cdr(cloud(ts, p, t), "sensor_msgs/msg/PointCloud2"))
        (mcap,) = bag.glob("*.mcap")
        shutil.move(str(mcap), out)


if __name__ == "__main__":
    main()
