"""The steps floor: the earliest tick at which *any* planner could catch the target, knowing the future.

A space-time reachability sweep on a grid: the set of centres a robot can occupy at tick k+1 is the set at
tick k dilated by one moving step, minus every centre that overlaps an obstacle at tick k+1 (ground truth,
all obstacles, their true motion). The first tick whose set touches the catch disc is a lower bound on the
steps of every planner that avoids collisions — up to the grid resolution, and checked at ticks only (as the
world does). It answers "how far from optimal is the planner?" and "is a target in N steps possible at all?".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.core.scenario import RobotSpec, Scenario

__all__ = ["FloorResult", "steps_floor"]


@dataclass(frozen=True)
class FloorResult:
    robot: str
    ticks: int | None  # None: not reachable within max_ticks
    resolution: float
    path: np.ndarray  # (ticks+1, 2) one optimal sequence of centres (grid points), empty if unreachable


def _disk_offsets(radius_cells: int) -> list[tuple[int, int]]:
    r = radius_cells
    return [(a, b) for a in range(-r, r + 1) for b in range(-r, r + 1) if a * a + b * b <= r * r]


def _dilate(mask: np.ndarray, offsets: list[tuple[int, int]]) -> np.ndarray:
    out = np.zeros_like(mask)
    n, m = mask.shape
    for a, b in offsets:
        src = mask[max(0, -a) : n - max(0, a), max(0, -b) : m - max(0, b)]
        out[max(0, a) : n - max(0, -a), max(0, b) : m - max(0, -b)] |= src
    return out


def steps_floor(scenario: Scenario, robot: RobotSpec | None = None, resolution: float = 0.05) -> FloorResult:
    """The earliest catch tick of ``robot`` (default: the first) alone among the scenario's obstacles."""
    robot = scenario.robots[0] if robot is None else robot
    if robot.target is None:
        return FloorResult(robot.id, None, resolution, np.zeros((0, 2)))
    xmin, ymin, xmax, ymax = scenario.bounds
    xs = np.arange(xmin + robot.radius, xmax - robot.radius + 1e-9, resolution)
    ys = np.arange(ymin + robot.radius, ymax - robot.radius + 1e-9, resolution)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    target_motion = next(t.motion for t in scenario.targets if t.id == robot.target)
    catch = scenario.catch_radius_of(robot)
    # Grid moves are exact multiples of the resolution; a step a hair longer than the true one would be a
    # bound that is too optimistic, so round the step down.
    offsets = _disk_offsets(int(np.floor(robot.moving_step / resolution + 1e-9)))

    reach = np.zeros(gx.shape, dtype=bool)
    i0 = int(np.argmin(np.abs(xs - robot.start[0])))
    j0 = int(np.argmin(np.abs(ys - robot.start[1])))
    reach[i0, j0] = True
    history = [reach]
    for tick in range(1, scenario.max_ticks + 1):
        t = tick * scenario.dt
        free = np.ones_like(reach)
        for obstacle in scenario.obstacles:
            ox, oy = obstacle.motion.position(t)
            free &= (gx - ox) ** 2 + (gy - oy) ** 2 >= (obstacle.radius + robot.radius) ** 2
        reach = _dilate(reach, offsets) & free
        history.append(reach)
        tx, ty = target_motion.position(t)
        hit = reach & ((gx - tx) ** 2 + (gy - ty) ** 2 <= catch**2)
        if hit.any():
            return FloorResult(robot.id, tick, resolution, _backtrack(history, np.argwhere(hit)[0], offsets, xs, ys))
        if not reach.any():
            break
    return FloorResult(robot.id, None, resolution, np.zeros((0, 2)))


def _backtrack(history, cell, offsets, xs, ys) -> np.ndarray:
    cells = [tuple(cell)]
    n, m = history[0].shape
    for earlier in reversed(history[:-1]):
        i, j = cells[-1]
        for a, b in offsets:
            pi, pj = i - a, j - b
            if 0 <= pi < n and 0 <= pj < m and earlier[pi, pj]:
                cells.append((pi, pj))
                break
    cells.reverse()
    return np.array([[xs[i], ys[j]] for i, j in cells])
