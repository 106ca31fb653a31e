"""swarm: robots that flow like water (SOMA on an imaginary map), one OS process per robot over Eclipse Zenoh.

The Python front door::

    import swarm

    result = swarm.run("scenarios/paper.toml", seed=3)  # in this process; processes=True: world + agents
    print(result.outcome, result.ticks, result.collisions)

Names are imported on first use, so ``import swarm`` loads neither Zenoh, nor Rerun, nor numba.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

try:
    __version__ = version("swarm-soma")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

# name -> the module that defines it
_EXPORTS = {
    "Agent": "swarm.cli.custom_agent",
    "load": "swarm.runs",
    "run": "swarm.runs",
    "bench": "swarm.runs",
    "Bench": "swarm.runs",
    "RunError": "swarm.runs",
    "Result": "swarm.result",
    "RobotResult": "swarm.result",
    "Scenario": "swarm.core.scenario",
    "ScenarioError": "swarm.core.scenario",
    "World": "swarm.core.simulation",
    "Planner": "swarm.planning.planners.base",
    "register_planner": "swarm.planning.planners.base",
    "Observation": "swarm.contracts",
    "Plan": "swarm.contracts",
    "RobotBody": "swarm.contracts",
    "Sensed": "swarm.contracts",
    "SensedShapes": "swarm.contracts",
    "Scan": "swarm.contracts",
    "VelocityCommand": "swarm.contracts",
}

__all__ = [
    "Agent",
    "Bench",
    "Observation",
    "Plan",
    "Planner",
    "Result",
    "RobotBody",
    "RobotResult",
    "RunError",
    "Scan",
    "Scenario",
    "ScenarioError",
    "Sensed",
    "SensedShapes",
    "VelocityCommand",
    "World",
    "__version__",
    "bench",
    "load",
    "register_planner",
    "run",
]

if TYPE_CHECKING:
    from swarm.cli.custom_agent import Agent
    from swarm.contracts import Observation, Plan, RobotBody, Scan, Sensed, SensedShapes, VelocityCommand
    from swarm.core.scenario import Scenario, ScenarioError
    from swarm.core.simulation import World
    from swarm.planning.planners.base import Planner, register_planner
    from swarm.result import Result, RobotResult
    from swarm.runs import Bench, RunError, bench, load, run


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'swarm' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
