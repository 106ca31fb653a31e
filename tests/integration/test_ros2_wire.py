"""swarm.ros2: rmw_zenoh's keys, tokens, gids, attachments and CDR payloads, byte for byte, for Humble and Jazzy.

What each expectation comes from, so that none is our own output read back:
- literals from rmw_zenoh's docs/design.md (ros2-gbp/rmw_zenoh-release, upstream/0.2.10): String's data keys and
  the listener/talker liveliness tokens;
- RIHS01 hashes of Twist and Odometry as ROS 2 Jazzy itself prints them (``ros2 topic info -v``; the same
  strings are in Jazzy's installed type-description JSON, share/<pkg>/msg/<Type>.json) and as zenoh-ros2-sdk's
  own RIHS01 implementation computes them from the .msg text below;
- gids computed by compiling rmw_zenoh's simplified_xxhash3.cpp (upstream/0.2.10) with g++ and hashing the tokens
  the way liveliness_utils.cpp does (low64 then high64, little-endian);
- zenoh-ros2-sdk (an independent implementation of rmw_zenoh's layout): its key builders, QoS encoder and
  attachment codec; Zenoh's own serializer (zenoh.ext.z_serialize, the format rmw_zenoh's attachment uses);
- rosbags' serialize_cdr on message objects this file builds field by field, and for the fixed-layout messages a
  hand-written CDR packer that knows nothing of rosbags.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

rosbags_typesys = pytest.importorskip("rosbags.typesys")
pytest.importorskip("xxhash")
sdk_attachment = pytest.importorskip("zenoh_ros2_sdk.attachment")
sdk_entity = pytest.importorskip("zenoh_ros2_sdk.entity")
sdk_keyexpr = pytest.importorskip("zenoh_ros2_sdk.keyexpr")
sdk_qos = pytest.importorskip("zenoh_ros2_sdk.qos")
sdk_utils = pytest.importorskip("zenoh_ros2_sdk.utils")
zenoh_ext = pytest.importorskip("zenoh.ext")

from swarm import ros2  # noqa: E402
from swarm.ros2 import payloads, wire  # noqa: E402

DISTROS = ("humble", "jazzy")
STORES = {"humble": rosbags_typesys.Stores.ROS2_HUMBLE, "jazzy": rosbags_typesys.Stores.ROS2_JAZZY}

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"  # docs/design.md
TWIST_HASH = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"  # ros2 topic info -v
ODOMETRY_HASH = "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"  # ros2 topic info -v

# docs/design.md, "Graph Cache" (identical at upstream/0.2.10 and upstream/0.1.9; Humble's copy keeps the RIHS01
# hash of the Jazzy branch although 0.1.x puts TypeHashNotSupported there)
LISTENER_NODE = "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
LISTENER_SUB = (
    "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
    f"{STRING_HASH}/::,10:,:,:,,"
)
TALKER_PUB = (
    "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/"
    f"{STRING_HASH}/::,7:,:,:,,"
)
# simplified_XXH3_128bits of each token (rmw_zenoh's own C++ compiled here), as the 16 gid bytes
GIDS = {
    LISTENER_NODE: "5bd72f4daf53c0bb00c7394e7fc19547",
    LISTENER_SUB: "f15f21d2fafc22891bb0db868309bfcb",
    TALKER_PUB: "eb85fa883b7846dc448a4501890ad062",
}
ZID = "aac3178e146ba6f1fc6e6a4085e77f21"

# the .msg definitions (comments dropped) of ros2/common_interfaces and rcl_interfaces, for zenoh-ros2-sdk's
# independent RIHS01 computation
MSG_TEXT = {
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/msg/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/msg/PoseWithCovariance": "Pose pose\nfloat64[36] covariance\n",
    "geometry_msgs/msg/Twist": "Vector3 linear\nVector3 angular\n",
    "geometry_msgs/msg/TwistWithCovariance": "Twist twist\nfloat64[36] covariance\n",
    "nav_msgs/msg/Odometry": (
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist\n"
    ),
}


def store(distro):
    return rosbags_typesys.get_typestore(STORES[distro])


# -- type hashes, type names, data keys --------------------------------------------------------------------------


def test_type_hashes_are_the_ones_ros2_prints_on_jazzy():
    assert ros2.type_hash("geometry_msgs/msg/Twist", "jazzy") == TWIST_HASH
    assert ros2.type_hash("nav_msgs/msg/Odometry", "jazzy") == ODOMETRY_HASH
    assert ros2.type_hash("std_msgs/msg/String", "jazzy") == STRING_HASH


@pytest.mark.parametrize("msgtype", ["geometry_msgs/msg/Twist", "nav_msgs/msg/Odometry"])
def test_type_hashes_match_zenoh_ros2_sdk_from_the_msg_text(msgtype):
    deps = {name: text for name, text in MSG_TEXT.items() if name != msgtype}
    expected = sdk_utils.compute_type_hash_from_msg(msgtype, MSG_TEXT[msgtype], deps)
    assert ros2.type_hash(msgtype, "jazzy") == expected == store("jazzy").hash_rihs01(msgtype)


@pytest.mark.parametrize(
    "msgtype",
    [
        "sensor_msgs/msg/LaserScan",
        "geometry_msgs/msg/PoseStamped",
        "visualization_msgs/msg/MarkerArray",
        "tf2_msgs/msg/TFMessage",
        "rosgraph_msgs/msg/Clock",
        "geometry_msgs/msg/TwistStamped",
    ],
)
def test_type_hashes_per_distro(msgtype):
    assert ros2.type_hash(msgtype, "humble") == "TypeHashNotSupported"
    assert ros2.type_hash(msgtype, "jazzy") == store("jazzy").hash_rihs01(msgtype)


def test_type_hash_refuses_unknown_types_and_distros():
    with pytest.raises(ValueError, match="not defined"):
        ros2.type_hash("nav_msgs/msg/Odometryy", "jazzy")
    with pytest.raises(ValueError, match="pkg/msg/Name"):
        ros2.type_hash("Odometry", "jazzy")
    with pytest.raises(ValueError, match="distro"):
        ros2.type_hash("nav_msgs/msg/Odometry", "iron")


@pytest.mark.parametrize(
    "msgtype", ["nav_msgs/msg/Odometry", "geometry_msgs/msg/Twist", "visualization_msgs/msg/MarkerArray"]
)
def test_dds_type(msgtype):
    assert ros2.dds_type(msgtype) == sdk_utils.ros2_to_dds_type(msgtype)
    assert ros2.dds_type("nav_msgs/msg/Odometry") == "nav_msgs::msg::dds_::Odometry_"


def test_data_keys_of_the_design_document():
    assert ros2.data_key(0, "/chatter", "std_msgs/msg/String", "jazzy") == (
        f"0/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
    )
    assert ros2.data_key(0, "/robot1/chatter", "std_msgs/msg/String", "jazzy") == (
        f"0/robot1/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
    )
    assert ros2.data_key(0, "/robot1/chatter", "std_msgs/msg/String", "humble") == (
        "0/robot1/chatter/std_msgs::msg::dds_::String_/TypeHashNotSupported"
    )


@pytest.mark.parametrize("distro", DISTROS)
@pytest.mark.parametrize("topic", ["/cmd_vel", "cmd_vel", "/robot_3/odom", "/a/b/scan"])
@pytest.mark.parametrize("domain", [0, 42])
def test_data_keys_match_zenoh_ros2_sdk(distro, topic, domain):
    msgtype = "nav_msgs/msg/Odometry"
    expected = sdk_keyexpr.topic_keyexpr(
        domain, topic, sdk_utils.ros2_to_dds_type(msgtype), ros2.type_hash(msgtype, distro)
    )
    assert ros2.data_key(domain, topic, msgtype, distro) == expected


@pytest.mark.parametrize("topic", ["", "/", "//cmd_vel", "/cmd_vel/", "/cmd*", "/9lives", "/a__b", "/a b", 3])
def test_data_key_refuses_bad_topics(topic):
    with pytest.raises(ValueError, match="topic"):
        ros2.data_key(0, topic, "geometry_msgs/msg/Twist", "jazzy")


def test_data_key_refuses_bad_domains():
    for domain in (-1, True, 1.0, "0"):
        with pytest.raises(ValueError, match="domain"):
            ros2.data_key(domain, "/x", "geometry_msgs/msg/Twist", "jazzy")


# -- QoS, liveliness tokens, gids --------------------------------------------------------------------------------


def test_qos_strings():
    assert ros2.qos_keyexpr(10) == "::,10:,:,:,,"
    assert ros2.qos_keyexpr(7) == "::,7:,:,:,,"
    assert ros2.qos_keyexpr(42) == ros2.qos_keyexpr(0) == "::,:,:,:,,"  # rmw_zenoh's default depth is left out
    assert ros2.qos_keyexpr(5, reliable=False) == "2::,5:,:,:,,"
    assert ros2.qos_keyexpr(1, transient_local=True) == ":1:,1:,:,:,,"
    with pytest.raises(ValueError, match="depth"):
        ros2.qos_keyexpr(-1)


@pytest.mark.parametrize("depth", [1, 5, 10, 100])
@pytest.mark.parametrize("reliable", [True, False])
@pytest.mark.parametrize("transient_local", [True, False])
def test_qos_strings_match_zenoh_ros2_sdk(depth, reliable, transient_local):
    # (the SDK's defaults differ from rmw_zenoh's at depth 42, which rmw_zenoh leaves out and the SDK writes)
    profile = sdk_qos.QosProfile(
        reliability=sdk_qos.QosReliability.RELIABLE if reliable else sdk_qos.QosReliability.BEST_EFFORT,
        durability=sdk_qos.QosDurability.TRANSIENT_LOCAL if transient_local else sdk_qos.QosDurability.VOLATILE,
        history_depth=depth,
    )
    assert ros2.qos_keyexpr(depth, reliable=reliable, transient_local=transient_local) == profile.encode()


def test_tokens_of_the_design_document():
    assert ros2.node_token(0, ZID, 0, "/", "listener") == LISTENER_NODE
    string = "std_msgs/msg/String"
    sub = ros2.endpoint_token("MS", 0, ZID, 0, 10, "/", "listener", "/chatter", string, "jazzy", ros2.qos_keyexpr(10))
    assert sub == LISTENER_SUB
    talker = "8b20917502ee955ac4476e0266340d5c"
    pub = ros2.endpoint_token("MP", 0, talker, 0, 10, "", "talker", "chatter", string, "jazzy", ros2.qos_keyexpr(7))
    assert pub == TALKER_PUB
    humble = ros2.endpoint_token("MS", 0, ZID, 0, 10, "/", "listener", "/chatter", string, "humble", "::,10:,:,:,,")
    assert humble == LISTENER_SUB.replace(STRING_HASH, "TypeHashNotSupported")


@pytest.mark.parametrize("distro", DISTROS)
@pytest.mark.parametrize("namespace", ["/", "/robot1", "/fleet/r_2"])
@pytest.mark.parametrize("kind", ["MP", "MS"])
def test_tokens_match_zenoh_ros2_sdk(distro, namespace, kind):
    zid, msgtype, topic = "1f2e3d4c5b6a79880123456789abcdef", "geometry_msgs/msg/Twist", "/robot1/cmd_vel"
    node = sdk_entity.NodeEntity(domain_id=3, session_id=zid, node_id=4, node_name="swarm_bridge", namespace=namespace)
    qos = sdk_qos.QosProfile(history_depth=5).encode()
    kinds = {"MP": sdk_entity.EntityKind.PUBLISHER, "MS": sdk_entity.EntityKind.SUBSCRIPTION}
    endpoint = sdk_entity.EndpointEntity(
        node=node,
        entity_id=9,
        kind=kinds[kind],
        name=topic,
        dds_type_name=sdk_utils.ros2_to_dds_type(msgtype),
        type_hash=ros2.type_hash(msgtype, distro),
        qos=qos,
    )
    assert ros2.node_token(3, zid, 4, namespace, "swarm_bridge") == sdk_keyexpr.node_liveliness_keyexpr(node)
    ours = ros2.endpoint_token(
        kind, 3, zid, 4, 9, namespace, "swarm_bridge", topic, msgtype, distro, ros2.qos_keyexpr(5)
    )
    assert ours == sdk_keyexpr.endpoint_liveliness_keyexpr(endpoint)


def test_enclave_is_mangled_like_the_namespace():
    assert ros2.node_token(0, ZID, 1, "/r1", "n", enclave="/secure/r1") == f"@ros2_lv/0/{ZID}/1/1/NN/%secure%r1/%r1/n"


@pytest.mark.parametrize(
    ("field", "call"),
    [
        ("kind", lambda: ros2.endpoint_token("SS", 0, ZID, 0, 1, "/", "n", "/t", ros2.TWIST, "jazzy", "::,:,:,:,,")),
        ("qos", lambda: ros2.endpoint_token("MP", 0, ZID, 0, 1, "/", "n", "/t", ros2.TWIST, "jazzy", "10")),
        ("zid", lambda: ros2.node_token(0, "ABC", 0, "/", "n")),
        ("zid", lambda: ros2.node_token(0, "a/b", 0, "/", "n")),
        ("namespace", lambda: ros2.node_token(0, ZID, 0, "robot1", "n")),
        ("namespace", lambda: ros2.node_token(0, ZID, 0, "/robot1/", "n")),
        ("node name", lambda: ros2.node_token(0, ZID, 0, "/", "a/b")),
        ("node name", lambda: ros2.node_token(0, ZID, 0, "/", "")),
        ("node_id", lambda: ros2.node_token(0, ZID, -1, "/", "n")),
    ],
)
def test_tokens_refuse_bad_fields(field, call):
    with pytest.raises(ValueError, match=field):
        call()


def test_gids_are_rmw_zenohs_xxh3_of_the_token():
    for token, gid in GIDS.items():
        assert ros2.entity_gid(token).hex() == gid
    with pytest.raises(ValueError, match="liveliness token"):
        ros2.entity_gid("0/chatter/std_msgs::msg::dds_::String_/TypeHashNotSupported")


# -- attachments -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("sequence", "timestamp"), [(1, 1_765_000_000_123_456_789), (2**63 - 1, 0), (0, -5)])
def test_attachment_is_zenohs_serialization(sequence, timestamp):
    gid = bytes.fromhex(GIDS[TALKER_PUB])
    ours = ros2.attachment(sequence, timestamp, gid)
    expected = zenoh_ext.z_serialize((zenoh_ext.Int64(sequence), zenoh_ext.Int64(timestamp), gid)).to_bytes()
    assert ours == expected
    assert len(ours) == ros2.ATTACHMENT_SIZE == 33
    assert ours[16] == 0x10
    assert ros2.parse_attachment(ours) == (sequence, timestamp, gid)
    assert ros2.parse_attachment(bytearray(ours)) == (sequence, timestamp, gid)


def test_attachment_matches_zenoh_ros2_sdk():
    gid = bytes(range(16))
    ours = ros2.attachment(7, 1_765_000_000_000_000_001, gid)
    assert ours == sdk_attachment.Attachment(sequence_id=7, timestamp_ns=1_765_000_000_000_000_001, gid=gid).to_bytes()
    theirs = sdk_attachment.Attachment.from_bytes(ours)
    assert (theirs.sequence_id, theirs.timestamp_ns, theirs.gid) == ros2.parse_attachment(ours)


def test_legacy_attachment_is_read():
    gid = bytes(range(100, 116))
    legacy = zenoh_ext.z_serialize(
        ("sequence_number", zenoh_ext.Int64(12), "source_timestamp", zenoh_ext.Int64(99), "source_gid", gid)
    ).to_bytes()
    assert len(legacy) == 77
    assert ros2.parse_attachment(legacy) == (12, 99, gid)
    bad_name = legacy.replace(b"source_timestamp", b"source_timestanp")
    with pytest.raises(ValueError, match="source_timestamp"):
        ros2.parse_attachment(bad_name)
    with pytest.raises(ValueError, match="gid length"):
        ros2.parse_attachment(legacy[:60] + b"\x0f" + legacy[61:])


def test_malformed_attachments_are_refused():
    good = ros2.attachment(1, 2, bytes(16))
    for data, message in [
        (good[:-1], "32 bytes"),
        (good + b"\0", "34 bytes"),
        (b"", "0 bytes"),
        (good[:16] + b"\x0f" + good[17:], "gid length byte is 15"),
        ("text", "must be bytes"),
        (None, "must be bytes"),
    ]:
        with pytest.raises(ValueError, match=message):
            ros2.parse_attachment(data)
    for args, name in [((1, 2, bytes(15)), "gid"), ((2**63, 0, bytes(16)), "sequence"), ((1, 0.5, bytes(16)), "time")]:
        with pytest.raises(ValueError, match=name):
            ros2.attachment(*args)


# -- CDR payloads ------------------------------------------------------------------------------------------------


def build(ts, msgtype, **fields):
    return ts.types[msgtype](**fields)


def time_(ts, sec, nanosec):
    return build(ts, "builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)


def header(ts, sec, nanosec, frame):
    return build(ts, "std_msgs/msg/Header", stamp=time_(ts, sec, nanosec), frame_id=frame)


def vec(ts, msgtype, x, y, z):
    return build(ts, msgtype, x=x, y=y, z=z)


def quat(ts, yaw):
    return build(ts, "geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def pose(ts, x, y, yaw, z=0.0):
    return build(
        ts, "geometry_msgs/msg/Pose", position=vec(ts, "geometry_msgs/msg/Point", x, y, z), orientation=quat(ts, yaw)
    )


def twist_msg(ts, vx, vy, wz):
    v3 = "geometry_msgs/msg/Vector3"
    return build(ts, "geometry_msgs/msg/Twist", linear=vec(ts, v3, vx, vy, 0.0), angular=vec(ts, v3, 0.0, 0.0, wz))


def cdr(ts, message, msgtype):
    return bytes(ts.serialize_cdr(message, msgtype, little_endian=True))


class Packer:
    """A minimal CDR (XCDR1, little-endian) writer, independent of rosbags: primitives aligned to their size
    from the start of the data (after the 4-byte encapsulation header), strings as uint32 length with the NUL."""

    def __init__(self):
        self.data = bytearray()

    def put(self, fmt, *values):
        size = struct.calcsize("<" + fmt.lstrip("0123456789")[0])  # the first field's alignment
        self.data += b"\0" * (-len(self.data) % size)
        self.data += struct.pack("<" + fmt, *values)
        return self

    def string(self, text):
        raw = text.encode() + b"\0"
        self.put("I", len(raw))
        self.data += raw
        return self

    def bytes(self):
        return b"\x00\x01\x00\x00" + bytes(self.data)


@pytest.mark.parametrize("distro", DISTROS)
def test_odometry(distro):
    ts = store(distro)
    args = (1_765_000_000_250_000_000, "odom", "robot_3/base_link", 1.5, -2.25, 0.75, 0.4, -0.1, 0.3)
    ours = ros2.odometry(*args, distro=distro)
    expected = build(
        ts,
        "nav_msgs/msg/Odometry",
        header=header(ts, 1_765_000_000, 250_000_000, "odom"),
        child_frame_id="robot_3/base_link",
        pose=build(
            ts, "geometry_msgs/msg/PoseWithCovariance", pose=pose(ts, 1.5, -2.25, 0.75), covariance=np.zeros(36)
        ),
        twist=build(
            ts, "geometry_msgs/msg/TwistWithCovariance", twist=twist_msg(ts, 0.4, -0.1, 0.3), covariance=np.zeros(36)
        ),
    )
    assert ours == cdr(ts, expected, "nav_msgs/msg/Odometry")
    packed = Packer().put("iI", 1_765_000_000, 250_000_000).string("odom").string("robot_3/base_link")
    packed.put("7d", 1.5, -2.25, 0.0, 0.0, 0.0, math.sin(0.375), math.cos(0.375)).put("36d", *[0.0] * 36)
    packed.put("6d", 0.4, -0.1, 0.0, 0.0, 0.0, 0.3).put("36d", *[0.0] * 36)
    assert ours == packed.bytes()
    assert ours[:4] == b"\x00\x01\x00\x00"


def test_world_to_body():
    vx, vy = ros2.world_to_body(0.0, 1.0, math.pi / 2)  # heading +y, moving +y: straight ahead
    assert vx == pytest.approx(1.0) and vy == pytest.approx(0.0, abs=1e-12)
    vx, vy = ros2.world_to_body(1.0, 0.0, math.pi / 2)  # heading +y, moving +x: to its right
    assert vx == pytest.approx(0.0, abs=1e-12) and vy == pytest.approx(-1.0)


@pytest.mark.parametrize("distro", DISTROS)
def test_laser_scan(distro):
    ts = store(distro)
    ranges = np.array([1.0, np.inf, 2.5, np.inf, 0.25], dtype=np.float32)
    ours = ros2.laser_scan(7_000_000_001, "robot_3/laser", -0.5, 0.25, 0.05, 8.0, ranges, distro=distro)
    expected = build(
        ts,
        "sensor_msgs/msg/LaserScan",
        header=header(ts, 7, 1, "robot_3/laser"),
        angle_min=-0.5,
        angle_max=0.5,
        angle_increment=0.25,
        time_increment=0.0,
        scan_time=0.0,
        range_min=0.05,
        range_max=8.0,
        ranges=ranges,
        intensities=np.zeros(0, dtype=np.float32),
    )
    assert ours == cdr(ts, expected, "sensor_msgs/msg/LaserScan")
    packed = Packer().put("iI", 7, 1).string("robot_3/laser").put("7f", -0.5, 0.5, 0.25, 0.0, 0.0, 0.05, 8.0)
    packed.put("I", 5).put("5f", *ranges).put("I", 0)
    assert ours == packed.bytes()
    assert ros2.laser_scan(0, "l", 0.0, 0.1, 0.0, 1.0, [0.5, math.inf], distro=distro) == ros2.laser_scan(
        0, "l", 0.0, 0.1, 0.0, 1.0, np.array([0.5, np.inf], dtype=np.float32), distro=distro
    )


@pytest.mark.parametrize("distro", DISTROS)
def test_pose_stamped(distro):
    ts = store(distro)
    ours = ros2.pose_stamped(3, "map", 4.0, 5.0, -1.0, distro=distro)
    expected = build(ts, "geometry_msgs/msg/PoseStamped", header=header(ts, 0, 3, "map"), pose=pose(ts, 4.0, 5.0, -1.0))
    assert ours == cdr(ts, expected, "geometry_msgs/msg/PoseStamped")


def marker(ts, **fields):
    """A Marker with every field given, the unused ones at rclcpp's defaults."""
    values = dict(
        ns="",
        id=0,
        type=0,
        action=0,
        pose=pose(ts, 0.0, 0.0, 0.0),
        scale=vec(ts, "geometry_msgs/msg/Vector3", 0.0, 0.0, 0.0),
        color=build(ts, "std_msgs/msg/ColorRGBA", r=0.0, g=0.0, b=0.0, a=0.0),
        lifetime=build(ts, "builtin_interfaces/msg/Duration", sec=0, nanosec=0),
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=build(
            ts, "sensor_msgs/msg/CompressedImage", header=header(ts, 0, 0, ""), format="", data=np.zeros(0, np.uint8)
        ),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=build(ts, "visualization_msgs/msg/MeshFile", filename="", data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False,
    )
    values.update(fields)
    return build(ts, "visualization_msgs/msg/Marker", **values)


@pytest.mark.parametrize("distro", DISTROS)
def test_marker_array(distro):
    ts = store(distro)
    discs = [(3, 1.0, 2.0, 0.5), (4, -1.0, 0.0, 0.25)]
    lines = [(1, [(0.0, 0.0), (4.0, 0.0)]), (2, [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 0.0)])]
    ours = ros2.marker_array(1_000_000_000, "map", discs, lines, distro=distro)
    h = header(ts, 1, 0, "map")
    disc_color = build(ts, "std_msgs/msg/ColorRGBA", r=0.85, g=0.33, b=0.2, a=1.0)
    line_color = build(ts, "std_msgs/msg/ColorRGBA", r=0.2, g=0.2, b=0.2, a=1.0)
    v3 = "geometry_msgs/msg/Vector3"
    expected = [marker(ts, header=h, action=3)]  # DELETEALL
    for marker_id, x, y, r in discs:
        expected.append(
            marker(
                ts,
                header=h,
                ns="discs",
                id=marker_id,
                type=3,  # CYLINDER
                pose=pose(ts, x, y, 0.0, z=0.1),
                scale=vec(ts, v3, 2 * r, 2 * r, 0.2),
                color=disc_color,
            )
        )
    for marker_id, points in lines:
        expected.append(
            marker(
                ts,
                header=h,
                ns="lines",
                id=marker_id,
                type=4,  # LINE_STRIP
                scale=vec(ts, v3, 0.05, 0.0, 0.0),
                color=line_color,
                points=[vec(ts, "geometry_msgs/msg/Point", px, py, 0.0) for px, py in points],
            )
        )
    message = build(ts, "visualization_msgs/msg/MarkerArray", markers=expected)
    assert ours == cdr(ts, message, "visualization_msgs/msg/MarkerArray")
    decoded = ts.deserialize_cdr(ours, "visualization_msgs/msg/MarkerArray").markers
    assert [(m.ns, m.id, m.type, m.action) for m in decoded] == [
        ("", 0, 0, 3),
        ("discs", 3, 3, 0),
        ("discs", 4, 3, 0),
        ("lines", 1, 4, 0),
        ("lines", 2, 4, 0),
    ]
    assert ros2.marker_array(0, "map", [], [], distro=distro) == cdr(
        ts,
        build(ts, "visualization_msgs/msg/MarkerArray", markers=[marker(ts, header=header(ts, 0, 0, "map"), action=3)]),
        "visualization_msgs/msg/MarkerArray",
    )


