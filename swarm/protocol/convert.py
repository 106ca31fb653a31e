"""Messages from and to the core's objects: what a robot senses, its command and planning data, the world's state.

The world and the agents build every message here, so a field is filled in one place; floats go out in their
shortest exact form and come back as the same bits, which keeps Zenoh runs identical to in-process ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from msgspec import UNSET

from swarm.contracts import NO_SHAPES, Observation, Scan, Sensed, SensedShapes
from swarm.core.sensors import MAX_BEAMS
from swarm.protocol.codec import ProtocolError, pack_f32, unpack_f32, unpack_ranges
from swarm.protocol.messages import (
    MAX_POPULATION,
    Body,
    Cmd,
    Debug,
    DebugMap,
    Event,
    InfoMap,
    Kinematics,
    LaserScan,
    ObstacleState,
    RobotState,
    Sense,
    Sensor,
    Shape,
    ShapeState,
    State,
    TargetState,
    Velocity,
)

if TYPE_CHECKING:  # the agents use this module too: they need not load the world's code
    from swarm.core.kinematics import KinematicsSpec
    from swarm.core.sensors import SensorSpec
    from swarm.core.simulation import Event as WorldEvent
    from swarm.core.simulation import World
    from swarm.geometry.grid_map import OccupancyMap

__all__ = [
    "DebugData",
    "command",
    "debug_data",
    "debug_from_plan",
    "info_map",
    "kinematics_message",
    "laser_scan",
    "map_grid",
    "map_surface",
    "observation_from_sense",
    "sense_from_observation",
    "sensor_message",
    "shape_message",
    "state_from_world",
]


def _point(p: Sequence[float]) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _bodies(sensed: Sensed) -> list[Body]:
    velocities = [UNSET] * len(sensed) if sensed.velocities is None else sensed.velocities.tolist()
    return [
        Body(
            id=body_id,
            position=(float(p[0]), float(p[1])),
            radius=float(r),
            velocity=u if u is UNSET else (float(u[0]), float(u[1])),
        )
        for body_id, p, r, u in zip(sensed.ids, sensed.positions.tolist(), sensed.radii.tolist(), velocities)
    ]


def shape_message(shape_id: str, vertices: np.ndarray, closed: bool, thickness: float) -> Shape:
    return Shape(id=shape_id, closed=closed, points=[(p[0], p[1]) for p in vertices.tolist()], thickness=thickness)


def _shapes(sensed: SensedShapes) -> list[Shape]:
    return [shape_message(*shape) for shape in zip(sensed.ids, sensed.vertices, sensed.closed, sensed.thickness)]


def sense_from_observation(observation: Observation, *, target_id: str | None, deadline: float | None) -> Sense:
    return Sense(
        tick=observation.tick,
        time=observation.time,
        robot=observation.robot_id,
        position=_point(observation.position),
        target=None if observation.target is None else _point(observation.target),
        target_id=target_id,
        obstacles=_bodies(observation.obstacles),
        peers=_bodies(observation.peers),
        deadline=deadline,
        shapes=_shapes(observation.shapes) if len(observation.shapes) else UNSET,
        heading=float(observation.heading),
        scan=UNSET if observation.scan is None else laser_scan(observation.scan),
    )


def laser_scan(scan: Scan) -> LaserScan:
    return LaserScan(
        angle_min=float(scan.angle_min),
        angle_increment=float(scan.angle_increment),
        range_max=float(scan.range_max),
        ranges_f32=pack_f32(scan.ranges),
    )


def _scan(message: LaserScan) -> Scan:
    ranges = unpack_ranges(message.ranges_f32, "scan.ranges_f32", limit=MAX_BEAMS)
    return Scan(message.angle_min, message.angle_increment, message.range_max, ranges)


def _sensed(bodies: list[Body]) -> Sensed:
    if not bodies:
        return Sensed()
    known = all(b.velocity is not UNSET for b in bodies)  # an older world sends none
    return Sensed(
        tuple(b.id for b in bodies),
        np.array([b.position for b in bodies], dtype=float),
        np.array([b.radius for b in bodies], dtype=float),
        np.array([b.velocity for b in bodies], dtype=float) if known else None,
    )


def _sensed_shapes(shapes: list[Shape]) -> SensedShapes:
    """The rule a schema cannot state: a polygon has at least 3 points."""
    for k, shape in enumerate(shapes):
        if shape.closed and len(shape.points) < 3:
            raise ProtocolError(f"field 'shapes[{k}].points': a polygon needs at least 3 points")
    return SensedShapes(
        tuple(s.id for s in shapes),
        tuple(np.array(s.points, dtype=float) for s in shapes),
        tuple(s.closed for s in shapes),
        tuple(s.thickness for s in shapes),
    )


def observation_from_sense(sense: Sense) -> Observation:
    return Observation(
        tick=int(sense.tick),
        time=sense.time,
        robot_id=sense.robot,
        position=np.array(sense.position, dtype=float),
        target=None if sense.target is None else np.array(sense.target, dtype=float),
        obstacles=_sensed(sense.obstacles),
        peers=_sensed(sense.peers),
        shapes=NO_SHAPES if sense.shapes is UNSET else _sensed_shapes(sense.shapes),
        heading=0.0 if sense.heading is UNSET else float(sense.heading),
        scan=None if sense.scan is UNSET else _scan(sense.scan),
    )


def command(
    tick: int,
    waypoint: Sequence[float] | None,
    token: str,
    *,
    plan_ms: float | None = None,
    velocity: tuple[float, float] | None = None,
) -> Cmd:
    """A cmd with a waypoint, or (``waypoint=None``) with a velocity ``(v, omega)``."""
    return Cmd(
        tick=int(tick),
        waypoint=UNSET if waypoint is None else _point(waypoint),
        velocity=UNSET if velocity is None else Velocity(v=float(velocity[0]), omega=float(velocity[1])),
        token=token,
        plan_ms=UNSET if plan_ms is None else plan_ms,
    )


def kinematics_message(spec: KinematicsSpec, max_speed: float, dt: float) -> Kinematics:
    """A robot's kinematics as join_ok and info carry it, the world's limits resolved (``max_speed``; a unicycle's
    turn rate)."""
    from swarm.core.kinematics import angular_speed_limit

    car = spec.kind == "ackermann"
    return Kinematics(
        kind=spec.kind,
        max_speed=max_speed,
        max_angular_speed=angular_speed_limit(spec, dt) if spec.kind == "unicycle" else None,
        max_acceleration=spec.max_acceleration,
        max_angular_acceleration=spec.max_angular_acceleration,
        wheelbase=spec.wheelbase if car else None,
        max_steering=spec.max_steering if car else None,
        max_steering_rate=spec.max_steering_rate if car else None,
        speed_noise=spec.speed_noise,
        turn_noise=spec.turn_noise,
        reverse=spec.reverse,
    )


def sensor_message(spec: SensorSpec) -> Sensor:
    if not spec.is_lidar:
        return Sensor(kind="disc", fov=spec.fov)
    from swarm.geometry.raycast import beam_layout

    angle_min, increment = beam_layout(spec.beams, spec.fov)
    return Sensor(
        kind="lidar",
        fov=spec.fov,
        beams=spec.beams,
        angle_min=angle_min,
        angle_increment=increment,
        noise=spec.noise,
        dropout=spec.dropout,
    )


def info_map(occupancy: OccupancyMap) -> InfoMap:
    height, width = occupancy.occupied.shape
    return InfoMap(
        source=str(occupancy.source)[-256:],
        resolution=occupancy.resolution,
        origin=_point(occupancy.origin),
        size=(width, height),
        segments_f32=pack_f32(occupancy.segments.reshape(-1)),
    )


# -- planning data ---------------------------------------------------------------------------------------------------


def map_grid(centre: Sequence[float], half_width: float, cells: int) -> tuple[np.ndarray, tuple[float, float], float]:
    """The (cells, cells, 2) grid of points a debug map covers, its origin (lower-left) and cell size."""
    cell = 2 * half_width / (cells - 1)
    origin = (float(centre[0]) - half_width, float(centre[1]) - half_width)
    axis = np.arange(cells) * cell
    gx, gy = np.meshgrid(origin[0] + axis, origin[1] + axis, indexing="xy")
    return np.stack([gx, gy], axis=-1), origin, cell


def map_surface(origin: Sequence[float], cell: float, values: np.ndarray) -> DebugMap:
    """An n × n grid of fitness values (row-major from the lower-left, x fastest), packed."""
    return DebugMap(origin=_point(origin), cell=float(cell), cells=int(values.shape[0]), values_f32=pack_f32(values))


def debug_from_plan(observation: Observation, plan: Any, plan_ms: float, surface: DebugMap | None = None) -> Debug:
    """One tick's planning data: the final population (packed: far cheaper to write and to read than JSON
    numbers), the waypoint and its fitness, and every few ticks the robot's imaginary map."""
    population = np.zeros((0, 2)) if plan.population is None else plan.population
    return Debug(
        tick=observation.tick,
        robot=observation.robot_id,
        position=_point(observation.position),
        waypoint=_point(plan.waypoint),
        fitness=float(plan.fitness) if math.isfinite(plan.fitness) else None,
        trapped=bool(plan.trapped),
        population_f32=pack_f32(population),
        plan_ms=float(plan_ms),
        map=UNSET if surface is None else surface,
    )


