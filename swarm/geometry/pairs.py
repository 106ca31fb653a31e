"""Who is near whom among many points, without looking at every pair: a uniform grid of square cells, the points
sorted by cell, each cell's neighbours found by binary search. Pure numpy; the cost grows with the points and the
pairs found, not with the square of the points (below DENSE_PAIRS pairs, where one matrix of every distance is
faster, :func:`nearest_pairs` uses that)."""

from __future__ import annotations

import numpy as np

__all__ = ["grid_pairs", "loosened", "nearest_pairs", "ranges"]

# up to this many (point, other) pairs a distance matrix finds nearest_pairs' pairs faster than the grids (measured,
# robots on a ring 3.9 m apart: 30 robots 32 against 571 us, 100 robots 174 against 517; 200 robots 1090 against 222)
DENSE_PAIRS = 10_000


def loosened(bound):
    """A bound computed in floating point with a little room for its rounding: 1e-6 of itself, and 1e-9."""
    return bound * (1 + 1e-6) + 1e-9


_OFFSETS = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)], dtype=np.int64)


def ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The concatenation of ``arange(s, s + c)`` for every (s, c), in one pass."""
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    keep = counts > 0
    starts, counts = np.asarray(starts, dtype=np.int64)[keep], counts[keep]
    steps = np.ones(total, dtype=np.int64)
    heads = np.concatenate([[0], np.cumsum(counts)[:-1]])
    steps[heads] = starts - np.concatenate([[0], starts[:-1] + counts[:-1] - 1])
    return np.cumsum(steps)


def grid_pairs(
    points: np.ndarray, reach: float, of: np.ndarray | None = None, others: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Ordered pairs (i, j), sorted by i then j, that include every pair of points within ``reach`` of each other
    (and some farther ones: all of those in neighbouring cells of side ``reach``): i != j among ``points``, or, with
    ``others``, i a point and j one of ``others``. With ``of`` (indices), only the pairs whose i is one of those.
    Non-finite points and a non-finite or non-positive reach give every pair."""
    among = others is None
    others = points if among else others
    n, m = len(points), len(others)
    queries = np.arange(n, dtype=np.int64) if of is None else np.sort(np.asarray(of, dtype=np.int64))
    if m < (2 if among else 1) or not len(queries):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if not (np.isfinite(reach) and reach > 0 and np.isfinite(points).all() and np.isfinite(others).all()):
        if not among:
            return np.repeat(queries, m), np.tile(np.arange(m, dtype=np.int64), len(queries))
        rest = np.arange(n - 1, dtype=np.int64)[None, :]
        return np.repeat(queries, n - 1), (rest + (rest >= queries[:, None])).ravel()
    low = others.min(axis=0) if among else np.minimum(points.min(axis=0), others.min(axis=0))
    # cells a little wider than the reach: far from the origin, p - low rounds by a few ulps of the coordinates,
    # and two points within reach must still fall in neighbouring cells
    scale = max(float(np.abs(others).max()), float(np.abs(points).max()))  # the cells' origin is one of these
    side = reach + 64 * float(np.spacing(scale))
    cells = np.floor((others - low) / side).astype(np.int64)  # >= 0
    asked = cells[queries] if among else np.floor((points[queries] - low) / side).astype(np.int64)
    width = max(int(cells[:, 1].max()), int(asked[:, 1].max())) + 3  # a cell's neighbours never wrap a column
    keys = (cells[:, 0] + 1) * width + (cells[:, 1] + 1)
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    asked_keys = (asked[:, 0] + 1) * width + (asked[:, 1] + 1)
    wanted = (asked_keys[None, :] + (_OFFSETS[:, 0] * width + _OFFSETS[:, 1])[:, None]).ravel()  # (9 q,)
    lo = np.searchsorted(sorted_keys, wanted, side="left")
    hi = np.searchsorted(sorted_keys, wanted, side="right")
    i = np.repeat(np.tile(queries, len(_OFFSETS)), hi - lo)
    j = order[ranges(lo, hi - lo)]
    if among:
        keep = i != j
        i, j = i[keep], j[keep]
    by = np.lexsort((j, i))
    return i[by], j[by]


