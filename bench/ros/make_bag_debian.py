#!/usr/bin/python3
"""Write a ROS 1 bag with Debian's python3-rosbag (the ROS 1 tools themselves).

Called by make_bags.py: argv = raw scene (label x y z rgba records, 20 bytes, little-endian),
JSON metadata, output path. Colour is written PCL-style as a float `rgb` field (alpha 255), so
this bag also covers float-packed colour. Needs only the Debian packages python3-rosbag and
python3-sensor-msgs (no numpy under Debian's Python).
"""
import json
import struct
import sys

import rosbag
import rospy
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import String

raw_path, meta, out = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
raw = open(raw_path, "rb").read()
w, h = meta["width"], meta["height"]
rec = struct.Struct("<IfffI")
# The float `rgb` field is written as its bit pattern: with alpha 255 and red >= 128 those
# bits are a NaN, and a trip through a Python float would quieten it and change red.
out_rec = struct.Struct("<fffII")  # x y z label rgb
data = bytearray()
for label, x, y, z, rgba in rec.iter_unpack(raw):
    data += out_rec.pack(x, y, z, label, (rgba & 0x00FFFFFF) | 0xFF000000)
fields = [PointField("x", 0, PointField.FLOAT32, 1), PointField("y", 4, PointField.FLOAT32, 1),
          PointField("z", 8, PointField.FLOAT32, 1), PointField("label", 12, PointField.UINT32, 1),
          PointField("rgb", 16, PointField.FLOAT32, 1)]
with rosbag.Bag(out, "w") as bag:
    bag.write("/notes", String(data="recorded by Debian rosbag"), rospy.Time(nsecs=meta["t0_ns"]))
    for i in range(meta["messages"]):
        t = rospy.Time(nsecs=meta["t0_ns"] + i * meta["period_ns"])
        msg = PointCloud2()
        msg.header.seq = i
        msg.header.stamp = t
        msg.header.frame_id = meta["frame"]
        msg.height, msg.width, msg.fields = h, w, fields
        msg.is_bigendian, msg.point_step, msg.row_step = False, 20, 20 * w
        msg.data, msg.is_dense = bytes(data), False
        bag.write(meta["topic"], msg, t)
