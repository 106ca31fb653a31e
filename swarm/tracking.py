"""A robot's memory of the bodies it has sensed: velocity estimates and recall of bodies out of view.

Only what the robot's own sensors reported goes in; there is no ground truth here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .observation import Sensed

__all__ = ["BodyMemory", "Recalled", "Surroundings", "SurroundingsMemory"]


@dataclass(frozen=True)
class Recalled:
    ids: tuple[str, ...]
    positions: np.ndarray  # (k, 2) now, or extrapolated for bodies out of view
    velocities: np.ndarray  # (k, 2) estimated
    radii: np.ndarray  # (k,)
    in_view: np.ndarray  # (k,) bool: sensed at this tick
    still: np.ndarray  # (k,) bool: seen standing still over two sightings (one sighting proves nothing)


class BodyMemory:
    """Velocity by finite difference of the two latest sightings; recall of bodies out of view.

    - A body seen for the first time (or after more than ``max_gap`` ticks unseen) has velocity zero: no
      evidence of motion yet. Exact for linear motion; lags a curved path by one tick.
    - A body out of view that was standing still is recalled for ``recall`` ticks after its last sighting, where
      it was. A moving one is recalled only for ``extrapolate`` ticks, moved on by its velocity: beyond that
      nobody knows where it went, and a stale hill would block a free way.
    """

    STILL = 1e-3  # m per tick: slower than this counts as standing still

    def __init__(self, dt: float, *, recall: int = 0, extrapolate: int = 5, max_gap: int = 3):
        self.dt = dt
        self.recall = recall
        self.extrapolate = extrapolate
        self.max_gap = max_gap
        # id → (tick last seen, position, velocity, radius, whether the velocity is measured)
        self._bodies: dict[str, tuple[int, tuple[float, float], tuple[float, float], float, bool]] = {}

    def update(self, tick: int, sensed: Sensed, prefix: str = "") -> Recalled:
        # Plain floats, not numpy scalars: this runs per body per tick and numpy's per-call cost dominates.
        positions = np.asarray(sensed.positions, dtype=float).reshape(-1, 2).tolist()
        radii = np.asarray(sensed.radii, dtype=float).reshape(-1).tolist()
        bodies = self._bodies
        seen = set()
        for raw_id, (x, y), radius in zip(sensed.ids, positions, radii):
            body_id = prefix + raw_id
            seen.add(body_id)
            velocity, measured = (0.0, 0.0), False
            previous = bodies.get(body_id)
            if previous is not None and 0 < tick - previous[0] <= self.max_gap:
                elapsed = (tick - previous[0]) * self.dt
                velocity, measured = ((x - previous[1][0]) / elapsed, (y - previous[1][1]) / elapsed), True
            bodies[body_id] = (tick, (x, y), velocity, radius, measured)
        horizon = max(self.recall, self.max_gap)
        if len(bodies) > len(seen):
            for body_id in [i for i, entry in bodies.items() if tick - entry[0] > horizon]:
                del bodies[body_id]

        ids, pos, vel, rad, view, still = [], [], [], [], [], []
        for body_id, (last, (x, y), (vx, vy), radius, measured) in bodies.items():
            age = tick - last
            standing = measured and math.hypot(vx, vy) * self.dt <= self.STILL
            if age and age > (self.recall if standing else self.extrapolate):
                continue
            ahead = min(age, self.extrapolate) * self.dt
            ids.append(body_id)
            pos.append((x + vx * ahead, y + vy * ahead))
            vel.append((vx, vy))
            rad.append(radius)
            view.append(age == 0)
            still.append(standing)
        return Recalled(
            tuple(ids),
            np.array(pos, dtype=float).reshape(-1, 2),
            np.array(vel, dtype=float).reshape(-1, 2),
            np.array(rad, dtype=float),
            np.array(view, dtype=bool),
            np.array(still, dtype=bool),
        )


@dataclass(frozen=True)
class Surroundings:
    """Every body a robot knows of this tick: sensed or recalled obstacles first, then its peers."""

    ids: tuple[str, ...]  # peers' ids are prefixed "robot:"
    positions: np.ndarray  # (k, 2)
    velocities: np.ndarray  # (k, 2) estimated
    radii: np.ndarray  # (k,)
    still: np.ndarray  # (k,) bool
    is_peer: np.ndarray  # (k,) bool


class SurroundingsMemory:
    """The two memories a planner keeps: obstacles (recalled out of view for ``recall`` ticks if still) and peers
    (never recalled: they move as fast as we do)."""

    def __init__(self, dt: float, recall: int = 0):
        self.obstacles = BodyMemory(dt, recall=recall)
        self.peers = BodyMemory(dt)

    def update(self, tick: int, obstacles: Sensed, peers: Sensed) -> Surroundings:
        o = self.obstacles.update(tick, obstacles)
        p = self.peers.update(tick, peers, prefix="robot:")
        return Surroundings(
            ids=o.ids + p.ids,
            positions=np.concatenate([o.positions, p.positions]),
            velocities=np.concatenate([o.velocities, p.velocities]),
            radii=np.concatenate([o.radii, p.radii]),
            still=np.concatenate([o.still, p.still]),
            is_peer=np.arange(len(o.ids) + len(p.ids)) >= len(o.ids),
        )
