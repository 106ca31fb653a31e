"""What a learning robot sees and does, as Gymnasium spaces: an :class:`Observation` (the very one its agent would
receive over Zenoh) laid out in fixed-size arrays, and an action turned into the world's command.

Observation (a ``Dict``; lengths in metres, angles in radians, everything relative to the robot but its own
``position``):

- ``position`` (2,), ``heading`` (1,), ``velocity`` (2,): the robot's own, its velocity over the last tick;
- ``target`` (2,): the offset to its target, and ``has_target`` (1,): 1 while it has one (else 0 and zeros);
- ``obstacles`` (K, 3) and ``peers`` (K, 3): the K nearest sensed discs and robots as (dx, dy, radius), nearest
  first, with ``obstacles_mask`` / ``peers_mask`` (K,): 1 for a real row, 0 for padding;
- ``segments`` (S, 4): the nearest S edges of sensed shapes as (dx0, dy0, dx1, dy1), with ``segments_mask``;
- ``scan`` (B,): lidar robots only, each beam's range (no return: the sensor's range).

Action (a ``Box`` in [-1, 1]²): a holonomic robot's waypoint offset as a fraction of its moving step (a longer one
is clipped to the step); a unicycle's or car's (v, ω) as fractions of its top speed and turn rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from swarm.contracts import Observation, VelocityCommand
from swarm.core.scenario import RobotSpec, Scenario
from swarm.core.views import Views

__all__ = [
    "DEFAULT_LAYOUT",
    "Layout",
    "action_command",
    "action_commands",
    "action_space",
    "encode",
    "encode_views",
    "observation_space",
]


@dataclass(frozen=True)
class Layout:
    """How many rows an observation holds: discs and robots (``bodies``), shape edges (``segments``)."""

    bodies: int = 8
    segments: int = 16


DEFAULT_LAYOUT = Layout()


def _reach(scenario: Scenario) -> float:
    """A bound on every relative coordinate: the diagonal of the world's bounds."""
    xmin, ymin, xmax, ymax = scenario.bounds
    return float(math.hypot(xmax - xmin, ymax - ymin))


def observation_space(scenario: Scenario, robot: RobotSpec, layout: Layout) -> spaces.Dict:
    xmin, ymin, xmax, ymax = scenario.bounds
    reach = _reach(scenario)
    top = max(robot.moving_step / scenario.dt, robot.kinematics.max_speed or 0.0) * 2.0
    box = lambda low, high, shape: spaces.Box(low, high, shape, dtype=np.float32)  # noqa: E731
    parts = {
        "position": spaces.Box(
            np.array([xmin, ymin], np.float32), np.array([xmax, ymax], np.float32), dtype=np.float32
        ),
        "heading": box(-math.pi, math.pi, (1,)),
        "velocity": box(-top, top, (2,)),
        "target": box(-reach, reach, (2,)),
        "has_target": box(0.0, 1.0, (1,)),
        "obstacles": box(-reach, reach, (layout.bodies, 3)),
        "obstacles_mask": box(0.0, 1.0, (layout.bodies,)),
        "peers": box(-reach, reach, (layout.bodies, 3)),
        "peers_mask": box(0.0, 1.0, (layout.bodies,)),
        "segments": box(-reach, reach, (layout.segments, 4)),
        "segments_mask": box(0.0, 1.0, (layout.segments,)),
    }
    if robot.sensor.is_lidar:
        parts["scan"] = box(0.0, robot.sensor_range, (robot.sensor.beams,))
    return spaces.Dict(parts)


def action_space() -> spaces.Box:
    return spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)


def encode(
    observation: Observation, velocity: np.ndarray, robot: RobotSpec, scenario: Scenario, layout: Layout
) -> dict[str, np.ndarray]:
    """The observation of ``observation_space`` for this :class:`Observation` (``velocity``: the robot's over the
    last tick), every value clipped into its space's bounds."""
    here = np.asarray(observation.position, dtype=float).reshape(1, 2)
    target = np.full((1, 2), np.nan) if observation.target is None else np.asarray(observation.target, float)[None]
    discs = {}
    for name, sensed in (("obstacles", observation.obstacles), ("peers", observation.peers)):
        positions = np.asarray(sensed.positions, float).reshape(-1, 2)
        discs[name] = (np.zeros(len(positions), np.int64), positions, np.asarray(sensed.radii, float).reshape(-1))
    shapes = observation.shapes
    table, first = _edge_table(shapes.vertices, shapes.closed)
    owners, edges = _expand(np.array([0, len(shapes.vertices)]), np.arange(len(shapes.vertices)), first)
    batch = _Batch(here, np.array([observation.heading], float), np.asarray(velocity, float).reshape(1, 2), target)
    scan = observation.scan
    return _encode_batch(batch, discs, (owners, table[edges]), [scan], [robot], scenario, layout)[0]


