"""From a lidar scan to surfaces a planner can put on its map: consecutive returns joined into polylines.

A scan is 360 points, not bodies. Joining the returns of neighbouring beams that lie close together, and
straightening each run to a tolerance (Douglas–Peucker), turns it into a handful of thin walls: what the planners
already handle for shapes (a hill per piece of surface, docs/method.md). The walls are *this tick's*: they carry no
identity across ticks (a scan cannot tell which returns belong to the same body), so planners neither track nor
remember them.
"""

from __future__ import annotations

import math

import numpy as np

from swarm.contracts import Observation, Scan, SensedShapes
from swarm.geometry.outline import cut_edges
from swarm.planning.tracking import KnownShapes, SurfacePieces

__all__ = ["SCAN_PREFIX", "ScanMotion", "scan_polylines", "scan_shapes", "with_scan"]

SCAN_PREFIX = "scan."  # ids of a scan's polylines: scan.<k>, valid for one tick


def scan_runs(
    scan: Scan, position: np.ndarray, heading: float, *, max_jump: float = 0.3
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The returns as world points (k, 2) and the runs of them that form one surface (index arrays, in beam
    order): two neighbouring beams' returns are joined when they are closer than ``max_jump`` metres or three beam
    spacings at their range (a wall seen at a grazing angle stays one wall); on a full circle the last beam's run
    continues into the first's."""
    points, beams = scan.points(position, heading)
    if not len(points):
        return points, []
    step = np.hypot(*np.diff(points, axis=0).T)
    reach = np.maximum(max_jump, 3.0 * abs(scan.angle_increment) * scan.ranges[beams[1:]].astype(float))
    joined = (np.diff(beams) == 1) & (step <= reach)
    order = np.arange(len(points))
    wraps = _wraps_around(scan) and beams[0] == 0 and beams[-1] == len(scan.ranges) - 1
    if wraps and math.hypot(*(points[0] - points[-1])) <= max_jump:
        cut = np.flatnonzero(~joined)
        if len(cut):
            first = cut[0] + 1
            order = np.concatenate([order[first:], order[:first]])
            joined = np.concatenate([joined[first:], [True], joined[: first - 1]])
    return points, np.split(order, np.flatnonzero(~joined) + 1)


def _median(rows: np.ndarray) -> np.ndarray:
    """np.median(rows, axis=0), without its per-call cost on a handful of rows (the same numbers: the middle one,
    or the mean of the two middle ones)."""
    ordered = np.sort(rows, axis=0)
    count = len(ordered)
    if count % 2:
        return ordered[count // 2]
    return (ordered[count // 2 - 1] + ordered[count // 2]) / 2


def scan_polylines(
    scan: Scan, position: np.ndarray, heading: float, *, tolerance: float = 0.05, max_jump: float = 0.3
) -> list[np.ndarray]:
    """The returns as polylines (k, 2), one per run of :func:`scan_runs`, each simplified so that no return lies
    farther than ``tolerance`` from it. A lone return is a one-point polyline (a disc of the margin on the map)."""
    points, runs = scan_runs(scan, position, heading, max_jump=max_jump)
    return [_simplify(points[run], tolerance) for run in runs]


class ScanMotion:
    """How far each of this tick's polylines moved since the last scan, from the scans alone: every return is
    paired with the nearest return of the previous scan, and a polyline moves by the median of its returns'
    displacements. A still wall's returns slide along it as the robot moves, but their nearest earlier returns lie
    beside them (the median is about 0); a body coming closer moves its returns toward the robot, and that part of
    its motion (the part that matters for a collision) is what the pairing measures. Displacements longer than
    ``max_move`` are no evidence (a surface newly in view) and count as 0."""

    def __init__(self, max_move: float):
        self.max_move = max_move
        self._last: tuple[int, np.ndarray] | None = None  # (tick, returns (k, 2))

    def update(self, tick: int, points: np.ndarray, runs: list[np.ndarray]) -> list[np.ndarray]:
        """One displacement (2,) per run of return indices; remembers this scan for the next tick."""
        last, self._last = self._last, (tick, points)
        if last is None or tick - last[0] != 1 or not len(last[1]) or not len(points):
            return [np.zeros(2) for _ in runs]
        # |p - q|² = |p|² + |q|² - 2 p·q: two outer products instead of a (k, k', 2) array of offsets (about the
        # scan's own centre, so the terms stay small and the difference exact enough to rank neighbours); not a
        # BLAS product, whose kernel (chosen for the CPU) fuses and orders the products its own way
        centre = points.mean(axis=0)
        here, before = points - centre, last[1] - centre
        dot = here[:, :1] * before[:, 0] + here[:, 1:] * before[:, 1]
        squared = (before * before).sum(axis=1)[None, :] - 2.0 * dot
        nearest = squared.argmin(axis=1)
        moves = points - last[1][nearest]
        moves[np.hypot(moves[:, 0], moves[:, 1]) > self.max_move] = 0.0
        return [_median(moves[run]) for run in runs]


def _wraps_around(scan: Scan) -> bool:
    return abs(abs(scan.angle_increment) * len(scan.ranges) - 2 * math.pi) < 1e-6


def _simplify(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Douglas–Peucker, iterative: keep the point farthest from each chord until every point is within tolerance."""
    if len(points) <= 2:
        return points
    keep = np.zeros(len(points), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(points) - 1)]
    while stack:
        first, last = stack.pop()
        if last - first < 2:
            continue
        a, e = points[first], points[last] - points[first]
        inner = points[first + 1 : last] - a
        length = math.hypot(e[0], e[1])
        if length > 0:
            deviation = np.abs(inner[:, 0] * e[1] - inner[:, 1] * e[0]) / length
        else:
            deviation = np.hypot(inner[:, 0], inner[:, 1])
        k = int(np.argmax(deviation))
        if deviation[k] > tolerance:
            middle = first + 1 + k
            keep[middle] = True
            stack.append((first, middle))
            stack.append((middle, last))
    return points[keep]


def scan_shapes(
    observation: Observation, tolerance: float = 0.05, thickness: float = 0.0, motion: ScanMotion | None = None
) -> SensedShapes:
    """The observation's scan as walls (ids ``scan.<k>``) of the given thickness, empty without a scan; with a
    ``motion`` tracker, each wall is placed where its motion since the last scan carries it one tick ahead."""
    if observation.scan is None:
        return SensedShapes()
    points, runs = scan_runs(observation.scan, np.asarray(observation.position, float), observation.heading)
    lines = [_simplify(points[run], tolerance) for run in runs]
    if motion is not None:
        lines = [line + move for line, move in zip(lines, motion.update(observation.tick, points, runs))]
    return SensedShapes(
        tuple(f"{SCAN_PREFIX}{k}" for k in range(len(lines))),
        tuple(lines),
        (False,) * len(lines),
        (thickness,) * len(lines),
    )


def scan_pieces(walls: SensedShapes, longest: float) -> SurfacePieces:
    """A scan's walls cut into straight pieces of at most ``longest`` metres, all of them at once (each edge into
    equal parts, as :func:`swarm.geometry.outline.pieces` cuts a shape); a lone return is a piece of length 0 (a
    point, guarded and a hill like the others). Nothing of it is still: a scan is this tick's."""
    heads, tails, owner = [], [], []
    for k, line in enumerate(walls.vertices):
        if len(line) == 1:
            heads.append(line), tails.append(line)
        else:
            heads.append(line[:-1]), tails.append(line[1:])
        owner.append(np.full(len(heads[-1]), k))
    if not heads:
        return SurfacePieces((), np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0, dtype=bool))
    segments, edge = cut_edges(np.concatenate(heads), np.concatenate(tails), longest)
    lines = np.concatenate(owner)[edge]
    ids = tuple(f"{walls.ids[line]}#{j}" for j, line in enumerate(lines.tolist()))
    half = np.asarray(walls.thickness, dtype=float)[lines] / 2
    return SurfacePieces(ids, segments, half, np.zeros(len(ids), dtype=bool))


def with_scan(
    known: KnownShapes,
    observation: Observation,
    tolerance: float = 0.05,
    reserve: float = 0.0,
    motion: ScanMotion | None = None,
) -> KnownShapes:
    """A planner's known shapes plus this tick's scan walls (never still: nothing is remembered of them), each
    thickened by ``reserve`` on either side (how far the surface behind a return may move beyond what ``motion``
    predicts) and carried one tick ahead by ``motion`` if given."""
    walls = scan_shapes(observation, tolerance, 2.0 * reserve, motion)
    if not len(walls):
        return known
    return KnownShapes(
        known.ids + walls.ids,
        known.vertices + walls.vertices,
        known.closed + walls.closed,
        known.thickness + walls.thickness,
        np.concatenate([known.still, np.zeros(len(walls), dtype=bool)]),
    )
