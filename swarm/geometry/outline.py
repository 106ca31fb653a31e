"""Exact distances from points to polygons and thick polylines, vectorised over points and shapes.

A set of shapes at one instant is an :class:`Outline`: every edge of every shape in flat arrays, each shape's edges
contiguous, so one pass over ``(points, edges)`` arrays and one ``reduceat`` per shape give every distance.
Two kinds of shape cover boxes, polygons and walls:

- a *closed* shape (polygon, box): its boundary is the closed chain of its vertices; the signed distance is the
  distance to that boundary, negative inside;
- an *open* shape (wall): a polyline with a half-thickness ``h``; the distance is the distance to the polyline
  minus ``h`` (a chain of capsules), negative inside.

Coordinates may be float64 (the world's ground truth) or float32 (a planner's candidates relative to its robot):
the functions keep the dtype of their inputs.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarm.geometry.pairs import ranges

__all__ = [
    "Outline",
    "closest_points",
    "cut_edges",
    "edge_distances",
    "edges_of_pairs",
    "equivalent_radius",
    "pair_signed_distances",
    "pieces",
    "polygon_area",
    "segments_cross",
    "signed_distances",
]


@dataclass(frozen=True)
class Outline:
    """The edges of ``len(starts)`` shapes: edge k runs from ``origins[k]`` to ``origins[k] + edges[k]``."""

    origins: np.ndarray  # (E, 2)
    edges: np.ndarray  # (E, 2)
    inverse_length2: np.ndarray  # (E,) 1/|edge|², 0 for a one-point edge
    first_edge: np.ndarray  # (J,) index of each shape's first edge, increasing
    closed: np.ndarray  # (J,) bool
    half_thickness: np.ndarray  # (J,) 0 for closed shapes

    @classmethod
    def of_segments(cls, segments: np.ndarray, half_thickness: np.ndarray, dtype: type = np.float64) -> Outline:
        """One-edge shapes from segments (n, 2, 2), each an open shape of its half-thickness: what :meth:`of` makes
        of them, without its loop."""
        segments = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
        a = segments[:, 0]
        e = segments[:, 1] - a
        length2 = (e * e).sum(axis=1)
        inverse = np.divide(1.0, length2, out=np.zeros_like(length2), where=length2 > 0)
        n = len(segments)
        return cls(
            a.astype(dtype),
            e.astype(dtype),
            inverse.astype(dtype),
            np.arange(n, dtype=int),
            np.zeros(n, dtype=bool),
            np.asarray(half_thickness, dtype=float).reshape(n).astype(dtype),
        )

    @classmethod
    def of(
        cls,
        vertices: Sequence[np.ndarray],
        closed: Sequence[bool],
        half_thickness: Sequence[float],
        dtype: type = np.float64,
    ) -> Outline:
        """Shapes from their vertex arrays (k, 2): a closed shape's last edge joins its last vertex to its first."""
        origins, ends, first = [], [], []
        count = 0
        for points, is_closed in zip(vertices, closed):
            points = np.asarray(points, dtype=float).reshape(-1, 2)
            first.append(count)
            tail = np.roll(points, -1, axis=0) if is_closed else points[1:]
            heads = points if is_closed else points[:-1]
            if not len(heads):  # a single point: a disc of the half-thickness
                heads, tail = points, points
            origins.append(heads)
            ends.append(tail)
            count += len(heads)
        if not first:
            empty = np.zeros((0, 2), dtype=dtype)
            return cls(empty, empty, np.zeros(0, dtype), np.zeros(0, int), np.zeros(0, bool), np.zeros(0, dtype))
        a = np.concatenate(origins)
        e = np.concatenate(ends) - a
        length2 = (e * e).sum(axis=1)
        inverse = np.divide(1.0, length2, out=np.zeros_like(length2), where=length2 > 0)
        return cls(
            a.astype(dtype),
            e.astype(dtype),
            inverse.astype(dtype),
            np.asarray(first, dtype=int),
            np.asarray(closed, dtype=bool),
            np.asarray(half_thickness, dtype=dtype),
        )

    def __len__(self) -> int:
        return len(self.first_edge)

    @functools.cached_property
    def shape_ends(self) -> np.ndarray:
        """(J,) one past each shape's last edge."""
        return np.append(self.first_edge[1:], len(self.origins)) if len(self.first_edge) else self.first_edge.copy()

    @functools.cached_property
    def end_heights(self) -> np.ndarray:
        """(E,) the y of each edge's end as the next edge of its shape starts (a closed shape's last: its first
        vertex): origins + edges rounds, and the crossing number must see each vertex at one height."""
        ends = self.origins[:, 1] + self.edges[:, 1]
        last = self.shape_ends - 1
        inner = np.ones(len(self.origins), dtype=bool)
        inner[last] = False
        inner_edges = np.flatnonzero(inner)
        ends[inner_edges] = self.origins[inner_edges + 1, 1]
        closed = last[self.closed]
        ends[closed] = self.origins[self.first_edge[self.closed], 1]
        return ends

    @functools.cached_property
    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """Each shape's bounding box of its edges: the lowest and the highest corners, (J, 2) each."""
        tails = self.origins + self.edges
        low = np.minimum.reduceat(np.minimum(self.origins, tails), self.first_edge, axis=0)
        return low, np.maximum.reduceat(np.maximum(self.origins, tails), self.first_edge, axis=0)

    def shifted(self, offset: Sequence[float], dtype: type | None = None) -> Outline:
        """The same shapes with ``offset`` subtracted from every point (e.g. relative to a robot)."""
        dtype = dtype or self.origins.dtype
        return Outline(
            (self.origins - np.asarray(offset, dtype=float)).astype(dtype),
            self.edges.astype(dtype),
            self.inverse_length2.astype(dtype),
            self.first_edge,
            self.closed,
            self.half_thickness.astype(dtype),
        )

    def select(self, shapes: Sequence[int]) -> Outline:
        """The shapes of the given indices, in that order."""
        ends = self.shape_ends
        pieces = [np.arange(self.first_edge[j], ends[j]) for j in shapes]
        rows = np.concatenate(pieces) if pieces else np.zeros(0, int)
        sizes = [len(p) for p in pieces]
        index = list(shapes)
        return Outline(
            self.origins[rows],
            self.edges[rows],
            self.inverse_length2[rows],
            np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int) if sizes else np.zeros(0, int),
            self.closed[index],
            self.half_thickness[index],
        )


