"""``orca``: Optimal Reciprocal Collision Avoidance (van den Berg et al. 2011) through the ``pyrvo`` bindings of RVO2.

Each tick the robot builds a small RVO2 simulation of what it senses and takes one step of it for itself:
- itself, as agent 0, at its position with its last velocity, preferring a full step toward the target;
- every sensed peer robot, as an agent at its position with its estimated velocity (ORCA assumes it runs ORCA
  too and so takes half of the avoidance);
- every sensed obstacle, as an agent moving with its estimated velocity (preferred velocity = that velocity);
- every sensed shape, as RVO2's static polygon obstacles where it is now (a polygon counter-clockwise, each
  segment of a wall as the rectangle of its thickness): RVO2 has no moving polygons, so a moving shape is
  avoided as if it stood still this tick.
ORCA gets exactly the observations SOMA gets (no ground truth, the same finite-difference velocity estimates).
What it assumes beyond them: that every other body *reciprocates* — shares the avoidance — which the
obstacles, blind to the robot, do not. Radii carry ``margin`` as a safety buffer.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from swarm.config import spec
from swarm.contracts import Observation, Plan
from swarm.geometry.outline import polygon_area
from swarm.planning.perception import with_scan
from swarm.planning.planners.base import Planner, register_planner
from swarm.planning.planners.greedy import step_toward
from swarm.planning.tracking import ShapeMemory, SurroundingsMemory

__all__ = ["OrcaParams", "OrcaPlanner"]


@dataclass(frozen=True)
class OrcaParams:
    time_horizon: float = spec(5.0, exclusive_min=0.0, doc="ticks ahead that collisions with agents are avoided")
    max_neighbors: int = spec(16, min=1)
    margin: float = spec(0.1, min=0.0, doc="added to every radius (m)")
    perturbation: float = spec(
        0.01, min=0.0, doc="random nudge of the preferred velocity, as a fraction of the top speed"
    )


@register_planner("orca")
class OrcaPlanner(Planner):
    params_type = OrcaParams
    params: OrcaParams

    def __init__(self, body, params, rng):
        super().__init__(body, params, rng)
        import pyrvo  # imported here: only runs that use ORCA need it

        self._rvo = pyrvo
        self._memory = SurroundingsMemory(body.dt)
        self._shapes = ShapeMemory(body.dt)
        self._last: tuple[int, np.ndarray] | None = None

    def plan(self, observation: Observation) -> Plan:
        rvo, body, p = self._rvo, self.body, self.params
        here = np.asarray(observation.position, dtype=float)
        if observation.target is None:
            return Plan(waypoint=here.copy())
        velocity = np.zeros(2)
        if self._last is not None and observation.tick - self._last[0] == 1:
            velocity = (here - self._last[1]) / body.dt
        self._last = (observation.tick, here.copy())
        speed = body.moving_step / body.dt
        goal = step_toward(here, np.asarray(observation.target, dtype=float), body.moving_step)
        preferred = (goal - here) / body.dt
        # As RVO2's own examples do: a tiny random perturbation, so perfect symmetry cannot deadlock the agents.
        angle, size = self.rng.uniform(0.0, 2 * np.pi), self.rng.uniform(0.0, p.perturbation * speed)
        preferred = preferred + size * np.array([np.cos(angle), np.sin(angle)])
        horizon = p.time_horizon * body.dt
        sim = rvo.RVOSimulator(body.dt, 50.0, p.max_neighbors, horizon, horizon, body.radius + p.margin, speed)
        me = sim.add_agent(_pair(here))
        sim.set_agent_velocity(me, _pair(velocity))
        sim.set_agent_pref_velocity(me, _pair(preferred))
        known = self._memory.update(observation.tick, observation.obstacles, observation.peers)
        for position, v, radius in zip(known.positions, known.velocities, known.radii):
            other = sim.add_agent(_pair(position))
            sim.set_agent_radius(other, float(radius) + p.margin)
            sim.set_agent_max_speed(other, max(float(np.hypot(*v)), speed))
            sim.set_agent_velocity(other, _pair(v))
            sim.set_agent_pref_velocity(other, _pair(v))
        shapes = with_scan(
            self._shapes.update(observation.tick, observation.shapes, predict=False), observation, reserve=p.margin
        )
        for vertices, closed, thickness in zip(shapes.vertices, shapes.closed, shapes.thickness):
            for polygon in rvo_polygons(vertices, closed, thickness):
                sim.add_obstacle([_pair(v) for v in polygon])
        if len(shapes):
            sim.process_obstacles()
        sim.do_step()
        x, y = sim.get_agent_position(me).to_tuple()
        return Plan(waypoint=np.array([x, y]))


def rvo_polygons(vertices: np.ndarray, closed: bool, thickness: float) -> list[np.ndarray]:
    """A shape as RVO2 obstacles: counter-clockwise polygons (a wall: one rectangle per segment)."""
    if closed:
        return [vertices if polygon_area(vertices) > 0 else vertices[::-1]]
    if len(vertices) == 1:  # a lone return: a small square around it
        half = max(thickness / 2, 0.01)
        return [vertices[0] + np.array([[-half, -half], [half, -half], [half, half], [-half, half]])]
    if thickness <= 0:  # a thin wall (a map's surface): RVO2's two-point obstacles
        return [np.array([a, b]) for a, b in itertools.pairwise(vertices) if (a != b).any()]
    rectangles = []
    for a, b in itertools.pairwise(vertices):
        along = b - a
        length = np.hypot(*along)
        if length == 0:
            continue
        normal = np.array([-along[1], along[0]]) / length * (thickness / 2)
        rectangles.append(np.array([a - normal, b - normal, b + normal, a + normal]))
    return rectangles


def _pair(v) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))