@dataclass(frozen=True)
class DebugMapData:
    origin: tuple[float, float]
    cell: float
    cells: int
    values: np.ndarray  # (cells * cells,) float64


@dataclass(frozen=True)
class DebugData:
    """A debug message checked against its key and unpacked, as a recorder draws it."""

    robot: str
    tick: int
    position: tuple[float, float]
    waypoint: tuple[float, float]
    plan_ms: float
    fitness: float | None
    trapped: bool
    population: np.ndarray  # (n, 2) float64
    map: DebugMapData | None


def debug_data(debug: Debug, robot_from_key: str) -> DebugData:
    """The rules a schema cannot state: the robot is the key's, the map holds cells² values."""
    if debug.robot != robot_from_key:
        raise ProtocolError(f"field 'robot' is {debug.robot!r} but the key is for {robot_from_key!r}")
    if debug.population_f32 is not UNSET:
        population = unpack_f32(debug.population_f32, "population_f32", limit=2 * MAX_POPULATION).reshape(-1, 2)
    elif debug.population is not UNSET:
        population = np.array(debug.population, dtype=float).reshape(-1, 2)
    else:
        population = np.zeros((0, 2))
    surface = None
    if debug.map is not UNSET:
        m = debug.map
        count = int(m.cells) ** 2
        if m.values_f32 is not UNSET:
            values = unpack_f32(m.values_f32, "map.values_f32", count=count)
        else:
            if len(m.values) != count:
                raise ProtocolError(f"field 'map.values' must hold {count} numbers (cells²)")
            values = np.array(m.values, dtype=float)
        surface = DebugMapData(m.origin, m.cell, int(m.cells), values)
    return DebugData(
        robot=debug.robot,
        tick=int(debug.tick),
        position=debug.position,
        waypoint=debug.waypoint,
        plan_ms=debug.plan_ms,
        fitness=None if debug.fitness is UNSET else debug.fitness,
        trapped=debug.trapped is True,
        population=population,
        map=surface,
    )