def _offsets(px, py, ax, ay, ex, ey, inverse_length2) -> tuple[np.ndarray, np.ndarray]:
    """Offsets from the closest point of each edge (a to a + e) to each point p: any shapes that broadcast (a
    matrix of edges by points, or pairs element by element: the same bits either way)."""
    dx = px - ax
    dy = py - ay
    t = (dx * ex + dy * ey) * inverse_length2
    np.clip(t, 0.0, 1.0, out=t)
    dx -= t * ex
    dy -= t * ey
    return dx, dy


def _crossings(px, py, ax, ay, ex, ey, by) -> np.ndarray:
    """Whether the ray from p toward +x crosses each edge (the crossing number's terms; shapes as _offsets; ``by``:
    the edge's end's height, Outline.end_heights)."""
    below_a = ay <= py
    below_b = by <= py
    straddles = below_a != below_b
    # how far up the edge p's height is, then that far along it: where the edge straddles p, (py - ay) / ey is in
    # [0, 1] but for rounding (ey is the end's height less ay, rounded: up to 1.4 for a rise of an ulp, found by a
    # review), so no term overflows (ex / ey first did, for a rise of 1e-308: 0 * inf, and a point outside counted
    # as inside) and the crossing stays on the edge
    with np.errstate(over="ignore", invalid="ignore"):  # only where the edge does not straddle p (unused there)
        crossing_x = ax + np.clip((py - ay) / np.where(ey == 0, 1, ey), 0.0, 1.0) * ex
    return straddles & (px < crossing_x)


def _signed(px, py, ax, ay, ex, ey, by, inverse_length2, heads, half_thickness, closed) -> np.ndarray:
    """Each shape's signed distance from its edges' terms (axis 0: edges, grouped by ``heads``)."""
    distance = np.hypot(*_offsets(px, py, ax, ay, ex, ey, inverse_length2))
    if len(heads) < len(distance):  # some shape has several edges
        distance = np.minimum.reduceat(distance, heads, axis=0)
    distance -= half_thickness
    if closed.any():
        counts = np.add.reduceat(_crossings(px, py, ax, ay, ex, ey, by).astype(np.int32), heads, axis=0)
        np.negative(distance, out=distance, where=(counts % 2 == 1) & closed)
    return distance


def _projection(x: np.ndarray, y: np.ndarray, outline: Outline) -> tuple[np.ndarray, np.ndarray]:
    """(E, N) offsets from each edge's closest point to each point (x, y of shape (N,))."""
    ax, ay = outline.origins[:, 0:1], outline.origins[:, 1:2]
    ex, ey = outline.edges[:, 0:1], outline.edges[:, 1:2]
    return _offsets(x[None, :], y[None, :], ax, ay, ex, ey, outline.inverse_length2[:, None])


def edge_distances(x: np.ndarray, y: np.ndarray, outline: Outline) -> np.ndarray:
    """(E, N) distance from each point to each edge (as a segment)."""
    dx, dy = _projection(x, y, outline)
    return np.hypot(dx, dy)


def signed_distances(x: np.ndarray, y: np.ndarray, outline: Outline) -> np.ndarray:
    """(J, N) signed distance from each point to each shape's surface: negative inside."""
    if not len(outline):
        return np.zeros((0, len(x)), dtype=np.result_type(x, outline.origins))
    o, e = outline.origins, outline.edges
    return _signed(
        x[None, :], y[None, :], o[:, 0:1], o[:, 1:2], e[:, 0:1], e[:, 1:2], outline.end_heights[:, None],
        outline.inverse_length2[:, None], outline.first_edge, outline.half_thickness[:, None], outline.closed[:, None],
    )  # fmt: skip


