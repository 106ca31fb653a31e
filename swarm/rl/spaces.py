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
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from swarm.contracts import Observation, VelocityCommand
from swarm.core.scenario import RobotSpec, Scenario

__all__ = ["DEFAULT_LAYOUT", "Layout", "action_command", "action_space", "encode", "observation_space"]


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


def _nearest_rows(rows: np.ndarray, distance: np.ndarray, count: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    out = np.zeros((count, width), np.float32)
    mask = np.zeros(count, np.float32)
    keep = np.argsort(distance, kind="stable")[:count]
    out[: len(keep)] = rows[keep]
    mask[: len(keep)] = 1.0
    return out, mask


def encode(
    observation: Observation, velocity: np.ndarray, robot: RobotSpec, scenario: Scenario, layout: Layout
) -> dict[str, np.ndarray]:
    """The observation of ``observation_space`` for this :class:`Observation` (``velocity``: the robot's over the
    last tick), every value clipped into its space's bounds."""
    here = np.asarray(observation.position, dtype=float)
    reach = _reach(scenario)
    out: dict[str, np.ndarray] = {
        "position": here.astype(np.float32),
        "heading": np.array([observation.heading], np.float32),
        "velocity": np.asarray(velocity, np.float32),
    }
    if observation.target is None:
        out["target"], out["has_target"] = np.zeros(2, np.float32), np.zeros(1, np.float32)
    else:
        out["target"] = (np.asarray(observation.target, float) - here).astype(np.float32)
        out["has_target"] = np.ones(1, np.float32)
    for name, sensed in (("obstacles", observation.obstacles), ("peers", observation.peers)):
        offsets = np.asarray(sensed.positions, float).reshape(-1, 2) - here
        rows = np.column_stack([offsets, np.asarray(sensed.radii, float).reshape(-1)])
        gaps = np.hypot(offsets[:, 0], offsets[:, 1]) - rows[:, 2]
        out[name], out[f"{name}_mask"] = _nearest_rows(rows, gaps, layout.bodies, 3)
    edges = []
    for vertices, closed in zip(observation.shapes.vertices, observation.shapes.closed):
        points = np.asarray(vertices, float).reshape(-1, 2)
        ends = np.vstack([points[1:], points[:1]]) if closed else points[1:]
        edges.append(np.column_stack([points[: len(ends)] - here, ends - here]))
    edge_rows = np.vstack(edges) if edges else np.zeros((0, 4))
    out["segments"], out["segments_mask"] = _nearest_rows(edge_rows, _segment_distances(edge_rows), layout.segments, 4)
    if robot.sensor.is_lidar:
        ranges = np.zeros(robot.sensor.beams, np.float32)
        if observation.scan is not None:
            ranges = np.minimum(np.asarray(observation.scan.ranges, np.float32), np.float32(robot.sensor_range))
        out["scan"] = ranges
    for key in ("target", "obstacles", "peers", "segments"):
        np.clip(out[key], -reach, reach, out=out[key])
    return out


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
    i = world.index_of(robot.id)
    a = np.clip(np.asarray(action, dtype=float).reshape(2), -1.0, 1.0)
    if robot.kinematics.kind == "holonomic":
        length = float(np.hypot(*a))
        if length > 1.0:
            a = a / length
        return np.asarray(world.robot_positions[i], float) + a * robot.moving_step
    spec, max_speed = robot.kinematics, float(world.max_speeds[i])
    if spec.kind == "unicycle":
        turn = spec.max_angular_speed if spec.max_angular_speed is not None else math.pi / world.scenario.dt
    else:  # a car: the tightest turn at top speed
        lock = spec.max_steering if spec.max_steering is not None else math.radians(30.0)
        turn = max_speed * math.tan(lock) / float(spec.wheelbase)
    return VelocityCommand(float(a[0] * max_speed), float(a[1] * turn))
