"""The contract between the world and a robot's brain: what a robot knows at one tick (:class:`Observation`), the
fixed facts of its body (:class:`RobotBody`), and what it answers (:class:`Plan`, or a :class:`VelocityCommand`).

An :class:`Observation` is the only input a planner gets. It is built by
:meth:`swarm.core.simulation.World.observe` in-process and decoded from the wire by an agent process, so both
paths hand a planner the very same values. This module sits beneath both the world (``swarm.core``) and the
planners (``swarm.planning``): neither imports the other's contract.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarm.geometry.outline import Outline

__all__ = [
    "NOTHING_SENSED",
    "NO_SHAPES",
    "Observation",
    "Plan",
    "RobotBody",
    "Scan",
    "Sensed",
    "SensedShapes",
    "VelocityCommand",
]


@dataclass(frozen=True)
class Sensed:
    """Bodies within sensor range: ids, centres (k, 2) in metres and radii (k,) in metres; ``velocities`` (k, 2) in
    m/s is the world's own (each body's move over the last tick / dt, exact), None when not given (an older world,
    or a view built by a planner). Our planners do not read it: they estimate velocities from their own history."""

    ids: tuple[str, ...] = ()
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    velocities: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.ids)


NOTHING_SENSED = Sensed()


@dataclass(frozen=True)
class SensedShapes:
    """Shapes within sensor range (boxes, polygons, walls): ids, each one's vertices (k, 2) in metres as they are
    now, whether it is closed (a polygon) or open (a wall), and its thickness (0 for closed shapes)."""

    ids: tuple[str, ...] = ()
    vertices: tuple[np.ndarray, ...] = ()
    closed: tuple[bool, ...] = ()
    thickness: tuple[float, ...] = ()

    def __len__(self) -> int:
        return len(self.ids)

    def outline(self) -> Outline:
        return Outline.of(self.vertices, self.closed, [t / 2 for t in self.thickness])


NO_SHAPES = SensedShapes()


@dataclass(frozen=True)
class Scan:
    """A lidar scan as a ROS ``sensor_msgs/LaserScan`` lays it out: beam b points at
    ``heading + angle_min + b · angle_increment`` (radians) and reads ``ranges[b]`` metres, ``inf`` for no return."""

    angle_min: float
    angle_increment: float
    range_max: float
    ranges: np.ndarray  # (B,) float32

    def points(self, position: np.ndarray, heading: float) -> tuple[np.ndarray, np.ndarray]:
        """The returns as world points (k, 2) and the index of each one's beam (k,)."""
        beams = np.flatnonzero(np.isfinite(self.ranges))
        angles = heading + self.angle_min + beams * self.angle_increment
        r = self.ranges[beams].astype(float)
        return np.column_stack([position[0] + r * np.cos(angles), position[1] + r * np.sin(angles)]), beams


@dataclass(frozen=True)
class Observation:
    tick: int
    time: float  # seconds since the start of the run
    robot_id: str
    position: np.ndarray  # (2,)
    target: np.ndarray | None  # (2,), None when the robot has no target left
    obstacles: Sensed = NOTHING_SENSED
    peers: Sensed = NOTHING_SENSED
    shapes: SensedShapes = NO_SHAPES
    heading: float = 0.0  # radians, counter-clockwise from +x
    scan: Scan | None = None  # lidar robots: what the beams returned (then obstacles, peers and shapes are empty)


@dataclass(frozen=True)
class RobotBody:
    """The fixed facts about a robot that a planner may rely on."""

    robot_id: str
    radius: float
    moving_step: float  # metres per tick, at most
    dt: float  # seconds per tick
    bounds: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax of the robot's centre + radius
    sensor_range: float = float("inf")  # surfaces this close to its centre are sensed


@dataclass
class Plan:
    """A planner's answer for one tick: the waypoint, plus what it looked at (for recordings and tests)."""

    waypoint: np.ndarray  # (2,) absolute, metres
    fitness: float = float("nan")
    population: np.ndarray | None = None  # (P, 2) absolute candidate points of the final population
    trapped: bool = False  # a trap was detected at this tick and the hills were raised
    velocity: tuple[float, float] | None = None  # instead of the waypoint: (v m/s, omega rad/s) for the tick


@dataclass(frozen=True)
class VelocityCommand:
    """A command in velocities, for agents that think in them: forward speed (m/s) and turn rate (rad/s, counter-
    clockwise), applied for one tick within the robot's kinematic limits."""

    v: float
    omega: float