# -- ground truth ----------------------------------------------------------------------------------------------------


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _shape_states(world: World, detected: np.ndarray) -> list[ShapeState]:
    _, vertices = world.shape_outline()
    robot_ids = world.robot_ids
    return [
        ShapeState(
            id=shape_id,
            closed=spec.closed,
            points=[(p[0], p[1]) for p in points.tolist()],
            thickness=spec.thickness,
            detected_by=[robot_ids[k] for k in np.flatnonzero(detected[:, j])],
        )
        for j, (shape_id, spec, points) in enumerate(zip(world.shape_ids, world.scenario.shapes, vertices))
    ]


def state_from_world(world: World, events: list[WorldEvent]) -> State:
    mask = world.detected_obstacle_mask()
    discs = len(world.obstacle_ids)
    detected = mask[:, :discs]
    robot_ids = world.robot_ids
    return State(
        tick=world.tick,
        time=world.time,
        robots=[
            RobotState(
                id=rid,
                position=(p[0], p[1]),
                radius=r,
                status=world.stats[rid].status,
                clearance=_finite_or_none(c),
                target_distance=_finite_or_none(d),
                heading=h,
                velocity=(u[0], u[1]),
                scan_f32=UNSET if k not in world.scans else pack_f32(world.scans[k]),
            )
            for k, (rid, p, r, c, d, h, u) in enumerate(
                zip(
                    robot_ids,
                    world.robot_positions.tolist(),
                    world.robot_radii.tolist(),
                    world.clearance_now.tolist(),
                    world.target_distance_now.tolist(),
                    world.robot_headings.tolist(),
                    world.robot_velocities.tolist(),
                )
            )
        ],
        obstacles=[
            ObstacleState(
                id=oid,
                position=(p[0], p[1]),
                radius=r,
                detected_by=[robot_ids[k] for k in np.flatnonzero(detected[:, j])],
                velocity=(u[0], u[1]),
            )
            for j, (oid, p, r, u) in enumerate(
                zip(
                    world.obstacle_ids,
                    world.obstacle_positions.tolist(),
                    world.obstacle_radii.tolist(),
                    world.obstacle_velocities.tolist(),
                )
            )
        ],
        targets=[
            TargetState(id=tid, position=(p[0], p[1]), caught=bool(c))
            for tid, p, c in zip(world.target_ids, world.target_positions.tolist(), world.target_caught.tolist())
        ],
        events=[Event(kind=e.kind, robot=e.robot, other=e.other, detail=e.detail) for e in events],
        shapes=_shape_states(world, mask[:, discs:]) if world.shape_ids else UNSET,
    )