def encode_views(
    views: Views, indices: Sequence[int], velocities: np.ndarray, robots: Sequence[RobotSpec], scenario: Scenario,
    layout: Layout,
) -> list[dict[str, np.ndarray]]:  # fmt: skip
    """``encode`` of robots ``indices`` at once, straight from the world's :class:`Views` (what the robots'
    ``Observation`` s hold, without making them): the same arrays, bit for bit (``velocities``: (len(indices), 2))."""
    idx = np.asarray(indices, dtype=np.int64)
    here = views.positions[idx]
    target = np.where(views.has_target[idx, None], views.targets[idx], np.nan)
    discs = {}
    for name, rows, positions, radii in (
        ("obstacles", views.obstacles, views.obstacle_positions, views.obstacle_radii),
        ("peers", views.peers, views.positions, views.radii),
    ):
        owners, which = _expand(rows.start, rows.index, idx=idx)
        discs[name] = (owners, positions[which], radii[which])
    table, first = _edge_table(views.shape_vertices, views.shape_closed)
    shape_owners, shape_edges = _expand(views.shapes.start, views.shapes.index, first, idx=idx)
    map_owners, pieces = _expand(views.map_pieces.start, views.map_pieces.index, idx=idx)
    map_rows = np.asarray(views.map_segments, float).reshape(-1, 4)[pieces]
    segments = (np.concatenate([shape_owners, map_owners]), np.vstack([table[shape_edges], map_rows]))
    scans = [views.scans.get(int(i)) for i in idx]
    batch = _Batch(here, views.headings[idx], np.asarray(velocities, float).reshape(-1, 2), target)
    return _encode_batch(batch, discs, segments, scans, robots, scenario, layout)


@dataclass(frozen=True)
class _Batch:
    here: np.ndarray  # (n, 2)
    heading: np.ndarray  # (n,)
    velocity: np.ndarray  # (n, 2)
    target: np.ndarray  # (n, 2), NaN rows: no target


def _encode_batch(batch, discs, segments, scans, robots, scenario, layout) -> list[dict[str, np.ndarray]]:
    """The observations of n robots from their sensed discs ``discs[name] = (owner, positions, radii)`` and
    sensed edges ``segments = (owner, (e, 4) absolute rows)``, each owner's rows in the order its observation
    lists them (ties in distance keep that order)."""
    n, here, reach = len(batch.here), batch.here, _reach(scenario)
    has_target = ~np.isnan(batch.target[:, 0])
    target = np.zeros((n, 2), np.float32)
    target[has_target] = batch.target[has_target] - here[has_target]
    columns = {
        "position": here.astype(np.float32),
        "heading": batch.heading.astype(np.float32).reshape(n, 1),
        "velocity": batch.velocity.astype(np.float32),
        "target": target,
        "has_target": has_target.astype(np.float32).reshape(n, 1),
    }
    for name, (owner, positions, radii) in discs.items():
        offsets = positions - here[owner]
        rows = np.column_stack([offsets, radii])
        gaps = np.hypot(offsets[:, 0], offsets[:, 1]) - radii
        columns[name], columns[f"{name}_mask"] = _nearest_rows(owner, rows, gaps, n, layout.bodies, 3)
    owner, absolute = segments
    rows = absolute - np.tile(here[owner], 2)
    columns["segments"], columns["segments_mask"] = _nearest_rows(
        owner, rows, _segment_distances(rows), n, layout.segments, 4
    )
    for key in ("target", "obstacles", "peers", "segments"):
        np.clip(columns[key], -reach, reach, out=columns[key])
    out = [{key: column[k] for key, column in columns.items()} for k in range(n)]
    for k, robot in enumerate(robots):
        if robot.sensor.is_lidar:
            ranges = np.zeros(robot.sensor.beams, np.float32)
            if scans[k] is not None:
                ranges = np.minimum(np.asarray(scans[k].ranges, np.float32), np.float32(robot.sensor_range))
            out[k]["scan"] = ranges
    return out


def _expand(start: np.ndarray, index: np.ndarray, first: np.ndarray | None = None, *, idx=None):
    """Compressed rows (owner i's items ``index[start[i]:start[i + 1]]``) as flat (owner, item) arrays, owners
    ``idx`` (default all) renumbered 0, 1, ...; with ``first``, each item k further expands to its
    ``first[k]:first[k + 1]`` (a shape's edges)."""
    n = len(start) - 1
    if idx is None or (len(idx) == n and (idx == np.arange(n)).all()):  # every owner, in order: as they are
        owners, items = np.repeat(np.arange(n), np.diff(start)), index
    else:
        owners, items = _ranges(start[idx], start[idx + 1])
        items = index[items]
    if first is not None:
        within, items = _ranges(first[items], first[items + 1])
        owners = owners[within]
    return owners, items


