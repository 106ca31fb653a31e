"""``swarm validate``: check scenario files, one line per file."""

from __future__ import annotations

import argparse
import sys
from collections import Counter

from swarm.defaults import Exit

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    validate = verbs.add_parser(
        "validate", help="check scenario files", description="Parse and validate scenario files; one line per file."
    )
    validate.add_argument("scenarios", metavar="SCENARIO", nargs="+")
    validate.set_defaults(func=validate_verb)


def validate_verb(args: argparse.Namespace) -> int:
    """One line per file (errors on stderr, each naming its file as its first word), every file checked."""
    from swarm.core.scenario import ScenarioError, load_scenario
    from swarm.core.scenario_checks import scenario_warnings

    failed = 0
    for path in args.scenarios:
        try:
            scenario = load_scenario(path)
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            failed += 1
            continue
        for warning in scenario_warnings(scenario):
            print(f"warning: {warning}", file=sys.stderr)
        shapes = f" and {len(scenario.shapes)} shape(s)" if scenario.shapes else ""
        extras = []
        if scenario.map is not None:
            height, width = scenario.map.occupied.shape
            extras.append(f"a {width} x {height}-cell map ({len(scenario.map.segments)} surface segments)")
        kinds = Counter(r.kinematics.kind for r in scenario.robots if r.kinematics.kind != "holonomic")
        kinds.update("lidar" for r in scenario.robots if r.sensor.is_lidar)
        extras += [f"{count} {kind}" for kind, count in sorted(kinds.items())]
        print(
            f"{path}: ok: {len(scenario.robots)} robot(s), {len(scenario.obstacles)} obstacle(s){shapes}, "
            f"{len(scenario.targets)} target(s), max {scenario.max_ticks} ticks of {scenario.dt:g} s"
            + "".join(f"; {extra}" for extra in extras)
        )
    return Exit.USAGE if failed else Exit.OK
