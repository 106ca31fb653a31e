"""``swarm world``: the world process alone; agents join it over Zenoh."""

from __future__ import annotations

import argparse

from swarm import defaults
from swarm.cli import scenario_args as scenarios
from swarm.cli.common import UsageError, check_writable, endpoint, run_id
from swarm.cli.flags import add_login_flags, add_scenario_flags, add_timing_flags, add_tls_flags
from swarm.cli.login import server_tls, tls_endpoints, uses_tls, world_login

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    world = verbs.add_parser(
        "world",
        help="the world process alone (agents join it over Zenoh)",
        description="Own ground truth, step it, and serve it over Zenoh to agents that join.",
    )
    world.add_argument("scenario", metavar="SCENARIO")
    world.add_argument(
        "--listen", type=endpoint, default=defaults.ENDPOINT, help=f"endpoint (default {defaults.ENDPOINT})"
    )
    world.add_argument(
        "--run-id",
        type=run_id,
        default=defaults.RUN_ID,
        help=f"keys live under swarm/<run-id>/ (default {defaults.RUN_ID!r})",
    )
    add_scenario_flags(world)
    world.add_argument("--report", metavar="PATH", default=None, help="write the JSON report here at the end")
    world.add_argument("--trajectories", action="store_true", help="include trajectories in the report")
    world.add_argument("--zenoh-config", metavar="FILE", default=None, help="a Zenoh JSON5 config file to start from")
    add_login_flags(world, "the run's credentials directory: every role's file is made there if missing")
    add_tls_flags(world, listens=True)
    world.add_argument("--wait-for-recorder", action="store_true", help="do not start before a recorder has joined")
    world.add_argument(
        "--connect",
        type=endpoint,
        action="append",
        default=[],
        help="also connect to this Zenoh node (a zenohd router, another world); repeatable",
    )
    world.add_argument(
        "--router",
        type=endpoint,
        default=None,
        help="serve the run through this swarm router (given the run's credentials) and listen nowhere",
    )
    add_timing_flags(world)
    world.set_defaults(func=world_verb)


def world_verb(args: argparse.Namespace) -> int:
    from swarm.session.world_host import WorldSettings
    from swarm.world.server import WorldOptions, serve_world

    scenario = scenarios.load(args)
    check_writable(args.report, "report")
    settings = WorldSettings(
        run_id=args.run_id,
        mode=args.mode,
        tick_period=args.tick_period,
        step_timeout=args.step_timeout,
        join_timeout=args.join_timeout,
        rejoin_timeout=args.rejoin_timeout,
        wait_for_recorder=args.wait_for_recorder,
        trajectories=args.trajectories,
    )
    credentials = world_login(args, scenario)
    if args.router and args.connect:
        raise UsageError("--router and --connect: behind a router the world connects to it alone")
    listen, connect = (None, (args.router,)) if args.router else (args.listen, tuple(args.connect))
    if uses_tls(args, listen, *connect):
        listen = tls_endpoints(args, [listen])[0] if listen else None
        connect = tuple(tls_endpoints(args, list(connect)))
        args.router = connect[0] if args.router else None
        credentials = server_tls(args, credentials, "world", [listen] if listen else [])
    options = WorldOptions(listen, settings, args.report, args.zenoh_config, connect, credentials)
    try:
        return serve_world(scenario, scenario.seed, options)
    except ConnectionError as exc:
        raise UsageError(
            f"cannot {'reach the router ' + args.router if args.router else 'listen on ' + listen}: {exc}"
        ) from None
