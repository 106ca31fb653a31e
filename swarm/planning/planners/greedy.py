"""``greedy``: one full moving step straight at the target, blind to everything else. The floor for steps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.contracts import Observation, Plan
from swarm.planning.planners.base import Planner, register_planner

__all__ = ["GreedyParams", "GreedyPlanner"]


@dataclass(frozen=True)
class GreedyParams:
    pass


@register_planner("greedy")
class GreedyPlanner(Planner):
    params_type = GreedyParams

    def plan(self, observation: Observation) -> Plan:
        here = np.asarray(observation.position, dtype=float)
        if observation.target is None:
            return Plan(waypoint=here.copy())
        return Plan(waypoint=step_toward(here, np.asarray(observation.target, dtype=float), self.body.moving_step))


def step_toward(here: np.ndarray, goal: np.ndarray, step: float) -> np.ndarray:
    offset = goal - here
    distance = float(np.hypot(*offset))
    if distance <= step:
        return goal.copy()
    return here + offset * (step / distance)
