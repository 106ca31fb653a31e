"""``swarm ros2``: a robot driven by ROS 2 nodes over rmw_zenoh (docs/ros2.md)."""

from __future__ import annotations

import argparse

from swarm import defaults
from swarm.cli.common import UsageError, endpoint, non_negative_int, positive_float
from swarm.cli.flags import add_login_flags
from swarm.cli.login import login

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    ros2 = verbs.add_parser(
        "ros2",
        help="a robot driven by ROS 2 nodes over rmw_zenoh",
        description="Join a run as one robot's agent and expose it to ROS 2 nodes on rmw_zenoh: odom, goal_pose, "
        "obstacles (markers), scan (lidar robots), tf and clock out; cmd_vel in (docs/ros2.md).",
    )
    ros2.add_argument("--connect", type=endpoint, required=True, help="the run's world endpoint")
    ros2.add_argument("--run-id", required=True)
    ros2.add_argument("--robot", required=True, help="the robot to drive")
    ros2.add_argument(
        "--ros-connect",
        type=endpoint,
        default="tcp/127.0.0.1:7447",
        help="the ROS 2 side's Zenoh router (rmw_zenoh's default tcp/127.0.0.1:7447; swarm router works)",
    )
    ros2.add_argument("--namespace", default="", help="the robot's ROS namespace (default /<robot>)")
    ros2.add_argument("--ros-distro", choices=("jazzy", "humble"), default="jazzy", help="the wire layout to speak")
    ros2.add_argument("--domain", type=non_negative_int, default=0, help="the ROS domain id (default 0)")
    ros2.add_argument("--cmd-vel", choices=("twist", "stamped"), default="twist", help="cmd_vel's message type")
    ros2.add_argument(
        "--wait", type=float, default=0.5, help="share of the step timeout to wait for a cmd_vel (default 0.5)"
    )
    ros2.add_argument("--join-timeout", type=positive_float, default=defaults.JOIN_TIMEOUT)
    ros2.add_argument("--zenoh-config", metavar="FILE", default=None)
    add_login_flags(ros2, "this robot's credentials file (from the run's credentials directory)")
    ros2.set_defaults(func=ros2_verb)


def ros2_verb(args: argparse.Namespace) -> int:
    from swarm.agents.ros2 import Ros2Options, run_ros2_bridge
    from swarm.protocol.access import robot_user

    if not 0.0 <= args.wait <= 1.0:
        raise UsageError(f"--wait {args.wait:g}: must be in [0, 1] (a share of the step timeout)")
    try:
        import rosbags  # noqa: F401  (the ROS 2 message definitions and CDR)
    except ImportError:
        raise UsageError("swarm ros2 needs the ros2 extra: pip install 'swarm-soma[ros2]'") from None
    credentials = login(args, robot_user(args.robot))
    options = Ros2Options(
        connect=args.connect,
        run_id=args.run_id,
        robot=args.robot,
        credentials=credentials,
        ros_connect=args.ros_connect,
        namespace=args.namespace,
        distro=args.ros_distro,
        domain=args.domain,
        stamped_cmd_vel=args.cmd_vel == "stamped",
        wait=args.wait,
        join_timeout=args.join_timeout,
        zenoh_config=args.zenoh_config,
    )
    return run_ros2_bridge(options)
