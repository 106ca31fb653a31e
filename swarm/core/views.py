"""What every robot senses at one tick, in flat arrays: the world computes it for all robots at once
(:meth:`swarm.core.simulation.World.views`), the world process encodes each robot's ``sense`` straight from it
(:mod:`swarm.protocol.sense_codec`), and :meth:`Views.observation` gives one robot's :class:`Observation` for a planner
in the same process. Robot i's share of a list is ``index[start[i]:start[i + 1]]`` (compressed rows)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.contracts import NO_SHAPES, Observation, Scan, Sensed, SensedShapes
from swarm.ids import map_segment_id

__all__ = ["Rows", "Views"]


@dataclass(frozen=True)
class Rows:
    """For each of n robots, a list of indices: robot i's is ``index[start[i]:start[i + 1]]``, increasing."""

    start: np.ndarray  # (n + 1,) int
    index: np.ndarray  # (k,) int

    @classmethod
    def of(cls, rows: np.ndarray, index: np.ndarray, n: int) -> Rows:
        """From (row, index) pairs sorted by row (then index)."""
        return cls(np.searchsorted(rows, np.arange(n + 1)), np.asarray(index, dtype=np.int64))

    @classmethod
    def of_mask(cls, mask: np.ndarray) -> Rows:
        rows, columns = np.nonzero(mask)
        return cls.of(rows, columns, mask.shape[0])

    def of_robot(self, i: int) -> np.ndarray:
        return self.index[self.start[i] : self.start[i + 1]]


@dataclass(frozen=True)
class Views:
    tick: int
    time: float
    robot_ids: tuple[str, ...]
    positions: np.ndarray  # (n, 2)
    headings: np.ndarray  # (n,)
    velocities: np.ndarray  # (n, 2) m/s: each robot's move over the last tick / dt
    radii: np.ndarray  # (n,)
    targets: np.ndarray  # (n, 2): the position of each robot's target; rows without one: NaN
    has_target: np.ndarray  # (n,) bool: it has a target that is not caught
    obstacle_ids: tuple[str, ...]
    obstacle_positions: np.ndarray  # (m, 2) at this tick
    obstacle_velocities: np.ndarray  # (m, 2) m/s: each one's move over the last tick / dt
    obstacle_radii: np.ndarray  # (m,)
    obstacles: Rows  # the disc obstacles each robot senses
    peers: Rows  # the robots each robot senses
    shape_ids: tuple[str, ...]
    shape_vertices: list[np.ndarray]  # each shape's vertices at this tick
    shape_closed: tuple[bool, ...]
    shape_thickness: tuple[float, ...]
    shapes: Rows  # the shapes each robot senses
    map_segments: np.ndarray  # (S, 2, 2): the map's surface (S = 0 without a map)
    map_pieces: Rows  # the map segments each robot senses
    scans: dict[int, Scan]  # lidar robots (active ones): their scan; they sense nothing else
    lidar: np.ndarray  # (n,) bool

    def observation(self, i: int) -> Observation:
        """Robot i's view as a planner takes it."""
        here = self.positions[i].copy()
        target = self.targets[i].copy() if self.has_target[i] else None
        heading = float(self.headings[i])
        if self.lidar[i]:
            return Observation(self.tick, self.time, self.robot_ids[i], here, target, heading=heading,
                               scan=self.scans.get(i))  # fmt: skip
        seen, peers = self.obstacles.of_robot(i), self.peers.of_robot(i)
        return Observation(
            tick=self.tick,
            time=self.time,
            robot_id=self.robot_ids[i],
            position=here,
            target=target,
            obstacles=Sensed(
                tuple(self.obstacle_ids[k] for k in seen.tolist()),
                self.obstacle_positions[seen],
                self.obstacle_radii[seen],
                self.obstacle_velocities[seen],
            ),
            peers=Sensed(
                tuple(self.robot_ids[k] for k in peers.tolist()),
                self.positions[peers],
                self.radii[peers],
                self.velocities[peers],
            ),
            shapes=self._shapes(i),
            heading=heading,
        )

    def _shapes(self, i: int) -> SensedShapes:
        which, pieces = self.shapes.of_robot(i).tolist(), self.map_pieces.of_robot(i).tolist()
        if not which and not pieces:
            return NO_SHAPES
        return SensedShapes(
            tuple(self.shape_ids[k] for k in which) + tuple(map_segment_id(k) for k in pieces),
            tuple(self.shape_vertices[k].copy() for k in which) + tuple(self.map_segments[k].copy() for k in pieces),
            tuple(self.shape_closed[k] for k in which) + (False,) * len(pieces),
            tuple(self.shape_thickness[k] for k in which) + (0.0,) * len(pieces),
        )
