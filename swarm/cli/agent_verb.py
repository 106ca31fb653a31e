"""``swarm agent``: one robot's agent process, driving it with its planner until the run ends."""

from __future__ import annotations

import argparse

from swarm import defaults
from swarm.cli.common import UsageError, endpoint, non_negative_int, positive_float, run_id
from swarm.cli.flags import add_login_flags, add_tls_flags, add_world_grace_flag
from swarm.cli.login import client_connection, login

__all__ = ["add_agent_flags", "agent_verb", "register"]


def register(verbs: argparse._SubParsersAction) -> None:
    agent = verbs.add_parser(
        "agent",
        help="one robot's agent process",
        description="Join a run as one robot and drive it with its planner until the run ends.",
    )
    add_agent_flags(agent)
    agent.set_defaults(func=agent_verb)


def add_agent_flags(agent: argparse.ArgumentParser) -> None:
    """The flags of an agent process: ``swarm agent``'s, and every ``swarm.Agent``'s."""
    agent.add_argument("--connect", type=endpoint, default=defaults.ENDPOINT, help="the world's endpoint")
    agent.add_argument("--run-id", type=run_id, default=defaults.RUN_ID)
    agent.add_argument("--robot", required=True, help="robot id to drive")
    agent.add_argument(
        "--join-timeout",
        type=positive_float,
        default=defaults.JOIN_TIMEOUT,
        help=f"seconds to find the world (default {defaults.JOIN_TIMEOUT:g})",
    )
    add_world_grace_flag(agent)
    agent.add_argument("--zenoh-config", metavar="FILE", default=None)
    add_login_flags(
        agent,
        "this robot's credentials file (robot-<id>.json of the run's credentials); one not there yet is waited for, "
        "up to the join timeout",
    )
    add_tls_flags(agent, listens=False)
    agent.add_argument(
        "--debug",
        action="store_true",
        help="attach planning data (population, waypoint, imaginary map) to each command, for recorders",
    )
    agent.add_argument(
        "--map-every",
        type=non_negative_int,
        default=None,
        help=f"with --debug: send the imaginary map every K ticks (0: never; default {defaults.MAP_EVERY})",
    )


def agent_verb(args: argparse.Namespace, *, driver=None, name: str | None = None, log=None) -> int:
    """Run the agent the flags say; ``driver`` (from the join reply, what answers each observation), ``name`` (how
    the report names the agent) and ``log`` (where its lines go) for an agent of one's own (``swarm.Agent``)."""
    from swarm.agents.robot import AgentOptions, run_agent_process
    from swarm.session.agent import AgentSettings

    if args.map_every is not None and not args.debug:
        raise UsageError("--map-every applies to the planning data: add --debug")
    settings = AgentSettings(
        run_id=args.run_id,
        robot=args.robot,
        debug=args.debug,
        map_every=defaults.MAP_EVERY if args.map_every is None else args.map_every,
        **({} if name is None else {"name": name}),
    )
    from swarm.protocol.access import robot_user

    credentials = login(args, robot_user(args.robot), wait=args.join_timeout)  # swarm run & may be making it
    connect, credentials = client_connection(args, credentials, wait=args.join_timeout)
    options = AgentOptions(
        connect,
        settings,
        args.join_timeout,
        world_grace=args.world_grace,
        zenoh_config=args.zenoh_config,
        credentials=credentials,
    )
    return run_agent_process(options, driver=driver, log=log)
