"""Occupancy grids as static obstacles: their exact surface and signed distance field (files: map_files).

An :class:`OccupancyMap` derives, once, what the world and the sensors ask of it every tick:

- ``segments``: the exact surface of the occupied region (the union of its cells as closed squares), as
  axis-aligned segments merged into maximal straight runs, with a bucket index so that the segments near a point
  are found without a pass over all of them (``segments_near``, ``surface_near``);
- ``distance``: a signed distance field at the cell centres, interpolated by ``distance_at`` and swept along
  straight moves by ``swept_distance`` (continuous collision checking at the cost of a few lookups).

scipy is imported only when a map is built: a process that never sees a map does not pay for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["DISTANCE_ERROR", "OVERSHOOT", "SAMPLE_ERROR", "OccupancyMap"]

BUCKET_METRES = 2.0  # side of the index's square buckets: a sensor's reach covers a handful of them
MAX_BUCKETS_A_SIDE = 256  # coarser buckets on huge maps, so the index stays small
# Errors of the distance field, in cells (see OccupancyMap):
SAMPLE_ERROR = (math.sqrt(2.0) - 1.0) / 2.0  # proven: how much a sample at a cell centre may exceed the exact value
DISTANCE_ERROR = math.sqrt(2.0) - 0.5  # proven: |distance_at - exact|, a 1-Lipschitz field's interpolation + samples
# measured: the most distance_at over-states a clearance, on hundreds of random maps: (1 + √2)/8 = 0.302 at convex
# corners, rounded up; tests/unit/geometry/test_grid_map.py checks it on seeded random maps
OVERSHOOT = 0.31


def _signed_distance_cells(occupied: np.ndarray) -> np.ndarray:
    """(H + 2, W + 2) float32 signed distance in cells at the centres of the cells and of a free ring around them.

    A free centre gets its exact distance to the occupied square whose *centre* is nearest (scipy's feature
    transform); an occupied centre, minus its distance to the nearest such free square. The square with the
    nearest centre is not always the nearest square, so the magnitude may exceed the exact one, by at most
    ``SAMPLE_ERROR`` = (√2 − 1)/2 cell: with e the distance to the nearest centre, every square is at least
    e − √2/2 away (a square lies within √2/2 of its centre) and the chosen one at most e − 1/2 (its surface is at
    least 1/2 from its centre towards us). Along a straight wall and at a lone corner the value is exact.
    """
    from scipy import ndimage

    padded = np.pad(occupied, 1)  # the ring: the area outside the image is free
    out = np.full(padded.shape, np.inf, dtype=np.float32)
    rows = np.arange(padded.shape[0], dtype=np.int32)[:, None]
    columns = np.arange(padded.shape[1], dtype=np.int32)[None, :]
    for inside in (False, True):
        region = padded if inside else ~padded  # the centres that get a value in this pass
        if region.all():  # nothing to measure to (an empty map): +inf outside
            continue
        nearest = ndimage.distance_transform_edt(region, return_distances=False, return_indices=True)
        gap_rows = np.abs(nearest[0] - rows).astype(np.float32) - 0.5
        gap_columns = np.abs(nearest[1] - columns).astype(np.float32) - 0.5
        np.maximum(gap_rows, 0.0, out=gap_rows)
        np.maximum(gap_columns, 0.0, out=gap_columns)
        magnitude = np.hypot(gap_rows, gap_columns)
        if inside:
            np.negative(magnitude, out=out, where=region)
        else:
            np.copyto(out, magnitude, where=region)
    return out


def _runs(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal runs of True along each row of a 2-D bool array: (row, first, end) with ``end`` exclusive."""
    framed = np.zeros((edges.shape[0], edges.shape[1] + 2), dtype=np.int8)
    framed[:, 1:-1] = edges
    change = np.diff(framed, axis=1)
    row, first = np.nonzero(change == 1)
    _, end = np.nonzero(change == -1)  # row-major order: each run's end pairs with its start
    return row, first, end


