"""Planners, registered by name; a scenario or the CLI picks one (``planner = { name = "soma" }``)."""

from swarm.contracts import RobotBody
from swarm.planning.planners import greedy as _greedy  # noqa: F401  (each module registers its planner)
from swarm.planning.planners import orca as _orca  # noqa: F401
from swarm.planning.planners import potential as _potential  # noqa: F401
from swarm.planning.planners import soma as _soma  # noqa: F401
from swarm.planning.planners.base import (
    NoParams,
    Planner,
    PlannerNotFound,
    planner_class,
    planner_names,
    register_planner,
)

__all__ = [
    "NoParams",
    "Planner",
    "PlannerNotFound",
    "make_planner",
    "planner_class",
    "planner_names",
    "register_planner",
]


def make_planner(body: RobotBody, planner: str, params, rng) -> Planner:
    return planner_class(planner)(body, params, rng)
