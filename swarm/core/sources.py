"""A scenario from wherever a user has it: a file path or TOML text, with a run's overrides applied."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from swarm.core.overrides import OVERRIDES, apply_overrides
from swarm.core.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from swarm.planning.planners import PlannerNotFound

__all__ = ["is_path", "load"]


def load(source: str | Path, **overrides: Any) -> Scenario:
    """A scenario from a file path or from TOML text, with ``planner``, ``robots``, ``seed``, ``moving_step``,
    ``max_ticks`` applied (any of them; None: the scenario's own). Errors: ``swarm.ScenarioError``, one line."""
    unknown = sorted(set(overrides) - set(OVERRIDES))
    if unknown:
        raise TypeError(f"unknown override(s) {', '.join(unknown)} (known: {', '.join(OVERRIDES)})")
    if is_path(source):
        scenario = load_scenario(source)
    elif isinstance(source, str):
        scenario = parse_scenario(source, source="<text>")
    else:
        raise TypeError(f"a scenario is a path or TOML text, not {type(source).__name__}")
    try:
        return apply_overrides(scenario, **overrides)
    except PlannerNotFound as exc:
        raise ScenarioError(f"{scenario.source}: {exc}") from None


def is_path(source: Any) -> bool:
    """A scenario given as a file (a Path, or a one-line string naming a file or a .toml) rather than TOML text."""
    if isinstance(source, Path):
        return True
    return isinstance(source, str) and "\n" not in source and (source.endswith(".toml") or Path(source).is_file())
