"""Motion models of obstacles and targets: pure functions of time (seconds) to positions (metres).

Every motion is given its start position and answers ``position(t)`` for a scalar ``t`` and
``positions(ts)`` for an array, so a world, a recorder or a test can sample it without stepping it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarm.config import ConfigError, as_number, as_point, check_keys
from swarm.core.expr import ExprError, compile_expr

__all__ = [
    "ExprMotion",
    "FleeMotion",
    "LinearMotion",
    "Motion",
    "RandomWalkMotion",
    "StaticMotion",
    "WaypointMotion",
    "motion_from_table",
    "motion_kinds",
    "register_motion",
]


class Motion:
    """Base class: ``positions(ts)`` is the one method a motion must implement."""

    kind = "abstract"
    stateful = False  # True: the world steps it from the state of the run (see FleeMotion)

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
    """pos(t) = start + (x(t), y(t)), with x and y safe math expressions in ``t`` (see :mod:`swarm.core.expr`)."""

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


@dataclass(frozen=True)
class RandomWalkMotion(Motion):
    """A seeded random walk at constant ``speed``: every second the heading turns by U(−turn, +turn) radians;
    the walker reflects off the edges of ``area`` (xmin, ymin, xmax, ymax). A pure function of time: the path is
    generated once per second from ``seed`` and interpolated, so any t gives the same answer in any process."""

    start: tuple[float, float]
    speed: float
    seed: int
    turn: float = 0.5
    area: tuple[float, float, float, float] | None = None
    kind = "random_walk"
    _path: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_path", [np.asarray(self.start, dtype=float)])

    def __reduce__(self):
        return (RandomWalkMotion, (self.start, self.speed, self.seed, self.turn, self.area))

    def _extend(self, seconds: int) -> np.ndarray:
        path = self._path
        if len(path) <= seconds:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed))
            turns = rng.uniform(-self.turn, self.turn, size=seconds + 1)
            heading0 = rng.uniform(0, 2 * np.pi)
            headings = heading0 + np.cumsum(turns)
            points = [np.asarray(self.start, dtype=float)]
            for k in range(seconds):
                step = self.speed * np.array([np.cos(headings[k]), np.sin(headings[k])])
                points.append(_reflect(points[-1] + step, self.area))
            self._path[:] = points
        return np.asarray(self._path)

    def positions(self, ts: np.ndarray) -> np.ndarray:
        ts = np.maximum(np.asarray(ts, dtype=float), 0.0)
        path = self._extend(int(np.ceil(ts.max())) + 1 if ts.size else 1)
        grid = np.arange(len(path), dtype=float)
        return np.stack([np.interp(ts, grid, path[:, 0]), np.interp(ts, grid, path[:, 1])], axis=-1)


def _reflect(point: np.ndarray, area: tuple[float, float, float, float] | None) -> np.ndarray:
    if area is None:
        return point
    low, high = np.array(area[:2]), np.array(area[2:])
    span = high - low
    offset = np.mod(point - low, 2 * span)
    return low + np.where(offset > span, 2 * span - offset, offset)


@dataclass(frozen=True)
class FleeMotion(Motion):
    """A target that runs straight away from the nearest robot at ``speed`` (m/s), kept ``keep_off`` m inside the
    bounds. It depends on where the robots are, so the world steps it (see :meth:`step`); ``positions`` gives
    only its start, which is where it stands before the run."""

    start: tuple[float, float]
    speed: float
    keep_off: float = 1.0
    kind = "flee"
    stateful = True

    def positions(self, ts: np.ndarray) -> np.ndarray:
        ts = np.asarray(ts, dtype=float)
        return np.broadcast_to(np.asarray(self.start, dtype=float), ts.shape + (2,)).copy()

    def step(
        self, here: np.ndarray, robots: np.ndarray, dt: float, bounds: tuple[float, float, float, float]
    ) -> np.ndarray:
        if robots.size == 0:
            return here
        away = here - robots[int(np.argmin(np.hypot(*(robots - here).T)))]
        norm = float(np.hypot(*away))
        direction = away / norm if norm > 1e-12 else np.array([1.0, 0.0])
        xmin, ymin, xmax, ymax = bounds
        k = self.keep_off
        return np.clip(here + self.speed * dt * direction, [xmin + k, ymin + k], [xmax - k, ymax - k])


# -- from a scenario file: every motion kind registers how it reads its table ------------------------------------

Point = tuple[float, float]
MotionReader = Callable[[Mapping[str, Any], Point, str], Motion]


@dataclass(frozen=True)
class _Kind:
    keys: tuple[str, ...]  # the keys its table may have besides "type"
    read: MotionReader
    targets_only: bool


_KINDS: dict[str, _Kind] = {}


def register_motion(kind: str, keys: tuple[str, ...] = (), *, targets_only: bool = False):
    """Register the reader of motion ``kind`` (``motion = { type = kind, … }`` in a scenario); a name used twice
    is a mistake."""

    def decorate(read: MotionReader) -> MotionReader:
        if kind in _KINDS:
            raise ValueError(f"motion {kind!r} is registered twice")
        _KINDS[kind] = _Kind(("type", *keys), read, targets_only)
        return read

    return decorate


def motion_kinds() -> list[str]:
    return list(_KINDS)


def motion_from_table(table: Mapping[str, Any] | None, start: Point, where: str, *, for_target: bool) -> Motion:
    """The motion a scenario's ``motion`` table describes (none: the body stays at its start); ConfigError names
    the field that is wrong."""
    if table is None:
        return StaticMotion(start)
    kind = table.get("type")
    if kind not in _KINDS:
        raise ConfigError(f"{where}.type", f"expected one of {', '.join(map(repr, _KINDS))}, got {kind!r}")
    entry = _KINDS[kind]
    check_keys(table, entry.keys, where)
    if entry.targets_only and not for_target:
        raise ConfigError(f"{where}.type", f"{kind!r} is for targets only")
    return entry.read(table, start, where)


def _required(table: Mapping[str, Any], key: str, where: str, what: str = "") -> Any:
    if key not in table:
        raise ConfigError(f"{where}.{key}", "missing required key" + (f" ({what})" if what else ""))
    return table[key]


def _speed(table: Mapping[str, Any], where: str, what: str = "m/s") -> float:
    speed = as_number(_required(table, "speed", where, what), f"{where}.speed")
    if speed < 0:
        raise ConfigError(f"{where}.speed", f"must be >= 0, got {speed}")
    return speed


@register_motion("static")
def _static(table: Mapping[str, Any], start: Point, where: str) -> Motion:
    return StaticMotion(start)


@register_motion("linear", ("velocity",))
def _linear(table: Mapping[str, Any], start: Point, where: str) -> Motion:
    velocity = _required(table, "velocity", where, "[vx, vy] in m/s")
    return LinearMotion(start, as_point(velocity, f"{where}.velocity"))


@register_motion("waypoints", ("points", "speed", "loop"))
def _waypoints(table: Mapping[str, Any], start: Point, where: str) -> Motion:
    points = table.get("points")
    if not isinstance(points, list) or not points:
        raise ConfigError(f"{where}.points", "expected a non-empty array of [x, y] points")
    speed = _speed(table, where)
    loop = table.get("loop", False)
    if not isinstance(loop, bool):
        raise ConfigError(f"{where}.loop", f"expected true or false, got {loop!r}")
    return WaypointMotion(start, tuple(as_point(p, f"{where}.points[{i}]") for i, p in enumerate(points)), speed, loop)


@register_motion("expr", ("x", "y"))
def _expr(table: Mapping[str, Any], start: Point, where: str) -> Motion:
    for axis in ("x", "y"):
        _required(table, axis, where, 'an expression in t, e.g. "t/10"; "0" for none')
    try:
        ExprMotion(start, table["x"], "0")
    except ExprError as exc:
        raise ConfigError(f"{where}.x", str(exc)) from None
    try:
        return ExprMotion(start, table["x"], table["y"])
    except ExprError as exc:
        raise ConfigError(f"{where}.y", str(exc)) from None


@register_motion("random_walk", ("speed", "seed", "turn", "area"))
def _random_walk(table: Mapping[str, Any], start: Point, where: str) -> Motion:
    speed = _speed(table, where)
    seed = as_number(_required(table, "seed", where), f"{where}.seed", integer=True)
    if not 0 <= seed < 2**63:
        raise ConfigError(f"{where}.seed", f"must be in [0, 2**63), got {seed}")
    turn = as_number(table.get("turn", 0.5), f"{where}.turn")
    area = table.get("area")
    if area is not None:
        if not isinstance(area, list) or len(area) != 4:
            raise ConfigError(f"{where}.area", "expected [xmin, ymin, xmax, ymax]")
        area = tuple(as_number(v, f"{where}.area[{i}]") for i, v in enumerate(area))
        if not (area[0] < area[2] and area[1] < area[3]):
            raise ConfigError(f"{where}.area", "expected xmin < xmax and ymin < ymax")
        if not (area[0] <= start[0] <= area[2] and area[1] <= start[1] <= area[3]):
            raise ConfigError(f"{where}.area", f"the start {list(start)} is outside the area")
    return RandomWalkMotion(start, speed, seed, turn, area)


@register_motion("flee", ("speed", "keep_off"), targets_only=True)
def _flee(table: Mapping[str, Any], start: Point, where: str) -> Motion:
    speed = _speed(table, where, "m/s; keep it below the robots' speed")
    keep_off = as_number(table.get("keep_off", 1.0), f"{where}.keep_off")
    if keep_off < 0:
        raise ConfigError(f"{where}.keep_off", f"must be >= 0, got {keep_off}")
    return FleeMotion(start, speed, keep_off)
