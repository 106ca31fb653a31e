"""ROS 2 message payloads from plain Python values: CDR (little-endian, encapsulation header ``00 01 00 00``), as
rmw_zenoh puts them on the wire (cdr.cpp: Fast-CDR ``DDS_CDR`` in the host's byte order, identical at
upstream/0.1.9 and upstream/0.2.10), serialized by rosbags from the distro's own message definitions
(``Stores.ROS2_HUMBLE`` / ``Stores.ROS2_JAZZY``).

Conventions (REP 103: metres, radians, counter-clockwise, x forward / y left / z up; REP 105 frames):

- ``stamp_ns`` is the message time in integer nanoseconds (``builtin_interfaces/Time``: int32 seconds, uint32
  nanoseconds), not negative. With a simulator that publishes ``/clock`` it is sim time.
- Everything is planar: z = 0, orientation a rotation of ``yaw`` about z, covariances 0 (not estimated).
- cmd_vel: Humble's and Jazzy's nav2 publish ``geometry_msgs/msg/Twist`` by default; Jazzy's nav2 publishes
  ``TwistStamped`` when its nodes' ``enable_stamped_cmd_vel`` parameter is true (nav2_util's TwistPublisher,
  docs.ros.org Jazzy API: "The default is to publish Twist"; Kilted's initialises it to true). Some Jazzy robot
  stacks (e.g. Clearpath's) already expect TwistStamped. ``CMD_VEL_TYPES`` gives the default per distro;
  ``decode_twist`` and ``twist`` take ``stamped=`` for the other one.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from numbers import Real
from typing import Any

import numpy as np

from swarm.ros2.wire import _check_distro, typestore

__all__ = [
    "CMD_VEL_TYPES",
    "DISC_COLOR",
    "LINE_COLOR",
    "TWIST",
    "TWIST_STAMPED",
    "clock",
    "decode_twist",
    "laser_scan",
    "marker_array",
    "odometry",
    "pose_stamped",
    "tf_message",
    "twist",
    "world_to_body",
]

TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
CMD_VEL_TYPES = {"humble": TWIST, "jazzy": TWIST}  # what nav2 publishes on cmd_vel unless configured otherwise

_MAX_STAMP_NS = (2**31 - 1) * 1_000_000_000 + 999_999_999  # Time.sec is an int32
_INT32 = (-(2**31), 2**31 - 1)
_DTYPES = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "uint8": np.uint8,
    "int8": np.int8,
    "uint16": np.uint16,
    "int16": np.int16,
    "uint32": np.uint32,
    "int32": np.int32,
    "uint64": np.uint64,
    "int64": np.int64,
    "float32": np.float32,
    "float64": np.float64,
}
DISC_COLOR = (0.85, 0.33, 0.2, 1.0)  # RGBA in [0, 1]
LINE_COLOR = (0.2, 0.2, 0.2, 1.0)


# -- building rosbags message objects ----------------------------------------------------------------------------


def _default(store: Any, node: tuple[int, Any]) -> Any:
    """The zero value of a field (rosbags' ``fielddefs`` node: BASE, NAME, ARRAY or SEQUENCE): 0, "", False, empty
    sequences, zero-filled fixed arrays, nested messages of those. It ignores .msg default values (Quaternion's
    w = 1): only fields no receiver reads are left to it — every pose and orientation here is set explicitly."""
    kind, detail = node
    if kind == 1:  # BASE: (type name, string bound)
        name = detail[0]
        if name in ("string", "wstring"):
            return ""
        return False if name == "bool" else (0.0 if name.startswith("float") else 0)
    if kind == 2:  # NAME: a nested message
        return _build(store, detail)
    sub, length = detail
    if sub[0] == 1 and sub[1][0] in _DTYPES:  # rosbags holds numeric arrays and sequences as numpy arrays
        return np.zeros(length if kind == 3 else 0, dtype=_DTYPES[sub[1][0]])
    return [_default(store, sub) for _ in range(length)] if kind == 3 else []


def _build(store: Any, msgtype: str, **fields: Any) -> Any:
    """A rosbags message object of ``msgtype``, the given fields set and every other one at its zero value: the
    Marker and LaserScan definitions carry fields we never use (textures, meshes, intensities), which differ
    between distros' definitions in principle, so they are filled from the distro's own store."""
    definition = store.fielddefs[msgtype][1]
    values = {name: fields.pop(name) if name in fields else _default(store, node) for name, node in definition}
    if fields:
        raise ValueError(f"{msgtype} has no field {', '.join(sorted(fields))}")
    return store.types[msgtype](**values)


def _serialize(store: Any, message: Any, msgtype: str) -> bytes:
    return bytes(store.serialize_cdr(message, msgtype, little_endian=True))


def _finite(name: str, value: object) -> float:
    """A finite float (NaN or inf in a pose or a velocity is garbage on the wire)."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _frame(name: str, value: object) -> str:
    # a CDR string is NUL-terminated: a NUL inside would cut the frame id short on the receiving side
    if not isinstance(value, str) or "\0" in value:
        raise ValueError(f"{name} must be a string without NUL characters, got {value!r}")
    return value


def _time(store: Any, stamp_ns: object) -> Any:
    if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, int | np.integer) or not 0 <= stamp_ns <= _MAX_STAMP_NS:
        raise ValueError(f"stamp_ns must be an integer number of nanoseconds in [0, {_MAX_STAMP_NS}], got {stamp_ns!r}")
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return _build(store, "builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)


def _header(store: Any, stamp_ns: int, frame_id: str) -> Any:
    return _build(store, "std_msgs/msg/Header", stamp=_time(store, stamp_ns), frame_id=_frame("frame_id", frame_id))


def _point(store: Any, x: float, y: float, z: float = 0.0, *, msgtype: str = "geometry_msgs/msg/Point") -> Any:
    return _build(store, msgtype, x=x, y=y, z=z)


def _yaw(store: Any, yaw: float) -> Any:
    """The quaternion of a rotation by ``yaw`` about z: (0, 0, sin(yaw/2), cos(yaw/2))."""
    half = _finite("yaw", yaw) / 2.0
    return _build(store, "geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def _pose(store: Any, x: float, y: float, yaw: float) -> Any:
    return _build(
        store,
        "geometry_msgs/msg/Pose",
        position=_point(store, _finite("x", x), _finite("y", y)),
        orientation=_yaw(store, yaw),
    )


def _twist(store: Any, vx: float, vy: float, wz: float) -> Any:
    vector = "geometry_msgs/msg/Vector3"
    return _build(
        store,
        "geometry_msgs/msg/Twist",
        linear=_point(store, _finite("vx", vx), _finite("vy", vy), msgtype=vector),
        angular=_point(store, 0.0, 0.0, _finite("wz", wz), msgtype=vector),
    )


def _color(name: str, rgba: Sequence[float]) -> tuple[float, float, float, float]:
    values = tuple(rgba)
    if len(values) != 4 or not all(isinstance(v, Real) and 0.0 <= v <= 1.0 for v in values):
        raise ValueError(f"{name} must be 4 numbers (r, g, b, a) in [0, 1], got {rgba!r}")
    return values  # type: ignore[return-value]


def _marker_id(kind: str, value: object, seen: set[int]) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not _INT32[0] <= value <= _INT32[1]:
        raise ValueError(f"{kind} id must be an int32, got {value!r}")
    if value in seen:
        raise ValueError(f"{kind} id {value} appears twice (a marker is identified by its namespace and id)")
    seen.add(int(value))
    return int(value)


# -- the messages ------------------------------------------------------------------------------------------------


def world_to_body(vx: float, vy: float, yaw: float) -> tuple[float, float]:
    """A world-frame velocity in the body frame of a robot heading ``yaw`` (rotated by -yaw): what
    ``odometry``'s ``vx, vy`` expect when the simulator knows the velocity in world coordinates."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * vx + s * vy, -s * vx + c * vy


def odometry(
    stamp_ns: int,
    frame_id: str,
    child_frame_id: str,
    x: float,
    y: float,
    yaw: float,
    vx: float,
    vy: float,
    wz: float,
    *,
    distro: str,
) -> bytes:
    """nav_msgs/msg/Odometry: the pose (x, y, yaw) in ``frame_id`` (e.g. ``odom``) and the twist in
    ``child_frame_id`` (e.g. ``base_link``), as the message defines it ("The twist in this message should be
    specified in the coordinate frame given by the child_frame_id"): ``vx`` forward, ``vy`` left, ``wz`` the turn
    rate. ``world_to_body`` converts a world-frame velocity. Covariances are all 0."""
    store = typestore(_check_distro(distro))
    message = _build(
        store,
        "nav_msgs/msg/Odometry",
        header=_header(store, stamp_ns, frame_id),
        child_frame_id=_frame("child_frame_id", child_frame_id),
        pose=_build(store, "geometry_msgs/msg/PoseWithCovariance", pose=_pose(store, x, y, yaw)),
        twist=_build(store, "geometry_msgs/msg/TwistWithCovariance", twist=_twist(store, vx, vy, wz)),
    )
    return _serialize(store, message, "nav_msgs/msg/Odometry")


def laser_scan(
    stamp_ns: int,
    frame_id: str,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    ranges: Iterable[float] | np.ndarray,
    *,
    distro: str,
) -> bytes:
    """sensor_msgs/msg/LaserScan: beam b at ``angle_min + b * angle_increment`` from the frame's x axis reads
    ``ranges[b]`` metres (float32). ``angle_max`` is the last beam's angle, ``angle_min + (n - 1) *
    angle_increment``. REP 117: +inf is "no return within range_max" (what swarm's ray caster gives), -inf "too
    close", NaN an erroneous reading; they pass through unchanged. ``time_increment`` and ``scan_time`` are 0 (all
    beams at the stamp), intensities empty."""
    store = typestore(_check_distro(distro))
    values = np.asarray(ranges, dtype=np.float32)
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"ranges must be a non-empty 1-D array of numbers, got shape {values.shape}")
    angle_min = _finite("angle_min", angle_min)
    angle_increment = _finite("angle_increment", angle_increment)
    range_min, range_max = _finite("range_min", range_min), _finite("range_max", range_max)
    if angle_increment == 0.0:
        raise ValueError("angle_increment must not be 0")
    if not 0.0 <= range_min < range_max:
        raise ValueError(f"need 0 <= range_min < range_max, got {range_min} and {range_max}")
    message = _build(
        store,
        "sensor_msgs/msg/LaserScan",
        header=_header(store, stamp_ns, frame_id),
        angle_min=angle_min,
        angle_max=angle_min + (values.size - 1) * angle_increment,
        angle_increment=angle_increment,
        range_min=range_min,
        range_max=range_max,
        ranges=np.ascontiguousarray(values),
    )
    return _serialize(store, message, "sensor_msgs/msg/LaserScan")


def pose_stamped(stamp_ns: int, frame_id: str, x: float, y: float, yaw: float, *, distro: str) -> bytes:
    """geometry_msgs/msg/PoseStamped: a planar pose (a goal, a target) in ``frame_id``."""
    store = typestore(_check_distro(distro))
    message = _build(
        store, "geometry_msgs/msg/PoseStamped", header=_header(store, stamp_ns, frame_id), pose=_pose(store, x, y, yaw)
    )
    return _serialize(store, message, "geometry_msgs/msg/PoseStamped")


def marker_array(
    stamp_ns: int,
    frame_id: str,
    discs: Iterable[tuple[int, float, float, float]],
    lines: Iterable[tuple[int, Sequence[tuple[float, float]]]],
    *,
    distro: str,
    disc_height: float = 0.2,
    line_width: float = 0.05,
    disc_color: Sequence[float] = DISC_COLOR,
    line_color: Sequence[float] = LINE_COLOR,
) -> bytes:
    """visualization_msgs/msg/MarkerArray of the whole scene, for rviz: first a ``DELETEALL`` marker, then a
    ``CYLINDER`` (namespace ``discs``) per ``(id, x, y, radius)`` and a ``LINE_STRIP`` (namespace ``lines``) per
    ``(id, [(x, y), ...])`` — a wall, or a polygon when its first vertex is repeated at the end.

    Why DELETEALL first: rviz keeps a marker until it is deleted or replaced by one with the same namespace and id,
    so a body that left the scene (a caught target, an obstacle out of range) would stay drawn forever. rviz
    applies an array's markers in order, so "delete all, then add the current ones" shows exactly this message's
    scene; the price is resending it whole each time. Markers live forever (lifetime 0) and are not frame-locked.
    Cylinders stand on z = 0, ``disc_height`` tall; lines are ``line_width`` wide at z = 0. A scene of 200 discs
    and 20 lines takes about 10 ms to build here (half of it rosbags' serializer): publish it at a few Hz, not
    every tick."""
    store = typestore(_check_distro(distro))
    header = _header(store, stamp_ns, frame_id)
    marker = store.types["visualization_msgs/msg/Marker"]
    disc_rgba = _build(store, "std_msgs/msg/ColorRGBA", **dict(zip("rgba", _color("disc_color", disc_color))))
    line_rgba = _build(store, "std_msgs/msg/ColorRGBA", **dict(zip("rgba", _color("line_color", line_color))))
    height = _finite("disc_height", disc_height)
    width = _finite("line_width", line_width)
    if height <= 0 or width <= 0:
        raise ValueError(f"disc_height and line_width must be positive, got {height} and {width}")
    identity = _pose(store, 0.0, 0.0, 0.0)  # an all-zero quaternion is not a rotation: rviz warns about it
    markers = [_build(store, "visualization_msgs/msg/Marker", header=header, action=marker.DELETEALL, pose=identity)]
    seen: set[int] = set()
    for disc in discs:
        marker_id, x, y, radius = disc
        radius = _finite("radius", radius)
        if radius <= 0:
            raise ValueError(f"disc {marker_id} radius must be positive, got {radius}")
        pose = _build(
            store,
            "geometry_msgs/msg/Pose",
            position=_point(store, _finite("x", x), _finite("y", y), height / 2),
            orientation=_yaw(store, 0.0),
        )
        markers.append(
            _build(
                store,
                "visualization_msgs/msg/Marker",
                header=header,
                ns="discs",
                id=_marker_id("disc", marker_id, seen),
                type=marker.CYLINDER,
                action=marker.ADD,
                pose=pose,
                scale=_point(store, 2 * radius, 2 * radius, height, msgtype="geometry_msgs/msg/Vector3"),
                color=disc_rgba,
            )
        )
    seen = set()
    for line in lines:
        marker_id, points = line
        vertices = [_point(store, _finite("x", px), _finite("y", py)) for px, py in points]
        if len(vertices) < 2:
            raise ValueError(f"line {marker_id} needs at least 2 points, got {len(vertices)}")
        markers.append(
            _build(
                store,
                "visualization_msgs/msg/Marker",
                header=header,
                ns="lines",
                id=_marker_id("line", marker_id, seen),
                type=marker.LINE_STRIP,
                action=marker.ADD,
                pose=identity,
                scale=_point(store, width, 0.0, 0.0, msgtype="geometry_msgs/msg/Vector3"),
                color=line_rgba,
                points=vertices,
            )
        )
    message = _build(store, "visualization_msgs/msg/MarkerArray", markers=markers)
    return _serialize(store, message, "visualization_msgs/msg/MarkerArray")


def tf_message(stamp_ns: int, parent: str, child: str, x: float, y: float, yaw: float, *, distro: str) -> bytes:
    """tf2_msgs/msg/TFMessage with one transform, ``parent`` -> ``child`` (e.g. ``odom`` -> ``base_link``): where
    ``child``'s origin is in ``parent`` and how it is turned, what ``/tf`` carries."""
    store = typestore(_check_distro(distro))
    transform = _build(
        store,
        "geometry_msgs/msg/Transform",
        translation=_point(store, _finite("x", x), _finite("y", y), msgtype="geometry_msgs/msg/Vector3"),
        rotation=_yaw(store, yaw),
    )
    stamped = _build(
        store,
        "geometry_msgs/msg/TransformStamped",
        header=_header(store, stamp_ns, parent),
        child_frame_id=_frame("child", child),
        transform=transform,
    )
    message = _build(store, "tf2_msgs/msg/TFMessage", transforms=[stamped])
    return _serialize(store, message, "tf2_msgs/msg/TFMessage")


def clock(stamp_ns: int, *, distro: str) -> bytes:
    """rosgraph_msgs/msg/Clock, what ``/clock`` carries for nodes with ``use_sim_time``."""
    store = typestore(_check_distro(distro))
    message = _build(store, "rosgraph_msgs/msg/Clock", clock=_time(store, stamp_ns))
    return _serialize(store, message, "rosgraph_msgs/msg/Clock")


def twist(
    vx: float, vy: float, wz: float, *, distro: str, stamped: bool = False, stamp_ns: int = 0, frame_id: str = ""
) -> bytes:
    """geometry_msgs/msg/Twist (or TwistStamped with ``stamped=True``): a velocity command as nav2 or teleop
    sends it on cmd_vel — the inverse of ``decode_twist``, for tests and tools that stand in for them."""
    store = typestore(_check_distro(distro))
    message = _twist(store, vx, vy, wz)
    if stamped:
        message = _build(store, TWIST_STAMPED, header=_header(store, stamp_ns, frame_id), twist=message)
    return _serialize(store, message, TWIST_STAMPED if stamped else TWIST)


def decode_twist(data: bytes | bytearray | memoryview, distro: str, stamped: bool) -> tuple[float, float, float]:
    """``(vx, vy, wz)`` — linear.x, linear.y, angular.z — of a CDR geometry_msgs/msg/Twist (or TwistStamped),
    refusing with a one-line ValueError anything that is not one: a bad encapsulation header, a short or overlong
    payload (XCDR1 allows up to 3 bytes of end padding, no more), a non-finite component."""
    msgtype = TWIST_STAMPED if stamped else TWIST
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ValueError(f"{msgtype} payload must be bytes, got {type(data).__name__}")
    from rosbags.serde import SerdeError

    try:
        message = typestore(_check_distro(distro)).deserialize_cdr(bytes(data), msgtype)
    except SerdeError as exc:
        raise ValueError(f"not a CDR {msgtype} ({len(data)} bytes): {exc}") from None
    velocity = message.twist if stamped else message
    components = (velocity.linear.x, velocity.linear.y, velocity.linear.z) + (
        velocity.angular.x,
        velocity.angular.y,
        velocity.angular.z,
    )
    if not all(math.isfinite(c) for c in components):
        raise ValueError(f"{msgtype} has a non-finite component: {components}")
    return velocity.linear.x, velocity.linear.y, velocity.angular.z
