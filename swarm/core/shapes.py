"""Obstacles that are not discs: boxes, polygons and walls, static or moving, read from scenario tables.

A shape is a rigid outline around an *anchor* point: the anchor follows any motion model (``motion`` as for a
disc obstacle) and the outline turns about it at ``spin`` degrees per second. Boxes and polygons are closed
outlines; a wall is a polyline with a thickness. On the wire and in the planners every shape is one of the two
kinds of :class:`swarm.geometry.outline.Outline`: closed (boxes become their four corners) or open with a
half-thickness.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm.config import ConfigError, as_identifier, as_number, as_point, check_keys
from swarm.core.motion import Motion, StaticMotion, motion_from_table
from swarm.geometry.outline import Outline, equivalent_radius, polygon_area, segments_cross

__all__ = ["SHAPE_KINDS", "ShapeSet", "ShapeSpec", "shape_from_table"]

SHAPE_KINDS = ("box", "polygon", "wall")
MAX_VERTICES = 10_000


def rotated(points: np.ndarray, cos: float, sin: float) -> np.ndarray:
    """Points (k, 2) turned by the angle of (cos, sin), each coordinate two products and a sum: not a BLAS product,
    whose kernel (chosen for the CPU) fuses them its own way, so that the same scenario would move its shapes by
    other last bits on another machine."""
    x, y = points[:, 0], points[:, 1]
    return np.column_stack([x * cos - y * sin, x * sin + y * cos])


@dataclass(frozen=True)
class ShapeSpec:
    id: str
    kind: str  # one of SHAPE_KINDS
    local: tuple[tuple[float, float], ...]  # vertices relative to the anchor at t = 0
    closed: bool
    thickness: float  # walls; 0 for boxes and polygons
    motion: Motion  # of the anchor
    spin: float = 0.0  # radians per second, counter-clockwise

    @property
    def moving(self) -> bool:
        return not isinstance(self.motion, StaticMotion) or self.spin != 0.0

    @property
    def equivalent_radius(self) -> float:
        """The radius of the disc of the same area: a shape's r_obs in eq. (1) (docs/method.md)."""
        return equivalent_radius(np.asarray(self.local, dtype=float), self.closed, self.thickness)

    def vertices_at(self, anchor: np.ndarray, time: float) -> np.ndarray:
        local = np.asarray(self.local, dtype=float)
        if self.spin:
            turn = self.spin * time
            cos, sin = math.cos(turn), math.sin(turn)
            local = rotated(local, cos, sin)
        return local + np.asarray(anchor, dtype=float)


class ShapeSet:
    """The world's shapes; :meth:`outline` gives them at an instant (computed once if none moves)."""

    def __init__(self, shapes: Sequence[ShapeSpec]):
        self.shapes = tuple(shapes)
        self.ids = tuple(s.id for s in self.shapes)
        self.closed = np.array([s.closed for s in self.shapes], dtype=bool)
        self.half_thickness = np.array([s.thickness / 2 for s in self.shapes], dtype=float)
        self.radii = np.array([s.equivalent_radius for s in self.shapes], dtype=float)
        self.moving = any(s.moving for s in self.shapes)
        self._static: tuple[Outline, list[np.ndarray]] | None = None

    def __len__(self) -> int:
        return len(self.shapes)

    def at(self, anchors: np.ndarray, time: float) -> tuple[Outline, list[np.ndarray]]:
        """The outline of every shape and each one's vertices, with the anchors (J, 2) where they are at ``time``."""
        if not self.moving and self._static is not None:
            return self._static
        vertices = [s.vertices_at(a, time) for s, a in zip(self.shapes, np.asarray(anchors).reshape(-1, 2))]
        outline = Outline.of(vertices, self.closed, self.half_thickness)
        if not self.moving:
            self._static = (outline, vertices)
        return outline, vertices


# -- scenario tables ---------------------------------------------------------------------------------------------

_COMMON = ("id", "shape", "start", "motion", "spin")
SHAPE_KEYS = {
    "box": (*_COMMON, "size", "angle"),
    "polygon": (*_COMMON, "points"),
    "wall": (*_COMMON, "points", "thickness"),
}


