"""What the rospy peers of the tests share: an uncompressed binary PCD (the data block of which
is a PointCloud2 data block) read as a sensor_msgs/PointCloud2."""
from sensor_msgs.msg import PointCloud2, PointField

TYPES = {("F", "4"): PointField.FLOAT32, ("U", "4"): PointField.UINT32, ("I", "4"): PointField.INT32,
         ("U", "1"): PointField.UINT8}
MARK = b"\nDATA binary\n"


def read_pcd(path):
    raw = open(path, "rb").read()
    end = raw.index(MARK) + len(MARK)
    h = {}
    for line in raw[:end].decode().splitlines():
        k, _, v = line.partition(" ")
        h[k] = v.split()
    fields, offset = [], 0
    for name, t, size, count in zip(h["FIELDS"], h["TYPE"], h["SIZE"], h["COUNT"]):
        fields.append(PointField(name, offset, TYPES[(t, size)], int(count)))
        offset += int(size) * int(count)
    w, hgt = int(h["WIDTH"][0]), int(h["HEIGHT"][0])
    return PointCloud2(height=hgt, width=w, fields=fields, is_bigendian=False, point_step=offset,
                       row_step=offset * w, data=raw[end:end + offset * w * hgt], is_dense=False)