def _boundary_cells(occupied: np.ndarray) -> np.ndarray:
    """(K, 2, 2) float64 in cell units: the occupied region's boundary, each segment a maximal straight run of cell
    edges with the occupied side on its left (counter-clockwise around obstacles, clockwise around holes)."""
    padded = np.pad(occupied, 1)
    below, above = padded[:-1, 1:-1], padded[1:, 1:-1]  # (H + 1, W): either side of the line y = k
    left, right = padded[1:-1, :-1].T, padded[1:-1, 1:].T  # (W + 1, H): either side of the line x = c
    pieces = []
    for mask, horizontal, forward in (
        (above & ~below, True, True),  # an obstacle's bottom: left to right
        (left & ~right, False, True),  # its right side: upwards
        (below & ~above, True, False),  # its top: right to left
        (right & ~left, False, False),  # its left side: downwards
    ):
        line, first, end = (a.astype(np.float64) for a in _runs(mask))
        a, b = (first, end) if forward else (end, first)
        if horizontal:
            pieces.append(np.stack([np.stack([a, line], -1), np.stack([b, line], -1)], axis=1))
        else:
            pieces.append(np.stack([np.stack([line, a], -1), np.stack([line, b], -1)], axis=1))
    return np.concatenate(pieces) if pieces else np.zeros((0, 2, 2))


