"""A verb's scenario: the file loaded, the command line's overrides applied, its warnings printed."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from swarm.cli.planners import one_planner
from swarm.process.options import ScenarioOverrides

if TYPE_CHECKING:
    from swarm.core.scenario import Scenario

__all__ = ["load"]


def load(args: argparse.Namespace, *, warn: bool = False, planner: bool = True) -> Scenario:
    """``args.scenario`` with ``--robots --seed --moving-step --max-ticks`` applied, and ``--planner`` unless
    ``planner`` is False (a verb that resolves it itself); ``warn``: print the scenario's warnings."""
    from swarm.core.overrides import apply_overrides
    from swarm.core.scenario import load_scenario
    from swarm.core.scenario_checks import scenario_warnings

    overrides = ScenarioOverrides.from_args(args)
    scenario = apply_overrides(
        load_scenario(args.scenario),
        planner=one_planner(overrides.planner) if planner and overrides.planner is not None else None,
        robots=overrides.robots,
        seed=overrides.seed,
        moving_step=overrides.moving_step,
        max_ticks=overrides.max_ticks,
    )
    if warn:
        for warning in scenario_warnings(scenario):
            print(f"warning: {warning}", file=sys.stderr)
    return scenario