def test_marker_array_refuses_bad_shapes():
    for discs, lines, message in [
        ([(1, 0, 0, 1), (1, 2, 2, 1)], [], "appears twice"),
        ([(1, 0, 0, 0)], [], "radius"),
        ([(1, math.nan, 0, 1)], [], "x must be"),
        ([], [(1, [(0, 0)])], "at least 2 points"),
        ([(2**31, 0, 0, 1)], [], "int32"),
    ]:
        with pytest.raises(ValueError, match=message):
            ros2.marker_array(0, "map", discs, lines, distro="jazzy")
    with pytest.raises(ValueError, match="disc_color"):
        ros2.marker_array(0, "map", [], [], distro="jazzy", disc_color=(1, 0, 0))


@pytest.mark.parametrize("distro", DISTROS)
def test_tf_message(distro):
    ts = store(distro)
    ours = ros2.tf_message(2_500_000_000, "odom", "base_link", 1.0, 2.0, 0.5, distro=distro)
    transform = build(
        ts,
        "geometry_msgs/msg/Transform",
        translation=vec(ts, "geometry_msgs/msg/Vector3", 1.0, 2.0, 0.0),
        rotation=quat(ts, 0.5),
    )
    stamped = build(
        ts,
        "geometry_msgs/msg/TransformStamped",
        header=header(ts, 2, 500_000_000, "odom"),
        child_frame_id="base_link",
        transform=transform,
    )
    assert ours == cdr(ts, build(ts, "tf2_msgs/msg/TFMessage", transforms=[stamped]), "tf2_msgs/msg/TFMessage")
    packed = Packer().put("I", 1).put("iI", 2, 500_000_000).string("odom").string("base_link")
    packed.put("7d", 1.0, 2.0, 0.0, 0.0, 0.0, math.sin(0.25), math.cos(0.25))
    assert ours == packed.bytes()