def edges_of_pairs(outline: Outline, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For pairs whose k-th is with shape ``shape[k]``: every such pair's edges in a row (their indices), the pair
    each belongs to, and where each pair's edges start in that row."""
    counts = (outline.shape_ends - outline.first_edge)[shape]
    heads = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    return ranges(outline.first_edge[shape], counts), np.repeat(np.arange(len(shape)), counts), heads


def pair_signed_distances(x: np.ndarray, y: np.ndarray, outline: Outline, shape: np.ndarray) -> np.ndarray:
    """(P,) the signed distance from point (x[k], y[k]) to shape ``shape[k]``: the same bits as that entry of
    :func:`signed_distances`' matrix, for a few pairs of a large one."""
    if not len(shape):
        return np.zeros(0, dtype=np.result_type(x, outline.origins))
    edge, owner, heads = edges_of_pairs(outline, shape)
    o, e = outline.origins[edge], outline.edges[edge]
    heights, inverse = outline.end_heights[edge], outline.inverse_length2[edge]
    return _signed(
        x[owner], y[owner], o[:, 0], o[:, 1], e[:, 0], e[:, 1], heights, inverse, heads,
        outline.half_thickness[shape], outline.closed[shape],
    )  # fmt: skip


def closest_points(x: np.ndarray, y: np.ndarray, outline: Outline) -> np.ndarray:
    """(J, N, 2) the point of each shape's surface closest to each point (for a point inside, the boundary's)."""
    dx, dy = _projection(x, y, outline)
    distance = np.hypot(dx, dy)
    ends = outline.shape_ends
    out = np.empty((len(outline), len(x), 2), dtype=distance.dtype)
    columns = np.arange(len(x))
    for j, (start, end) in enumerate(zip(outline.first_edge, ends)):
        best = start + distance[start:end].argmin(axis=0)
        gap = distance[best, columns]
        # from the point back along its offset to the edge, then out by the half-thickness
        scale = np.divide(outline.half_thickness[j], gap, out=np.zeros_like(gap), where=gap > 0)
        out[j, :, 0] = x - dx[best, columns] * (1.0 - scale)
        out[j, :, 1] = y - dy[best, columns] * (1.0 - scale)
    return out


def polygon_area(points: np.ndarray) -> float:
    """Signed area (shoelace): positive when the vertices run counter-clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def pieces(vertices: np.ndarray, closed: bool, longest: float) -> np.ndarray:
    """The shape's boundary cut into straight pieces of at most ``longest`` metres, (k, 2, 2): each edge into
    equal parts, in order along the boundary (so the k-th piece of a shape is the same piece at every tick)."""
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 2)
    heads = vertices if closed else vertices[:-1]
    tails = np.roll(vertices, -1, axis=0) if closed else vertices[1:]
    return cut_edges(heads, tails, longest)[0]


def cut_edges(heads: np.ndarray, tails: np.ndarray, longest: float) -> tuple[np.ndarray, np.ndarray]:
    """Edges heads[i] → tails[i] cut into equal straight pieces of at most ``longest`` metres, in order:
    the pieces (k, 2, 2) and the index of the edge each comes from (k,). An edge of length 0 is one piece."""
    lengths = np.hypot(*(tails - heads).T)
    parts = np.maximum(np.ceil(lengths / longest - 1e-9), 1).astype(int)
    edge = np.repeat(np.arange(len(heads)), parts)
    first = np.repeat(np.cumsum(parts) - parts, parts)
    k = np.arange(len(edge)) - first
    share = parts[edge].astype(float)
    a = heads[edge] + (tails[edge] - heads[edge]) * (k / share)[:, None]
    b = heads[edge] + (tails[edge] - heads[edge]) * ((k + 1) / share)[:, None]
    return np.stack([a, b], axis=1), edge


def equivalent_radius(points: np.ndarray, closed: bool, thickness: float) -> float:
    """The radius of the disc of the same area as the shape (a wall: its capsules, ends rounded)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if closed:
        area = abs(polygon_area(points))
    else:
        length = float(np.hypot(*np.diff(points, axis=0).T).sum())
        area = length * thickness + math.pi * (thickness / 2) ** 2
    return math.sqrt(area / math.pi)


def segments_cross(points: np.ndarray, closed: bool) -> tuple[int, int] | None:
    """Two non-adjacent edges of the chain that touch or cross, as their indices; None for a simple chain."""
    heads = points if closed else points[:-1]
    tails = np.roll(points, -1, axis=0) if closed else points[1:]
    count = len(heads)
    for i in range(count):
        for k in range(i + 1, count):
            if k == i + 1 or (closed and i == 0 and k == count - 1):
                continue  # neighbours share a vertex
            if _touch(heads[i], tails[i], heads[k], tails[k]):
                return i, k
    return None


def _touch(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    def orient(a, b, c) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    def on(a, b, c) -> bool:  # c on segment ab, given collinear
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        (d1 == 0 and on(q1, q2, p1))
        or (d2 == 0 and on(q1, q2, p2))
        or (d3 == 0 and on(p1, p2, q1))
        or (d4 == 0 and on(p1, p2, q2))
    )
