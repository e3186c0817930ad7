"""The ROS 2 peer of bench/ros/ros2.sh, with Eclipse Cyclone DDS's Python binding on loopback:
publish real 640x480 scenes as sensor_msgs/PointCloud2 on rt/<topic> at a fixed rate (each
scene held for --hold frames, as a fixed camera sees a table whose objects change), stamped at
publication, and receive gpsort's labelled clouds and markers back. Prints JSON: frames sent,
the send time, labelled clouds and marker arrays received, and the latency from the stamp to
the labelled cloud received (which includes both 6 MB DDS transfers and the peer's own
deserialization).

  python3 bench/ros/ros2_peer.py --domain D --rate HZ --frames N --scene A.pcd [B.pcd ...]
"""
import argparse
import json
import os
import sys
import time

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "../../crates/gpsort/tests"))
import ros2_msgs as m  # noqa: E402

m.loopback_config()

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

TYPES = {("F", "4"): m.FLOAT32, ("U", "4"): m.UINT32, ("I", "4"): m.INT32, ("U", "1"): m.UINT8}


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


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, max(0, int(-(-q * len(v) // 1)) - 1))] if v else 0.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--rate", type=float, default=15)
    ap.add_argument("--frames", type=int, default=90)
    ap.add_argument("--hold", type=int, default=15)
    ap.add_argument("--topic", default="/camera/depth_registered/points")
    ap.add_argument("--labelled", default="/gpsort/labelled")
    ap.add_argument("--markers", default="/gpsort/markers")
    ap.add_argument("--linger", type=float, default=3.0, help="seconds to wait for the last results")
    ap.add_argument("--qos", choices=["reliable", "best-effort"], default="reliable")
    ap.add_argument("--scene", nargs="+", required=True)
    a = ap.parse_args()

    rel = (Policy.Reliability.Reliable(duration(seconds=1)) if a.qos == "reliable"
           else Policy.Reliability.BestEffort)
    reliable = Qos(rel, Policy.History.KeepLast(1), Policy.Durability.Volatile)
    keep = Qos(rel, Policy.History.KeepLast(8), Policy.Durability.Volatile)
    dp = DomainParticipant(a.domain)
    writer = DataWriter(dp, Topic(dp, "rt" + a.topic, m.PointCloud2), qos=reliable)
    clouds = DataReader(dp, Topic(dp, "rt" + a.labelled, m.PointCloud2), qos=keep)
    marks = DataReader(dp, Topic(dp, "rt" + a.markers, m.MarkerArray), qos=keep)
    deadline = time.time() + 60
    while (writer.get_publication_matched_status().current_count == 0
           or clouds.get_subscription_matched_status().current_count == 0
           or marks.get_subscription_matched_status().current_count == 0):
        if time.time() > deadline:
            sys.exit("ros2_peer: gpsort's node did not match within 60 s")
        time.sleep(0.05)
    time.sleep(0.5)
    scenes = [read_pcd(p) for p in a.scene]
    latencies, n_marks = [], 0

    def drain():
        nonlocal n_marks
        now = time.time()
        # InvalidSample: an instance-state notice (e.g. gpsort's writer left), no message.
        for c in clouds.take(N=8):
            if not isinstance(c, InvalidSample):
                latencies.append(1e3 * (now - (c.header.stamp.sec + 1e-9 * c.header.stamp.nanosec)))
        n_marks += sum(not isinstance(a, InvalidSample) for a in marks.take(N=8))

    period = 1.0 / a.rate
    start = time.time()
    for k in range(a.frames):
        due = start + k * period
        while time.time() < due:
            drain()
            time.sleep(0.001)
        t = time.time()
        header = m.Header(m.Time(int(t), int((t % 1) * 1e9)), "camera_rgb_optical_frame")
        writer.write(m.PointCloud2(header=header, **scenes[(k // a.hold) % len(scenes)]))
    send_seconds = time.time() - start
    end = time.time() + a.linger
    while time.time() < end:
        drain()
        time.sleep(0.002)
    print(json.dumps({
        "rate_hz": a.rate, "sent": a.frames, "send_seconds": send_seconds,
        "received_labelled": len(latencies), "received_markers": n_marks,
        "latency_ms": {"p50": pct(latencies, 0.5), "p95": pct(latencies, 0.95),
                       "max": max(latencies, default=0.0)},
    }))


if __name__ == "__main__":
    main()
