"""``swarm ros2``: a robot driven by ROS 2 nodes over rmw_zenoh (docs/ros2.md). The bridge is a :class:`swarm.Agent`:
the agent's rules are the library's, the ROS 2 side (swarm.agents.ros2) answers each observation."""

from __future__ import annotations

import argparse

from swarm.cli.common import UsageError, endpoint, non_negative_int
from swarm.cli.custom_agent import Agent
from swarm.contracts import Observation, Plan
from swarm.defaults import Exit

__all__ = ["Ros2Bridge", "register"]


class Ros2Bridge(Agent):
    """One robot exposed to ROS 2: its odometry, target, sensed bodies and scan out each tick; the newest
    ``cmd_vel`` in, as the robot's velocity command."""

    name = "swarm-ros2-bridge"
    description = (
        "Join a run as one robot's agent and expose it to ROS 2 nodes on rmw_zenoh: odom, goal_pose, obstacles "
        "(markers), scan (lidar robots), tf and clock out; cmd_vel in (docs/ros2.md)."
    )

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--ros-connect",
            type=endpoint,
            default="tcp/127.0.0.1:7447",
            help="the ROS 2 side's Zenoh router (rmw_zenoh's default tcp/127.0.0.1:7447; swarm router works)",
        )
        parser.add_argument("--namespace", default="", help="the robot's ROS namespace (default /<robot>)")
        parser.add_argument("--ros-distro", choices=("jazzy", "humble"), default="jazzy", help="the wire layout")
        parser.add_argument("--domain", type=non_negative_int, default=0, help="the ROS domain id (default 0)")
        parser.add_argument("--cmd-vel", choices=("twist", "stamped"), default="twist", help="cmd_vel's message type")
        parser.add_argument(
            "--wait", type=float, default=0.5, help="share of the step timeout to wait for a cmd_vel (default 0.5)"
        )

    def start(self) -> int | None:
        args = self.args
        if not 0.0 <= args.wait <= 1.0:
            raise UsageError(f"--wait {args.wait:g}: must be in [0, 1] (a share of the step timeout)")
        try:
            import rosbags  # noqa: F401  (the ROS 2 message definitions and CDR)
        except ImportError:
            raise UsageError("swarm ros2 needs the ros2 extra: pip install 'swarm-soma[ros2]'") from None
        from swarm.agents.ros2 import RosNode, RosSettings

        self.settings = RosSettings(
            ros_connect=args.ros_connect,
            namespace=args.namespace,
            distro=args.ros_distro,
            domain=args.domain,
            stamped_cmd_vel=args.cmd_vel == "stamped",
            wait=args.wait,
        )
        self.topics = None
        try:
            self.node = RosNode.open(self.settings, args.robot)
        except ConnectionError as exc:
            self.node = None
            self.log(str(exc))
            return Exit.UNREACHABLE
        return None

    def setup(self) -> None:
        from swarm.agents.ros2 import RosTopics

        if self.topics is None:  # a rejoin keeps the node's topics (and what ROS 2 nodes discovered of them)
            args = self.args
            self.log(
                f"robot {args.robot} of run {args.run_id} on ROS 2 ({args.ros_distro}, domain {args.domain}) as "
                f"{self.node.namespace}: odom, goal_pose, obstacles, scan, tf, clock; cmd_vel in"
            )
            self.topics = RosTopics(self.join, self.node, self.settings, self.log)
        self.topics.join = self.join

    def plan(self, observation: Observation) -> Plan:
        return self.topics.plan(observation)

    def close(self) -> None:
        if getattr(self, "node", None) is not None:
            self.node.close()


def register(verbs: argparse._SubParsersAction) -> None:
    bridge = Ros2Bridge()
    parser = verbs.add_parser(
        "ros2", help="a robot driven by ROS 2 nodes over rmw_zenoh", description=bridge.description
    )
    bridge.add_flags(parser)
    parser.set_defaults(func=lambda args: bridge.run(args, prog="swarm ros2"))
