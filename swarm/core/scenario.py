"""Scenario files (TOML): parsing and validation into frozen, pure data.

Every error is a :class:`ScenarioError` whose message is one line: ``FILE: table.field: what is wrong``.
The reference of the format is docs/scenarios.md.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swarm.config import ConfigError, as_identifier, as_number, as_point, build, check_keys, read_text
from swarm.contracts import RobotBody
from swarm.core.crowd import GENERATED_PREFIX, CrowdMotion, CrowdSpec
from swarm.core.kinematics import HOLONOMIC, KinematicsSpec, kinematics_from_table
from swarm.core.motion import Motion, motion_from_table
from swarm.core.sensors import DISC_SENSOR, SensorSpec, sensor_from_table
from swarm.core.shapes import ShapeSpec, shape_from_table
from swarm.geometry.grid_map import OccupancyMap
from swarm.geometry.map_files import MapError, load_occupancy_map
from swarm.ids import MAP_ID, is_map_segment_id
from swarm.planning.planners import planner_class

__all__ = [
    "ObstacleSpec",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "TargetSpec",
    "load_scenario",
    "parse_scenario",
    "scenario_from_table",
]

MAX_BODIES = 10_000
MAX_TICKS = 10_000_000


class ScenarioError(ValueError):
    """A scenario that cannot be used; ``str()`` is the one line to show the user."""


@dataclass(frozen=True)
class RobotSpec:
    id: str
    start: tuple[float, float]
    radius: float
    sensor_range: float
    moving_step: float
    target: str | None
    planner: str
    planner_params: Any
    heading: float = 0.0  # radians, at the start
    kinematics: KinematicsSpec = HOLONOMIC
    sensor: SensorSpec = DISC_SENSOR


@dataclass(frozen=True)
class ObstacleSpec:
    id: str
    radius: float
    motion: Motion


@dataclass(frozen=True)
class TargetSpec:
    id: str
    motion: Motion


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    seed: int
    max_ticks: int
    dt: float
    bounds: tuple[float, float, float, float]
    end: str  # "all" targets caught, or "any" robot catches its target
    catch_radius: float | None  # None: each robot's own radius
    robots: tuple[RobotSpec, ...]
    obstacles: tuple[ObstacleSpec, ...]
    targets: tuple[TargetSpec, ...]
    source: str = "<memory>"
    shapes: tuple[ShapeSpec, ...] = ()  # obstacles that are boxes, polygons or walls (``obstacles``: the discs)
    map: OccupancyMap | None = dataclasses.field(default=None, compare=False)  # static obstacles from a map file
    crowd: CrowdSpec | None = None  # how the obstacles of motion "crowd" walk (swarm.core.crowd)
    scale: str = "grid"  # how --robots N changes the swarm: copies on a grid, or re-laid on a circle (circle swaps)
    # where it came from, for a run in other processes: the TOML it was parsed from, and the overrides applied since
    # (swarm.core.overrides.apply_overrides records them; a process run passes them on as flags)
    text: str | None = dataclasses.field(default=None, compare=False, repr=False)
    overrides: tuple[tuple[str, Any], ...] = dataclasses.field(default=(), compare=False, repr=False)

    def robot(self, robot_id: str) -> RobotSpec:
        for robot in self.robots:
            if robot.id == robot_id:
                return robot
        raise KeyError(
            f"no robot {robot_id!r} in scenario {self.name!r} (robots: {', '.join(r.id for r in self.robots)})"
        )

    def body(self, robot: RobotSpec) -> RobotBody:
        return RobotBody(robot.id, robot.radius, robot.moving_step, self.dt, self.bounds, robot.sensor_range)

    def catch_radius_of(self, robot: RobotSpec) -> float:
        return robot.radius if self.catch_radius is None else self.catch_radius

    def with_planner(self, name: str) -> Scenario:
        """Every robot driven by planner ``name``; robots that already use it keep their parameters."""
        cls = planner_class(name)
        robots = tuple(
            r if r.planner == name else dataclasses.replace(r, planner=name, planner_params=cls.params_type())
            for r in self.robots
        )
        return dataclasses.replace(self, robots=robots)

    def with_overrides(
        self, *, seed: int | None = None, moving_step: float | None = None, max_ticks: int | None = None
    ) -> Scenario:
        """A copy with CLI overrides applied (``--seed``, ``--moving-step``, ``--max-ticks``)."""
        changes: dict[str, Any] = {}
        if seed is not None:
            changes["seed"] = int(seed)
        if max_ticks is not None:
            changes["max_ticks"] = int(max_ticks)
        if moving_step is not None:
            changes["robots"] = tuple(dataclasses.replace(r, moving_step=float(moving_step)) for r in self.robots)
        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------------------------------------------------------
# parsing

_TOP_KEYS = (
    "name",
    "description",
    "seed",
    "max_ticks",
    "dt",
    "bounds",
    "end",
    "catch_radius",
    "enclosed",
    "map",
    "map_unknown",
    "scale",
    "crowd",
    "robot_defaults",
    "robots",
    "obstacles",
    "targets",
)
_ROBOT_KEYS = (
    "id",
    "start",
    "radius",
    "sensor_range",
    "moving_step",
    "target",
    "planner",
    "heading",
    "kinematics",
    "sensor",
)
_OBSTACLE_KEYS = ("id", "shape", "start", "radius", "motion")
_TARGET_KEYS = ("id", "start", "motion")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. Raises :class:`ScenarioError` (one line) on any problem."""
    path = Path(path)
    return parse_scenario(read_text(path, "a scenario file", ScenarioError), source=str(path))