def nearest_pairs(
    points: np.ndarray, reach: float, slack: float, others: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`grid_pairs` that also hold, for every point, each j at most ``slack`` farther from it than its nearest
    j: so whatever distance differs from the centres' by less than ``slack`` (a gap between discs of different
    radii, the closest approach during a move), each point's smallest is among them. A point whose nearest j found,
    plus ``slack``, lies beyond its cells' edge (alone, far from everybody) is looked at again in wider grids, each
    twice as wide as the last (four times while those left find nobody), until its cells hold every j that may be
    that one; the cost grows with the points and the pairs, not with the product of the counts. ``reach`` and the
    nearest plus ``slack`` are bounds computed in floating point: each gets 1e-6 of itself (and 1e-9) of room.
    Up to ``DENSE_PAIRS`` (point, j) pairs, all finite, they come from the matrix of every distance instead: exactly
    the pairs asked for, no farther ones."""
    target = points if others is None else others
    if not reach >= 0:  # negative or nan: every pair, as grid_pairs gives them (and no loner to look for)
        return grid_pairs(points, reach, others=others)
    reach = loosened(reach)
    few = len(points) * len(target) <= DENSE_PAIRS and np.isfinite(reach)
    if few and np.isfinite(points).all() and np.isfinite(target).all():  # else the grid's rules: every pair
        return _dense_nearest(points, target, reach, slack, among=others is None)
    i, j = grid_pairs(points, reach, others=others)
    lonely = _short_of(points, target, i, j, np.arange(len(points)), slack, reach)
    if not len(lonely):
        return i, j
    keep = ~np.isin(i, lonely)
    found_i, found_j = [i[keep]], [j[keep]]
    both = target if others is None else np.vstack([points, others])
    extent = float(np.ptp(both, axis=0).max())
    wide = 2.0 * reach
    while len(lonely):
        last = not wide <= 2.0 * extent < np.inf  # cells wider than all the points (or one not finite): every pair
        li, lj = grid_pairs(points, np.inf if last else wide, lonely, others)
        still = lonely[:0] if last else _short_of(points, target, li, lj, lonely, slack, wide)
        done = ~np.isin(li, still)
        found_i.append(li[done])
        found_j.append(lj[done])
        # four times as wide when none of those left found anybody in these cells (far from all: fewer levels)
        wide *= 2.0 if np.isin(still, li).any() else 4.0
        lonely = still
    i, j = np.concatenate(found_i), np.concatenate(found_j)
    order = np.lexsort((j, i))
    return i[order], j[order]


def _dense_nearest(
    points: np.ndarray, target: np.ndarray, reach: float, slack: float, among: bool
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_pairs` from the matrix of every distance (few points, all finite; ``reach`` with its room):
    exactly the pairs within reach and those within ``slack`` of each point's nearest, sorted by i then j."""
    if len(target) < (2 if among else 1) or not len(points):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    distance = np.hypot(points[:, 0:1] - target[None, :, 0], points[:, 1:2] - target[None, :, 1])
    if among:
        np.fill_diagonal(distance, np.inf)
    nearest = distance.min(axis=1, keepdims=True)
    keep = (distance <= reach) | (distance <= loosened(nearest + slack))
    if among:
        np.fill_diagonal(keep, False)
    i, j = np.nonzero(keep)
    return i.astype(np.int64, copy=False), j.astype(np.int64, copy=False)


def _short_of(
    points: np.ndarray, target: np.ndarray, i: np.ndarray, j: np.ndarray, rows: np.ndarray, slack: float, cell: float
) -> np.ndarray:
    """Those of ``rows`` whose pairs (i, j) from a grid of side ``cell`` may miss a j within ``slack`` of their
    nearest: that nearest found, plus ``slack``, lies beyond ``cell`` (within ``cell`` of a point a grid misses
    nobody)."""
    nearest = np.full(len(points), np.inf)
    if len(i):  # i is sorted: each point's pairs are one run (a reduction per run, not ufunc.at's per element)
        heads = np.flatnonzero(np.concatenate([[True], i[1:] != i[:-1]]))
        distance = np.hypot(points[i, 0] - target[j, 0], points[i, 1] - target[j, 1])
        nearest[i[heads]] = np.minimum.reduceat(distance, heads)
    return rows[loosened(nearest[rows] + slack) > cell]
