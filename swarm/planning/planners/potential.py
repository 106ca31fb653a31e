"""``potential``: the classic artificial potential field (Khatib 1986), descending its gradient one step a tick.

Attraction of constant magnitude ``k_att`` toward the target; each sensed body within ``influence`` m (surface to
surface) repels with ``k_rep · (1/d − 1/influence) / d²`` along the line from it, d the gap (a shape: from its
surface point closest to the robot). The robot moves one
moving step along the total force — or less, in proportion, when the force is weaker than ``k_att`` (it slows
down where forces cancel). It has no notion of a trap: in a local minimum it stalls, which is the point of the
comparison with SOMA's trap escape. Bodies are placed at their predicted positions, as SOMA's are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.config import spec
from swarm.contracts import Observation, Plan
from swarm.geometry.outline import closest_points, signed_distances
from swarm.planning.perception import with_scan
from swarm.planning.planners.base import Planner, register_planner
from swarm.planning.tracking import ShapeMemory, SurroundingsMemory

__all__ = ["PotentialParams", "PotentialPlanner"]


@dataclass(frozen=True)
class PotentialParams:
    k_att: float = spec(1.0, exclusive_min=0.0, doc="attraction toward the target")
    k_rep: float = spec(1.0, min=0.0, doc="repulsion gain")
    influence: float = spec(2.0, exclusive_min=0.0, doc="bodies farther than this (surface gap, m) do not repel")


@register_planner("potential")
class PotentialPlanner(Planner):
    params_type = PotentialParams
    params: PotentialParams

    def __init__(self, body, params, rng):
        super().__init__(body, params, rng)
        self._memory = SurroundingsMemory(body.dt)
        self._shapes = ShapeMemory(body.dt)

    def plan(self, observation: Observation) -> Plan:
        here = np.asarray(observation.position, dtype=float)
        if observation.target is None:
            return Plan(waypoint=here.copy())
        p = self.params
        to_target = np.asarray(observation.target, dtype=float) - here
        distance = float(np.hypot(*to_target))
        if distance < 1e-12:
            return Plan(waypoint=here.copy())
        force = p.k_att * to_target / distance
        known = self._memory.update(observation.tick, observation.obstacles, observation.peers)
        centres = known.positions + known.velocities * self.body.dt
        radii = known.radii
        if len(radii):
            away = here - centres
            centre_distance = np.maximum(np.hypot(away[:, 0], away[:, 1]), 1e-9)
            gap = np.maximum(centre_distance - radii - self.body.radius, 1e-3)
            push = np.where(gap < p.influence, p.k_rep * (1.0 / gap - 1.0 / p.influence) / gap**2, 0.0)
            force = force + _weighted_sum(push / centre_distance, away)
        shapes = with_scan(self._shapes.update(observation.tick, observation.shapes), observation)
        if len(shapes):
            # a shape repels from its closest point, as a disc from its centre (outward when the centre is inside)
            outline = shapes.outline()
            x, y = here[:1], here[1:]
            surface = signed_distances(x, y, outline)[:, 0]
            away = (here - closest_points(x, y, outline)[:, 0]) * np.sign(surface)[:, None]
            length = np.maximum(np.hypot(away[:, 0], away[:, 1]), 1e-9)
            gap = np.maximum(surface - self.body.radius, 1e-3)
            push = np.where(gap < p.influence, p.k_rep * (1.0 / gap - 1.0 / p.influence) / gap**2, 0.0)
            force = force + _weighted_sum(push / length, away)
        magnitude = float(np.hypot(*force))
        if magnitude < 1e-12:
            return Plan(waypoint=here.copy())
        length = self.body.moving_step * min(1.0, magnitude / p.k_att)
        return Plan(waypoint=here + force / magnitude * min(length, distance))


def _weighted_sum(weights: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """sum_k weights[k] * vectors[k], added in order: not ``weights @ vectors``, whose BLAS kernel (chosen for the
    CPU it runs on) fuses and orders the products its own way, so that the same seed gave other trajectories on
    another machine."""
    return (weights[:, None] * vectors).sum(axis=0)