def parse_scenario(text: str, source: str = "<memory>") -> Scenario:
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: invalid TOML: {exc}") from None
    return dataclasses.replace(scenario_from_table(table, source), text=text)


def scenario_from_table(table: Mapping[str, Any], source: str = "<memory>") -> Scenario:
    """A scenario from its parsed TOML table (a file's, perhaps with keys changed: ``swarm sweep``); ``source``
    names it in errors and is the folder its map file is relative to. It has no ``text``: a process run cannot
    start from it."""
    try:
        return _scenario_from_table(table, source)
    except ConfigError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def _table(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(where, f"expected a table, got {type(value).__name__}")
    return value


def _array_of_tables(table: Mapping[str, Any], key: str) -> list[Mapping[str, Any]]:
    value = table.get(key, [])
    if not isinstance(value, list):
        raise ConfigError(key, f"expected an array of tables ([[{key}]]), got {type(value).__name__}")
    if len(value) > MAX_BODIES:
        raise ConfigError(key, f"{len(value)} entries (at most {MAX_BODIES})")
    return [_table(v, f"{key}[{i}]") for i, v in enumerate(value)]


def _positive(value: Any, where: str) -> float:
    number = as_number(value, where)
    if number <= 0:
        raise ConfigError(where, f"must be > 0, got {number!r}")
    return number


def _scenario_from_table(table: Mapping[str, Any], source: str) -> Scenario:
    check_keys(table, _TOP_KEYS, "")
    name = table.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ConfigError("name", f"expected a string, got {type(name).__name__}")
    description = table.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", f"expected a string, got {type(description).__name__}")
    seed = as_number(table.get("seed", 0), "seed", integer=True)
    if not 0 <= seed < 2**63:
        raise ConfigError("seed", f"must be in [0, 2**63), got {seed}")
    max_ticks = as_number(table.get("max_ticks", 1000), "max_ticks", integer=True)
    if not 1 <= max_ticks <= MAX_TICKS:
        raise ConfigError("max_ticks", f"must be in [1, {MAX_TICKS}], got {max_ticks}")
    dt = _positive(table.get("dt", 1.0), "dt")
    end = table.get("end", "all")
    if end not in ("all", "any"):
        raise ConfigError("end", f"expected 'all' (every target caught) or 'any' (one catch ends the run), got {end!r}")
    catch_radius = None if "catch_radius" not in table else _positive(table["catch_radius"], "catch_radius")
    scale = table.get("scale", "grid")
    if scale not in ("grid", "circle"):
        raise ConfigError(
            "scale",
            f"expected 'grid' (--robots adds copies on a grid) or 'circle' (re-lays a circle swap), got {scale!r}",
        )
    occupancy = _map(table, source)
    if "bounds" not in table and occupancy is not None:
        bounds_value = list(occupancy.bounds)
    elif "bounds" not in table:
        raise ConfigError("bounds", "missing required key (bounds = [xmin, ymin, xmax, ymax] in metres)")
    else:
        bounds_value = table["bounds"]
    if not isinstance(bounds_value, list) or len(bounds_value) != 4:
        raise ConfigError("bounds", f"expected [xmin, ymin, xmax, ymax], got {bounds_value!r}"[:200])
    bounds = tuple(as_number(v, f"bounds[{i}]") for i, v in enumerate(bounds_value))
    if not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
        raise ConfigError("bounds", f"expected xmin < xmax and ymin < ymax, got {list(bounds)}")

    targets = tuple(_target(t, f"targets[{i}]") for i, t in enumerate(_array_of_tables(table, "targets")))
    _unique([t.id for t in targets], "targets")
    target_ids = [t.id for t in targets]

    defaults = _table(table.get("robot_defaults", {}), "robot_defaults")
    check_keys(defaults, _ROBOT_KEYS[1:], "robot_defaults")
    robot_tables = _array_of_tables(table, "robots")
    if not robot_tables:
        raise ConfigError("robots", "no robots: add at least one [[robots]] table")
    robots = tuple(_robot(r, defaults, f"robots[{i}]", target_ids, bounds, dt) for i, r in enumerate(robot_tables))
    _unique([r.id for r in robots], "robots")
    if occupancy is not None:
        _check_free_starts(robots, occupancy)

    bodies = [_obstacle(o, f"obstacles[{i}]") for i, o in enumerate(_array_of_tables(table, "obstacles"))]
    crowd, members = _crowd(table, bodies)
    bodies += members
    enclosed = table.get("enclosed", False)
    if not isinstance(enclosed, bool):
        raise ConfigError("enclosed", f"expected true or false, got {enclosed!r}"[:200])
    if enclosed:
        bodies += bounding_walls(bounds)
    _unique([o.id for o in bodies], "obstacles")
    if occupancy is not None:
        for i, body in enumerate(bodies):
            if body.id == MAP_ID or is_map_segment_id(body.id):
                raise ConfigError(f"obstacles[{i}].id", f"{MAP_ID!r} and ids starting '{MAP_ID}.' name the map")
    obstacles = tuple(o for o in bodies if isinstance(o, ObstacleSpec))
    shapes = tuple(o for o in bodies if isinstance(o, ShapeSpec))

    scenario = Scenario(
        name=name,
        description=description,
        seed=seed,
        max_ticks=max_ticks,
        dt=dt,
        bounds=bounds,  # type: ignore[arg-type]
        end=end,
        catch_radius=catch_radius,
        robots=robots,
        obstacles=obstacles,
        targets=targets,
        source=source,
        shapes=shapes,
        map=occupancy,
        scale=scale,
        crowd=crowd,
    )
    _check_motions(scenario, bodies)
    return scenario


def _map(table: Mapping[str, Any], source: str) -> OccupancyMap | None:
    """``map = "maps/x.yaml"`` (a ROS map_server file, relative to the scenario's folder) and ``map_unknown``."""
    unknown = table.get("map_unknown", "occupied")
    if unknown not in ("occupied", "free"):
        raise ConfigError(
            "map_unknown", f"expected 'occupied' or 'free' (cells between the thresholds), got {unknown!r}"
        )
    if "map" not in table:
        if "map_unknown" in table:
            raise ConfigError("map_unknown", "set without a map")
        return None
    name = table["map"]
    if not isinstance(name, str) or not name:
        raise ConfigError("map", f"expected the path of a map_server YAML file, got {name!r}"[:200])
    path = Path(name) if Path(name).is_absolute() or source == "<memory>" else Path(source).parent / name
    try:
        return load_occupancy_map(path, unknown=unknown)
    except MapError as exc:
        raise ConfigError("map", str(exc)) from None


def _check_free_starts(robots: tuple[RobotSpec, ...], occupancy: OccupancyMap) -> None:
    starts = np.array([r.start for r in robots], dtype=float)
    gaps = occupancy.distance_at(starts) - np.array([r.radius for r in robots])
    for i in np.flatnonzero(gaps < 0).tolist():
        raise ConfigError(
            f"robots[{i}].start",
            f"{list(robots[i].start)} puts the robot on the map's occupied cells ({occupancy.source})",
        )


BOUNDING_WALL = 0.2  # metres: the thickness of the walls that ``enclosed = true`` puts along the bounds


def bounding_walls(bounds: tuple[float, ...]) -> list[ShapeSpec]:
    """Four walls just outside the bounds (their surface on the bounds), sensed like any other wall."""
    xmin, ymin, xmax, ymax = bounds
    h = BOUNDING_WALL / 2
    sides = {
        "bounds-south": ((xmin - h, ymin - h), (xmax + h, ymin - h)),
        "bounds-east": ((xmax + h, ymin - h), (xmax + h, ymax + h)),
        "bounds-north": ((xmax + h, ymax + h), (xmin - h, ymax + h)),
        "bounds-west": ((xmin - h, ymax + h), (xmin - h, ymin - h)),
    }
    return [
        shape_from_table({"id": name, "shape": "wall", "points": [list(a), list(b)], "thickness": BOUNDING_WALL}, name)
        for name, (a, b) in sides.items()
    ]


def _unique(ids: list[str], key: str) -> None:
    seen: dict[str, int] = {}
    for i, body_id in enumerate(ids):
        if body_id in seen:
            raise ConfigError(f"{key}[{i}].id", f"duplicate id {body_id!r} (also {key}[{seen[body_id]}])")
        seen[body_id] = i


def _robot(
    table: Mapping[str, Any],
    defaults: Mapping[str, Any],
    where: str,
    target_ids: list[str],
    bounds: tuple[float, ...],
    dt: float,
) -> RobotSpec:
    check_keys(table, _ROBOT_KEYS, where)
    merged = {**defaults, **table}

    def need(key: str) -> Any:
        if key not in merged:
            raise ConfigError(f"{where}.{key}", "missing required key (set it here or in [robot_defaults])")
        return merged[key]

    robot_id = as_identifier(need("id"), f"{where}.id")
    start = as_point(need("start"), f"{where}.start")
    radius = _positive(need("radius"), f"{where}.radius")
    sensor_range = as_number(need("sensor_range"), f"{where}.sensor_range")
    if sensor_range < 0:
        raise ConfigError(f"{where}.sensor_range", f"must be >= 0, got {sensor_range}")
    moving_step = _positive(need("moving_step"), f"{where}.moving_step")
    if not (
        bounds[0] + radius <= start[0] <= bounds[2] - radius and bounds[1] + radius <= start[1] <= bounds[3] - radius
    ):
        raise ConfigError(
            f"{where}.start", f"{list(start)} puts the robot (radius {radius}) outside bounds {list(bounds)}"
        )
    target = merged.get("target", target_ids[0] if len(target_ids) == 1 else None)
    if target is not None:
        target = as_identifier(target, f"{where}.target")
        if target not in target_ids:
            raise ConfigError(
                f"{where}.target", f"no target with id {target!r} (targets: {', '.join(target_ids) or 'none'})"
            )
    elif target_ids:
        raise ConfigError(f"{where}.target", f"missing: several targets exist ({', '.join(target_ids)}), name one")

    inherited = _planner_table(defaults.get("planner", {}), "robot_defaults.planner")
    own = _planner_table(table.get("planner", {}), f"{where}.planner")
    if "name" in own and own["name"] != inherited.get("name", "soma"):
        inherited = {}  # another planner than the defaults': none of their parameters apply to it
    planner_table = {**inherited, **own}
    planner_name = planner_table.pop("name", "soma")
    if not isinstance(planner_name, str):
        raise ConfigError(f"{where}.planner.name", f"expected a planner's name, got {planner_name!r}"[:200])
    try:
        cls = planner_class(planner_name)
    except KeyError as exc:
        raise ConfigError(f"{where}.planner.name", str(exc.args[0])) from None
    params = build(cls.params_type, planner_table, f"{where}.planner")
    heading = math.radians(as_number(merged.get("heading", 0.0), f"{where}.heading"))
    heading = math.atan2(math.sin(heading), math.cos(heading))
    kinematics = kinematics_from_table(_optional_table(merged, "kinematics", where), f"{where}.kinematics")
    if kinematics.max_speed is not None and kinematics.max_speed * dt > moving_step * (1 + 1e-12):
        raise ConfigError(
            f"{where}.kinematics.max_speed",
            f"{kinematics.max_speed:g} m/s × dt {dt:g} s exceeds the moving step {moving_step:g} m",
        )
    sensor = sensor_from_table(_optional_table(merged, "sensor", where), f"{where}.sensor")
    if sensor.is_lidar and sensor_range <= 0:
        raise ConfigError(f"{where}.sensor_range", "a lidar needs a range > 0 (its beams' maximum range)")
    return RobotSpec(
        robot_id, start, radius, sensor_range, moving_step, target, planner_name, params, heading, kinematics, sensor
    )


def _planner_table(value: Any, where: str) -> dict[str, Any]:
    """``planner = "name"`` (that planner, with its defaults) or ``planner = { name = "name", key = value, … }``."""
    if isinstance(value, str):
        return {"name": value}
    return dict(_table(value, where))


def _optional_table(merged: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any] | None:
    value = merged.get(key)
    if value is None or isinstance(value, Mapping):
        return value
    hint = "; did you mean 'sensor_range'?" if key == "sensor" and isinstance(value, int | float) else ""
    got = type(value).__name__
    raise ConfigError(f"{where}.{key}", f"expected a table ({key} = {{ kind = ... }}), got {got}{hint}")


def _obstacle(table: Mapping[str, Any], where: str) -> ObstacleSpec | ShapeSpec:
    if table.get("shape", "disc") != "disc":
        return shape_from_table(table, where)
    check_keys(table, _OBSTACLE_KEYS, where)
    for key in ("id", "start", "radius"):
        if key not in table:
            raise ConfigError(f"{where}.{key}", "missing required key")
    obstacle_id = as_identifier(table["id"], f"{where}.id")
    start = as_point(table["start"], f"{where}.start")
    radius = _positive(table["radius"], f"{where}.radius")
    return ObstacleSpec(obstacle_id, radius, _motion(table.get("motion"), start, f"{where}.motion"))


def _crowd(table: Mapping[str, Any], bodies: list) -> tuple[CrowdSpec | None, list[ObstacleSpec]]:
    """``[crowd]``: how the crowd walks, and the members its layout generates (ids h0, h1, ...)."""
    walking = any(isinstance(b, ObstacleSpec) and isinstance(b.motion, CrowdMotion) for b in bodies)
    if "crowd" not in table and not walking:
        return None, []
    crowd = build(CrowdSpec, _table(table.get("crowd", {}), "crowd"), "crowd")
    for i, body in enumerate(bodies):  # a member without a speed of its own walks at the crowd's
        if isinstance(body, ObstacleSpec) and isinstance(body.motion, CrowdMotion) and body.motion.speed is None:
            bodies[i] = dataclasses.replace(body, motion=dataclasses.replace(body.motion, speed=crowd.speed))
    members = [
        ObstacleSpec(f"{GENERATED_PREFIX}{k}", crowd.radius, CrowdMotion(crowd.centre, speed=crowd.speed, placed=True))
        for k in range(crowd.humans)
    ]
    return crowd, members


def _target(table: Mapping[str, Any], where: str) -> TargetSpec:
    check_keys(table, _TARGET_KEYS, where)
    for key in ("id", "start"):
        if key not in table:
            raise ConfigError(f"{where}.{key}", "missing required key")
    target_id = as_identifier(table["id"], f"{where}.id")
    start = as_point(table["start"], f"{where}.start")
    return TargetSpec(target_id, _motion(table.get("motion"), start, f"{where}.motion"))


def _motion(table: Any, start: tuple[float, float], where: str) -> Motion:
    return motion_from_table(
        None if table is None else _table(table, where), start, where, for_target=where.startswith("targets")
    )


def _check_motions(scenario: Scenario, obstacles: list[ObstacleSpec | ShapeSpec]) -> None:
    """Every motion must give finite positions over the whole run (catches log(-t), 1/(t-5), overflow)."""
    times = (
        np.arange(scenario.max_ticks + 1, dtype=float) * scenario.dt
        if scenario.max_ticks <= 100_000
        else np.linspace(0, scenario.max_ticks * scenario.dt, 100_001)
    )
    for key, bodies in (("obstacles", obstacles), ("targets", scenario.targets)):
        for i, body in enumerate(bodies):
            positions = body.motion.positions(times)
            bad = ~np.isfinite(positions).all(axis=1)
            if bad.any():
                t = float(times[int(np.argmax(bad))])
                raise ConfigError(f"{key}[{i}].motion", f"position is not finite at t = {t:g} s")
            if np.abs(positions).max() > 1e9:
                raise ConfigError(f"{key}[{i}].motion", "position exceeds 1e9 m within the run")