def _points(value: Any, where: str, least: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) < least:
        got = f"{len(value)} point(s)" if isinstance(value, list) else type(value).__name__
        raise ConfigError(where, f"expected an array of at least {least} [x, y] points, got {got}")
    if len(value) > MAX_VERTICES:
        raise ConfigError(where, f"{len(value)} points (at most {MAX_VERTICES})")
    return np.array([as_point(p, f"{where}[{i}]") for i, p in enumerate(value)], dtype=float)


def _degrees(table: Mapping[str, Any], key: str, where: str) -> float:
    return math.radians(as_number(table.get(key, 0.0), f"{where}.{key}"))


def shape_from_table(table: Mapping[str, Any], where: str) -> ShapeSpec:
    """A ``[[obstacles]]`` table with ``shape = "box" | "polygon" | "wall"`` (docs/scenarios.md)."""
    kind = table["shape"]
    if kind not in SHAPE_KINDS:
        raise ConfigError(f"{where}.shape", f"unknown shape {kind!r} (known: disc, {', '.join(SHAPE_KINDS)})")
    check_keys(table, SHAPE_KEYS[kind], where)
    if "id" not in table:
        raise ConfigError(f"{where}.id", "missing required key")
    shape_id = as_identifier(table["id"], f"{where}.id")
    spin = _degrees(table, "spin", where)
    thickness = 0.0
    if kind == "box":
        for key in ("start", "size"):
            if key not in table:
                raise ConfigError(
                    f"{where}.{key}", "missing required key" + (" ([width, height] in metres)" if key == "size" else "")
                )
        anchor = np.array(as_point(table["start"], f"{where}.start"))
        width, height = as_point(table["size"], f"{where}.size")
        if width <= 0 or height <= 0:
            raise ConfigError(f"{where}.size", f"width and height must be > 0, got {[width, height]}")
        angle = _degrees(table, "angle", where)
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float) * (width / 2, height / 2)
        cos, sin = math.cos(angle), math.sin(angle)
        local = rotated(corners, cos, sin)
        closed = True
    else:
        if "points" not in table:
            raise ConfigError(f"{where}.points", "missing required key (an array of [x, y] points in metres)")
        closed = kind == "polygon"
        points = _points(table["points"], f"{where}.points", 3 if closed else 2)
        crossing = segments_cross(points, closed)
        if crossing is not None:
            i, k = crossing
            raise ConfigError(f"{where}.points", f"self-intersecting: edges {i} and {k} cross or touch")
        if closed:
            if abs(polygon_area(points)) <= 1e-12:
                raise ConfigError(f"{where}.points", "the polygon has no area (its points are collinear)")
        else:
            lengths = np.hypot(*np.diff(points, axis=0).T)
            if (lengths <= 0).any():
                k = int(np.argmax(lengths <= 0))
                raise ConfigError(f"{where}.points", f"points {k} and {k + 1} are equal: a wall of zero length")
            if "thickness" not in table:
                raise ConfigError(f"{where}.thickness", "missing required key (metres)")
            thickness = as_number(table["thickness"], f"{where}.thickness")
            if thickness <= 0:
                raise ConfigError(f"{where}.thickness", f"must be > 0, got {thickness}")
        anchor = np.array(as_point(table["start"], f"{where}.start")) if "start" in table else points.mean(axis=0)
        local = points - anchor
    motion_table = table.get("motion")
    if motion_table is not None and not isinstance(motion_table, Mapping):
        raise ConfigError(f"{where}.motion", f"expected a table, got {type(motion_table).__name__}")
    motion = motion_from_table(motion_table, (float(anchor[0]), float(anchor[1])), f"{where}.motion", for_target=False)
    return ShapeSpec(
        id=shape_id,
        kind=kind,
        local=tuple((float(x), float(y)) for x, y in local),
        closed=closed,
        thickness=thickness,
        motion=motion,
        spin=spin,
    )
