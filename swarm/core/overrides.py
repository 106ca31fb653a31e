"""A scenario with a run's changes applied: another planner, N robots, a seed, a moving step, a time limit. The one
place the command line and ``swarm.load`` / ``swarm.run`` change a scenario, in one order."""

from __future__ import annotations

import dataclasses
from typing import Any

from swarm.core.scaling import scale_robots
from swarm.core.scenario import Scenario

__all__ = ["OVERRIDES", "apply_overrides"]

OVERRIDES = ("planner", "robots", "seed", "moving_step", "max_ticks")


def apply_overrides(
    scenario: Scenario,
    *,
    planner: str | None = None,
    robots: int | None = None,
    seed: int | None = None,
    moving_step: float | None = None,
    max_ticks: int | None = None,
) -> Scenario:
    """``scenario`` driven by ``planner`` (every robot), scaled to ``robots`` robots, then with the seed, moving
    step and time limit given (None: the scenario's own). The changes are recorded on the result
    (``Scenario.overrides``), so a run in other processes can make them again from the file."""
    if planner is not None:
        scenario = scenario.with_planner(planner)
    if robots is not None:
        scenario = scale_robots(scenario, robots)
    scenario = scenario.with_overrides(seed=seed, moving_step=moving_step, max_ticks=max_ticks)
    given: dict[str, Any] = dict(scenario.overrides)
    given.update(
        (name, value)
        for name, value in zip(OVERRIDES, (planner, robots, seed, moving_step, max_ticks))
        if value is not None
    )
    return dataclasses.replace(scenario, overrides=tuple((name, given[name]) for name in OVERRIDES if name in given))
