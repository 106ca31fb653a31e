"""What one robot knows at one tick: its own pose, its target, and the bodies its sensors detect.

This is the only input a planner gets. It is built by :func:`swarm.core.world.World.observe` in-process and decoded
from the wire by an agent process, so both paths hand a planner the very same values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarm.geometry.outline import Outline

__all__ = ["NOTHING_SENSED", "NO_SHAPES", "Observation", "Sensed", "SensedShapes"]


@dataclass(frozen=True)
class Sensed:
    """Bodies within sensor range: ids, centres (k, 2) in metres and radii (k,) in metres."""

    ids: tuple[str, ...] = ()
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    radii: np.ndarray = field(default_factory=lambda: np.zeros(0))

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
class Observation:
    tick: int
    time: float  # seconds since the start of the run
    robot_id: str
    position: np.ndarray  # (2,)
    target: np.ndarray | None  # (2,), None when the robot has no target left
    obstacles: Sensed = NOTHING_SENSED
    peers: Sensed = NOTHING_SENSED
    shapes: SensedShapes = NO_SHAPES