@dataclass(frozen=True)
class _Buckets:
    """Square buckets of ``size`` cells over the map, each listing the segments that touch it (CSR layout)."""

    size: int  # cells a side
    shape: tuple[int, int]  # (rows, columns) of buckets
    start: np.ndarray  # (rows * columns + 1,) where each bucket's list begins in ``items``
    items: np.ndarray  # segment indices, bucket after bucket

    @classmethod
    def of(cls, cells: np.ndarray, grid_shape: tuple[int, int], size: int) -> _Buckets:
        # bucket b covers cells [b * size, (b + 1) * size); the far edge of the map (cell coordinate W) gets a bucket
        shape = (grid_shape[0] // size + 1, grid_shape[1] // size + 1)
        low = (np.minimum(cells[:, 0], cells[:, 1]) // size).astype(np.int64)  # integers: exact
        high = (np.maximum(cells[:, 0], cells[:, 1]) // size).astype(np.int64)
        span = high - low + 1  # (K, 2) buckets along x and y; one of them is 1 (axis-aligned segments)
        counts = span[:, 0] * span[:, 1]
        segment = np.repeat(np.arange(len(cells)), counts)
        step = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        bx = low[segment, 0] + step % span[segment, 0]
        by = low[segment, 1] + step // span[segment, 0]
        bucket = by * shape[1] + bx
        order = np.argsort(bucket, kind="stable")
        start = np.zeros(shape[0] * shape[1] + 1, dtype=np.int64)
        np.cumsum(np.bincount(bucket, minlength=shape[0] * shape[1]), out=start[1:])
        return cls(size, shape, start, segment[order].astype(np.int64))

    def near(self, x: float, y: float, reach: float) -> np.ndarray:
        """Segments in the buckets the square [x ± reach] × [y ± reach] (cell units) touches, each once."""
        slack = 1e-6  # a bucket's worth of rounding is far beyond this; a superset is harmless
        bx0, bx1 = math.floor((x - reach) / self.size - slack), math.floor((x + reach) / self.size + slack)
        by0, by1 = math.floor((y - reach) / self.size - slack), math.floor((y + reach) / self.size + slack)
        rows, columns = self.shape
        if bx1 < 0 or by1 < 0 or bx0 >= columns or by0 >= rows:
            return np.zeros(0, dtype=np.int64)
        bx0, bx1, by0, by1 = max(bx0, 0), min(bx1, columns - 1), max(by0, 0), min(by1, rows - 1)
        # a row of buckets is one contiguous slice of ``items``
        lists = [
            self.items[self.start[by * columns + bx0] : self.start[by * columns + bx1 + 1]]
            for by in range(by0, by1 + 1)
        ]
        found = np.concatenate(lists)  # a copy: the caller may do as it likes with it
        return np.unique(found) if len(lists) > 1 or bx1 > bx0 else found


def _points(points: Any, name: str) -> np.ndarray:
    """(n, 2) float64 from (n, 2) or one (2,) point: a wrong shape is a bug in the caller, said at once."""
    array = np.asarray(points, dtype=np.float64)
    if array.shape[-1:] != (2,) or array.ndim > 2:
        raise ValueError(f"{name} must be (n, 2) or (2,) coordinates, got shape {array.shape}")
    return array.reshape(-1, 2)


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """Occupied cells as static obstacles, with their exact surface and a signed distance field.

    ``occupied[r, c]`` is the cell [x0 + c·res, x0 + (c+1)·res] × [y0 + r·res, y0 + (r+1)·res] with
    ``(x0, y0) = origin``: row 0 is the map's *bottom* row (the image flipped). The obstacle is the union of the
    occupied cells as closed squares; everything else, including the area outside the image, is free.

    Derived once, at construction:

    - ``segments`` (K, 2, 2): the exact surface of the obstacle, maximal straight runs of cell edges between an
      occupied cell and a free (or off-map) one, each with the obstacle on its left;
    - ``distance`` (H, W) float32: the signed distance (metres) from each cell's centre to that surface, positive
      in free cells, negative in occupied ones (+inf everywhere on a map with no occupied cell). Each value is the
      exact distance to the occupied (free) square whose centre is nearest, so its magnitude may *exceed* the
      exact one, by at most (√2 − 1)/2·res ≈ 0.21·res (``SAMPLE_ERROR``, proven in
      :func:`_signed_distance_cells`), and only some cells away from the surface, where two squares compete:
      along a straight wall and at a lone corner it is exact.

    ``distance_at`` interpolates it bilinearly. Its error against the exact signed distance to ``segments``:

    - proven, on the image: at most (√2 − ½)·res ≈ 0.91·res either way (``DISTANCE_ERROR``): the exact field is
      1-Lipschitz, so interpolating it errs by at most the mean distance to the four centres (√2/2 cell), plus
      the samples' error;
    - measured on hundreds of random maps (~10⁶ points): in free space it *over-states* the clearance by at most
      0.302·res, the (1 + √2)/8 of a bilinear patch at a convex corner (the cone of the distance pinches to 0 at
      the corner, the patch does not): subtract ``distance_error`` (``OVERSHOOT`` = 0.31·res) to be safe. It
      under-states the clearance by up to ~0.6·res half-way between obstacles, where the distance peaks between
      the centres (safe). Inside occupied cells the same holds with the signs swapped. Along walls it is exact.
    """

    occupied: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    source: str = "<memory>"
    distance: np.ndarray = field(init=False, repr=False)
    segments: np.ndarray = field(init=False, repr=False)
    _padded_distance: np.ndarray = field(init=False, repr=False)
    _buckets: _Buckets = field(init=False, repr=False)

    def __post_init__(self) -> None:
        occupied = np.array(self.occupied, dtype=bool)  # our own copy: the derived data must never go stale
        if occupied.ndim != 2 or not occupied.size:
            raise ValueError(f"occupied must be a non-empty 2-D array, got shape {occupied.shape}")
        resolution = float(self.resolution)
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be a finite number > 0, got {self.resolution!r}")
        origin = (float(self.origin[0]), float(self.origin[1]))
        if not all(map(math.isfinite, origin)):
            raise ValueError(f"origin must be finite, got {self.origin!r}")
        occupied.flags.writeable = False
        padded = _signed_distance_cells(occupied) * np.float32(resolution)
        padded.flags.writeable = False
        cells = _boundary_cells(occupied)
        segments = cells * resolution + np.asarray(origin)
        segments.flags.writeable = False
        bucket_cells = max(math.ceil(BUCKET_METRES / resolution), math.ceil(max(occupied.shape) / MAX_BUCKETS_A_SIDE))
        for name, value in (
            ("occupied", occupied),
            ("resolution", resolution),
            ("origin", origin),
            ("_padded_distance", padded),
            ("distance", padded[1:-1, 1:-1]),
            ("segments", segments),
            ("_buckets", _Buckets.of(cells, occupied.shape, bucket_cells)),
        ):
            object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        height, width = self.occupied.shape
        return (
            f"OccupancyMap({self.source!r}, {width} × {height} cells of {self.resolution:g} m, "
            f"origin {self.origin}, {len(self.segments)} segments)"
        )

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the image."""
        height, width = self.occupied.shape
        x0, y0 = self.origin
        return (x0, y0, x0 + width * self.resolution, y0 + height * self.resolution)

    @property
    def distance_error(self) -> float:
        """Metres by which ``distance_at`` may over-state a clearance (``OVERSHOOT`` cells, measured)."""
        return OVERSHOOT * self.resolution

    def distance_at(self, points: np.ndarray) -> np.ndarray:
        """(n,) float64 signed distance (metres) at ``points`` (n, 2): ``distance`` interpolated bilinearly.

        Between the outermost cell centres and the image's edge the interpolation runs on to the centres of a ring
        of free cells just outside the image (computed with the rest). Outside the image, with ``q`` the image's
        nearest point and ``a`` the distance to it, the value is ``hypot(a, distance_at(q))``: the exact distance
        when the nearest surface is at ``q`` (a wall along the edge, seen straight across) or along the edge
        beside it, and never more than the exact distance (up to the error at ``q``) since everything occupied
        lies inside the image: at worst it says 1/√2 of the true clearance, far out diagonally. NaN coordinates
        give NaN; +inf on a map without occupied cells. Never raises.
        """
        points = _points(points, "points")
        height, width = self.occupied.shape
        if not len(points):
            return np.zeros(0)
        if not self.occupied.any():
            return np.where(np.isnan(points).any(axis=1), np.nan, np.inf)
        # coordinates in the padded grid of centres: the ring's centres are at 0 and W + 1, the image's edges at
        # 0.5 and W + 0.5
        u = (points[:, 0] - self.origin[0]) / self.resolution + 0.5
        v = (points[:, 1] - self.origin[1]) / self.resolution + 0.5
        unknown = np.isnan(u) | np.isnan(v)
        if unknown.any():
            u, v = np.where(unknown, 0.0, u), np.where(unknown, 0.0, v)
        uc, vc = np.clip(u, 0.5, width + 0.5), np.clip(v, 0.5, height + 0.5)
        column = np.minimum(np.floor(uc), width).astype(np.intp)
        row = np.minimum(np.floor(vc), height).astype(np.intp)
        fu, fv = uc - column, vc - row
        grid = self._padded_distance
        value = (grid[row, column] * (1.0 - fu) + grid[row, column + 1] * fu) * (1.0 - fv) + (
            grid[row + 1, column] * (1.0 - fu) + grid[row + 1, column + 1] * fu
        ) * fv
        outside = np.hypot(u - uc, v - vc) * self.resolution
        value = np.where(outside > 0.0, np.hypot(outside, value), value)
        if unknown.any():
            value[unknown] = np.nan
        return value

    def swept_distance(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """(n,) the smallest ``distance_at`` along each straight path p0[i] → p1[i] (n, 2), sampled at a spacing of
        at most ``resolution / 2`` (ends included), so a one-cell wall between the ends is never stepped over. Its
        cost grows with the path's length over the resolution: it is meant for one tick of motion."""
        p0, p1 = _points(p0, "p0"), _points(p1, "p1")
        if p0.shape != p1.shape:
            raise ValueError(f"p0 and p1 must have the same shape, got {p0.shape} and {p1.shape}")
        if not len(p0):
            return np.zeros(0)
        change = p1 - p0
        length = np.hypot(change[:, 0], change[:, 1])
        finite = np.isfinite(length)
        result = np.minimum(self.distance_at(p0), self.distance_at(p1))  # non-finite paths: their ends only
        if not finite.any():
            return result
        starts, change = p0[finite], change[finite]
        count = np.maximum(np.ceil(length[finite] / (self.resolution / 2.0)), 1).astype(np.int64) + 1  # >= 2 a path
        first = np.cumsum(count) - count
        path = np.repeat(np.arange(len(count)), count)
        t = (np.arange(count.sum()) - first[path]) / (count[path] - 1)
        samples = starts[path] + t[:, None] * change[path]
        result[finite] = np.minimum.reduceat(self.distance_at(samples), first)
        return result

    def segments_near(self, center: np.ndarray, radius: float) -> np.ndarray:
        """Indices (into ``segments``, increasing) of the segments that may lie within ``radius`` of ``center``:
        a superset from the bucket index that never misses one; the caller measures the exact distances."""
        x = (float(center[0]) - self.origin[0]) / self.resolution
        y = (float(center[1]) - self.origin[1]) / self.resolution
        reach = float(radius) / self.resolution
        if not (math.isfinite(x) and math.isfinite(y) and reach >= 0):  # a NaN anywhere: nothing is near it
            return np.zeros(0, dtype=np.int64)
        if reach == math.inf:
            return np.arange(len(self.segments))
        return self._buckets.near(x, y, reach)

    def surface_near(self, center: np.ndarray, radius: float) -> np.ndarray:
        """(k, 2, 2) the pieces of ``segments`` inside the disc of ``radius`` around ``center``: each segment that
        crosses the disc clipped to it (what a range sensor of that reach can sense), keeping its direction;
        pieces of zero length (a segment that only touches the circle) are left out."""
        segments = self.segments[self.segments_near(center, radius)]
        if not len(segments):
            return np.zeros((0, 2, 2))
        a = segments[:, 0] - np.asarray(center, dtype=np.float64)
        e = segments[:, 1] - segments[:, 0]
        # |a + t e|² = r², t in [0, 1]
        ee = (e * e).sum(axis=1)
        ae = (a * e).sum(axis=1)
        discriminant = ae * ae - ee * ((a * a).sum(axis=1) - float(radius) ** 2)
        root = np.sqrt(np.maximum(discriminant, 0.0))
        t0 = np.maximum((-ae - root) / ee, 0.0)
        t1 = np.minimum((-ae + root) / ee, 1.0)
        keep = (discriminant > 0) & (t1 > t0)
        base, e = segments[keep, 0], e[keep]
        return np.stack([base + t0[keep, None] * e, base + t1[keep, None] * e], axis=1)
