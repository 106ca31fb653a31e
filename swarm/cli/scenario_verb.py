"""``swarm scenario``: write a scenario file by a documented rule (today: circle swaps of any size)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm.cli.common import UsageError, non_negative_int, positive_float, positive_int

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    scenario = verbs.add_parser(
        "scenario",
        help="write a scenario file (a circle swap of N robots)",
        description="Write a scenario file by a documented rule (docs/scenarios.md): circle-swap, N robots evenly "
        "on a circle, each with its target at the antipode, neighbours 2.5 diameters apart (at least 8 m radius).",
    )
    scenario.add_argument("kind", choices=("circle-swap",), help="what to write")
    scenario.add_argument("--robots", type=positive_int, required=True, help="how many robots (at least 2)")
    scenario.add_argument("--radius", type=positive_float, default=0.5, help="each robot's radius (default 0.5 m)")
    scenario.add_argument("--moving-step", type=positive_float, default=0.3, help="metres per tick (default 0.3)")
    scenario.add_argument("--sensor-range", type=positive_float, default=3.0, help="metres (default 3)")
    scenario.add_argument("--planner", default=None, help="every robot's planner (default: the scenario default)")
    scenario.add_argument("--seed", type=non_negative_int, default=0, help="the scenario's seed (default 0)")
    scenario.add_argument("--name", default=None, help="the scenario's name (default circle-swap-N)")
    scenario.add_argument("-o", "--output", metavar="FILE", default=None, help="write here (default: stdout)")
    scenario.set_defaults(func=scenario_verb)


def scenario_verb(args: argparse.Namespace) -> int:
    from swarm.core.circle_swap import circle_swap_toml
    from swarm.core.scenario import ScenarioError, parse_scenario

    if args.robots < 2:
        raise UsageError(f"--robots {args.robots}: a circle swap needs at least 2 robots")
    try:
        text = circle_swap_toml(
            args.robots, radius=args.radius, moving_step=args.moving_step, sensor_range=args.sensor_range,
            planner=args.planner, seed=args.seed, name=args.name,
        )  # fmt: skip
        parse_scenario(text, source=args.output or "<stdout>")  # what we write must load
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None
    if args.output is None:
        sys.stdout.write(text)
        return 0
    out = Path(args.output)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"--output {out}: cannot write: {exc.strerror}") from None
    print(f"{out}: a circle swap of {args.robots} robots", file=sys.stderr)
    return 0
