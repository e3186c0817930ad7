#!/usr/bin/python3
"""The ROS 1 side of `serve_ros1_with_a_real_model_agrees_with_classify` (ros_bags_cli.rs), with
Debian's rospy: publish a real scene read from an uncompressed binary PCD (its data block is a
PointCloud2 data block) twice, with a garbage cloud and a table-less one in between, and report what gpsort publishes
as JSON: per labelled cloud its size and the number of points per `label` value, per
MarkerArray its markers. argv: pcd, input topic, labelled topic, marker topic.
"""
import json
import struct
import sys
import time

import rospy
from sensor_msgs.msg import PointCloud2, PointField

from ros1_pcd import read_pcd
from visualization_msgs.msg import MarkerArray

pcd_path, topic_in, topic_cloud, topic_markers = sys.argv[1:5]


clouds, markers = [], []


def on_cloud(m):
    off = next(f.offset for f in m.fields if f.name == "label")
    counts = {}
    data = m.data
    for i in range(m.width * m.height):
        (lab,) = struct.unpack_from("<I", data, i * m.point_step + off)
        counts[lab] = counts.get(lab, 0) + 1
    clouds.append({"width": m.width, "height": m.height, "frame_id": m.header.frame_id,
                   "fields": [f.name for f in m.fields],
                   "label_counts": {str(k): v for k, v in counts.items()}})


def on_markers(m):
    markers.append([{"ns": k.ns, "type": k.type, "action": k.action, "text": k.text,
                     "frame_id": k.header.frame_id,
                     "position": [k.pose.position.x, k.pose.position.y, k.pose.position.z]}
                    for k in m.markers])


rospy.init_node("gpsort_serve_peer", anonymous=True, disable_signals=True)
subs = [rospy.Subscriber(topic_cloud, PointCloud2, on_cloud, queue_size=10, buff_size=1 << 26),
        rospy.Subscriber(topic_markers, MarkerArray, on_markers, queue_size=10)]
pub = rospy.Publisher(topic_in, PointCloud2, queue_size=10)
deadline = time.time() + 60
while time.time() < deadline and (pub.get_num_connections() == 0
                                  or any(s.get_num_connections() == 0 for s in subs)):
    time.sleep(0.1)
time.sleep(0.3)

scene = read_pcd(pcd_path)
scene.header.frame_id = "camera_rgb_optical_frame"
garbage = PointCloud2(height=1, width=3, fields=[PointField("q", 0, PointField.FLOAT32, 1)],
                      point_step=4, row_step=12, data=b"\xff" * 12, is_dense=True)
# Well-formed, but no table to find in four points: the model's segmentation fails on it.
tiny = PointCloud2(height=1, width=4, fields=[
    PointField("x", 0, PointField.FLOAT32, 1), PointField("y", 4, PointField.FLOAT32, 1),
    PointField("z", 8, PointField.FLOAT32, 1)], point_step=12, row_step=48,
    data=struct.pack("<12f", 0, 0, 1, 0.1, 0, 1, 0, 0.1, 1, 0.1, 0.1, 1), is_dense=True)
# The second scene starts from the first one's table plane; the last one, after the failure, searches.
for msg in [scene, scene, garbage, tiny, scene]:
    msg.header.stamp = rospy.Time.now()
    pub.publish(msg)
    time.sleep(1.5)

deadline = time.time() + 60
while time.time() < deadline and (len(clouds) < 3 or len(markers) < 3):
    time.sleep(0.1)
print(json.dumps({"clouds": clouds, "markers": markers}))
rospy.signal_shutdown("done")