@pytest.mark.parametrize("distro", DISTROS)
def test_clock(distro):
    ts = store(distro)
    ours = ros2.clock(12_000_000_345, distro=distro)
    assert ours == cdr(ts, build(ts, "rosgraph_msgs/msg/Clock", clock=time_(ts, 12, 345)), "rosgraph_msgs/msg/Clock")
    assert ours == Packer().put("iI", 12, 345).bytes()


@pytest.mark.parametrize("distro", DISTROS)
def test_twist_both_ways(distro):
    ts = store(distro)
    plain = cdr(ts, twist_msg(ts, 0.5, -0.25, 1.5), ros2.TWIST)
    assert plain == Packer().put("6d", 0.5, -0.25, 0.0, 0.0, 0.0, 1.5).bytes()
    assert ros2.twist(0.5, -0.25, 1.5, distro=distro) == plain
    assert ros2.decode_twist(plain, distro, stamped=False) == (0.5, -0.25, 1.5)
    stamped = cdr(
        ts,
        build(ts, ros2.TWIST_STAMPED, header=header(ts, 4, 5, "base_link"), twist=twist_msg(ts, -1.0, 0.0, 0.25)),
        ros2.TWIST_STAMPED,
    )
    assert ros2.twist(-1.0, 0.0, 0.25, distro=distro, stamped=True, stamp_ns=4_000_000_005, frame_id="base_link") == (
        stamped
    )
    assert ros2.decode_twist(stamped, distro, stamped=True) == (-1.0, 0.0, 0.25)
    big_endian = bytes(ts.serialize_cdr(twist_msg(ts, 2.0, 0.0, -1.0), ros2.TWIST, little_endian=False))
    assert big_endian[:2] == b"\x00\x00"
    assert ros2.decode_twist(big_endian, distro, stamped=False) == (2.0, 0.0, -1.0)
    assert ros2.decode_twist(plain + b"\0\0\0", distro, stamped=False) == (0.5, -0.25, 1.5)  # XCDR1 end padding


