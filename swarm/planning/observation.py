"""What one robot knows at one tick: its own pose, its target, and the bodies its sensors detect.

This is the only input a planner gets. It is built by :func:`swarm.core.world.World.observe` in-process and decoded
from the wire by an agent process, so both paths hand a planner the very same values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["NOTHING_SENSED", "Observation", "Sensed"]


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
class Observation:
    tick: int
    time: float  # seconds since the start of the run
    robot_id: str
    position: np.ndarray  # (2,)
    target: np.ndarray | None  # (2,), None when the robot has no target left
    obstacles: Sensed = NOTHING_SENSED
    peers: Sensed = NOTHING_SENSED
