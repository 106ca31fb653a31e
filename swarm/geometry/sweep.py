"""Closest approach during a tick: bodies move in straight lines from where they were to where they are, so a
contact between two ticks is seen even when neither end of the tick shows it (a fast body cannot tunnel)."""

from __future__ import annotations

import numpy as np

from swarm.geometry.outline import Outline, edges_of_pairs, pair_signed_distances, signed_distances

__all__ = ["swept_disc_gaps", "swept_pair_gaps", "swept_shape_distances", "swept_shape_pair_distances"]


def swept_disc_gaps(
    a0: np.ndarray, a1: np.ndarray, ra: np.ndarray, b0: np.ndarray, b1: np.ndarray, rb: np.ndarray
) -> np.ndarray:
    """(n, m) smallest surface gap between discs a (n) and b (m) while each moves straight from *0 to *1."""
    if a0.size == 0 or b0.size == 0:
        return np.zeros((a0.shape[0], b0.shape[0]))
    return swept_pair_gaps(a0[:, None, :], a1[:, None, :], ra[:, None], b0[None, :, :], b1[None, :, :], rb[None, :])


def swept_pair_gaps(
    a0: np.ndarray, a1: np.ndarray, ra: np.ndarray, b0: np.ndarray, b1: np.ndarray, rb: np.ndarray
) -> np.ndarray:
    """The same gap for discs paired element by element (any shapes that broadcast; points on the last axis): a
    pair gives the same bits here as in :func:`swept_disc_gaps`'s matrix, which is this with a grid of pairs."""
    start = a0 - b0  # offsets at the start of the tick
    change = (a1 - a0) - (b1 - b0)
    length2 = (change * change).sum(axis=-1)
    s = np.divide(-(start * change).sum(axis=-1), length2, out=np.zeros_like(length2), where=length2 > 0)
    np.clip(s, 0.0, 1.0, out=s)
    closest = start + s[..., None] * change
    return np.hypot(closest[..., 0], closest[..., 1]) - ra - rb


def _point_segment(px, py, ax, ay, ex, ey):
    length2 = ex * ex + ey * ey
    t = np.divide((px - ax) * ex + (py - ay) * ey, length2, out=np.zeros(np.broadcast(px, ax).shape), where=length2 > 0)
    np.clip(t, 0.0, 1.0, out=t)
    return np.hypot(px - ax - t * ex, py - ay - t * ey)


def _cross(ux, uy, vx, vy):
    return ux * vy - uy * vx


def _swept_edges(sx, sy, dx, dy, ax, ay, ex, ey) -> np.ndarray:
    """The smallest distance between each path s to s + d and each edge a to a + e (any shapes that broadcast)."""
    distance = np.minimum.reduce(
        [
            _point_segment(sx, sy, ax, ay, ex, ey),
            _point_segment(sx + dx, sy + dy, ax, ay, ex, ey),
            _point_segment(ax, ay, sx, sy, dx, dy),
            _point_segment(ax + ex, ay + ey, sx, sy, dx, dy),
        ]
    )
    # a proper crossing of the path and the edge: distance 0. Nearly parallel ones (the sine of their angle below
    # 1e-12) are parallel: for a path along the edge's own line the denominator is rounding noise, and u and v
    # noise over noise once made a path that never came within a metre of a wall cross it; the ends' distances
    # above are then the answer (off by at most 1e-12 of the lengths for a real crossing that flat)
    denominator = _cross(dx, dy, ex, ey)
    flat = denominator * denominator <= 1e-24 * (dx * dx + dy * dy) * (ex * ex + ey * ey)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = _cross(ax - sx, ay - sy, ex, ey) / denominator  # along the path
        v = _cross(ax - sx, ay - sy, dx, dy) / denominator  # along the edge
    crosses = ~flat & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    distance[crosses] = 0.0
    return distance


def swept_shape_distances(p0: np.ndarray, p1: np.ndarray, outline: Outline) -> np.ndarray:
    """(J, n) smallest signed distance from the path p0[i] → p1[i] of each point to each shape's surface."""
    if not len(outline) or not len(p0):
        return np.zeros((len(outline), len(p0)))
    # edges (E, 1) against paths (1, n)
    o, e, change = outline.origins, outline.edges, p1 - p0
    distance = _swept_edges(
        p0[None, :, 0], p0[None, :, 1], change[None, :, 0], change[None, :, 1], o[:, 0:1], o[:, 1:2], e[:, 0:1],
        e[:, 1:2],
    )  # fmt: skip
    if len(outline) < len(outline.origins):
        distance = np.minimum.reduceat(distance, outline.first_edge, axis=0)
    distance = distance - outline.half_thickness[:, None]
    # inside a closed shape at either end: the signed distance there is the depth
    ends = np.minimum(signed_distances(p0[:, 0], p0[:, 1], outline), signed_distances(p1[:, 0], p1[:, 1], outline))
    return np.minimum(distance, ends)


def swept_shape_pair_distances(
    p0: np.ndarray, p1: np.ndarray, outline: Outline, point: np.ndarray, shape: np.ndarray
) -> np.ndarray:
    """(P,) the same for pairs: the path of point ``point[k]`` to shape ``shape[k]`` (the same bits as that entry
    of :func:`swept_shape_distances`' matrix, for a few pairs of a large one)."""
    if not len(point):
        return np.zeros(0)
    edge, owner, heads = edges_of_pairs(outline, shape)
    o, e, change, path = outline.origins[edge], outline.edges[edge], p1 - p0, point[owner]
    distance = _swept_edges(
        p0[path, 0], p0[path, 1], change[path, 0], change[path, 1], o[:, 0], o[:, 1], e[:, 0], e[:, 1]
    )
    distance = np.minimum.reduceat(distance, heads) - outline.half_thickness[shape]
    a, b = p0[point], p1[point]
    ends = np.minimum(
        pair_signed_distances(a[:, 0], a[:, 1], outline, shape), pair_signed_distances(b[:, 0], b[:, 1], outline, shape)
    )
    return np.minimum(distance, ends)
