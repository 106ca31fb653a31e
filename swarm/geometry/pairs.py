"""Who is near whom among many points, without looking at every pair: a uniform grid of square cells, the points
sorted by cell, each cell's neighbours found by binary search. Pure numpy; the cost grows with the points and the
pairs found, not with the square of the points."""

from __future__ import annotations

import numpy as np

__all__ = ["grid_pairs", "ranges"]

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


def grid_pairs(points: np.ndarray, reach: float, of: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ordered pairs (i, j), i != j, sorted by i then j, that include every pair of points within ``reach`` of each
    other (and some farther ones: all of those in neighbouring cells of side ``reach``); with ``of`` (indices), only
    the pairs whose i is one of those. Non-finite points and a non-finite or non-positive reach give every pair."""
    n = len(points)
    queries = np.arange(n, dtype=np.int64) if of is None else np.asarray(of, dtype=np.int64)
    if n < 2 or not len(queries):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if not (np.isfinite(reach) and reach > 0 and np.isfinite(points).all()):
        others = np.arange(n - 1, dtype=np.int64)[None, :]
        every = (others + (others >= np.sort(queries)[:, None])).ravel()
        return np.repeat(np.sort(queries), n - 1), every
    low = points.min(axis=0)
    cells = np.floor((points - low) / reach).astype(np.int64)  # >= 0
    width = int(cells[:, 1].max()) + 3  # keys of a cell's neighbours never wrap into another column
    keys = (cells[:, 0] + 1) * width + (cells[:, 1] + 1)
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    wanted = (keys[queries][None, :] + (_OFFSETS[:, 0] * width + _OFFSETS[:, 1])[:, None]).ravel()  # (9 q,)
    lo = np.searchsorted(sorted_keys, wanted, side="left")
    hi = np.searchsorted(sorted_keys, wanted, side="right")
    first = np.tile(queries, len(_OFFSETS))
    i = np.repeat(first, hi - lo)
    j = order[ranges(lo, hi - lo)]
    keep = i != j
    i, j = i[keep], j[keep]
    by = np.lexsort((j, i))
    return i[by], j[by]
