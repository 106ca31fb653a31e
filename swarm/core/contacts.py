"""Gaps between bodies, now and along a tick's moves: pure functions of positions and radii, no world state.

Contacts are counted along each tick's motion (a fast robot crossing a thin wall within one tick touches it), and
detections, clearances and contacts are decided from the same gaps. From a size on, only the pairs that may decide
something are measured (a grid's neighbours, bounding boxes); the others are +inf, deciding nothing, and every
result is the same, bit for bit, as from the dense matrices (tests/unit/core/test_views.py forces both).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.geometry.outline import Outline, pair_signed_distances, signed_distances
from swarm.geometry.pairs import loosened, nearest_pairs
from swarm.geometry.sweep import swept_disc_gaps, swept_pair_gaps, swept_shape_distances, swept_shape_pair_distances

__all__ = [
    "SPARSE_OBSTACLES",
    "SPARSE_PAIRS",
    "SPARSE_SHAPE_PAIRS",
    "PeerPairs",
    "disc_gaps",
    "peer_pairs",
    "shape_surface",
    "swept_still_shapes",
]

# from this many robot-obstacle pairs, and obstacles, the grid's pairs beat the dense (robots, obstacles) matrices
# (most robots far from every obstacle cost a wider grid or two each, which is why few obstacles stay dense)
SPARSE_PAIRS, SPARSE_OBSTACLES = 20_000, 50
# from this many robot-shape pairs, the distances to shapes (now, and during the tick to shapes that do not move) are
# measured only for the pairs that may decide something
SPARSE_SHAPE_PAIRS = 1000


def disc_gaps(
    robots: np.ndarray,
    radii: np.ndarray,
    reaches: np.ndarray,
    obstacles: np.ndarray,
    sizes: np.ndarray,
    before: tuple[np.ndarray, np.ndarray] | None,
    moved: np.ndarray,
) -> tuple[np.ndarray, np.ndarray | None]:
    """(robots, disc obstacles): the gaps now, and the smallest during the last tick given ``before`` (robots
    and obstacles then; ``moved``: how far each robot moved; ``reaches``: each robot's sensor range). From
    SPARSE_PAIRS pairs and SPARSE_OBSTACLES obstacles on only those that may matter are measured (a grid's
    neighbours, and each robot's pairs that may hold its smallest gap: nearest_pairs), unless one huge disc, sensor
    or jump would have the grid pair nearly everybody; the others are +inf, as no detection, contact or smallest
    clearance can be decided by them."""
    n, m = len(robots), len(obstacles)
    if n * m < SPARSE_PAIRS or m < SPARSE_OBSTACLES:
        return _dense_disc_gaps(robots, radii, obstacles, sizes, before)
    robot_step = float(moved.max())
    obstacle_step = 0.0 if before is None else float(np.hypot(*(obstacles - before[1]).T).max())
    biggest, largest = float(radii.max()), float(sizes.max())
    # a pair beyond `reach` can be neither detected, nor touching, nor touch during the tick; a robot's smallest
    # gap, now or during the tick, is to an obstacle whose centre is at most `slack` farther than its nearest's
    reach = max(float(reaches.max()) + largest, biggest + largest + robot_step + obstacle_step)
    slack = (largest - float(sizes.min())) + robot_step + obstacle_step
    extent = max(float(np.ptp(robots, axis=0).max()), float(np.ptp(obstacles, axis=0).max()))
    if not reach + slack < extent / 4:  # one huge disc, sensor or jump: the grid would pair nearly everybody
        return _dense_disc_gaps(robots, radii, obstacles, sizes, before)
    i, j = nearest_pairs(robots, reach, slack, obstacles)
    gap = np.full((n, m), np.inf)
    gap[i, j] = np.hypot(robots[i, 0] - obstacles[j, 0], robots[i, 1] - obstacles[j, 1]) - radii[i] - sizes[j]
    if before is None:
        return gap, None
    swept = np.full((n, m), np.inf)
    swept[i, j] = swept_pair_gaps(before[0][i], robots[i], radii[i], before[1][j], obstacles[j], sizes[j])
    return gap, swept


def _dense_disc_gaps(
    robots: np.ndarray,
    radii: np.ndarray,
    obstacles: np.ndarray,
    sizes: np.ndarray,
    before: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray | None]:
    gap = _gaps(robots, obstacles, radii, sizes)
    swept = None if before is None else swept_disc_gaps(before[0], robots, radii, before[1], obstacles, sizes)
    return gap, swept


def shape_surface(
    robots: np.ndarray, radii: np.ndarray, reaches: np.ndarray, outline: Outline, moved: np.ndarray
) -> np.ndarray:
    """(robots, shapes): each robot centre's signed distance to each shape now. From SPARSE_SHAPE_PAIRS pairs
    on, only for the pairs that may decide a detection, an overlap, a robot's nearest body or (each having
    ``moved`` that far) a contact or smallest value during the tick: a shape's box (widened by its half-thickness)
    is no farther than its surface, its first vertex (less the half-thickness) no nearer; the others are +inf."""
    n, shapes = len(robots), len(outline)
    if n * shapes < SPARSE_SHAPE_PAIRS:
        return signed_distances(robots[:, 0], robots[:, 1], outline).T
    low, high = outline.boxes
    low, high = low - outline.half_thickness[:, None], high + outline.half_thickness[:, None]
    x, y = robots[:, 0:1], robots[:, 1:2]
    below = np.hypot(
        np.maximum(np.maximum(low[:, 0] - x, x - high[:, 0]), 0.0),
        np.maximum(np.maximum(low[:, 1] - y, y - high[:, 1]), 0.0),
    )  # (n, shapes): no more than the distance to the surface outside the box; 0 inside it
    first = outline.origins[outline.first_edge]
    nearest = (np.hypot(x - first[:, 0], y - first[:, 1]) - outline.half_thickness).min(axis=1)  # no less
    step = moved[:, None]
    reach = np.maximum(np.maximum(nearest, reaches), radii)[:, None]
    room = 1e-6 * (below + step) + _far_room(robots, outline.origins, outline.edges)
    i, j = np.nonzero(below - step <= loosened(reach) + room)
    surface = np.full((n, shapes), np.inf)
    surface[i, j] = pair_signed_distances(robots[i, 0], robots[i, 1], outline, j)
    return surface


def swept_still_shapes(
    robots_then: np.ndarray, robots: np.ndarray, radii: np.ndarray, outline: Outline, surface: np.ndarray,
    moved: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """(shapes, robots): each robot's smallest signed distance to each shape that does not move, during the last
    tick. From SPARSE_SHAPE_PAIRS pairs on, only the pairs that may hold a contact or the robot's smallest value
    are measured: along a path no longer than the robot's move, the distance is at most that much less than
    now's (signed distances change no faster than the point moves); the others are +inf, deciding nothing."""
    n, shapes = surface.shape
    # a closed shape with a thickness has a signed distance that jumps at its edges: no bound from now's (a guard:
    # the scenario format gives polygons and boxes no thickness)
    if n * shapes < SPARSE_SHAPE_PAIRS or (outline.closed & (outline.half_thickness > 0)).any():
        return swept_shape_distances(robots_then, robots, outline)
    step = moved[:, None]
    bound = np.maximum(surface.min(axis=1), radii)[:, None]  # a contact is below the radius
    room = 1e-6 * (np.abs(surface) + step) + _far_room(robots, robots_then, outline.origins, outline.edges)
    near = surface - step <= loosened(bound) + room
    i, j = np.nonzero(near & np.isfinite(surface))  # a pair not measured now (+inf) is not during the tick either
    swept = np.full((shapes, n), np.inf)
    swept[j, i] = swept_shape_pair_distances(robots_then, robots, outline, i, j)
    return swept


@dataclass
class PeerPairs:
    """Ordered pairs of robots (i, j), sorted by i then j, that include every pair that matters at this tick: their
    gap now and the smallest during the last tick (surface to surface), and whether i detects j."""

    i: np.ndarray
    j: np.ndarray
    codes: np.ndarray  # i·n + j
    gap: np.ndarray
    swept: np.ndarray
    seen: np.ndarray  # bool
    start: np.ndarray  # (n + 1,): robot i's pairs are [start[i], start[i + 1])

    @classmethod
    def none(cls) -> PeerPairs:
        empty, nothing = np.zeros(0, dtype=np.int64), np.zeros(0)
        return cls(empty, empty, empty, nothing, nothing, np.zeros(0, dtype=bool), np.zeros(2, dtype=np.int64))

    def row_min(self, values: np.ndarray) -> np.ndarray:
        """Each robot's smallest value over its pairs (every robot has one when there are two robots or more)."""
        return np.minimum.reduceat(values, self.start[:-1])

    def swept_of(self, i: int, j: int) -> float:
        k = self.start[i] + int(np.searchsorted(self.j[self.start[i] : self.start[i + 1]], j))
        return float(self.swept[k])


def peer_pairs(
    robots: np.ndarray, radii: np.ndarray, reaches: np.ndarray, robots_then: np.ndarray | None, moved: np.ndarray
) -> PeerPairs:
    """The pairs of robots that may matter now (a grid's neighbours: the gaps to anybody farther cannot
    decide a detection, a contact or a smallest clearance), with their gaps now and during the last tick
    (``moved``: how far each robot moved from ``robots_then``; ``reaches``: each one's sensor range)."""
    n = len(robots)
    if n < 2:
        return PeerPairs.none()
    step, biggest = float(moved.max()), float(radii.max())
    # a pair beyond `reach` can be neither detected, nor touching, nor touch during the tick
    reach = max(float(reaches.max()) + biggest, 2 * biggest + 2 * step)
    # robot i's smallest gap, now or during the tick, is to a peer whose centre is at most this farther than
    # its nearest peer's
    slack = (biggest - float(radii.min())) + 2 * step
    i, j = nearest_pairs(robots, reach, slack)
    gap = np.hypot(robots[i, 0] - robots[j, 0], robots[i, 1] - robots[j, 1]) - radii[i] - radii[j]
    if robots_then is None:
        swept = gap
    else:
        swept = swept_pair_gaps(robots_then[i], robots[i], radii[i], robots_then[j], robots[j], radii[j])
    seen = gap + radii[i] <= reaches[i]
    return PeerPairs(i, j, i * n + j, gap, swept, seen, np.searchsorted(i, np.arange(n + 1)))


def _gaps(a: np.ndarray, b: np.ndarray, ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
    """Surface-to-surface distances between discs (negative when they overlap)."""
    if a.size == 0 or b.size == 0:
        return np.zeros((a.shape[0], b.shape[0]))
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    return d - ra[:, None] - rb[None, :]


def _far_room(*coordinates: np.ndarray) -> float:
    """What rounding may take from a distance computed among these coordinates: a few ulps of the largest (far from
    the origin a box corner rounds by more than 1e-6 of a sub-millimetre gap: tests/unit/core/test_views.py has
    the case)."""
    return 64 * float(np.spacing(max(float(np.abs(c).max(initial=0.0)) for c in coordinates)))
