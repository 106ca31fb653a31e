"""``swarm floor``: the earliest catch any planner could achieve (a space-time search with perfect knowledge)."""

from __future__ import annotations

import argparse

from swarm.cli import scenario_args as scenarios
from swarm.cli.common import UsageError, positive_float, write_json
from swarm.cli.flags import add_scenario_flags

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    floor = verbs.add_parser(
        "floor",
        help="earliest catch any planner could achieve (space-time search)",
        description="Lower bound on steps: a space-time reachability sweep with perfect "
        "knowledge of every obstacle's motion (each robot alone, peers ignored).",
    )
    floor.add_argument("scenario", metavar="SCENARIO")
    floor.add_argument("--robot", default=None, help="only this robot id")
    add_scenario_flags(floor, seed=None, planner=None)
    floor.add_argument("--resolution", type=positive_float, default=0.05, help="grid cell (m, default 0.05)")
    floor.add_argument("--report", metavar="PATH", default=None, help="write JSON here")
    floor.set_defaults(func=floor_verb)


def floor_verb(args: argparse.Namespace) -> int:
    from swarm.analysis.floor import steps_floor

    scenario = scenarios.load(args, warn=True)
    try:
        robots = scenario.robots if args.robot is None else (scenario.robot(args.robot),)
    except KeyError as exc:
        raise UsageError(exc.args[0]) from None
    results = []
    for robot in robots:
        result = steps_floor(scenario, robot, resolution=args.resolution)
        results.append(
            {
                "robot": robot.id,
                "moving_step": robot.moving_step,
                "floor_ticks": result.ticks,
                "resolution": args.resolution,
            }
        )
        when = f"tick {result.ticks}" if result.ticks is not None else f"not within {scenario.max_ticks} ticks"
        print(
            f"{robot.id}: earliest possible catch {when} (moving step {robot.moving_step:g} m, grid "
            f"{args.resolution:g} m, perfect knowledge)"
        )
    write_json(args.report, {"scenario": scenario.name, "floors": results})
    return 0
