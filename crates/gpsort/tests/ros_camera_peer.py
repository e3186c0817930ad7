#!/usr/bin/python3
"""The camera of `a_table_seen_over_ros1_is_sorted_by_a_person` (sort_live.rs), with Debian's
rospy: publish the newest frame of a folder (uncompressed binary PCDs, named in the order they
were taken) as sensor_msgs/PointCloud2 on a topic at 5 Hz, as a depth camera's driver would,
until a file named `stop` appears. argv: folder, topic.
"""
import os
import sys
import time

import rospy
from sensor_msgs.msg import PointCloud2

from ros1_pcd import read_pcd

folder, topic = sys.argv[1:3]


rospy.init_node("gpsort_camera_peer", anonymous=True, disable_signals=True)
pub = rospy.Publisher(topic, PointCloud2, queue_size=1)
shown, msg, sent = None, None, 0
deadline = time.time() + 900
while not os.path.exists(os.path.join(folder, "stop")) and time.time() < deadline:
    frames = sorted(f for f in os.listdir(folder) if f.endswith(".pcd"))
    if frames and frames[-1] != shown:
        shown = frames[-1]
        msg = read_pcd(os.path.join(folder, shown))
        msg.header.frame_id = "camera_depth_optical_frame"
    if msg is not None:
        msg.header.stamp = rospy.Time.now()
        pub.publish(msg)
        sent += 1
    time.sleep(0.2)
print(f"published {sent} frames, the last {shown}")
rospy.signal_shutdown("done")
