"""``swarm run``: the world plus one agent process per robot over Zenoh (swarm.process.launcher)."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
from pathlib import Path

from swarm import defaults
from swarm.cli import render_verb
from swarm.cli import scenario_args as scenarios
from swarm.cli.common import UsageError, check_writable, endpoint, non_negative_int, robot_choice, run_id, some
from swarm.cli.flags import add_login_flags, add_scenario_flags, add_timing_flags, add_tls_flags
from swarm.cli.login import tls_endpoints, uses_tls
from swarm.defaults import Exit
from swarm.ids import chosen

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    run = verbs.add_parser(
        "run",
        help="a run over Zenoh: the world plus one agent process per robot",
        description="Start the world and one agent process per robot, wait for the end "
        "(every target caught or max ticks) and print the report.",
    )
    run.add_argument("scenario", metavar="SCENARIO")
    add_scenario_flags(run)
    run.add_argument("--listen", type=endpoint, default=None, help="world endpoint (default: a free port on 127.0.0.1)")
    run.add_argument("--run-id", type=run_id, default=None, help="run id (default: a random one)")
    run.add_argument("--report", metavar="PATH", default=None, help="write the JSON report here")
    run.add_argument("--trajectories", action="store_true", help="include every robot's trajectory in the report")
    run.add_argument(
        "--external",
        metavar="ROBOT_ID",
        action="append",
        default=[],
        help="do not start an agent for this robot: an outside process joins it (repeatable)",
    )
    run.add_argument(
        "--teleop",
        metavar="ROBOT_ID",
        default=None,
        help="drive this robot from this terminal's keyboard (swarm teleop, docs/teleop.md); the others by their "
        "agents; q stops the run",
    )
    run.add_argument("--record", metavar="PATH", default=None, help="write the whole run to one Rerun .rrd file")
    run.add_argument("--viewer", action="store_true", help="with --record: also stream live to a spawned Rerun viewer")
    run.add_argument(
        "--map-every",
        type=non_negative_int,
        default=None,
        help=f"with --record: log each robot's imaginary map every K ticks (0: never; default {defaults.MAP_EVERY})",
    )
    run.add_argument(
        "--maps",
        metavar="IDS",
        type=robot_choice,
        default=None,
        help="with --record: whose imaginary maps to record and show, robot ids separated by commas or 'all' "
        f"(default: the first {defaults.MAPS_RECORDED})",
    )
    add_login_flags(run, "keep the run's credentials in this directory (default: a private one, removed at the end)")
    add_tls_flags(run, listens=True)
    add_timing_flags(run)
    render_verb.add_picture_flags(run)
    run.set_defaults(func=run_verb)


def run_verb(args: argparse.Namespace) -> int:
    from swarm.process.launcher import launch
    from swarm.process.options import RunOptions, ScenarioFacts

    scenario = scenarios.load(args, warn=True)
    recording_flags = [
        flag
        for flag, value in (("--viewer", args.viewer), ("--map-every", args.map_every), ("--maps", args.maps))
        if value not in (None, False)
    ]
    if args.record is None and recording_flags:
        raise UsageError(f"{recording_flags[0]} applies to a recording: add --record PATH")
    check_writable(args.record, "recording")
    check_writable(args.report, "report")
    robots = [x.id for x in scenario.robots]
    for named in args.external:
        if named not in robots:
            raise UsageError(f"--external {named}: no such robot (robots: {some(robots)})")
    if args.teleop is not None:
        if args.teleop not in robots:
            raise UsageError(f"--teleop {args.teleop}: no such robot (robots: {some(robots)})")
        if args.teleop in args.external:
            raise UsageError(f"--teleop {args.teleop} and --external {args.teleop}: give one")
        if not os.isatty(sys.stdin.fileno()):
            raise UsageError(f"--teleop {args.teleop}: standard input is not a terminal to read the arrow keys from")
    try:
        chosen(robots, args.maps, defaults.MAPS_RECORDED)
    except ValueError as exc:
        raise UsageError(f"--maps {args.maps}: {exc} (robots: {some(robots)})") from None
    pictures = render_verb.picture_options(args)
    options = _with_tls(args, RunOptions.from_args(args))
    if args.teleop is not None:
        launch = _keeping_the_terminal(launch)
    if pictures is None:
        return launch(options, ScenarioFacts.of(scenario))
    # a picture is drawn from the run's recording: a temporary one unless --record keeps it
    with tempfile.TemporaryDirectory(prefix="swarm-render-") as scratch:
        temporary = args.record is None
        if temporary:
            args.record = str(Path(scratch) / "run.rrd")
        code = launch(dataclasses.replace(options, record=args.record), ScenarioFacts.of(scenario))
        if code in (Exit.OK, Exit.FAILED) and Path(args.record).is_file():
            render_verb.render_recording(args.record, pictures)
            if temporary:
                print("(the recording above was temporary and is now removed: --record PATH keeps it)")
    return code


def _with_tls(args: argparse.Namespace, options):
    """``--tls``: the world listens on a ``tls/`` endpoint, and so every child of the run talks TLS (a ``tls/``
    endpoint turns it on in each), with the certificates the world makes in the run's credentials directory."""
    from swarm.process.endpoints import free_port

    if not uses_tls(args, args.listen):
        return options
    if args.insecure:
        raise UsageError("--tls needs the run's credentials, not --insecure: over TLS the login proves each client")
    [listen] = tls_endpoints(args, [args.listen or f"tcp/127.0.0.1:{free_port()}"])
    names = ("--tls-names", args.tls_names) if args.tls_names else ()
    return dataclasses.replace(options, listen=listen, extra_world_args=(*options.extra_world_args, *names))


def _keeping_the_terminal(launch):
    """``launch`` with the terminal's settings put back at the end: the teleop child restores them itself, but a
    child killed at the end of its grace cannot."""

    def launched(*args, **kwargs) -> int:
        import termios

        saved = termios.tcgetattr(sys.stdin.fileno())
        try:
            return launch(*args, **kwargs)
        finally:
            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, saved)

    return launched