def _ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The concatenation of ``range(lo[k], hi[k])``, with k for each of its items."""
    counts = hi - lo
    which = np.repeat(np.arange(len(lo)), counts)
    offsets = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    return which, (np.repeat(lo, counts) + offsets).astype(np.int64)


def _edge_table(vertices: Sequence[np.ndarray], closed: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    """Every edge of the shapes as (x0, y0, x1, y1) rows, shape k's at rows ``first[k]:first[k + 1]``."""
    edges = []
    for points, is_closed in zip(vertices, closed):
        points = np.asarray(points, float).reshape(-1, 2)
        ends = np.vstack([points[1:], points[:1]]) if is_closed else points[1:]
        edges.append(np.column_stack([points[: len(ends)], ends]))
    first = np.concatenate([[0], np.cumsum([len(e) for e in edges], dtype=np.int64)]).astype(np.int64)
    return (np.vstack(edges) if edges else np.zeros((0, 4))), first


def _nearest_rows(owner, rows, distance, n: int, count: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Each owner's ``count`` rows nearest first (ties in their given order), zero-padded, with a 0/1 mask."""
    out = np.zeros((n, count, width), np.float32)
    mask = np.zeros((n, count), np.float32)
    if len(rows):
        order = np.lexsort((distance, owner))  # stable: equal keys keep their order
        sorted_owner = owner[order]
        rank = np.arange(len(order)) - np.searchsorted(sorted_owner, sorted_owner)
        keep = rank < count
        out[sorted_owner[keep], rank[keep]] = rows[order[keep]]
        mask[sorted_owner[keep], rank[keep]] = 1.0
    return out, mask


def _segment_distances(rows: np.ndarray) -> np.ndarray:
    """The distance from the origin (the robot) to each segment (dx0, dy0, dx1, dy1)."""
    if not len(rows):
        return np.zeros(0)
    start, edge = rows[:, 0:2], rows[:, 2:4] - rows[:, 0:2]
    length2 = (edge * edge).sum(axis=1)
    along = np.divide(-(start * edge).sum(axis=1), length2, out=np.zeros(len(rows)), where=length2 > 0)
    closest = start + np.clip(along, 0.0, 1.0)[:, None] * edge
    return np.hypot(closest[:, 0], closest[:, 1])


def action_command(action: np.ndarray, world, robot: RobotSpec):
    """The world's command for a learner's action: a waypoint (holonomic) or a :class:`VelocityCommand`."""
    return action_commands([action], world, [robot])[0]


def action_commands(actions: Sequence[np.ndarray], world, robots: Sequence[RobotSpec]) -> list:
    """``action_command`` of several learners at once (the holonomic ones' waypoints in one array operation)."""
    a = np.asarray(actions, dtype=float)
    if a.shape != (len(robots), 2):
        shapes = sorted({np.shape(action) for action in actions})
        raise ValueError(f"an action is 2 numbers in [-1, 1] (the action space's Box (2,)), not of shape {shapes}")
    a = np.clip(a, -1.0, 1.0)
    idx = np.array([world.index_of(robot.id) for robot in robots], dtype=np.int64).reshape(-1)
    holonomic = np.array([robot.kinematics.kind == "holonomic" for robot in robots], dtype=bool).reshape(-1)
    length = np.hypot(a[:, 0], a[:, 1])
    long = holonomic & (length > 1.0)
    a[long] = a[long] / length[long, None]
    steps = np.array([robot.moving_step for robot in robots], dtype=float).reshape(-1, 1)
    waypoints = np.asarray(world.robot_positions, float)[idx] + a * steps
    return [
        waypoints[k] if holonomic[k] else _velocity_command(a[k], world, robot, int(idx[k]))
        for k, robot in enumerate(robots)
    ]


def _velocity_command(a: np.ndarray, world, robot: RobotSpec, i: int) -> VelocityCommand:
    """A unicycle's or car's (v, ω) from an action in [-1, 1]²."""
    spec, max_speed = robot.kinematics, float(world.max_speeds[i])
    if spec.kind == "unicycle":
        turn = spec.max_angular_speed if spec.max_angular_speed is not None else math.pi / world.scenario.dt
    else:  # a car: the tightest turn at top speed
        lock = spec.max_steering if spec.max_steering is not None else math.radians(30.0)
        turn = max_speed * math.tan(lock) / float(spec.wheelbase)
    return VelocityCommand(float(a[0] * max_speed), float(a[1] * turn))
