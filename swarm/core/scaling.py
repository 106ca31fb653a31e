"""``--robots N``: scale a scenario's swarm to N robots by a documented, deterministic rule (this one; a scenario
with ``scale = "circle"`` is re-laid as a wider circle swap instead: swarm.core.circle_swap).

- N ≤ the robots declared: the first N robots are kept as they are.
- N > declared: the declared robots are kept and robots are added, each a copy of the *first* robot (radius,
  sensor range, moving step, planner) with id ``r<k>`` (the next free k). Their starts are the cells of a square
  grid of pitch ``2·radius + gap`` (gap 1 m) around the centroid of the declared starts, nearest cells first;
  a cell is skipped when the robot would leave the bounds or come within ``gap`` of another robot, of an
  obstacle's position at t = 0, of a shape as it stands at t = 0 or of the map's occupied cells.
- Targets: added robot j (counting from 0) takes the scenario's targets in turn, target j mod T in file order,
  so one target is shared by everybody and K targets are spread evenly.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from swarm.core.circle_swap import scale_circle
from swarm.core.scenario import RobotSpec, Scenario, ScenarioError
from swarm.core.shapes import ShapeSet
from swarm.geometry.outline import signed_distances

__all__ = ["GAP", "scale_robots"]

GAP = 1.0  # metres of free space kept around every generated start


def scale_robots(scenario: Scenario, count: int) -> Scenario:
    if scenario.scale == "circle":
        return scale_circle(scenario, count)
    if count < 1:
        raise ScenarioError(f"--robots must be >= 1, got {count}")
    declared = list(scenario.robots)
    if count <= len(declared):
        return dataclasses.replace(scenario, robots=tuple(declared[:count]))
    template = declared[0]
    pitch = 2 * template.radius + GAP
    placed = [(np.array(r.start), r.radius) for r in declared]
    obstacles = [(o.motion.position(0.0), o.radius) for o in scenario.obstacles]
    centre = np.mean([r.start for r in declared], axis=0)
    used = {r.id for r in declared}
    targets = [t.id for t in scenario.targets]
    xmin, ymin, xmax, ymax = scenario.bounds
    added: list[RobotSpec] = []
    next_index = 0
    for cell in _cells_nearest_first(centre, pitch, max_cells=100 * count + 1000):
        if len(declared) + len(added) == count:
            break
        r = template.radius
        if not (xmin + r <= cell[0] <= xmax - r and ymin + r <= cell[1] <= ymax - r):
            continue
        if any(np.hypot(*(cell - p)) < pr + r + GAP for p, pr in placed + obstacles):
            continue
        if _near_a_surface(scenario, cell, r + GAP):
            continue
        while f"r{next_index}" in used:
            next_index += 1
        robot_id = f"r{next_index}"
        used.add(robot_id)
        target = targets[len(added) % len(targets)] if targets else None
        added.append(dataclasses.replace(template, id=robot_id, start=(float(cell[0]), float(cell[1])), target=target))
        placed.append((cell, r))
    if len(declared) + len(added) < count:
        raise ScenarioError(
            f"{scenario.source}: --robots {count}: only room for {len(declared) + len(added)} robots inside the bounds"
        )
    return dataclasses.replace(scenario, robots=tuple(declared + added))


def _near_a_surface(scenario: Scenario, cell: np.ndarray, clearance: float) -> bool:
    """The cell is closer than ``clearance`` to a shape (as it stands at t = 0) or to the map's occupied cells."""
    if scenario.map is not None and scenario.map.distance_at(cell[None, :])[0] < clearance:
        return True
    if scenario.shapes:
        outline, _ = ShapeSet(scenario.shapes).at(
            np.array([s.motion.position(0.0) for s in scenario.shapes], dtype=float), 0.0
        )
        return bool((signed_distances(cell[:1], cell[1:], outline) < clearance).any())
    return False


def _cells_nearest_first(centre: np.ndarray, pitch: float, max_cells: int):
    """Grid points centre + pitch·(i, j), in rings of growing Chebyshev radius, each ring sorted by distance."""
    radius = 0
    produced = 0
    while produced < max_cells:
        ring = [
            (i, j)
            for i in range(-radius, radius + 1)
            for j in range(-radius, radius + 1)
            if max(abs(i), abs(j)) == radius
        ]
        ring.sort(key=lambda ij: (math.hypot(*ij), math.atan2(ij[1], ij[0])))
        for i, j in ring:
            produced += 1
            yield centre + pitch * np.array([i, j], dtype=float)
        radius += 1
