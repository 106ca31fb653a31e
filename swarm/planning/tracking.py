"""A robot's memory of the bodies it has sensed: velocity estimates and recall of bodies out of view.

Only what the robot's own sensors reported goes in; there is no ground truth here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm.contracts import Sensed, SensedShapes
from swarm.geometry.outline import Outline, pieces

__all__ = [
    "BodyMemory",
    "KnownShapes",
    "PieceMemory",
    "PointTracker",
    "Recalled",
    "ShapeMemory",
    "SurfacePieces",
    "Surroundings",
    "SurroundingsMemory",
]


@dataclass(frozen=True)
class Recalled:
    ids: tuple[str, ...]
    positions: np.ndarray  # (k, 2) now, or extrapolated for bodies out of view
    velocities: np.ndarray  # (k, 2) estimated
    radii: np.ndarray  # (k,)
    in_view: np.ndarray  # (k,) bool: sensed at this tick
    still: np.ndarray  # (k,) bool: seen standing still over two sightings (one sighting proves nothing)


def _finite_difference(
    then: int, was: tuple[float, float], tick: int, now: tuple[float, float], dt: float, max_gap: int
) -> tuple[float, float] | None:
    """Velocity between two sightings, or None when they are not 1 … ``max_gap`` ticks apart (no evidence)."""
    if not 0 < tick - then <= max_gap:
        return None
    elapsed = (tick - then) * dt
    return (now[0] - was[0]) / elapsed, (now[1] - was[1]) / elapsed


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
        # id → (tick last seen, position, velocity, radius, whether a measured velocity says it stands still)
        self._bodies: dict[str, tuple[int, tuple[float, float], tuple[float, float], float, bool]] = {}

    def update(self, tick: int, sensed: Sensed, prefix: str = "") -> Recalled:
        # Plain floats, not numpy scalars, and the rule of _finite_difference written out: this runs per body per
        # tick, and function calls and numpy's per-call cost are what it costs
        positions = np.asarray(sensed.positions, dtype=float).reshape(-1, 2).tolist()
        radii = np.asarray(sensed.radii, dtype=float).reshape(-1).tolist()
        bodies = self._bodies
        dt, max_gap, still = self.dt, self.max_gap, self.STILL
        for raw_id, (x, y), radius in zip(sensed.ids, positions, radii):
            body_id = prefix + raw_id
            previous = bodies.get(body_id)
            if previous is not None and 0 < tick - previous[0] <= max_gap:
                elapsed = (tick - previous[0]) * dt
                vx, vy = (x - previous[1][0]) / elapsed, (y - previous[1][1]) / elapsed
                bodies[body_id] = (tick, (x, y), (vx, vy), radius, math.hypot(vx, vy) * dt <= still)
            else:  # no evidence of motion yet: velocity zero, and not known to stand still
                bodies[body_id] = (tick, (x, y), (0.0, 0.0), radius, False)
        horizon = max(self.recall, max_gap)
        if len(bodies) > len(set(sensed.ids)):
            for body_id in [i for i, entry in bodies.items() if tick - entry[0] > horizon]:
                del bodies[body_id]

        ids, rows, flags = [], [], []
        recall, extrapolate = self.recall, self.extrapolate
        for body_id, (last, (x, y), (vx, vy), radius, standing) in bodies.items():
            age = tick - last
            if age and age > (recall if standing else extrapolate):
                continue
            ahead = min(age, extrapolate) * dt
            ids.append(body_id)
            rows.append((x + vx * ahead, y + vy * ahead, vx, vy, radius))
            flags.append((age == 0, standing))
        # one array per kind, sliced: numpy's per-call cost, not the data, is what this costs
        table = np.array(rows, dtype=float).reshape(-1, 5)
        flag_table = np.array(flags, dtype=bool).reshape(-1, 2)
        return Recalled(tuple(ids), table[:, 0:2], table[:, 2:4], table[:, 4], flag_table[:, 0], flag_table[:, 1])


class PointTracker:
    """One body's velocity by finite difference of its two latest sightings (the rule of :class:`BodyMemory`:
    zero at the first sighting and after more than ``max_gap`` ticks unseen), for a single point: the target."""

    def __init__(self, dt: float, *, max_gap: int = 3):
        self.dt = dt
        self.max_gap = max_gap
        self._last: tuple[int, tuple[float, float]] | None = None

    def update(self, tick: int, x: float, y: float) -> tuple[float, float]:
        """Record a sighting; the velocity estimate (m/s)."""
        velocity = (
            None
            if self._last is None
            else _finite_difference(self._last[0], self._last[1], tick, (x, y), self.dt, self.max_gap)
        )
        self._last = (tick, (x, y))
        return velocity or (0.0, 0.0)


@dataclass(frozen=True)
class Surroundings:
    """Every body a robot knows of this tick: sensed or recalled obstacles first, then its peers."""

    ids: tuple[str, ...]  # peers' ids are prefixed "robot:"
    positions: np.ndarray  # (k, 2)
    velocities: np.ndarray  # (k, 2) estimated
    radii: np.ndarray  # (k,)
    still: np.ndarray  # (k,) bool
    is_peer: np.ndarray  # (k,) bool
    peers_from: int | None = None  # the peers are the rows from this one on (None: wherever is_peer says)

    @property
    def has_peers(self) -> bool:
        return self.peers_from is not None or bool(self.is_peer.any())

    @property
    def has_obstacles(self) -> bool:
        return self.peers_from > 0 if self.peers_from is not None else not bool(self.is_peer.all())

    @property
    def peer_rows(self) -> slice | np.ndarray:
        """Index of the peers' rows: a slice when they are the last rows (a view, cheaper than the mask's copy)."""
        return self.is_peer if self.peers_from is None else slice(self.peers_from, None)

    def peer_ids(self) -> tuple[str, ...]:
        if self.peers_from is not None:
            return self.ids[self.peers_from :]
        return tuple(i for i, peer in zip(self.ids, self.is_peer.tolist()) if peer)


class SurroundingsMemory:
    """The two memories a planner keeps: obstacles (recalled out of view for ``recall`` ticks if still) and peers
    (never recalled: they move as fast as we do)."""

    def __init__(self, dt: float, recall: int = 0):
        self.obstacles = BodyMemory(dt, recall=recall)
        self.peers = BodyMemory(dt)

    def update(self, tick: int, obstacles: Sensed, peers: Sensed) -> Surroundings:
        o = self.obstacles.update(tick, obstacles)
        p = self.peers.update(tick, peers, prefix="robot:")
        if not p.ids:
            return Surroundings(o.ids, o.positions, o.velocities, o.radii, o.still, np.zeros(len(o.ids), dtype=bool))
        if not o.ids:  # peers only (a swarm in the open): nothing to join
            return Surroundings(p.ids, p.positions, p.velocities, p.radii, p.still, np.ones(len(p.ids), dtype=bool), 0)
        return Surroundings(
            ids=o.ids + p.ids,
            positions=np.concatenate([o.positions, p.positions]),
            velocities=np.concatenate([o.velocities, p.velocities]),
            radii=np.concatenate([o.radii, p.radii]),
            still=np.concatenate([o.still, p.still]),
            is_peer=np.arange(len(o.ids) + len(p.ids)) >= len(o.ids),
            peers_from=len(o.ids),
        )


@dataclass(frozen=True)
class KnownShapes:
    """The shapes a robot knows of this tick (sensed, or recalled by the rules of :class:`BodyMemory`), each placed
    where its vertices' mean is predicted to be one tick ahead (translation only: a shape's turning is not
    estimated)."""

    ids: tuple[str, ...]
    vertices: tuple[np.ndarray, ...]
    closed: tuple[bool, ...]
    thickness: tuple[float, ...]
    still: np.ndarray  # (k,) bool

    def __len__(self) -> int:
        return len(self.ids)

    def outline(self) -> Outline:
        return Outline.of(self.vertices, self.closed, [t / 2 for t in self.thickness])


NO_KNOWN_SHAPES = KnownShapes((), (), (), (), np.zeros(0, dtype=bool))


class ShapeMemory:
    """Velocity and recall of sensed shapes, tracked by the mean of their vertices."""

    def __init__(self, dt: float, recall: int = 0):
        self._anchors = BodyMemory(dt, recall=recall)
        self._last: dict[str, tuple[np.ndarray, np.ndarray, bool, float]] = {}  # vertices, their mean, closed, t

    def update(self, tick: int, sensed: SensedShapes, predict: bool = True) -> KnownShapes:
        if not len(sensed) and not self._last:
            return NO_KNOWN_SHAPES
        means = np.array([v.mean(axis=0) for v in sensed.vertices], dtype=float).reshape(-1, 2)
        for shape_id, vertices, mean, closed, thickness in zip(
            sensed.ids, sensed.vertices, means, sensed.closed, sensed.thickness
        ):
            self._last[shape_id] = (vertices, mean, closed, thickness)
        recalled = self._anchors.update(tick, Sensed(sensed.ids, means, np.zeros(len(sensed.ids))))
        if len(self._last) > len(recalled.ids):
            self._last = {i: self._last[i] for i in recalled.ids}
        ahead = recalled.positions + recalled.velocities * self._anchors.dt if predict else recalled.positions
        vertices, closed, thickness = [], [], []
        for shape_id, where in zip(recalled.ids, ahead):
            points, mean, is_closed, t = self._last[shape_id]
            vertices.append(points + (where - mean))
            closed.append(is_closed)
            thickness.append(t)
        return KnownShapes(recalled.ids, tuple(vertices), tuple(closed), tuple(thickness), recalled.still)


@dataclass(frozen=True)
class SurfacePieces:
    """Straight pieces of the shapes' surfaces on a robot's map: ``segments[k]`` runs from ``[k, 0]`` to ``[k, 1]``,
    its surface ``half_thickness[k]`` from that line (a wall's; 0 for a polygon's edge)."""

    ids: tuple[str, ...]  # "<shape>#<k>": the k-th piece along the shape's boundary
    segments: np.ndarray  # (n, 2, 2)
    half_thickness: np.ndarray  # (n,)
    still: np.ndarray  # (n,) bool

    def __len__(self) -> int:
        return len(self.ids)

    def outline(self) -> Outline:
        return Outline.of_segments(self.segments, self.half_thickness)


NO_PIECES = SurfacePieces((), np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0, dtype=bool))


class PieceMemory:
    """The pieces of shapes' surfaces a robot has sensed: every piece within its sensor range now, and the pieces
    of shapes standing still that it sensed within the last ``recall`` ticks (a moving shape's pieces only while
    in range: where they were is no longer where they are)."""

    def __init__(self, recall: int, longest: float):
        self.recall = recall
        self.longest = longest
        self._seen: dict[str, tuple[int, np.ndarray, float, bool]] = {}  # id -> tick, segment, half-thickness, still
        self._cuts: dict[tuple[str, bytes], np.ndarray] = {}

    def _cut(self, shape_id: str, vertices: np.ndarray, closed: bool) -> np.ndarray:
        key = (shape_id, vertices.tobytes())
        cut = self._cuts.get(key)
        if cut is None:
            if len(self._cuts) > 4096:
                self._cuts.clear()
            cut = self._cuts[key] = pieces(vertices, closed, self.longest)
        return cut

    def update(self, tick: int, shapes: KnownShapes, here: np.ndarray, sensor_range: float) -> SurfacePieces:
        if not len(shapes) and not self._seen:
            return NO_PIECES
        x, y = float(here[0]), float(here[1])
        seen = self._seen
        for shape_id, vertices, closed, thickness, still in zip(
            shapes.ids, shapes.vertices, shapes.closed, shapes.thickness, shapes.still
        ):
            cut = self._cut(shape_id, vertices, closed)
            a, e = cut[:, 0], cut[:, 1] - cut[:, 0]
            t = np.clip(((x - a[:, 0]) * e[:, 0] + (y - a[:, 1]) * e[:, 1]) / (e * e).sum(axis=1), 0.0, 1.0)
            gap = np.hypot(x - a[:, 0] - t * e[:, 0], y - a[:, 1] - t * e[:, 1]) - thickness / 2
            for k in np.flatnonzero(gap <= sensor_range).tolist():
                seen[f"{shape_id}#{k}"] = (tick, cut[k], thickness / 2, bool(still))
        kept = {i: v for i, v in seen.items() if tick - v[0] <= (self.recall if v[3] else 0)}
        self._seen = kept
        if not kept:
            return NO_PIECES
        rows = list(kept.values())
        return SurfacePieces(
            tuple(kept),
            np.array([r[1] for r in rows], dtype=float),
            np.array([r[2] for r in rows], dtype=float),
            np.array([r[3] for r in rows], dtype=bool),
        )
