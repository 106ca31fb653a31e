"""``swarm run``: the world plus one agent process per robot over Zenoh (swarm.process.launcher)."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from swarm import defaults
from swarm.cli import render_verb
from swarm.cli import scenario_args as scenarios
from swarm.cli.common import UsageError, check_writable, endpoint, non_negative_int, robot_choice, run_id, some
from swarm.cli.flags import add_login_flags, add_scenario_flags, add_timing_flags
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
    if args.teleop is not None:
        launch = _keeping_the_terminal(launch)
    if pictures is None:
        return launch(RunOptions.from_args(args), ScenarioFacts.of(scenario))
    # a picture is drawn from the run's recording: a temporary one unless --record keeps it
    with tempfile.TemporaryDirectory(prefix="swarm-render-") as scratch:
        temporary = args.record is None
        if temporary:
            args.record = str(Path(scratch) / "run.rrd")
        code = launch(RunOptions.from_args(args), ScenarioFacts.of(scenario))
        if code in (Exit.OK, Exit.FAILED) and Path(args.record).is_file():
            render_verb.render_recording(args.record, pictures)
            if temporary:
                print("(the recording above was temporary and is now removed: --record PATH keeps it)")
    return code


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
