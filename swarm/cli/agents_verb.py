"""``swarm agents``: one host's share of a swarm, an agent per robot (docs/deploy.md)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from swarm import defaults
from swarm.cli.common import UsageError, endpoint, positive_float, run_id
from swarm.cli.flags import add_tls_flags, add_world_grace_flag
from swarm.cli.login import tls_endpoints, uses_tls

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    agents = verbs.add_parser(
        "agents",
        help="drive several robots of a run from this host (one agent process each)",
        description="One host's share of a swarm: an agent process per robot named, forked from one template as "
        "swarm run forks its own, connected to the world (or a swarm router) at --connect. Each agent's output "
        "goes to its log file (--logs) or here, each line prefixed by its robot; when every agent has exited, one "
        "line per robot gives its exit status. Ctrl-C (or SIGTERM) stops them all. Exit code 0 when every agent "
        "saw the run end, else 1 (130 when stopped).",
    )
    agents.add_argument("--connect", type=endpoint, default=defaults.ENDPOINT, help="the world's or router's endpoint")
    agents.add_argument("--run-id", type=run_id, default=defaults.RUN_ID)
    agents.add_argument(
        "--robots", required=True, metavar="IDS", help="the robots to drive: ids and ranges, e.g. r0-r49 or r0-r9,c"
    )
    agents.add_argument(
        "--credentials",
        metavar="DIR",
        default=None,
        help="a directory with robot-<id>.json for every robot named (copied from the run's credentials)",
    )
    agents.add_argument("--insecure", action="store_true", help="no credentials (a world started with --insecure)")
    add_tls_flags(agents, listens=False)
    agents.add_argument("--logs", metavar="DIR", default=None, help="write agent-<robot>.log files there")
    agents.add_argument(
        "--join-timeout",
        type=positive_float,
        default=defaults.JOIN_TIMEOUT,
        help=f"seconds each agent looks for the world (default {defaults.JOIN_TIMEOUT:g})",
    )
    add_world_grace_flag(agents)
    agents.add_argument("--debug", action="store_true", help="every agent sends its planning data, for recorders")
    agents.set_defaults(func=agents_verb)


def _robots(text: str) -> list[str]:
    from swarm.ids import id_ranges

    try:
        return id_ranges(text)
    except ValueError as exc:
        raise UsageError(f"--robots {text}: {exc}") from None


def _login(args: argparse.Namespace, robots: list[str]) -> list[str]:
    """Every agent's login flags, each robot's file checked first: a missing or foreign one is said here, once,
    instead of by its agent after a wait."""
    from swarm.process.credentials import CredentialsError, load_credentials, role_file
    from swarm.protocol.access import robot_user

    if args.insecure == bool(args.credentials):
        raise UsageError("give --credentials DIR (robot-<id>.json for each robot) or --insecure")
    if args.insecure:
        return ["--insecure"]
    folder = Path(args.credentials)
    if not folder.is_dir():
        raise UsageError(f"--credentials {folder}: not a directory (give the one holding robot-<id>.json files)")
    missing = [r for r in robots if not role_file(folder, robot_user(r)).is_file()]
    if missing:
        names = ", ".join(role_file(folder, robot_user(r)).name for r in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise UsageError(f"--credentials {folder}: no {names}{more} there")
    for robot in robots:
        try:
            load_credentials(folder, run_id=args.run_id, user=robot_user(robot))
        except CredentialsError as exc:
            raise UsageError(str(exc)) from None
    return ["--credentials", str(folder)]


def _tls(args: argparse.Namespace, login: list[str]) -> tuple[str, list[str]]:
    """The endpoint and every agent's login flags with ``--tls``: the run's CA checked here, once."""
    from swarm.process.tls import TlsError, client_files

    if not uses_tls(args, args.connect):
        return args.connect, login
    if args.insecure:
        raise UsageError("--tls needs the run's credentials (--credentials DIR), not --insecure")
    [connect] = tls_endpoints(args, [args.connect])
    try:
        client_files(args.credentials)
    except TlsError as exc:
        raise UsageError(f"--tls: {exc}") from None
    return connect, [*login, "--tls"]


def agents_verb(args: argparse.Namespace) -> int:
    from swarm.defaults import Exit
    from swarm.log import say
    from swarm.process.host_agents import HostAgents, HostAgentsOptions, exit_meaning
    from swarm.process.signals import stop_signals

    robots = _robots(args.robots)
    connect, login = _tls(args, _login(args, robots))
    if args.logs:
        try:
            os.makedirs(args.logs, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"--logs {args.logs}: {exc.strerror}") from None
    options = HostAgentsOptions(
        connect=connect,
        run_id=args.run_id,
        robots=robots,
        login=login,
        logs=args.logs,
        join_timeout=args.join_timeout,
        world_grace=args.world_grace,
        agent_args=["--debug"] if args.debug else [],
    )
    host = HostAgents(options)
    stopping: list[int] = []
    with stop_signals(lambda signum: stopping.append(signum)):
        try:
            host.start()
            where = f"; logs in {args.logs}" if args.logs else ""
            say(f"[agents] {len(host.agents)} agent(s) for run {args.run_id} at {connect}{where}")
            host.wait(lambda: bool(stopping))
        finally:
            if stopping:
                say(f"[agents] stopping {sum(code is None for code in host.codes().values())} agent(s)")
            host.stop()
    codes = host.codes()
    for robot, code in codes.items():
        log = f" (log {host.log_of(robot)})" if args.logs else ""
        say(f"[agents] {robot}: exit {code}, {exit_meaning(code)}{log}")
    ended = sum(code == Exit.OK for code in codes.values())
    say(f"[agents] {ended} of {len(codes)} agent(s) saw the run end")
    if stopping:
        return Exit.INTERRUPTED
    return Exit.OK if ended == len(codes) else Exit.FAILED
