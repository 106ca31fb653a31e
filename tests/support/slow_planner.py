"""A planner whose first plan takes 3 s of CPU with the GIL held (a busy loop in Python), then heads straight for
its target: for the test that a slow plan keeps its agent's Zenoh link and join."""

from __future__ import annotations

import time

import numpy as np

import swarm

__all__ = ["Busy", "Hang"]

FIRST_PLAN_S = 3.0


class Busy(swarm.Planner):
    def plan(self, observation: swarm.Observation) -> swarm.Plan:
        if observation.tick == 0:
            end, spins = time.perf_counter() + FIRST_PLAN_S, 0
            while time.perf_counter() < end:
                spins += 1
        here = np.asarray(observation.position, dtype=float)
        if observation.target is None:
            return swarm.Plan(waypoint=here.copy())
        offset = observation.target - here
        return swarm.Plan(waypoint=here + offset * min(1.0, self.body.moving_step / float(np.hypot(*offset))))


class Hang(Busy):
    """Answers tick 0, then never again (sleeps through the test's timeout)."""

    def plan(self, observation: swarm.Observation) -> swarm.Plan:
        if observation.tick >= 1:
            time.sleep(120.0)
        return Busy.plan(self, observation) if observation.tick else self._straight(observation)

    def _straight(self, observation: swarm.Observation) -> swarm.Plan:
        here = np.asarray(observation.position, dtype=float)
        offset = observation.target - here
        return swarm.Plan(waypoint=here + offset * min(1.0, self.body.moving_step / float(np.hypot(*offset))))
