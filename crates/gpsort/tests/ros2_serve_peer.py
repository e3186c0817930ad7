"""The ROS 2 side of `serve_ros2_with_a_real_model_agrees_with_classify` (ros_bags_cli.rs), with
Eclipse Cyclone DDS's Python binding on loopback: publish a real scene read from an uncompressed
binary PCD (its data block is a PointCloud2 data block) as sensor_msgs/PointCloud2 on
rt/<topic>, a garbage sample, a cloud with no x/y/z, a table-less cloud and the scene again, and
report as JSON what gpsort publishes: per labelled cloud its size and the number of points per
`label` value, per MarkerArray its markers.

A second subscriber process (`--vanish`) matches gpsort's writers and is killed with SIGKILL
after the first result: a reliable peer that vanishes without a goodbye must not stall gpsort.

argv: pcd, input topic, labelled topic, marker topic, domain id. Every wait is bounded.
"""
import json
import os
import signal
import struct
import subprocess
import sys
import time
from dataclasses import dataclass

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ros2_msgs as m  # noqa: E402

m.loopback_config()

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import sequence, uint8  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

TYPES = {("F", "4"): m.FLOAT32, ("U", "4"): m.UINT32, ("I", "4"): m.INT32, ("U", "1"): m.UINT8}
RELIABLE = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10),
               Policy.Durability.Volatile)


def wait(what, cond, seconds):
    deadline = time.time() + seconds
    while not cond():
        if time.time() > deadline:
            sys.exit(f"peer: timed out after {seconds} s waiting for {what}")
        time.sleep(0.05)


def read_pcd(path):
    raw = open(path, "rb").read()
    end = raw.index(b"\nDATA binary\n") + len(b"\nDATA binary\n")
    h = {}
    for line in raw[:end].decode().splitlines():
        k, _, v = line.partition(" ")
        h[k] = v.split()
    fields, offset = [], 0
    for name, t, size, count in zip(h["FIELDS"], h["TYPE"], h["SIZE"], h["COUNT"]):
        fields.append(m.PointField(name, offset, TYPES[(t, size)], int(count)))
        offset += int(size) * int(count)
    w, hgt = int(h["WIDTH"][0]), int(h["HEIGHT"][0])
    return dict(height=hgt, width=w, fields=fields, is_bigendian=False, point_step=offset,
                row_step=offset * w, data=raw[end:end + offset * w * hgt], is_dense=False)


def cloud(frame_id="camera_rgb_optical_frame", **kw):
    t = time.time()
    header = m.Header(m.Time(int(t), int((t % 1) * 1e9)), frame_id)
    return m.PointCloud2(header=header, **kw)


def topics(dp, names):
    cloud_topic = Topic(dp, "rt" + names[0], m.PointCloud2)
    marker_topic = Topic(dp, "rt" + names[1], m.MarkerArray)
    return DataReader(dp, cloud_topic, qos=RELIABLE), DataReader(dp, marker_topic, qos=RELIABLE)


def vanish(domain, names):
    """Subscribe like a viewer, say so, and wait to be killed."""
    dp = DomainParticipant(domain)
    readers = topics(dp, names)
    wait("gpsort's writers (vanishing peer)",
         lambda: all(r.get_subscription_matched_status().current_count > 0 for r in readers), 60)
    print("ready", flush=True)
    time.sleep(120)


@dataclass
class Garbage(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    """Same type name, but the body is just bytes: gpsort must reject it as malformed."""
    junk: sequence[uint8]


def main():
    if sys.argv[1] == "--vanish":
        vanish(int(sys.argv[2]), sys.argv[3:5])
        return
    pcd_path, topic_in, topic_cloud, topic_markers, domain = sys.argv[1:6]
    domain = int(domain)
    dp = DomainParticipant(domain)
    writer = DataWriter(dp, Topic(dp, "rt" + topic_in, m.PointCloud2), qos=RELIABLE)
    # Another participant writes the garbage under the same topic and type name.
    dp2 = DomainParticipant(domain)
    garbage_writer = DataWriter(dp2, Topic(dp2, "rt" + topic_in, Garbage), qos=RELIABLE)
    cloud_reader, marker_reader = topics(dp, (topic_cloud, topic_markers))
    vanisher = subprocess.Popen([sys.executable, __file__, "--vanish", str(domain), topic_cloud,
                                 topic_markers], stdout=subprocess.PIPE, text=True)
    clouds, markers = [], []

    def drain():
        # A take also returns instance-state notices (InvalidSample: no data), e.g. when
        # gpsort's writers go away after its last frame; they carry no message.
        for c in cloud_reader.take(N=10):
            if isinstance(c, InvalidSample):
                continue
            off = next(f.offset for f in c.fields if f.name == "label")
            counts = {}
            for i in range(c.width * c.height):
                (lab,) = struct.unpack_from("<I", c.data, i * c.point_step + off)
                counts[lab] = counts.get(lab, 0) + 1
            clouds.append({"width": c.width, "height": c.height, "frame_id": c.header.frame_id,
                           "fields": [f.name for f in c.fields],
                           "label_counts": {str(k): v for k, v in counts.items()}})
        for a in marker_reader.take(N=10):
            if isinstance(a, InvalidSample):
                continue
            markers.append([{"ns": k.ns, "type": k.type, "action": k.action, "text": k.text,
                             "frame_id": k.header.frame_id,
                             "position": [k.pose.position.x, k.pose.position.y, k.pose.position.z]}
                            for k in a.markers])

    try:
        wait("gpsort's subscription", lambda: writer.get_publication_matched_status().current_count > 0
             and garbage_writer.get_publication_matched_status().current_count > 0, 60)
        wait("gpsort's writers", lambda: cloud_reader.get_subscription_matched_status().current_count > 0
             and marker_reader.get_subscription_matched_status().current_count > 0, 60)
        line = vanisher.stdout.readline()
        if line.strip() != "ready":
            sys.exit(f"peer: the vanishing subscriber did not come up ({line!r})")
        time.sleep(0.3)

        scene = read_pcd(pcd_path)
        no_xyz = dict(height=1, width=3, fields=[m.PointField("q", 0, m.FLOAT32, 1)],
                      is_bigendian=False, point_step=4, row_step=12, data=b"\xff" * 12, is_dense=True)
        # Well-formed, but no table to find in four points: the model's segmentation fails on it.
        tiny = dict(height=1, width=4, fields=[m.PointField(n, 4 * i, m.FLOAT32, 1)
                                               for i, n in enumerate("xyz")],
                    is_bigendian=False, point_step=12, row_step=48,
                    data=struct.pack("<12f", 0, 0, 1, 0.1, 0, 1, 0, 0.1, 1, 0.1, 0.1, 1), is_dense=True)

        def send(msg, results):
            writer.write(msg)
            if results:
                wait(f"result {results}", lambda: (drain(), len(clouds) >= results and len(markers) >= results)[1], 60)
            else:
                time.sleep(1.5)

        # The second scene starts from the first one's table plane; the last one, after the
        # failures, searches.
        send(cloud(**scene), 1)
        vanisher.send_signal(signal.SIGKILL)
        vanisher.wait()
        send(cloud(**scene), 2)
        garbage_writer.write(Garbage(junk=list(b"\x01\x02\x03")))
        time.sleep(1.5)
        send(cloud(**no_xyz), 0)
        send(cloud(**tiny), 0)
        send(cloud(**scene), 3)
        time.sleep(0.5)
        drain()
        print(json.dumps({"clouds": clouds, "markers": markers}))
    finally:
        if vanisher.poll() is None:
            vanisher.kill()
            vanisher.wait()


if __name__ == "__main__":
    main()
