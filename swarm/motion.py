"""Motion models of obstacles and targets: pure functions of time (seconds) to positions (metres).

Every motion is given its start position and answers ``position(t)`` for a scalar ``t`` and
``positions(ts)`` for an array, so a world, a recorder or a test can sample it without stepping it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .expr import compile_expr

__all__ = ["Motion", "StaticMotion", "LinearMotion", "WaypointMotion", "ExprMotion"]


class Motion:
    """Base class: ``positions(ts)`` is the one method a motion must implement."""

    kind = "abstract"

    def positions(self, ts: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def position(self, t: float) -> np.ndarray:
        return self.positions(np.array([float(t)]))[0]


@dataclass(frozen=True)
class StaticMotion(Motion):
    start: tuple[float, float]
    kind = "static"

    def positions(self, ts: np.ndarray) -> np.ndarray:
        ts = np.asarray(ts, dtype=float)
        return np.broadcast_to(np.asarray(self.start, dtype=float), ts.shape + (2,)).copy()


@dataclass(frozen=True)
class LinearMotion(Motion):
    start: tuple[float, float]
    velocity: tuple[float, float]
    kind = "linear"

    def positions(self, ts: np.ndarray) -> np.ndarray:
        ts = np.asarray(ts, dtype=float)[..., None]
        return np.asarray(self.start, dtype=float) + ts * np.asarray(self.velocity, dtype=float)


@dataclass(frozen=True)
class WaypointMotion(Motion):
    """Constant speed along start → points[0] → … → points[-1]; then ``stop`` there or ``loop`` back to start."""

    start: tuple[float, float]
    points: tuple[tuple[float, float], ...]
    speed: float
    loop: bool = False
    kind = "waypoints"
    _vertices: np.ndarray = field(init=False, repr=False, compare=False)
    _arc: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        vertices = np.vstack([np.asarray(self.start, float)[None, :], np.asarray(self.points, float)])
        if self.loop:
            vertices = np.vstack([vertices, vertices[:1]])
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(vertices, axis=0).T))])
        object.__setattr__(self, "_vertices", vertices)
        object.__setattr__(self, "_arc", arc)

    def positions(self, ts: np.ndarray) -> np.ndarray:
        ts = np.asarray(ts, dtype=float)
        total = self._arc[-1]
        s = np.maximum(ts, 0.0) * self.speed
        if total <= 0.0:
            s = np.zeros_like(s)
        elif self.loop:
            s = np.mod(s, total)
        else:
            s = np.minimum(s, total)
        x = np.interp(s, self._arc, self._vertices[:, 0])
        y = np.interp(s, self._arc, self._vertices[:, 1])
        return np.stack([x, y], axis=-1)


@dataclass(frozen=True)
class ExprMotion(Motion):
    """pos(t) = start + (x(t), y(t)), with x and y safe math expressions in ``t`` (see :mod:`swarm.expr`)."""

    start: tuple[float, float]
    x: str
    y: str
    kind = "expr"
    _fx: object = field(init=False, repr=False, compare=False)
    _fy: object = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_fx", compile_expr(self.x))
        object.__setattr__(self, "_fy", compile_expr(self.y))

    def __reduce__(self):  # compiled closures do not pickle; the source text does
        return (ExprMotion, (self.start, self.x, self.y))

    def positions(self, ts: np.ndarray) -> np.ndarray:
        ts = np.asarray(ts, dtype=float)
        offset = np.stack([self._fx(ts), self._fy(ts)], axis=-1)
        return np.asarray(self.start, dtype=float) + offset
