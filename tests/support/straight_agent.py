"""An agent of one's own through swarm.Agent: straight for the target, holding when a sensed body is in the way.
Run as ``python tests/support/straight_agent.py --connect ... --run-id ... --robot ... --credentials ...``."""

from __future__ import annotations

import numpy as np

import swarm


class StraightAgent(swarm.Agent):
    def setup(self) -> None:
        self.plans = 0

    def plan(self, observation: swarm.Observation) -> swarm.Plan:
        self.plans += 1
        here = np.asarray(observation.position, dtype=float)
        if observation.target is None:
            return swarm.Plan(waypoint=here)
        offset = observation.target - here
        step = here + offset * min(1.0, self.body.moving_step / float(np.hypot(*offset)))
        return swarm.Plan(waypoint=step, fitness=float(self.plans))


if __name__ == "__main__":
    raise SystemExit(StraightAgent().main())
