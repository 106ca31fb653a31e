"""Planners that take their time, for the tests of slow plans over Zenoh: each heads straight for its target."""

from __future__ import annotations

import time

import numpy as np

import swarm

__all__ = ["Busy", "Hang"]

FIRST_PLAN_S = 3.0


def _straight(planner: swarm.Planner, observation: swarm.Observation) -> swarm.Plan:
    here = np.asarray(observation.position, dtype=float)
    if observation.target is None:
        return swarm.Plan(waypoint=here.copy())
    offset = observation.target - here
    return swarm.Plan(waypoint=here + offset * min(1.0, planner.body.moving_step / float(np.hypot(*offset))))


class Busy(swarm.Planner):
    """Its first plan takes 3 s of CPU with the GIL held (a busy loop in Python)."""

    def plan(self, observation: swarm.Observation) -> swarm.Plan:
        if observation.tick == 0:
            end, spins = time.perf_counter() + FIRST_PLAN_S, 0
            while time.perf_counter() < end:
                spins += 1
        return _straight(self, observation)


class Hang(swarm.Planner):
    """Answers tick 0, then never again (sleeps through the test's timeout)."""

    def plan(self, observation: swarm.Observation) -> swarm.Plan:
        if observation.tick >= 1:
            time.sleep(120.0)
        return _straight(self, observation)
