"""The ROS 2 side of the bridge (``swarm ros2``, a :class:`swarm.Agent`: swarm/cli/ros2_verb.py), which joins a run
as one robot's agent and exposes that robot to ROS 2 nodes on rmw_zenoh, laid out exactly as rmw_zenoh lays its
topics out (swarm.ros2.wire: keys, CDR, attachments, liveliness tokens), so a node with
``RMW_IMPLEMENTATION=rmw_zenoh_cpp`` drives the simulated robot unchanged.

Each tick, on the robot's ``sense``: it publishes ``/clock`` (the run's time: nodes with ``use_sim_time`` follow
it), ``/tf`` (``odom`` → ``base_link``), ``<ns>/odom``, ``<ns>/goal_pose`` (the target), ``<ns>/obstacles`` (what
the robot senses, as markers) and, for a lidar robot, ``<ns>/scan``; then it waits for ``<ns>/cmd_vel`` and answers
the world with the newest one as a velocity command. In lockstep the newest ``cmd_vel`` received by the time a
fixed share of the world's step timeout has passed drives the tick (``--wait``, default 0.5 of it), or at once
when one arrives after this tick's odometry was published; no ``cmd_vel`` yet means standing still.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import zenoh
from msgspec import UNSET

from swarm import ros2 as rmw
from swarm.contracts import Observation, Plan
from swarm.process.zenoh_transport import ros_config
from swarm.protocol import JoinOk, Mode

__all__ = ["RosNode", "RosSettings", "RosTopics"]

SECOND = 1_000_000_000


@dataclass(frozen=True)
class RosSettings:
    """The ROS 2 side of a bridge: where its nodes are, and how to speak to them."""

    ros_connect: str = "tcp/127.0.0.1:7447"  # the ROS 2 side's Zenoh router (rmw_zenoh's default)
    namespace: str = ""  # default: /<robot>
    distro: str = "jazzy"
    domain: int = 0
    stamped_cmd_vel: bool = False  # geometry_msgs/TwistStamped instead of Twist
    wait: float = 0.5  # share of the step timeout to wait for a cmd_vel


class _Endpoint:
    """One rmw_zenoh publisher (``on_sample`` None) or subscription of the bridge's node: its liveliness token (so
    ``ros2 topic list`` sees it), its data key and, for a publisher, its attachment's sequence numbers and gid."""

    def __init__(self, node: RosNode, topic: str, msgtype: str, on_sample=None, depth: int = 10):
        kind = "MP" if on_sample is None else "MS"
        self.node, self.topic, self.msgtype = node, topic, msgtype
        entity = node.next_id()
        token = rmw.endpoint_token(
            kind, node.domain, node.zid, node.node_id, entity, node.namespace, node.name, topic, msgtype,
            node.distro, rmw.qos_keyexpr(depth),
        )  # fmt: skip
        self.key = rmw.data_key(node.domain, topic, msgtype, node.distro)
        self.gid = rmw.entity_gid(token)
        self.sequence = 0
        self.token = node.session.liveliness().declare_token(token)
        self.publisher = node.session.declare_publisher(self.key) if on_sample is None else None
        self.subscriber = None if on_sample is None else node.session.declare_subscriber(self.key, on_sample)

    def put(self, payload: bytes) -> None:
        self.sequence += 1
        self.publisher.put(payload, attachment=rmw.attachment(self.sequence, time.time_ns(), self.gid))

    def close(self) -> None:
        for declared in (self.publisher, self.subscriber):
            if declared is not None:
                declared.undeclare()
        self.token.undeclare()


class RosNode:
    """The bridge's ROS 2 node (``<ns>/swarm_bridge``) on a Zenoh session of its own, a client of the ROS side's
    router; closing the node closes the session."""

    @classmethod
    def open(cls, settings: RosSettings, robot: str) -> RosNode:
        """The node of ``robot``'s bridge; ConnectionError (one line) when the ROS side's router is not there."""
        try:
            session = zenoh.open(ros_config(settings.ros_connect))
        except zenoh.ZError as exc:
            raise ConnectionError(
                f"cannot reach the ROS 2 side's router at {settings.ros_connect}: {str(exc).split(' at ')[0]}"
            ) from None
        try:
            return cls(session, settings.domain, settings.distro, settings.namespace or f"/{robot}")
        except BaseException:
            session.close()
            raise

    def __init__(self, session: zenoh.Session, domain: int, distro: str, namespace: str, name: str = "swarm_bridge"):
        self.session, self.domain, self.distro, self.namespace, self.name = session, domain, distro, namespace, name
        self.zid = str(session.info.zid())
        self._ids = iter(range(1, 2**31))
        self.node_id = next(self._ids)
        self.token = session.liveliness().declare_token(rmw.node_token(domain, self.zid, self.node_id, namespace, name))
        self.endpoints: list[_Endpoint] = []

    def next_id(self) -> int:
        return next(self._ids)

    def endpoint(self, topic: str, msgtype: str, on_sample=None) -> _Endpoint:
        """A publisher, or with ``on_sample`` a subscription, closed with the node."""
        self.endpoints.append(_Endpoint(self, topic, msgtype, on_sample))
        return self.endpoints[-1]

    def close(self) -> None:
        try:
            for endpoint in self.endpoints:
                endpoint.close()
            self.token.undeclare()
        finally:
            self.session.close()


