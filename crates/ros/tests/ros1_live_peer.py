#!/usr/bin/python3
"""The ROS 1 side of tests/ros1_live.rs, with Debian's rospy and rosbag.

Publishes the real scene from a ROS 1 bag (recorded by Debian's rosbag) on the input topic,
with two bad clouds in between (no x/y/z fields; data shorter than its layout), listens to what
gpsort publishes and prints it as JSON. argv: bag, input topic, labelled topic, marker topic.
"""
import json
import sys
import time

import rosbag
import rospy
from sensor_msgs.msg import PointCloud2, PointField
from visualization_msgs.msg import MarkerArray

bag_path, topic_in, topic_cloud, topic_markers = sys.argv[1:5]
rospy.init_node("gpsort_test_peer", anonymous=True, disable_signals=True)
clouds, markers = [], []


def on_cloud(m):
    clouds.append({"width": m.width, "height": m.height, "fields": [f.name for f in m.fields],
                   "point_step": m.point_step, "bytes": len(m.data), "frame": m.header.frame_id,
                   "stamp_ns": m.header.stamp.to_nsec()})


def on_markers(m):
    markers.append([{"ns": k.ns, "id": k.id, "type": k.type, "action": k.action, "text": k.text,
                     "scale": [k.scale.x, k.scale.y, k.scale.z],
                     "position": [k.pose.position.x, k.pose.position.y, k.pose.position.z],
                     "frame": k.header.frame_id} for k in m.markers])


subs = [rospy.Subscriber(topic_cloud, PointCloud2, on_cloud),
        rospy.Subscriber(topic_markers, MarkerArray, on_markers)]
pub = rospy.Publisher(topic_in, PointCloud2, queue_size=10)

# Wait until gpsort listens to us and we listen to gpsort, so no frame is published unheard.
deadline = time.time() + 60
while time.time() < deadline and (pub.get_num_connections() == 0
                                  or any(s.get_num_connections() == 0 for s in subs)):
    time.sleep(0.1)
time.sleep(0.3)

scene = [m for _, m, _ in rosbag.Bag(bag_path).read_messages(topics=["/camera/depth_registered/points"])]
no_xyz = PointCloud2(height=1, width=2, fields=[PointField("a", 0, PointField.FLOAT32, 1)],
                     point_step=4, row_step=8, data=bytes(8), is_dense=True)
short = PointCloud2(height=scene[0].height, width=scene[0].width, fields=scene[0].fields,
                    point_step=scene[0].point_step, row_step=scene[0].row_step,
                    data=scene[0].data[:1000], is_dense=False)
for msg in [scene[0], no_xyz, short, scene[1]]:
    pub.publish(msg)
    time.sleep(0.7)

deadline = time.time() + 30
while time.time() < deadline and (len(clouds) < 2 or len(markers) < 2):
    time.sleep(0.1)
print(json.dumps({"clouds": clouds, "markers": markers}))
rospy.signal_shutdown("done")
