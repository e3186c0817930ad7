"""ROS 2 message types for Eclipse Cyclone DDS's Python binding (`pip install cyclonedds`), named
and laid out as ROS 2's IDL generator (rosidl) makes them: module `pkg::msg::dds_`, type `T_`,
topic `rt/<name>`. sensor_msgs/PointCloud2 with std_msgs/Header, builtin_interfaces/Time and
PointField; visualization_msgs/MarkerArray in the Humble-and-later layout (texture, uv
coordinates, mesh file). Used by the ROS 2 peers of the tests and of bench/ros.

A `uint8[]` is `sequence<uint8>` on the wire (a length, then the bytes); the binding would turn
a 6 MB one into a list of six million ints, so `fast_bytes` swaps in its `bytes` machine for
those fields: the same wire format, read and written as one `bytes` object.
"""
import os
import tempfile
from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl._machinery import BytesMachine, StructMachine
from cyclonedds.idl.types import float32, float64, int32, sequence, uint8, uint32


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str
    offset: uint32
    datatype: uint8
    count: uint32


INT8, UINT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 = range(1, 9)


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header
    height: uint32
    width: uint32
    fields: sequence[PointField]
    is_bigendian: bool
    point_step: uint32
    row_step: uint32
    data: sequence[uint8]
    is_dense: bool


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32
    g: float32
    b: float32
    a: float32


@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header
    format: str
    data: sequence[uint8]


@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32
    v: float32


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str
    data: sequence[uint8]


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header
    ns: str
    id: int32
    type: int32
    action: int32
    pose: Pose
    scale: Vector3
    color: ColorRGBA
    lifetime: Duration
    frame_locked: bool
    points: sequence[Point]
    colors: sequence[ColorRGBA]
    texture_resource: str
    texture: CompressedImage
    uv_coordinates: sequence[UVCoordinate]
    text: str
    mesh_resource: str
    mesh_file: MeshFile
    mesh_use_embedded_materials: bool


@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker]


def fast_bytes(cls, field="data"):
    """Read and write `cls.field` (a `sequence<uint8>`) as one `bytes` object."""
    cls.__idl__.populate()
    for machine in (cls.__idl__.v1_machine, cls.__idl__.v2_machine):
        assert isinstance(machine, StructMachine) and field in machine.members_machines
        machine.members_machines[field] = BytesMachine()


fast_bytes(PointCloud2)


def loopback_config(directory=None):
    """Point Cyclone DDS at 127.0.0.1 only, without multicast (discovery by unicast to the
    well-known ports of participant indices 0..9 on 127.0.0.1), with socket buffers large
    enough for a 6 MB sample when the kernel allows (CYCLONEDDS_SOCKET_BUFFER bytes asked for,
    default 4 MB; Linux caps it at net.core.rmem_max / wmem_max, silently). Sets CYCLONEDDS_URI for this process; returns the file."""
    buf = os.environ.get("CYCLONEDDS_SOCKET_BUFFER", str(4 << 20))
    # CYCLONEDDS_MAX_MESSAGE=BYTES: datagrams up to BYTES, fragments just under (Cyclone's
    # defaults are 14720 and 1344 B: a 6 MB cloud is ~4 700 fragments).
    big = os.environ.get("CYCLONEDDS_MAX_MESSAGE")
    sizes = (f"<MaxMessageSize>{big}B</MaxMessageSize><FragmentSize>{int(big) - 256}B</FragmentSize>"
             if big else "")
    xml = f"""<CycloneDDS><Domain id="any">
  <General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
    <AllowMulticast>false</AllowMulticast>{sizes}</General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
  <Internal><SocketReceiveBufferSize max="{buf}B"/><SocketSendBufferSize max="{buf}B"/></Internal>
</Domain></CycloneDDS>"""
    fd, path = tempfile.mkstemp(prefix="cyclonedds_", suffix=".xml", dir=directory)
    with os.fdopen(fd, "w") as f:
        f.write(xml)
    os.environ["CYCLONEDDS_URI"] = "file://" + path
    return path