class RosTopics:
    """The robot's topics: each observation goes out to ROS 2, and the answer is the newest ``cmd_vel`` (a velocity
    command)."""

    def __init__(self, join: JoinOk, node: RosNode, options: RosSettings, log):
        self.join, self.node, self.options, self.log = join, node, options, log
        ns = node.namespace.rstrip("/")
        prefix = ns.strip("/")  # tf frames have no leading '/': "r0/odom", or "odom" without a namespace
        self.frame_odom, self.frame_base = (f"{prefix}/{f}" if prefix else f for f in ("odom", "base_link"))
        self.is_lidar = join.robot.sensor is not UNSET and join.robot.sensor.kind == "lidar"
        self.odom = node.endpoint(f"{ns}/odom", "nav_msgs/msg/Odometry")
        self.goal = node.endpoint(f"{ns}/goal_pose", "geometry_msgs/msg/PoseStamped")
        self.markers = node.endpoint(f"{ns}/obstacles", "visualization_msgs/msg/MarkerArray")
        self.scan = node.endpoint(f"{ns}/scan", "sensor_msgs/msg/LaserScan") if self.is_lidar else None
        self.tf = node.endpoint("/tf", "tf2_msgs/msg/TFMessage")
        self.clock = node.endpoint("/clock", "rosgraph_msgs/msg/Clock")
        twist = "geometry_msgs/msg/TwistStamped" if options.stamped_cmd_vel else "geometry_msgs/msg/Twist"
        self._twist_type = twist
        self._latest: tuple[float, float] = (0.0, 0.0)
        self._fresh = threading.Event()
        self._bad = 0
        self.cmd_vel = node.endpoint(f"{ns}/cmd_vel", twist, self._on_cmd_vel)
        self._last: tuple[int, float, float, float] | None = None  # tick, x, y, heading of the previous tick
        period = join.step_timeout if join.mode == Mode.LOCKSTEP else join.tick_period
        self._wait = max(0.0, options.wait * float(period))

    def _on_cmd_vel(self, sample: zenoh.Sample) -> None:
        try:
            vx, _vy, wz = rmw.decode_twist(sample.payload.to_bytes(), self.options.distro, self.options.stamped_cmd_vel)
        except ValueError as exc:
            self._bad += 1
            if self._bad <= 3:
                self.log(f"ignored a cmd_vel: {exc}")
            return
        self._latest = (vx, wz)
        self._fresh.set()

    def plan(self, observation: Observation) -> Plan:
        stamp = round(observation.time * SECOND)
        x, y = float(observation.position[0]), float(observation.position[1])
        heading = float(observation.heading)
        v, w = self._measured_velocity(observation.tick, x, y, heading)
        self._fresh.clear()
        distro = self.options.distro
        self.clock.put(rmw.clock(stamp, distro=distro))
        self.tf.put(rmw.tf_message(stamp, self.frame_odom, self.frame_base, x, y, heading, distro=distro))
        self.odom.put(rmw.odometry(stamp, self.frame_odom, self.frame_base, x, y, heading, v, 0.0, w, distro=distro))
        if observation.target is not None:
            tx, ty = float(observation.target[0]), float(observation.target[1])
            self.goal.put(rmw.pose_stamped(stamp, self.frame_odom, tx, ty, 0.0, distro=distro))
        self.markers.put(self._markers(stamp, observation))
        if self.scan is not None and observation.scan is not None:
            s = observation.scan
            self.scan.put(
                rmw.laser_scan(
                    stamp, self.frame_base, s.angle_min, s.angle_increment, 0.0, s.range_max, s.ranges, distro=distro
                )
            )
        self._fresh.wait(self._wait)
        return Plan(waypoint=observation.position.copy(), velocity=self._latest)

    def _measured_velocity(self, tick: int, x: float, y: float, heading: float) -> tuple[float, float]:
        last, self._last = self._last, (tick, x, y, heading)
        if last is None or tick - last[0] != 1:
            return 0.0, 0.0
        dt = self.join.dt
        forward = ((x - last[1]) * math.cos(heading) + (y - last[2]) * math.sin(heading)) / dt
        return forward, math.remainder(heading - last[3], 2 * math.pi) / dt

    def _markers(self, stamp: int, observation: Observation) -> bytes:
        # marker ids are integers: the k-th sensed disc (obstacles, then peers) and the k-th shape of this tick
        bodies = [
            (float(p[0]), float(p[1]), float(r))
            for sensed in (observation.obstacles, observation.peers)
            for p, r in zip(np.asarray(sensed.positions).tolist(), sensed.radii.tolist())
        ]
        discs = [(k, x, y, r) for k, (x, y, r) in enumerate(bodies)]
        shapes = observation.shapes
        lines = [
            (k, [(float(a), float(b)) for a, b in (v.tolist() + ([v[0].tolist()] if closed else []))])
            for k, (v, closed) in enumerate(zip(shapes.vertices, shapes.closed))
        ]
        return rmw.marker_array(stamp, self.frame_odom, discs, lines, distro=self.options.distro)