def test_cmd_vel_types():
    assert ros2.CMD_VEL_TYPES == {"humble": "geometry_msgs/msg/Twist", "jazzy": "geometry_msgs/msg/Twist"}


@pytest.mark.parametrize("distro", DISTROS)
def test_malformed_twists_are_refused(distro):
    plain = ros2.twist(0.5, 0.0, 0.1, distro=distro)
    stamped = ros2.twist(0.5, 0.0, 0.1, distro=distro, stamped=True, frame_id="base_link")
    nan = Packer().put("6d", math.nan, 0.0, 0.0, 0.0, 0.0, 0.0).bytes()
    inf = Packer().put("6d", 0.0, 0.0, 0.0, 0.0, 0.0, math.inf).bytes()
    for data, is_stamped in [
        (b"", False),
        (plain[:4], False),
        (plain[:-1], False),
        (plain + bytes(4), False),
        (b"\x01\x01\x00\x00" + plain[4:], False),
        (stamped, False),
        (plain, True),
        (stamped[:-8], True),
        (nan, False),
        (inf, False),
        ("not bytes", False),
    ]:
        with pytest.raises(ValueError) as caught:
            ros2.decode_twist(data, distro, stamped=is_stamped)
        assert "\n" not in str(caught.value)


def test_constructors_refuse_bad_values():
    for call, message in [
        (lambda: ros2.odometry(0, "odom", "base", math.nan, 0, 0, 0, 0, 0, distro="jazzy"), "x must be"),
        (lambda: ros2.odometry(-1, "odom", "base", 0, 0, 0, 0, 0, 0, distro="jazzy"), "stamp_ns"),
        (lambda: ros2.odometry(0.5, "odom", "base", 0, 0, 0, 0, 0, 0, distro="jazzy"), "stamp_ns"),
        (lambda: ros2.odometry(2**31 * 10**9, "odom", "base", 0, 0, 0, 0, 0, 0, distro="jazzy"), "stamp_ns"),
        (lambda: ros2.odometry(0, "od\0om", "base", 0, 0, 0, 0, 0, 0, distro="jazzy"), "NUL"),
        (lambda: ros2.odometry(0, "odom", "base", 0, 0, 0, 0, 0, 0, distro="rolling"), "distro"),
        (lambda: ros2.laser_scan(0, "l", 0, 0.1, 0, 1, [], distro="jazzy"), "non-empty"),
        (lambda: ros2.laser_scan(0, "l", 0, 0.0, 0, 1, [1.0], distro="jazzy"), "angle_increment"),
        (lambda: ros2.laser_scan(0, "l", 0, 0.1, 2, 1, [1.0], distro="jazzy"), "range_min"),
        (lambda: ros2.pose_stamped(0, "map", 0, 0, math.inf, distro="jazzy"), "yaw"),
        (lambda: ros2.twist(True, 0, 0, distro="jazzy"), "vx"),
    ]:
        with pytest.raises(ValueError, match=message):
            call()


def test_numpy_scalars_are_numbers():
    assert ros2.pose_stamped(np.int64(3), "map", np.float32(1.5), np.float64(2.0), 0, distro="jazzy") == (
        ros2.pose_stamped(3, "map", 1.5, 2.0, 0.0, distro="jazzy")
    )


def test_module_split():
    assert ros2.odometry is payloads.odometry and ros2.data_key is wire.data_key
    assert set(ros2.DISTROS) == set(DISTROS) == set(ros2.RMW_ZENOH_RELEASES)
