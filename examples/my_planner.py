"""A planner of your own, plugged in by name: ``--planner examples.my_planner:Sidestep`` (from the repository's root),
``planner = "examples.my_planner:Sidestep"`` in a scenario, or ``swarm.run(..., planner=...)``. docs/planners.md
explains each part.

Sidestep heads straight for its target, one moving step a tick; when that step would bring it closer than
``margin`` metres to a sensed obstacle (where it will be, at the speed it had) or robot (counted a step larger: it
moves too), it tries the step turned left and right by growing angles and takes the first that keeps the margin
(holding still when none does).

    python -c "import swarm; print(swarm.run('scenarios/paper.toml', planner='examples.my_planner:Sidestep'))"
    swarm run scenarios/paper.toml --planner examples.my_planner:Sidestep   # one agent process per robot
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import swarm


@dataclass(frozen=True)
class SidestepParams:
    """Set in a scenario as ``planner = { name = "examples.my_planner:Sidestep", margin = 0.3 }``."""

    margin: float = 0.2  # metres kept between the robot's surface and anything it senses
    turns: int = 12  # headings tried on each side, 15 degrees apart


class Sidestep(swarm.Planner):
    params_type = SidestepParams

    def __init__(self, body: swarm.RobotBody, params: SidestepParams, rng):
        super().__init__(body, params, rng)
        self._seen: dict[str, np.ndarray] = {}  # obstacle id -> where it was at the last tick

    def plan(self, observation: swarm.Observation) -> swarm.Plan:
        here = np.asarray(observation.position, dtype=float)
        if observation.target is None:
            return swarm.Plan(waypoint=here.copy())  # nothing left to catch: hold
        offset = np.asarray(observation.target, dtype=float) - here
        distance = float(np.hypot(*offset))
        step = min(self.body.moving_step, distance)
        if step == 0.0:
            return swarm.Plan(waypoint=here.copy())
        heading = float(np.arctan2(offset[1], offset[0]))
        # every sensed body as a disc: obstacles, and peers grown by a step (they move this tick too); a lidar
        # robot's returns as points of radius 0
        centres = [self._next_positions(observation.obstacles), observation.peers.positions]
        radii = [observation.obstacles.radii, observation.peers.radii + self.body.moving_step]
        if observation.scan is not None:
            points, _ = observation.scan.points(here, observation.heading)
            centres.append(points)
            radii.append(np.zeros(len(points)))
        centres, radii = np.vstack(centres).reshape(-1, 2), np.concatenate(radii)
        for turn in self._turns():
            angle = heading + turn
            waypoint = here + step * np.array([np.cos(angle), np.sin(angle)])
            gaps = np.hypot(*(centres - waypoint).T) - radii - self.body.radius
            if not len(gaps) or gaps.min() >= self.params.margin:
                return swarm.Plan(waypoint=waypoint, fitness=float(abs(turn)))
        return swarm.Plan(waypoint=here.copy(), trapped=True)

    def _next_positions(self, obstacles: swarm.Sensed) -> np.ndarray:
        """Where each sensed obstacle will be after this tick, if it keeps the velocity it had since the last one
        (a planner is one robot's, kept for the whole run: its memory is its own)."""
        now = np.asarray(obstacles.positions, dtype=float).reshape(-1, 2)
        ahead = np.array([now[k] + (now[k] - self._seen.get(oid, now[k])) for k, oid in enumerate(obstacles.ids)])
        self._seen = {oid: now[k] for k, oid in enumerate(obstacles.ids)}
        return ahead.reshape(-1, 2)

    def _turns(self) -> list[float]:
        """0, then +15°, -15°, +30°, ... up to ``turns`` on each side (the robot's own generator picks which side
        first, so two robots meeting head-on do not both turn the same way)."""
        side = 1.0 if self.rng.random() < 0.5 else -1.0
        angles = [0.0]
        for k in range(1, self.params.turns + 1):
            angles += [side * np.radians(15 * k), -side * np.radians(15 * k)]
        return angles
